"""Arm kinematics: α(t), α̇(t), α̈(t) in SI.

The isokinetic constraint fixes the arm's motion, so every effect is a
closed-form function of these three arrays (no ODE is ever solved). α̈ (and α̇
when a file has no velocity) comes from :func:`isocorrect.signal.derivative.derivative`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.signal.derivative import (commanded_stretches, constant_stretches, derivative,
                                          derivative_noise_sd, derivative_truncation,
                                          derivative_with_gain)


@dataclass(frozen=True)
class Kinematics:
    """Arm angle and its time derivatives, model frame.

    Attributes
    ----------
    alpha_rad : ndarray
        Arm angle α, rad.
    alpha_dot_rad_s : ndarray
        α̇, rad/s.
    alpha_ddot_rad_s2 : ndarray
        α̈, rad/s² (zero in the isokinetic phase, large in the ramps).
    time_s : ndarray or None
        Sample times, s, when known.
    alpha_ddot_sd_rad_s2 : ndarray or None
        SD of α̈ from the noise of the velocity it was differentiated from, rad/s²
        (None: α̈ is exact, e.g. given by the file or by the protocol).
    """

    alpha_rad: np.ndarray
    alpha_dot_rad_s: np.ndarray
    alpha_ddot_rad_s2: np.ndarray
    time_s: np.ndarray | None = None
    alpha_ddot_sd_rad_s2: np.ndarray | None = None

    def __post_init__(self):
        a = np.atleast_1d(np.asarray(self.alpha_rad, dtype=float))
        n = a.shape
        ad = np.broadcast_to(np.asarray(self.alpha_dot_rad_s, dtype=float), n).copy()
        add = np.broadcast_to(np.asarray(self.alpha_ddot_rad_s2, dtype=float), n).copy()
        for name, arr in (("angle", a), ("velocity", ad), ("acceleration", add)):
            if arr.size and not np.all(np.isfinite(arr)):
                i = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ParameterError(f"arm {name} is not finite at sample {i} (NaN or inf)")
        object.__setattr__(self, "alpha_rad", a)
        object.__setattr__(self, "alpha_dot_rad_s", ad)
        object.__setattr__(self, "alpha_ddot_rad_s2", add)
        if self.alpha_ddot_sd_rad_s2 is not None:
            sd = np.broadcast_to(np.asarray(self.alpha_ddot_sd_rad_s2, dtype=float), n).copy()
            object.__setattr__(self, "alpha_ddot_sd_rad_s2", sd)

    def __len__(self) -> int:
        return self.alpha_rad.size

    @cached_property
    def trig(self) -> tuple[np.ndarray, np.ndarray]:
        """(cos α, sin α), computed once for these kinematics (fits reuse them)."""
        return np.cos(self.alpha_rad), np.sin(self.alpha_rad)

    @classmethod
    def static(cls, alpha_rad) -> "Kinematics":
        """Isometric: the arm held still at each angle."""
        a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
        return cls(a, np.zeros_like(a), np.zeros_like(a))

    @classmethod
    def constant_velocity(cls, alpha_rad, alpha_dot_rad_s) -> "Kinematics":
        """Isokinetic phase: α̇ given, α̈ = 0."""
        a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
        return cls(a, np.broadcast_to(alpha_dot_rad_s, a.shape), np.zeros_like(a))

    @classmethod
    def from_samples(cls, time_s, alpha_rad, alpha_dot_rad_s=None,
                     smooth_s: float | None = None,
                     commanded_speed_rad_s=None) -> "Kinematics":
        """Build from sampled angle (and, when the file has it, velocity).

        α̈ is the Savitzky–Golay derivative of the velocity (zero lag; window from the
        sampling rate, :func:`isocorrect.signal.derivative.derivative_window`), zero where
        the angle does not change (the arm still) and where the speed holds the commanded
        isokinetic speed within its noise, with its SD from the velocity's own noise and
        the truncation error of the fit (short ramps,
        :func:`isocorrect.signal.derivative.derivative_truncation`) (:attr:`alpha_ddot_sd_rad_s2`).

        Parameters
        ----------
        time_s : array_like
            Strictly increasing sample times, s.
        alpha_rad : array_like
            Arm angle, rad.
        alpha_dot_rad_s : array_like, optional
            Measured velocity; differentiated from the angle when absent.
        smooth_s : float, optional
            Span of the derivative's window, s (None or 0: the default,
            :data:`isocorrect.signal.derivative.DERIVATIVE_WINDOW_S`, at least 7 samples).
        commanded_speed_rad_s : array_like, optional
            The programmed isokinetic speed per sample, rad/s (magnitude; 0 where none),
            e.g. a file's ``speed_dps`` column.

        Raises
        ------
        ParameterError
            If time is not strictly increasing.
        """
        t = np.asarray(time_s, dtype=float)
        a = np.asarray(alpha_rad, dtype=float)
        if t.size >= 2 and not np.all(np.diff(t) > 0):
            i = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
            raise ParameterError(f"time is not strictly increasing at sample {i}")
        if t.size < 2:
            z = np.zeros_like(a)
            return cls(a, z if alpha_dot_rad_s is None else alpha_dot_rad_s, z, t)
        window_s = smooth_s if smooth_s else None
        ad = (derivative(a, t, window_s=window_s) if alpha_dot_rad_s is None
              else np.asarray(alpha_dot_rad_s, float))
        # where the angle does not change the arm is still: α̈ = 0 whatever the velocity's
        # noise, and no window reaches across the start of a movement
        still = constant_stretches(a, t, window_s=window_s)
        sd_v = derivative_noise_sd(ad, t, window_s=window_s, still=still)
        if commanded_speed_rad_s is not None:
            still = still | commanded_stretches(ad, t, commanded_speed_rad_s, sd_v,
                                                window_s=window_s)
        add, gain = derivative_with_gain(ad, t, window_s=window_s, still=still)
        trunc = derivative_truncation(ad, t, window_s=window_s, still=still, noise_sd=sd_v)
        return cls(a, ad, add, t, np.hypot(np.sqrt(gain) * sd_v, trunc))
