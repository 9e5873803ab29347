"""The noise floor of a run: how small a model's residual can possibly get.

Method ``repeat`` (default when a run has repetitions)
    Samples of two repetitions of the same condition (same set, same
    movement direction, same place in the repetition) taken at the same arm
    angle carry the same systematic error, whatever it is: the muscle torque,
    every modelled or unmodelled effect. Their difference cancels it and
    leaves only the two noise samples, so with d_i = r_b(α_i) − r_a(α_i)::

        σ̂² = mean(d²) / 2

    Differences beyond 5 robust SDs (1.4826 × MAD) are dropped first: they
    come from pairs that do not match (run edges, a repetition that differs)
    and would not occur in Gaussian noise. Repetitions are seconds apart, far longer than the correlation time of
    filtered sensor noise, so the estimate is right for white and low-pass
    noise alike. Pairs are matched by nearest angle (nearest time within an
    isometric hold), never interpolated: interpolating noise averages it and
    would bias σ̂ low. Matches further apart than ``tol`` are dropped. The pairing is
    :func:`isocorrect.signal.pairing.repetition_differences` (``apply`` uses it too).

Method ``smooth`` (fallback without repetitions, when the times are known)
    The project's noise model (:func:`isocorrect.signal.noise.estimate_noise`): the
    residual about a Savitzky–Golay smooth, with the share of a low-passed noise the
    smooth takes put back from the noise's fitted corner; a lower bound only when the
    noise is correlated beyond what the smooth can see (then labelled so).

Method ``diff`` (without repetitions or times)
    The second difference of the residual removes any smooth systematic
    part; for white noise ``var(r_{i+1} − 2 r_i + r_{i−1}) = 6 σ²``. Filtered
    (low-pass) noise is smooth too, so this underestimates it: the result is
    then a lower bound and is labelled so.

Numerical floor
    A noise-free run (a virtual session without ``--noise-nm``) would give
    σ̂ = 0, and no model could "reach" a zero floor through the rounding of
    the numbers in its file. The estimate is therefore never below
    ``MIN_FLOOR_NM`` = 1e-6 N·m, far below any ergometer's resolution
    (0.01–0.1 N·m); the note says when this limit was used.

The same difference series gives the noise's correlation: its normalised
autocorrelation equals the noise's, so ``tau`` (integrated autocorrelation
time, samples) gives the effective number of independent samples of any
residual, ``n_eff = n / tau``, and ``decorrelation_lag`` the step at which
decimated samples are nearly independent.

References
----------
Rice, J. (1984). Bandwidth choice for nonparametric regression. Ann. Statist.
12, 1215–1230 (difference-based variance estimators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from isocorrect.errors import InputError
from isocorrect.segment import motion_direction
from isocorrect.signal.derivative import derivative
from isocorrect.signal.noise import autocorrelation, estimate_noise, noise_family_acf
from isocorrect.signal.pairing import MIN_FLOOR_NM, repetition_differences

#: "Reaches the noise floor": RMS at most this many times the noise floor. The one
#: threshold for compare, diagnose and the residual's signature.
REACH_FACTOR = 1.1


def at_noise_floor(rms_nm: float, floor_nm: float) -> bool:
    """Whether a residual RMS reaches the noise floor: RMS ≤ REACH_FACTOR × floor."""
    return bool(rms_nm <= REACH_FACTOR * floor_nm)


@dataclass
class NoiseFloor:
    """A noise-floor estimate.

    Attributes
    ----------
    sd_nm : float
        Estimated noise standard deviation, N·m (or the unit of the input).
    method : str
        ``repeat`` or ``diff``.
    n_pairs : int
        Difference samples used.
    tau : float
        Integrated autocorrelation time of the noise, samples (1 = white).
    decorrelation_lag : int
        Smallest lag at which the noise autocorrelation falls below 0.1.
    lower_bound : bool
        True when the estimate can only be a lower bound (``diff`` method).
    note : str
        How it was obtained, in words.
    """

    sd_nm: float
    method: str
    n_pairs: int
    tau: float = 1.0
    decorrelation_lag: int = 1
    lower_bound: bool = False
    note: str = ""
    extra: dict = field(default_factory=dict)

    def n_eff(self, n: int) -> float:
        """Effective independent samples among ``n`` noisy samples: n / tau."""
        return float(max(1.0, n / max(self.tau, 1.0)))

    def to_dict(self) -> dict:
        return {"sd_nm": self.sd_nm, "method": self.method, "n_pairs": self.n_pairs,
                "tau_samples": self.tau, "decorrelation_lag": self.decorrelation_lag,
                "lower_bound": self.lower_bound, "note": self.note}


def movement_direction(alpha_dot_rad_s, time_s) -> np.ndarray:
    """−1, 0, +1 per sample: the direction of the arm inside each sweep the segmentation
    finds (:func:`isocorrect.segment.motion_direction`), 0 on a still arm."""
    return motion_direction(time_s, alpha_dot_rad_s)


def correlation_time(series_list: list[np.ndarray], max_lag: int = 200) -> tuple[float, int]:
    """Integrated autocorrelation time (samples) and decorrelation lag of a noise.

    ``tau = 1 + 2 Σ ρ_k`` summed while ρ_k > 0 (initial positive sequence),
    the ACF averaged over the pieces weighted by length; the lag is the first
    k with ρ_k < 0.1.
    """
    acc = np.zeros(max_lag + 1)
    wsum = np.zeros(max_lag + 1)
    for s in series_list:
        s = np.asarray(s, float)
        if s.size < 8:
            continue
        m = min(max_lag, s.size // 4)
        a = autocorrelation(s, m)
        acc[: a.size] += a * s.size
        wsum[: a.size] += s.size
    ok = wsum > 0
    if not ok[1:].any():
        return 1.0, 1
    rho = np.where(ok, acc / np.where(ok, wsum, 1), 0.0)
    tau = 1.0
    lag = 1
    found = False
    for k in range(1, rho.size):
        if not ok[k]:
            break
        if not found and rho[k] < 0.1:
            lag, found = k, True
        if rho[k] <= 0:
            if not found:
                lag, found = k, True
            break
        tau += 2.0 * rho[k]
    if not found:
        lag = rho.size - 1
    return float(tau), int(max(lag, 1))


def estimate_noise_floor(residual_nm, alpha_rad, *, alpha_dot_rad_s=None, time_s=None,
                         condition=None, rep=None, method: str = "auto",
                         angle_tol_rad: float | None = None) -> NoiseFloor:
    """Estimate the noise SD of a residual (or of any repeated signal).

    Parameters
    ----------
    residual_nm : array_like
        Model residual (model − reading), or the reading itself; N·m.
    alpha_rad : array_like
        Arm angle, rad.
    alpha_dot_rad_s : array_like, optional
        Arm velocity (movement direction); differentiated from the angle when absent.
    time_s : array_like, optional
        Sample times (needed to match samples inside isometric holds).
    condition : array_like, optional
        A label per sample that is equal for samples of the same condition
        (e.g. the set number: speed × torque level × contraction mode).
    rep : array_like, optional
        Repetition number per sample (0: not in a repetition). Without it
        every run of the same condition and direction counts as a repetition.
    method : {"auto", "repeat", "smooth", "diff"}
        ``auto``: ``repeat`` when enough repeated samples exist, else ``smooth`` (with
        ``time_s``), else ``diff``.
    angle_tol_rad : float, optional
        Largest angle mismatch of a matched pair (default: the larger of
        0.5° and the median angle step of moving samples).

    Returns
    -------
    NoiseFloor

    Raises
    ------
    InputError
        If the residual has fewer than 10 finite samples.
    """
    r = np.asarray(residual_nm, dtype=float)
    a = np.asarray(alpha_rad, dtype=float)
    n = r.size
    if n < 10 or np.count_nonzero(np.isfinite(r)) < 10:
        raise InputError("too few samples to estimate the noise floor")
    if alpha_dot_rad_s is None:
        t = np.arange(n, dtype=float) if time_s is None else np.asarray(time_s, float)
        alpha_dot_rad_s = derivative(a, t)
    t = np.arange(n, dtype=float) if time_s is None else np.asarray(time_s, float)
    if method not in ("auto", "repeat", "smooth", "diff"):
        raise InputError(f"noise-floor method {method!r}: choose auto, repeat, smooth or diff")
    nf = None
    if method in ("auto", "repeat"):
        nf = _repeat(r, a, np.asarray(alpha_dot_rad_s, float), t, condition, rep, angle_tol_rad)
        if nf is None and method == "repeat":
            raise InputError("no repeated samples to estimate the noise floor from "
                             "(the run needs at least two repetitions of a condition)")
    if nf is None and method in ("auto", "smooth") and time_s is not None:
        nf = _smooth(r, t, np.asarray(alpha_dot_rad_s, float))
    return _at_least_numerical(nf if nf is not None else _diff(r))


def _smooth(r: np.ndarray, t: np.ndarray, v: np.ndarray) -> NoiseFloor | None:
    """The project's noise model on the residual (:func:`isocorrect.signal.noise.estimate_noise`):
    a Savitzky–Golay residual, the share a low-passed noise loses to the smooth put back."""
    dt = np.diff(t)
    dt = dt[np.isfinite(dt) & (dt > 0)]
    if not dt.size or not np.isfinite(r).all():
        return None
    nm = estimate_noise(r, 1.0 / float(np.median(dt)), speed_dps=np.degrees(np.abs(v)))
    if not math.isfinite(nm.sd_nm):
        return None
    lag = int(np.argmax(noise_family_acf(None if nm.corner_hz is None else
                                         nm.corner_hz * float(np.median(dt)), 4096) < 0.1))
    return NoiseFloor(sd_nm=nm.sd_nm, method="smooth", n_pairs=int(r.size), tau=nm.tau_samples,
                      decorrelation_lag=max(lag, 1), lower_bound=nm.lower_bound,
                      note=f"from the residual about a smooth (no repetitions to compare): "
                           f"{nm.note}")


def _at_least_numerical(nf: NoiseFloor) -> NoiseFloor:
    if nf.sd_nm >= MIN_FLOOR_NM:
        return nf
    return replace(nf, sd_nm=MIN_FLOOR_NM,
                   note=f"{nf.note}; {nf.sd_nm:.2g} N·m raised to the numerical floor "
                        f"{MIN_FLOOR_NM:g} N·m (a noise-free run)")


def noise_floor_nm(residual_nm, alpha_rad, **kwargs) -> float:
    """The noise SD, N·m: :func:`estimate_noise_floor` (...).sd_nm."""
    return estimate_noise_floor(residual_nm, alpha_rad, **kwargs).sd_nm


def _repeat(r, a, v, t, condition, rep, tol) -> NoiseFloor | None:
    """The ``repeat`` method: :func:`isocorrect.signal.pairing.repetition_differences`,
    with the correlation of the differences."""
    rd = repetition_differences(r, a, movement_direction(v, t), t, condition=condition,
                                rep=rep, angle_tol_rad=tol)
    if rd is None:
        return None
    tau, lag = correlation_time(rd.differences)
    total, dropped = rd.n_used, rd.dropped
    return NoiseFloor(sd_nm=rd.sd_nm, method="repeat", n_pairs=total, tau=tau,
                      decorrelation_lag=lag,
                      note=(f"from {total} differences between repetitions at the same angle "
                            f"(systematic errors cancel; σ² = mean(d²)/2"
                            + (f"; {dropped} mismatched pairs beyond 5 robust SD dropped)"
                               if dropped else ")")),
                      extra={"dropped": dropped, "differences": rd.differences})


def _diff(r: np.ndarray) -> NoiseFloor:
    d2 = r[2:] - 2.0 * r[1:-1] + r[:-2]
    d2 = d2[np.isfinite(d2)]
    sd = math.sqrt(float(np.mean(d2 ** 2)) / 6.0)
    return NoiseFloor(sd_nm=sd, method="diff", n_pairs=int(d2.size), tau=1.0,
                      decorrelation_lag=1, lower_bound=True,
                      note=("from second differences of the residual (no repetitions to "
                            "compare): right for white noise, a lower bound for filtered "
                            "exports"))


def session_noise_floor(session, residual_nm=None, **kwargs) -> NoiseFloor:
    """:func:`estimate_noise_floor` with the session's angle, velocity, time, set and rep.

    ``residual_nm`` defaults to the reading itself (differences between
    repetitions then also contain the subject's rep-to-rep variation).
    """
    ex = session.extra or {}
    r = session.torque_nm if residual_nm is None else residual_nm
    return estimate_noise_floor(r, session.alpha_rad, alpha_dot_rad_s=session.alpha_dot_rad_s,
                                time_s=session.time_s, condition=ex.get("set"),
                                rep=ex.get("rep"), **kwargs)


__all__ = ["NoiseFloor", "estimate_noise_floor", "noise_floor_nm", "session_noise_floor",
           "movement_direction", "correlation_time"]
