"""The sensor noise read where a recording holds no muscle signal: its stretches at rest.

A movement's smooth cannot see a noise low-passed below what its short window resolves
(:func:`isocorrect.signal.noise.estimate_noise` then gives a lower bound). Where the arm is
still and the torque at its resting level the reading is noise alone, and a long window
keeps most of it: :func:`rest_mask` finds those samples, :func:`rest_noise` reads the noise
there, :func:`session_noise` chooses between the two for ``apply``'s bounds. The
differences between repetitions never enter: they hold the subject's variation. See
``docs/uncertainty.md`` (sensor noise).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from isocorrect.signal.noise import (MIN_RESIDUAL_FRACTION, NOISE_STILL_DEG, NoiseModel,
                                     corner_correlation_samples, estimate_noise,
                                     fit_noise_corner, noise_min_samples, residual_fraction,
                                     robust_sd, robust_sd_without_jumps, trusted_corner,
                                     window_arc_deg)
from isocorrect.signal.smooth import running_max, savgol_centre_weights, savgol_residual

#: A sample is at rest when its torque's running median lies within this fraction of the
#: session's torque span of the quietest still level (:func:`rest_mask`) ...
REST_LEVEL_FRACTION = 0.1
#: ... and the arm turns slower than this, °/s.
REST_SPEED_DPS = 5.0
#: Fewest independent residual samples (samples / τ) the stretches at rest must hold to
#: give the noise a movement's smooth cannot see.
REST_MIN_NEFF = 10.0
#: Longest smoothing window of the stretches at rest, s.
REST_WINDOW_S = 1.0


def _still_mask(speed_dps, fs_hz: float, w: int, n: int) -> np.ndarray:
    """Samples every ``w``-sample window of which the arm turns less than
    :data:`NOISE_STILL_DEG` in (held or resting), and under :data:`REST_SPEED_DPS`."""
    v = np.abs(np.asarray(speed_dps, dtype=float))
    v = np.where(np.isfinite(v), v, np.inf)
    if v.size < w:
        return np.zeros(n, dtype=bool)
    ok = window_arc_deg(np.where(np.isfinite(v), v, 1e9), fs_hz, w) <= NOISE_STILL_DEG
    bad = np.concatenate(([0], np.cumsum(~ok)))
    i = np.arange(n)
    lo, hi = np.clip(i - w + 1, 0, ok.size), np.clip(i + 1, 0, ok.size)
    return (hi > lo) & (bad[hi] - bad[lo] == 0) & (v < REST_SPEED_DPS)


def _held_values(r: np.ndarray, w: int) -> np.ndarray:
    """Samples within ``w // 2`` of a run of three or more identical readings: an export
    that clamps or holds its value (a Cybex reads exactly 0 at rest) shows no noise there."""
    same = np.concatenate(([False], r[1:] == r[:-1]))
    run3 = same & np.concatenate(([False], same[:-1]))
    if not run3.any():
        return np.zeros(r.size, dtype=bool)
    return running_max(run3.astype(float), 2 * (w // 2) + 3) > 0


def rest_mask(torque_nm, fs_hz: float, speed_dps, window_s: float = 0.25,
              order: int = 3) -> np.ndarray:
    """The samples of a reading that hold no muscle signal: the arm still, the torque near
    its resting level.

    A sample is at rest when every full window (``window_s``, :func:`noise_window`) holding
    it turns less than :data:`NOISE_STILL_DEG`, its running median (one window) lies within
    :data:`REST_LEVEL_FRACTION` of the session's torque span of the quietest still level
    (the 10th percentile of |median| over the still samples; span: the 99.5th percentile of
    |R|), and it is not within half a window of a run of identical readings (a clamped or
    held export value carries no noise).

    Parameters
    ----------
    torque_nm : ndarray
        Reading, N·m.
    fs_hz : float
        Sampling rate, Hz.
    speed_dps : ndarray
        |α̇| per sample, °/s.
    window_s, order
        As :func:`isocorrect.signal.noise.estimate_noise_sd`.

    Returns
    -------
    ndarray of bool
        One per sample; all False without a sampling rate or with fewer samples than
        :func:`isocorrect.signal.noise.noise_min_samples`.
    """
    r = np.asarray(torque_nm, dtype=float)
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None or r.size < need or speed_dps is None or not np.isfinite(r).all():
        return np.zeros(r.size, dtype=bool)
    w = need // 2
    still = _still_mask(speed_dps, fs_hz, w, r.size)
    if not still.any():
        return still
    from scipy.ndimage import median_filter  # only when a session is corrected

    level = np.abs(median_filter(r, size=w, mode="nearest"))
    base = float(np.percentile(level[still], 10))
    top = float(np.percentile(np.abs(r), 99.5))
    near = level <= base + REST_LEVEL_FRACTION * max(top - base, 0.0)
    return still & near & ~_held_values(r, w)


def _rest_window(runs, fs_hz: float, w0: int) -> int:
    """The smoothing window of the stretches at rest: :data:`REST_WINDOW_S` long (it keeps
    most of a low-passed noise, so the corner's uncertainty hardly matters), shortened in
    steps of 0.7 until the stretches of two windows or more hold half the rest samples; at
    least ``w0``."""
    total = sum(p.size for p in runs)
    w = max(int(round(REST_WINDOW_S * fs_hz)) | 1, w0)
    while w > w0 and sum(p.size for p in runs if p.size >= 2 * w) < 0.5 * total:
        w = max(w0, int(w * 0.7) | 1)
    return w


def rest_noise(torque_nm, fs_hz: float, speed_dps, window_s: float = 0.25,
               order: int = 3, *, corner_hint_hz: float | None = None
               ) -> tuple[NoiseModel, float] | None:
    """The sensor noise from the stretches at rest alone (:func:`rest_mask`).

    Each rest stretch of at least a window plus two samples is reduced to its
    Savitzky–Golay residual with a window of up to :data:`REST_WINDOW_S` (shortened until
    the stretches of two windows hold half the rest samples; at least ``window_s``, the
    movements' window), which keeps most of a low-passed noise; the noise's corner is
    fitted to the stretches' residual autocorrelation (:func:`isocorrect.signal.noise.fit_noise_corner`), and
    σ̂ = robust SD(residual) / √g, with g the fraction of the noise the window leaves
    (:func:`isocorrect.signal.noise.residual_fraction`). The neighbourhoods of jumps (|r| > 4 σ̂) are left out. A
    corner the window cannot see (g < :data:`MIN_RESIDUAL_FRACTION`) is raised to one it
    can, and the model is marked a lower bound. With ``corner_hint_hz`` (the corner the
    movements show), the stretches are judged by the more correlated of the two corners (a
    short stretch cannot show a correlation longer than itself): the effective number of
    samples is counted with its τ, and a window that cannot see it makes a lower bound; the
    SD stays the stretches' own (the least the noise can be).

    Parameters
    ----------
    torque_nm, fs_hz, speed_dps, window_s, order
        As :func:`rest_mask`.
    corner_hint_hz : float, optional
        A corner seen elsewhere in the reading, Hz.

    Returns
    -------
    (NoiseModel, n_eff) or None
        The model (method ``rest``) and the effective number of independent residuals it
        rests on (samples / τ, with the hint's τ where it is longer); None when no stretch is
        long enough or every stretch is flat.
    """
    r = np.asarray(torque_nm, dtype=float)
    m = rest_mask(r, fs_hz, speed_dps, window_s, order)
    if not m.any():
        return None
    w0 = noise_min_samples(fs_hz, window_s, order) // 2
    edges = np.flatnonzero(np.diff(np.concatenate(([0], m.astype(np.int8), [0]))))
    runs = [r[a:b] for a, b in zip(edges[::2], edges[1::2]) if np.ptp(r[a:b]) > 0]
    w = _rest_window(runs, fs_hz, w0)
    pieces = [p for p in runs if p.size >= w + 2]
    if not pieces:
        return None
    h0 = float(savgol_centre_weights(w, order)[w // 2])
    z = np.concatenate([savgol_residual(p, w, order)[0] for p in pieces]) / math.sqrt(1.0 - h0)
    sd, keep = robust_sd_without_jumps(z, np.isfinite(z), w)
    if not sd > 0:
        return None
    corner, low = trusted_corner(fit_noise_corner(pieces, w, order), [w], order)
    g = residual_fraction(w, order, corner)
    sd = robust_sd(z[keep]) * math.sqrt((1.0 - h0) / g)
    tau = corner_correlation_samples(corner)
    # a short stretch cannot show a correlation longer than itself: judged by the more
    # correlated of its corner and the hint, it holds fewer independent samples, or its
    # window does not see that corner (a lower bound)
    hint = None if corner_hint_hz is None else corner_hint_hz / fs_hz
    tau_check = tau
    if hint is not None and (corner is None or hint < corner):
        low = low or residual_fraction(w, order, hint) < MIN_RESIDUAL_FRACTION
        tau_check = max(tau, corner_correlation_samples(hint))
    fc_hz = None if corner is None else corner * fs_hz
    words = "white" if fc_hz is None else f"low-passed near {fc_hz:.3g} Hz"
    n_rest = int(sum(p.size for p in pieces))
    note = (f"sensor noise {words}, from {n_rest / fs_hz:.3g} s at rest (arm still, no muscle "
            "torque)" + ("; correlated beyond what the smooth can see: a lower bound"
                         if low else ""))
    return (NoiseModel(sd, fc_hz, tau, "rest", low, note),
            float(np.count_nonzero(keep)) / max(tau_check, 1.0))


def _lower_bound_words(words: str) -> str:
    """What a noise correlated beyond what the data can separate is called."""
    return (f"sensor noise {words}; correlated beyond what the smooth of these movements can "
            "see and no stretch at rest long enough to read it: a lower bound")


def session_noise(torque_nm, fs_hz: float, speed_dps, window_s: float = 0.25,
                  order: int = 3) -> NoiseModel:
    """The measurement noise of a session, as ``apply``'s bounds use it.

    The high-frequency residual of :func:`isocorrect.signal.noise.estimate_noise`; where its
    smooth cannot see the noise's corner (a lower bound), the noise of the stretches at rest
    (:func:`rest_noise`, with the more correlated of the corners the rest and the movements
    show) when they hold :data:`REST_MIN_NEFF` independent samples and their window sees
    the corner. With less rest, the least noise the rest allows, marked a lower bound (the
    movements' lower bound holds some of their torque curve); with none, the movements' lower
    bound, said to be one in its note. Never the differences between repetitions.

    Parameters
    ----------
    torque_nm, fs_hz, speed_dps, window_s, order
        As :func:`rest_mask`.

    Returns
    -------
    NoiseModel
        Method ``smooth-residual`` or ``rest``.
    """
    model = estimate_noise(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps)
    if not model.lower_bound:
        return model
    rest = rest_noise(torque_nm, fs_hz, speed_dps, window_s, order,
                      corner_hint_hz=model.seen_corner_hz)
    if rest is None:
        words = ("white" if model.corner_hz is None
                 else f"low-passed near {model.corner_hz:.3g} Hz")
        return replace(model, note=_lower_bound_words(words))
    at_rest, n_eff = rest
    if n_eff >= REST_MIN_NEFF and not at_rest.lower_bound:
        return at_rest
    # too little rest to read the correlation the movements show: the least noise the rest
    # allows (its own correlation), a lower bound; the movements' one holds muscle torque
    return replace(at_rest, lower_bound=True,
                   note=at_rest.note.split("; correlated")[0] + "; too short to read the "
                   "noise's correlation (the smooth of the movements cannot see it either): "
                   "a lower bound")


__all__ = ["rest_mask", "rest_noise", "session_noise", "REST_LEVEL_FRACTION", "REST_SPEED_DPS",
           "REST_MIN_NEFF", "REST_WINDOW_S"]
