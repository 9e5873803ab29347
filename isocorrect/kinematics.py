"""Arm kinematics: α(t), α̇(t), α̈(t) in SI.

The isokinetic constraint fixes the arm's motion, so every effect is a
closed-form function of these three arrays (no ODE is ever solved).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from isocorrect.errors import ParameterError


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
    """

    alpha_rad: np.ndarray
    alpha_dot_rad_s: np.ndarray
    alpha_ddot_rad_s2: np.ndarray
    time_s: np.ndarray | None = None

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
                     smooth_s: float = 0.0) -> "Kinematics":
        """Build from sampled angle (and, when the file has it, velocity).

        Parameters
        ----------
        time_s : array_like
            Strictly increasing sample times, s.
        alpha_rad : array_like
            Arm angle, rad.
        alpha_dot_rad_s : array_like, optional
            Measured velocity; differentiated from the angle when absent.
        smooth_s : float
            Width of a centred moving average applied to the velocity before it
            is differentiated for α̈ (0: none). Real velocity channels are noisy.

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
        ad = np.gradient(a, t) if alpha_dot_rad_s is None else np.asarray(alpha_dot_rad_s, float)
        v = ad
        if smooth_s > 0:
            dt = float(np.median(np.diff(t)))
            w = max(1, int(round(smooth_s / dt)))
            if w > 1:
                v = np.convolve(ad, np.ones(w) / w, mode="same")
        add = np.gradient(v, t)
        return cls(a, ad, add, t)
