"""Sensor noise: robust SD, the noise of a reading, its correlation length and effective n.

The one copy in isocorrect of the robust SD (1.4826 × MAD), the autocorrelation of a
series and the effective number of independent samples it implies, and the estimate of
a dynamometer's sensor noise from a recorded session (a Savitzky–Golay residual whose
window follows the arm's speed). See ``docs/physics.md`` (error bounds) for the method.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.signal.smooth import running_max, savgol_residual


def robust_sd(x: np.ndarray) -> float:
    """Robust SD: 1.4826 × the median absolute deviation from the median.

    Parameters
    ----------
    x : ndarray

    Returns
    -------
    float
        The SD of a normal sample, robust to a minority of outliers.
    """
    med = np.median(x)
    return 1.4826 * float(np.median(np.abs(x - med)))


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Autocorrelation ρ_0..ρ_max_lag of a series (FFT, biased estimator).

    Parameters
    ----------
    x : ndarray
        The series (finite values).
    max_lag : int

    Returns
    -------
    ndarray
        ρ_k, ρ_0 = 1; ``[1.0]`` alone for a constant series or fewer than 4 samples.
    """
    x = x - x.mean()
    n = x.size
    var = float(np.dot(x, x)) / n
    if var == 0 or n < 4:
        return np.ones(1)
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(x, nfft)
    return np.fft.irfft(f * np.conj(f), nfft)[: max_lag + 1] / (n * var)


def effective_sample_size(residuals: np.ndarray, max_lag: int | None = None) -> float:
    """Effective number of independent samples of a correlated series.

    n_eff = n / (1 + 2 Σ_k ρ_k), summing the autocorrelation ρ_k until it first
    drops below zero (initial positive sequence), capped to [1, n].

    Parameters
    ----------
    residuals : ndarray
        A series, e.g. fit residuals in time order (non-finite values left out).
    max_lag : int, optional
        Largest lag considered (default n // 4).

    Returns
    -------
    float

    References
    ----------
    Geyer, C. J. (1992). Practical Markov chain Monte Carlo. Statist. Sci. 7, 473–483.
    """
    r = np.asarray(residuals, dtype=float)
    r = r[np.isfinite(r)]
    n = r.size
    if n < 4:
        return float(max(n, 1))
    c = r - r.mean()
    if float(np.dot(c, c)) / n == 0:
        return float(n)
    max_lag = max_lag or n // 4
    acf = autocorrelation(r, max_lag)
    tau = 1.0
    for k in range(1, max_lag + 1):
        if acf[k] <= 0:
            break
        tau += 2.0 * acf[k]
    return float(min(max(n / tau, 1.0), n))


def noise_min_samples(fs_hz: float, window_s: float = 0.25, order: int = 3) -> int | None:
    """Fewest samples :func:`estimate_noise_sd` can work with: two smoothing windows.

    The window is ``window_s · fs_hz`` samples, made odd and at least
    ``order + 3`` (0.25 s: 50 samples at 100 Hz, 502 at 1 kHz). None when the
    sampling rate is not a positive finite number.
    """
    if not (fs_hz > 0 and math.isfinite(fs_hz)):
        return None
    w = int(round(window_s * fs_hz)) | 1
    w = max(w, order + 3 if (order + 3) % 2 else order + 4)
    return 2 * w


#: The noise estimate's smoothing window spans at most this arc at the top speed (°).
NOISE_ARC_DEG = 25.0
#: ... except where the arm turns less than this (°) within the window (rests, holds).
NOISE_STILL_DEG = 2.0


def _window_arc_deg(speed_dps: np.ndarray, fs_hz: float, w: int) -> np.ndarray:
    """Arc (°) the arm covers within each ``w``-sample window (``valid`` alignment)."""
    cum = np.concatenate(([0.0], np.cumsum(np.abs(speed_dps) / fs_hz)))
    return cum[w:] - cum[:-w]


def _robust_sd_without_jumps(resid: np.ndarray, keep: np.ndarray, w: int) -> tuple[float, np.ndarray]:
    """Robust SD of ``resid[keep]``, twice leaving out the neighbourhood (``w`` samples) of
    values beyond 4 SD (jumps the smooth cannot follow: torque onsets)."""
    sd = robust_sd(resid[keep])
    for _ in range(2):
        bad = (np.abs(np.nan_to_num(resid)) > 4.0 * sd).astype(float)
        near = running_max(bad, w | 1) > 0  # within w // 2 samples of a jump
        cand = keep & ~near
        if np.count_nonzero(cand) < max(w, np.count_nonzero(keep) // 4):
            break
        keep = cand
        sd = robust_sd(resid[keep])
    return sd, keep


def noise_window(fs_hz: float, window_s: float = 0.25, order: int = 3, *, speed_dps=None,
                 arc_deg: float = NOISE_ARC_DEG) -> int | None:
    """Window of the noise estimate's smooth, samples (odd).

    ``window_s · fs`` (at least ``order + 3``), shortened to the longest window that
    spans at most ``arc_deg`` at the session's top speed, the 99th percentile of
    ``speed_dps`` (|α̇|, °/s), but never below ``order + 2`` samples (5 for a cubic).
    None without a sampling rate.
    """
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None:
        return None
    w = need // 2
    if speed_dps is not None:
        v = np.abs(np.asarray(speed_dps, dtype=float))
        v = v[np.isfinite(v)]
        top = float(np.percentile(v, 99)) if v.size else 0.0
        if top > 0:
            w_min = order + 2 if order % 2 else order + 3
            w_arc = int(math.floor(arc_deg / top * fs_hz)) + 1  # (w − 1) samples span the arc
            w_arc = w_arc if w_arc % 2 else w_arc - 1
            w = min(w, max(w_arc, w_min))
    return w


def _window_ladder(w_long: int, w_short: int) -> list[int]:
    """Odd windows from ``w_long`` down to ``w_short``, each about 0.7 of the one before."""
    ws = [w_long]
    while ws[-1] > w_short:
        nxt = max(w_short, int(ws[-1] * 0.7) | 1)
        if nxt >= ws[-1]:
            nxt = ws[-1] - 2
        ws.append(max(nxt, w_short))
    return ws


def noise_residual(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                   speed_dps=None, arc_deg: float = NOISE_ARC_DEG):
    """The normalised Savitzky–Golay residual :func:`estimate_noise_sd` works on.

    Per sample, the residual of the longest window, from the full ``window_s · fs``
    down to the one that spans ``arc_deg`` at the session's top speed
    (:func:`noise_window`) in steps of about 0.7, that spans at most ``arc_deg`` at
    the top speed found within a full window of that sample, or in which the arm
    turns less than :data:`NOISE_STILL_DEG` = 2°: the full window at rest and in
    slow movements, a short one only in and around the fast ones (a
    Cybex export's fast returns do not shorten the window of its 60 °/s test
    movements). Each residual is
    divided by √(1 − h₀) of its window: white noise of SD σ keeps SD σ whatever
    the window. A long window takes the least of a low-passed noise for signal.

    Returns
    -------
    (z, keep, windows) or None
        ``z`` per sample (NaN at the ends no window covers), ``keep`` the samples used
        (covered, away from jumps), ``windows`` the windows used (samples). None when there
        are fewer samples than :func:`noise_min_samples`.
    """
    r = np.asarray(torque_nm, dtype=float)
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None or r.size < need:
        return None
    w0 = need // 2
    w_top = noise_window(fs_hz, window_s, order, speed_dps=speed_dps, arc_deg=arc_deg)
    ws = [w0] if w_top >= w0 else _window_ladder(w0, w_top)
    v = None
    if len(ws) > 1:
        v = np.abs(np.asarray(speed_dps, dtype=float))
        v = np.where(np.isfinite(v), v, 0.0)
        # the top speed near each sample (within a full window either side): the ramps of a
        # fast movement get its short window too
        v_near = running_max(v, 2 * w0 + 1)
    z = np.full(r.size, np.nan)
    if len(ws) == 1:
        res, h0 = savgol_residual(r, w0, order)
        z[w0 // 2: w0 // 2 + res.size] = res / math.sqrt(max(1.0 - h0, 1e-12))
    else:
        # which window each sample takes (-1: none covers it), then each residual only there
        choice = np.full(r.size, -1, dtype=np.int8)
        for j, w in enumerate(ws[::-1]):  # shortest first, replaced by longer ones where allowed
            half = w // 2
            n_valid = r.size - w + 1
            if j == 0:
                choice[half: half + n_valid] = 0
                continue
            ok = ((v_near[half: half + n_valid] * (w - 1) / fs_hz <= arc_deg)
                  | (_window_arc_deg(v, fs_hz, w) <= NOISE_STILL_DEG))
            choice[half: half + n_valid][ok] = j
        r_fft = None
        if ws[0] > 48 and r.size > 8 * ws[0] and np.isfinite(r).all():  # one transform of R
            size = 1 << (r.size + ws[0] - 2).bit_length()
            r_fft = (size, np.fft.rfft(r, size))
        for j, w in enumerate(ws[::-1]):
            sel = choice[w // 2: r.size - w // 2] == j
            if sel.any():
                res, h0 = savgol_residual(r, w, order, r_fft)
                z[w // 2: r.size - w // 2][sel] = res[sel] / math.sqrt(max(1.0 - h0, 1e-12))
    _, keep = _robust_sd_without_jumps(z, np.isfinite(z), w_top)
    return z, keep, ws


def estimate_noise_sd(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                      speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Sensor-noise SD estimated from the reading itself, N·m.

    σ̂ = 1.4826 · MAD(r) / √(1 − h₀), r = R − SG(R), with SG a Savitzky–Golay
    smooth (degree ``order``, ``window_s`` wide) and h₀ its centre weight; for
    white noise E[r²] = σ²(1 − h₀), hence the division. Robust to the few
    samples where the torque changes faster than the smooth can follow; the
    neighbourhoods of jumps (|r| > 4 σ̂) are left out, twice.

    With the arm's speed, the window is shortened, except at rest, so that it
    spans at most ``arc_deg`` (25°) of rotation at the top speed near each sample
    (:func:`noise_window`, :func:`noise_residual`):
    a window fixed in time fills with a torque–angle curve the cubic cannot follow
    at high speed (0.25 s at 300 °/s is 75°), and its residual is taken for noise
    (a noise-free 300 °/s session read as 3 N·m, 0.5 N·m of white noise as 1.3).

    Parameters
    ----------
    torque_nm : ndarray
        Reading, N·m, in time order.
    fs_hz : float
        Sampling rate, Hz.
    window_s : float
        Smoothing window, s.
    order : int
        Polynomial degree.
    speed_dps : ndarray, optional
        |α̇| per sample, °/s.
    arc_deg : float
        Largest arc a window may span, degrees.

    Returns
    -------
    float
        The estimate; NaN when it cannot be made: fewer samples than
        :func:`noise_min_samples` (two windows), or no sampling rate.

    Notes
    -----
    Noise low-passed by the ergometer below about 2/window Hz is partly taken
    as signal and underestimated, the more the shorter the window: for noise
    filtered at 20 Hz and sampled at 100 Hz, by about 2 %, −2 %, 5 % and 21 %
    at 60, 120, 180 and 300 °/s (short simulated sessions, 3 repetitions); at
    11 Hz and 256 Hz by 13 %, 13 %, 25 % and 56 %. White noise reads up to about
    10 % high there (a little of the torque curve taken for noise). Give the
    noise SD when it is known.
    """
    res = noise_residual(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps,
                         arc_deg=arc_deg)
    if res is None:
        return float("nan")
    z, keep, _ = res
    # every sample counts, the fast ones too: a machine's noise while it moves (motor,
    # gears) may exceed its noise at rest, so rests alone could read it low
    return robust_sd(z[keep])


#: For its autocorrelation, the noise residual's window spans at least this many
#: correlation lengths (a shorter one takes the slow part of a low-passed noise for signal).
NOISE_CORRELATION_WINDOWS = 8.0
#: ... up to this window (s).
NOISE_CORRELATION_MAX_WINDOW_S = 1.0


def noise_correlation_samples(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3,
                              *, speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Integrated correlation length of the sensor noise, samples.

    τ = 1 + 2 Σ_k ρ_k, the autocorrelation ρ_k of the Savitzky–Golay residual
    R − SG(R) (:func:`noise_window`; samples beyond 4 robust SDs, jumps the smooth
    cannot follow, set to zero) summed while it stays positive (initial positive
    sequence, :func:`effective_sample_size`). The smooth
    removes the noise's slowest part with the signal; while τ exceeds 1/8 of the
    window (:data:`NOISE_CORRELATION_WINDOWS`), the window is doubled, up to
    :data:`NOISE_CORRELATION_MAX_WINDOW_S` = 1 s (or a quarter of the session).

    The sum of a noise over m samples with weights a_i has the variance
    σ² Σ_ij a_i a_j ρ_|i−j| ≈ σ² τ Σ a_i² when the a_i change slowly over the
    correlation length: τ = 1 for white noise, about 2.7 for noise low-passed
    (2nd-order Butterworth) at 20 Hz and sampled at 100 Hz, 11 for 11 Hz at
    256 Hz.

    Returns
    -------
    float
        τ ≥ 1; 1 when the session is too short (fewer than
        :func:`noise_min_samples`) or has no sampling rate.

    Notes
    -----
    Noise low-passed near or below the smooth's own cut-off (about 5 Hz for
    0.25 s) still reads short: for noise filtered at 5 Hz about 60 % of τ at
    100 Hz and 65 % at 256 Hz.

    References
    ----------
    Geyer, C. J. (1992). Practical Markov chain Monte Carlo. Statist. Sci. 7, 473–483.
    """
    r = np.asarray(torque_nm, dtype=float)
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None or r.size < need:
        return 1.0
    w = noise_window(fs_hz, window_s, order, speed_dps=speed_dps, arc_deg=arc_deg)
    w_max = max(w, min(int(NOISE_CORRELATION_MAX_WINDOW_S * fs_hz), r.size // 4) | 1)
    while True:
        res, _ = savgol_residual(r, w, order)
        res = res - np.median(res)
        sd = robust_sd(res)
        res = np.where(np.abs(res) > 4.0 * sd, 0.0, res)
        tau = res.size / effective_sample_size(res) if sd > 0 else 1.0
        if NOISE_CORRELATION_WINDOWS * tau <= w or 2 * w + 1 > w_max:
            return float(max(tau, 1.0))
        w = 2 * w + 1


__all__ = ["robust_sd", "autocorrelation", "effective_sample_size", "estimate_noise_sd",
           "noise_residual", "noise_window", "noise_min_samples", "noise_correlation_samples",
           "NOISE_ARC_DEG", "NOISE_STILL_DEG", "NOISE_CORRELATION_WINDOWS",
           "NOISE_CORRELATION_MAX_WINDOW_S"]
