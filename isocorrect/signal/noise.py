"""Sensor noise: the noise of a reading, its correlation length and effective n.

The estimate of a dynamometer's sensor noise from a recorded session (a Savitzky–Golay
residual whose window follows the arm's speed), modelled as white noise through a
2nd-order low-pass whose corner is fitted (:func:`estimate_noise`, :class:`NoiseModel`):
every command's noise SD and correlation length; for movements too fast for a smooth to
see a low corner, the noise of the stretches at rest (:mod:`isocorrect.signal.rest`), never the
differences between repetitions (they hold the subject's variation). The robust SD,
autocorrelation and effective sample size live in :mod:`isocorrect.signal.stats` and are
re-exported here. See ``docs/uncertainty.md`` (sensor noise).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from isocorrect.signal.smooth import running_max, savgol_centre_weights, savgol_residual
from isocorrect.signal.stats import (autocorrelation, centred_pieces,  # noqa: F401
                                     effective_sample_size, robust_sd)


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


def window_arc_deg(speed_dps: np.ndarray, fs_hz: float, w: int) -> np.ndarray:
    """Arc (°) the arm covers within each ``w``-sample window (``valid`` alignment)."""
    cum = np.concatenate(([0.0], np.cumsum(np.abs(speed_dps) / fs_hz)))
    return cum[w:] - cum[:-w]


def robust_sd_without_jumps(resid: np.ndarray, keep: np.ndarray,
                            w: int) -> tuple[float, np.ndarray]:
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
                   speed_dps=None, arc_deg: float = NOISE_ARC_DEG, with_windows: bool = False):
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
        are fewer samples than :func:`noise_min_samples`. With ``with_windows``, a
        fourth item: per sample, the index into ``windows[::-1]`` of its window (−1: none).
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
    choice = np.full(r.size, -1, dtype=np.int8)
    if len(ws) == 1:
        res, h0 = savgol_residual(r, w0, order)
        z[w0 // 2: w0 // 2 + res.size] = res / math.sqrt(max(1.0 - h0, 1e-12))
        choice[w0 // 2: w0 // 2 + res.size] = 0
    else:
        # which window each sample takes (-1: none covers it), then each residual only there
        for j, w in enumerate(ws[::-1]):  # shortest first, replaced by longer ones where allowed
            half = w // 2
            n_valid = r.size - w + 1
            if j == 0:
                choice[half: half + n_valid] = 0
                continue
            ok = ((v_near[half: half + n_valid] * (w - 1) / fs_hz <= arc_deg)
                  | (window_arc_deg(v, fs_hz, w) <= NOISE_STILL_DEG))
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
    _, keep = robust_sd_without_jumps(z, np.isfinite(z), w_top)
    return (z, keep, ws, choice) if with_windows else (z, keep, ws)


def estimate_noise_sd(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                      speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Sensor-noise SD estimated from the reading itself, N·m.

    σ̂ = 1.4826 · MAD(r) / √(1 − h₀), r = R − SG(R), with SG a Savitzky–Golay
    smooth (degree ``order``, ``window_s`` wide) and h₀ its centre weight; for
    white noise E[r²] = σ²(1 − h₀), hence the division. Robust to the few
    samples where the torque changes faster than the smooth can follow; the
    neighbourhoods of jumps (|r| > 4 σ̂) are left out, twice.

    With the arm's speed, the window is shortened except at rest, to span at most
    ``arc_deg`` (25°) at the top speed near each sample (:func:`noise_residual`).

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
    The SD of :func:`estimate_noise`: a noise low-passed by the ergometer is partly
    taken as signal by the smooth, and that part is put back from its fitted corner.
    Give the noise SD when it is known.
    """
    # every sample counts, the fast ones too: a machine's noise while it moves (motor,
    # gears) may exceed its noise at rest, so rests alone could read it low
    return estimate_noise(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps,
                          arc_deg=arc_deg).sd_nm


def noise_correlation_samples(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3,
                              *, speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Integrated correlation length τ = 1 + 2 Σ_k ρ_k of the sensor noise, samples.

    τ of the noise model :func:`estimate_noise` fits to the reading (a 2nd-order
    low-passed white noise): 1 for white noise, about 2.5 for noise low-passed at
    20 Hz and sampled at 100 Hz, 9.5 at 5 Hz. The sum of a noise over m samples with
    slowly changing weights a_i has the variance ≈ σ² τ Σ a_i².

    Returns
    -------
    float
        τ ≥ 1; 1 when the session is too short (fewer than
        :func:`noise_min_samples`) or has no sampling rate.
    """
    return estimate_noise(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps,
                          arc_deg=arc_deg).tau_samples


# -- the noise model: low-passed white noise, its corner fitted, the smoother corrected --

#: Corners of the noise family, fractions of the sampling rate (white noise above the
#: largest): 2nd-order Butterworth low-passed white noise, as ergometers filter.
CORNER_GRID = tuple(float(f) for f in np.geomspace(0.4, 0.004, 128))
#: Lags of the family's autocorrelation kept, samples.
_FAMILY_LAGS = 4096
#: A smoother must leave at least this fraction of the noise's variance in its residual
#: for the correction to be trusted (beyond it the corner is not seen by the window).
MIN_RESIDUAL_FRACTION = 0.1


def _butterworth2_power(tan_half_omega: np.ndarray, fc: float) -> np.ndarray:
    """|H(e^{iω})|² of the 2nd-order digital Butterworth low-pass with corner ``fc`` (cycles per
    sample), made by the bilinear transform: 1 / (1 + (tan(ω/2) / tan(π fc))⁴)."""
    return 1.0 / (1.0 + (tan_half_omega / math.tan(math.pi * fc)) ** 4)


@functools.lru_cache(maxsize=1)
def _family_acf() -> np.ndarray:
    """ρ_k of every corner of :data:`CORNER_GRID` (rows), lags 0.._FAMILY_LAGS; row 0 white."""
    nfft = 1 << 16
    omega = np.linspace(0.0, math.pi, nfft // 2 + 1)
    rows = [np.eye(1, _FAMILY_LAGS + 1)[0]]
    half = np.tan(omega / 2.0)
    half[-1] = np.inf  # tan(π/2): the filter's zero at Nyquist
    for fc in CORNER_GRID:
        acf = np.fft.irfft(_butterworth2_power(half, fc), nfft)[: _FAMILY_LAGS + 1]
        rows.append(acf / acf[0])
    return np.array(rows)


@functools.lru_cache(maxsize=1)
def _family_tau() -> np.ndarray:
    """τ = 2 Σ_k ρ_k − 1 (at least 1) of every row of :func:`_family_acf`."""
    return np.maximum(2.0 * _family_acf().sum(axis=1) - 1.0, 1.0)


def noise_family_acf(corner_frac: float | None, max_lag: int) -> np.ndarray:
    """Autocorrelation ρ_0..ρ_max_lag of the noise family at the grid corner nearest
    ``corner_frac`` (corner / sampling rate; None: white)."""
    fam = _family_acf()
    row = 0 if corner_frac is None else 1 + int(np.argmin(np.abs(np.log(CORNER_GRID)
                                                                    - math.log(corner_frac))))
    out = np.zeros(max_lag + 1)
    m = min(max_lag, _FAMILY_LAGS)
    out[: m + 1] = fam[row, : m + 1]
    return out


@functools.lru_cache(maxsize=256)
def _residual_covariances(window: int, order: int, max_lag: int) -> np.ndarray:
    """Covariance of the Savitzky–Golay residual R − SG(R) of unit noise, lags
    0..max_lag, for every member of the family (rows as :func:`_family_acf`)."""
    h = -savgol_centre_weights(window, order)
    h[window // 2] += 1.0
    a = np.correlate(h, h, "full")  # lags −(w−1)..(w−1)
    lags = np.arange(-(window - 1), window)
    fam = _family_acf()
    out = np.empty((fam.shape[0], max_lag + 1))
    for m in range(max_lag + 1):  # one lag at a time: memory stays O(family × window)
        out[:, m] = fam[:, np.minimum(np.abs(m - lags), _FAMILY_LAGS)] @ a
    return out


def residual_fraction(window: int, order: int, corner_frac: float | None) -> float:
    """Fraction of a noise's variance left in its Savitzky–Golay residual (``window``,
    ``order``): 1 − 2 s·ρ + sᵀ R s for the centre weights s, R the family's correlation at
    ``corner_frac`` (corner / sampling rate; None: white, 1 − h₀).
    """
    h = -savgol_centre_weights(window, order)
    h[window // 2] += 1.0
    a = np.correlate(h, h, "full")
    rho = noise_family_acf(corner_frac, window)
    return float(a @ rho[np.abs(np.arange(-(window - 1), window))])


def fit_noise_corner(pieces, window: int | None, order: int = 3) -> float | None:
    """The noise family's corner whose smoother residual has the observed autocorrelation.

    Each piece (a noise-only series: a stretch at rest, or a fit residual) is reduced to
    its Savitzky–Golay residual (``window``, ``order``); samples beyond 4 robust SDs are
    set to zero; the pieces' autocorrelation (lags 1..window/2, length-weighted) is
    matched in least squares to the one each corner predicts for that residual.

    Parameters
    ----------
    pieces : sequence of ndarray
    window : int or None
        Odd; pieces shorter than two windows are not used. None: the pieces as they
        are (their median removed), matched to the family's own autocorrelation.
    order : int

    Returns
    -------
    float or None
        Corner / sampling rate; None for white noise or when no piece is long enough.
    """
    raw = window is None
    if raw:
        longest = max((np.size(p) for p in pieces), default=0)
        max_lag, window = max(2, longest // 4), 1
    else:
        max_lag = max(2, window // 2)
    kept = []
    for p in pieces:
        p = np.asarray(p, float)
        if not np.isfinite(p).all():
            p = p[np.isfinite(p)]
        if p.size >= 2 * window and p.size >= 8:
            kept.append(p if raw else savgol_residual(p, window, order)[0])
    acc = np.zeros(max_lag + 1)
    wsum = wsq = 0.0
    for res, sd in zip(*centred_pieces(kept)) if kept else ():
        if not sd > 0:
            continue
        res = np.where(np.abs(res) > 4.0 * sd, 0.0, res)
        a = autocorrelation(res, min(max_lag, res.size // 4))
        acc[: a.size] += a * res.size
        wsum += res.size
        wsq += float(res.size) ** 2
    if wsum == 0:
        return None
    observed = acc / wsum
    if raw:  # the family's own autocorrelation, less the bias of each piece's level
        # removed: E ρ̂_k ≈ (ρ_k − τ/n)/(1 − τ/n) for a piece of n samples
        fam = _family_acf()
        tau = _family_tau()[:, None]
        frac = np.minimum(tau / (wsq / wsum), 0.9)
        pred = (fam[:, 1: max_lag + 1] - frac) / (1.0 - frac)
    else:
        cov = _residual_covariances(window, order, max_lag)
        pred = cov[:, 1:] / cov[:, :1]
    best = int(np.argmin(np.sum((pred - observed[1:]) ** 2, axis=1)))
    return None if best == 0 else CORNER_GRID[best - 1]


def corner_correlation_samples(corner_frac: float | None) -> float:
    """Integrated correlation length τ = Σ_k ρ_k over all lags of the family, samples."""
    if corner_frac is None:
        return 1.0
    rho = noise_family_acf(corner_frac, _FAMILY_LAGS)
    return float(max(1.0, 2.0 * rho.sum() - 1.0))


@dataclass(frozen=True)
class NoiseModel:
    """The sensor noise of a run as every command uses it.

    Attributes
    ----------
    sd_nm : float
        SD of the noise, N·m (or the unit of the series); NaN when it cannot be estimated.
    corner_hz : float or None
        Corner of the 2nd-order low-pass the noise follows; None: white.
    tau_samples : float
        Integrated correlation length, samples (1: white).
    method : str
        ``smooth-residual``, ``+repetitions`` when the corner came from them.
    lower_bound : bool
        The noise is correlated beyond what the smooth can see: the SD may be higher.
    note : str
    seen_corner_hz : float or None
        The corner the data showed, before it was raised to one the smooth can see (differs
        from ``corner_hz`` only for a lower bound).
    """

    sd_nm: float
    corner_hz: float | None = None
    tau_samples: float = 1.0
    method: str = "smooth-residual"
    lower_bound: bool = False
    note: str = ""
    seen_corner_hz: float | None = None

    def n_eff(self, n: int) -> float:
        """Effective number of independent samples among ``n``: n / τ, at least 1."""
        return float(max(1.0, n / max(self.tau_samples, 1.0)))

    def without_time(self) -> "NoiseModel":
        """The model of a run read sample by sample (no time, no rate): the corner, in
        cycles per sample, has no frequency; the correlation stays, in samples."""
        if self.corner_hz is None:
            return self
        return replace(self, corner_hz=None,
                       note=self.note.replace(f"near {self.corner_hz:.3g} Hz",
                                              f"(correlated over {self.tau_samples:.3g} "
                                              "samples; in seconds only with a sampling rate)"))

    def to_dict(self) -> dict:
        """JSON-friendly record."""
        return {"sd": self.sd_nm, "corner_hz": self.corner_hz, "tau_samples": self.tau_samples,
                "method": self.method, "lower_bound": self.lower_bound, "note": self.note}


def trusted_corner(corner: float | None, windows, order: int,
                   least: float = MIN_RESIDUAL_FRACTION) -> tuple[float | None, bool]:
    """The corner, raised until every window leaves ``least`` of the noise in its
    residual; True when it had to be raised (the estimate a lower bound)."""
    if corner is None:
        return None, False
    w = min(windows)
    if residual_fraction(w, order, corner) >= least:
        return corner, False
    for fc in sorted(c for c in CORNER_GRID if c > corner):
        if residual_fraction(w, order, fc) >= least:
            return fc, True
    return None, True


def _corner_from_reading(r: np.ndarray, ws, choice: np.ndarray, order: int) -> float | None:
    """The noise's corner from the reading: over the stretches that keep the longest window
    (rests, slow movements: the least torque curve in the residual) when they hold four
    windows, else over the whole reading with the shortest window."""
    w = ws[0]
    slow = np.concatenate(([False], choice == len(ws) - 1, [False]))
    edges = np.flatnonzero(np.diff(slow.astype(np.int8)))
    pieces = [r[max(a - w // 2, 0): b + w // 2] for a, b in zip(edges[::2], edges[1::2])]
    pieces = [p for p in pieces if p.size >= 2 * w]
    if sum(p.size for p in pieces) >= 4 * w and len(ws) > 1:
        return fit_noise_corner(pieces, w, order)
    return fit_noise_corner([r], ws[-1], order)


def estimate_noise(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                   speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> NoiseModel:
    """Sensor noise of a reading, honest for low-passed noise: SD, corner, correlation length.

    The Savitzky–Golay residual of :func:`noise_residual` takes the slow part of a
    low-passed noise for signal. The noise is modelled as white noise through a
    2nd-order low-pass of corner f_c (white: no corner); f_c is fitted to the
    autocorrelation of the reading's residual over the stretches that keep the full
    window (rests, slow movements; :func:`fit_noise_corner`). Each sample's residual is
    then divided by the square root of the fraction of the noise its window leaves
    (:func:`residual_fraction`) instead of the white-noise 1 − h₀. When the shortest
    window cannot see the corner (it would keep under :data:`MIN_RESIDUAL_FRACTION` of
    the noise: fast movements under a low corner), the corner is raised to one the window
    sees and the estimate is marked a lower bound
    (:func:`isocorrect.signal.rest.session_noise` then reads it from the stretches at
    rest). The differences between repetitions are never used: they hold what differs
    between the subject's repetitions (its variation, :mod:`isocorrect.correct.variation`),
    not the sensor's noise.

    Parameters
    ----------
    torque_nm, fs_hz, window_s, order, speed_dps, arc_deg
        As :func:`estimate_noise_sd`.

    Returns
    -------
    NoiseModel
        ``sd_nm`` NaN when the run is shorter than :func:`noise_min_samples`.
    """
    res = noise_residual(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps,
                         arc_deg=arc_deg, with_windows=True)
    if res is None:
        return NoiseModel(float("nan"), note="too few samples")
    z, keep, ws, choice = res
    seen = _corner_from_reading(np.asarray(torque_nm, float), ws, choice, order)
    corner, low = trusted_corner(seen, ws, order)
    scale = np.ones(z.size)
    if corner is not None:
        for j, w in enumerate(ws[::-1]):
            h0 = float(savgol_centre_weights(w, order)[w // 2])
            scale[choice == j] = math.sqrt((1.0 - h0) / residual_fraction(w, order, corner))
    longest = keep & (choice == len(ws) - 1)
    # the short windows of fast movements take a little of the torque curve, and the
    # correction for a low-passed noise magnifies it: the longest window's samples
    # (slow movements as well as rests) when they are a quarter of the run
    use = longest if corner is not None and longest.sum() >= 0.25 * keep.sum() else keep
    sd = robust_sd((z * scale)[use])
    fc_hz = None if corner is None else corner * fs_hz
    words = ("white" if fc_hz is None else f"low-passed near {fc_hz:.3g} Hz")
    note = (f"sensor noise {words} (correlation from the residual itself)"
            + ("; correlated beyond what the smooth can see: a lower bound" if low else ""))
    return NoiseModel(sd, fc_hz, corner_correlation_samples(corner), "smooth-residual", low,
                      note, None if seen is None else seen * fs_hz)


__all__ = ["robust_sd", "autocorrelation", "effective_sample_size", "estimate_noise_sd",
           "noise_residual", "noise_window", "noise_min_samples", "noise_correlation_samples",
           "NOISE_ARC_DEG", "NOISE_STILL_DEG", "NoiseModel", "estimate_noise", "fit_noise_corner",
           "residual_fraction", "noise_family_acf", "corner_correlation_samples", "CORNER_GRID",
           "MIN_RESIDUAL_FRACTION", "trusted_corner", "robust_sd_without_jumps",
           "window_arc_deg"]
