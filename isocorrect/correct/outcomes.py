"""Per-movement outcomes: peak torque and its angle, work, mean power, cw/ccw ratios.

- peak torque: the largest |C| in the movement's torque direction on a cubic
  Savitzky–Golay smooth whose window spans at most ``peak_smooth_s`` and
  :data:`PEAK_SMOOTH_ARC_DEG` of rotation, mirrored at the movement's ends and capped
  at its largest sample (isometric contractions: a moving average); the largest sample
  itself as vendor reports give it;
- work ``W = ∫ C dθ`` over the active samples (raw: the reading over α; corrected:
  the corrected torque over the limb angle β), mean power ``W / duration``;
- per speed and mode, the largest cw peak over the largest ccw peak, between
  comparable movements only;
- time to peak (from the movement's first sample to its largest sample) and
  :func:`time_to_peak`; the acceleration time and the per-set outcomes (best and mean
  repetition, total work, work fatigue, peak torque per body mass) are in
  :mod:`isocorrect.correct.sets`.

Movements come from :func:`isocorrect.segment.segment`. See ``docs/physics.md``
(outcomes).
"""

from __future__ import annotations

import functools

import math
from typing import Any

import numpy as np

from isocorrect.segment import Segmentation, majority_phases
from isocorrect.segment.contractions import contraction_timing
from isocorrect.segment.result import SPEED_GROUP_REL
from isocorrect.signal.smooth import (moving_average, peak_smooth, savgol_centre_weights,
                                      savgol_slope_weights, segment_max)
from isocorrect.units import DEG

#: The peak smooth of a dynamic movement spans at most this arc (°, first to last sample).
PEAK_SMOOTH_ARC_DEG = 3.0


def _smoothers(seg: Segmentation, smooth_n: int, smooth_n_iso: int | None) -> bool:
    """True when isometric contractions get their own (moving-average) smooth."""
    return smooth_n_iso is not None and smooth_n_iso > 1 and bool(np.any(seg.kind == "iso"))


def _reflect_into(idx: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Indices mirrored into [lo, hi) about its end samples (j < lo → 2 lo − j), clipped."""
    idx = np.where(idx < lo, 2 * lo - idx, idx)
    idx = np.where(idx >= hi, 2 * (hi - 1) - idx, idx)
    return np.clip(idx, lo, hi - 1)


def _window_smooth(c: np.ndarray, seg: Segmentation, index: np.ndarray, width: int,
                   mov0: np.ndarray) -> np.ndarray:
    """The cubic Savitzky–Golay smooth at samples ``index``, each window kept inside the
    movement ``mov0`` (0-based) by mirroring at the movement's ends."""
    h = savgol_centre_weights(width, 3)
    half = width // 2
    win = index[:, None] + np.arange(-half, half + 1)[None, :]
    win = _reflect_into(win, seg.starts[mov0][:, None], seg.stops[mov0][:, None])
    return c[win] @ h


def _edge_weights(width: int) -> np.ndarray:
    """``H[r, m]``: weight of sample ``a + m`` in the smooth at ``a + r`` (``r`` < half a
    window from a movement's first sample ``a``), the window mirrored about ``a``.

    By the symmetry of the centred weights, the same matrix serves the last sample ``b − 1``
    with ``b − 1 − r`` and ``b − 1 − m``.
    """
    h = savgol_centre_weights(width, 3)
    half = width // 2
    r = np.arange(half)[:, None]
    j = np.arange(-half, half + 1)[None, :]
    H = np.zeros((half, width))
    np.add.at(H, (np.broadcast_to(r, (half, width)), np.abs(r + j)),
              np.broadcast_to(h[None, :], (half, width)))
    return H


def peak_widths(seg: Segmentation, smooth_n: int,
                arc_deg: float | None = PEAK_SMOOTH_ARC_DEG) -> np.ndarray:
    """Window of each movement's peak smooth, samples (odd).

    ``n_i = min(smooth_n, 1 + 2⌊arc / (2 s_i)⌋)`` with ``s_i = v_i Δt`` the arc one
    sample spans (``v_i`` the movement's measured speed, °/s, ``Δt`` the sample
    interval), so that the window covers at most ``arc_deg`` of rotation,
    ``(n_i − 1) s_i ≤ arc``, as well as at most ``smooth_n`` samples (the time
    bound). Isometric contractions, movements of unknown speed and
    ``arc_deg=None`` keep ``smooth_n``. Windows of 4 samples or fewer do not
    smooth (:func:`peak_smooth`).

    Parameters
    ----------
    seg : Segmentation
    smooth_n : int
        The time bound, samples (made odd).
    arc_deg : float or None
        The arc bound, degrees.

    Returns
    -------
    ndarray of int, one per movement
    """
    k = seg.n_movements
    base = max(1, int(smooth_n) | 1)
    out = np.full(k, base, dtype=np.int64)
    if (k == 0 or arc_deg is None or seg.measured_speed_dps is None
            or not seg.sample_interval_s > 0):
        return out
    step = np.abs(np.asarray(seg.measured_speed_dps, dtype=float)) * seg.sample_interval_s
    dyn = (np.asarray(seg.kind) != "iso") & np.isfinite(step) & (step > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        n_arc = 1 + 2 * np.floor(float(arc_deg) / (2.0 * np.where(dyn, step, 1.0)))
    return np.where(dyn, np.minimum(base, np.maximum(n_arc, 1)), base).astype(np.int64)


def _movement_smooth_fixed(seg: Segmentation, c: np.ndarray, width: int,
                           sel: np.ndarray) -> np.ndarray:
    """:func:`movement_smooth` with one window, its ends mirrored for the movements ``sel``."""
    width = int(width) | 1
    sm = peak_smooth(c, width)
    if width <= 4 or c.size < width or seg.n_movements == 0 or not np.any(sel):
        return sm
    sm = sm.copy()
    half = width // 2
    a, b = seg.starts, seg.stops
    long = (b - a >= width) & sel  # both ends apart: fixed edge weights
    if np.any(long):
        H = _edge_weights(width)
        al, bl = a[long], b[long]
        offs = np.arange(width)
        sm[al[:, None] + np.arange(half)] = c[al[:, None] + offs] @ H.T
        sm[bl[:, None] - 1 - np.arange(half)] = c[bl[:, None] - 1 - offs] @ H.T
    short = ~long & sel
    if np.any(short):  # short movements: every sample, windows mirrored at both ends
        lab = np.isin(seg.movement, np.flatnonzero(short) + 1)
        idx = np.flatnonzero(lab)
        sm[idx] = _window_smooth(c, seg, idx, width, seg.movement[idx] - 1)
    return sm


def movement_smooth(seg: Segmentation, torque_nm: np.ndarray, width) -> np.ndarray:
    """The peak smooth (:func:`peak_smooth`) with no window running past a movement's ends.

    Inside a movement, the samples within half a window of its first or last sample are
    smoothed over the movement's own samples mirrored at that end: a cubic fitted across
    the step from rest to effort would overshoot the plateau (≈ 8 % at a clean step).

    Parameters
    ----------
    seg : Segmentation
    torque_nm : ndarray
    width : int or ndarray of int
        One window for the whole file, or one per movement (:func:`peak_widths`; samples
        outside every movement are then returned unsmoothed).
    """
    c = np.asarray(torque_nm, float)
    k = seg.n_movements
    w = np.asarray(width)
    if w.ndim == 0:
        return _movement_smooth_fixed(seg, c, int(w), np.ones(k, bool))
    widths = w.astype(np.int64) | 1
    out = c.copy()
    label = np.maximum(seg.movement - 1, 0)
    for w_i in np.unique(widths):  # one pass per distinct window (a few per file)
        sel = widths == w_i
        lab = (seg.movement > 0) & sel[label]
        out[lab] = _movement_smooth_fixed(seg, c, int(w_i), sel)[lab]
    return out


def peak_max_values(seg: Segmentation, torque_nm: np.ndarray) -> np.ndarray:
    """Largest sample of each movement in its torque direction (unsmoothed), magnitude."""
    if seg.n_movements == 0:
        return np.zeros(0)
    c = np.asarray(torque_nm, float)
    return segment_max(np.where(seg.movement > 0, seg.sample_direction * c, -np.inf),
                       seg.starts, seg.stops)


def peak_max_index(seg: Segmentation, torque_nm: np.ndarray) -> np.ndarray:
    """Sample index of each movement's largest sample in its torque direction (the first)."""
    if seg.n_movements == 0:
        return np.zeros(0, int)
    c = np.asarray(torque_nm, float)
    inside = seg.movement > 0
    vals = np.where(inside, seg.sample_direction * c, -np.inf)
    peak = segment_max(vals, seg.starts, seg.stops)
    hit = np.flatnonzero(inside & (vals == peak[np.maximum(seg.movement - 1, 0)]))
    _, first = np.unique(seg.movement[hit], return_index=True)
    return hit[first]


def peak_values(seg: Segmentation, torque_nm: np.ndarray, *, smooth_n: int = 1,
                smooth_n_iso: int | None = None,
                arc_deg: float | None = PEAK_SMOOTH_ARC_DEG,
                _return_smooth: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Peak (in each movement's torque direction, smoothed) and its sample index.

    The smooth stays inside each movement (:func:`movement_smooth`), its window bounded by
    ``smooth_n`` samples and by ``arc_deg`` of rotation (:func:`peak_widths`), and the peak
    is capped at the movement's largest sample in that direction: a smoothed peak never
    exceeds every sample it comes from.

    Returns
    -------
    (peak_nm, index) : ndarray, ndarray
    """
    k = seg.n_movements
    c = np.asarray(torque_nm, float)
    if k == 0:
        return (np.zeros(0), np.zeros(0, int)) + ((c.copy(),) if _return_smooth else ())
    sm = movement_smooth(seg, c, peak_widths(seg, smooth_n, arc_deg))
    if _smoothers(seg, smooth_n, smooth_n_iso):
        is_iso = np.isin(seg.movement, np.flatnonzero(seg.kind == "iso") + 1)
        sm = np.where(is_iso, moving_average(c, smooth_n_iso), sm)
    mov0 = np.maximum(seg.movement - 1, 0)
    inside = seg.movement > 0
    vals = np.where(inside, seg.direction[mov0] * sm, -np.inf)
    peak = segment_max(vals, seg.starts, seg.stops)
    hit = np.flatnonzero(inside & (vals == peak[mov0]))
    _, first = np.unique(seg.movement[hit], return_index=True)
    if _return_smooth:
        return np.minimum(peak, peak_max_values(seg, c)), hit[first], sm
    return np.minimum(peak, peak_max_values(seg, c)), hit[first]


@functools.lru_cache(maxsize=256)
def _slope_noise_factor(width: int, order: int = 3) -> float:
    """√Σ d_j² of the weights d of the central difference (S[i+1] − S[i−1]) / 2 of the
    Savitzky–Golay smooth S (``width`` samples; no smoothing for 4 or fewer)."""
    d = savgol_slope_weights(width, order)
    return float(np.sqrt(np.sum(d * d)))


def peak_angle_noise_sd(seg: Segmentation, angle_rad: np.ndarray, smooth_nm: np.ndarray,
                        index: np.ndarray, widths: np.ndarray,
                        noise_sd_nm: np.ndarray) -> np.ndarray:
    """SD of the angle of peak from the sensor noise, degrees, one per movement.

    The peak sits where the smoothed curve S(θ) has zero slope; noise that tilts the
    slope there by δS' moves it by δθ = δS' / |S''|. With the noise SD σ at the peak
    (in the torque's units) and the smooth's central-difference weights d
    (:func:`_slope_noise_factor`)::

        SD θ = σ √(Σ d²) / (Δθ |S''|)

    Δθ the sample step and S'' the second difference of S over ± half a window (at
    least one sample) about the peak, inside the movement. Capped at the SD of an angle
    spread evenly over the movement (its range / √12), where the top is flat; then
    Δθ/√12 is added in quadrature, since the peak is read at a sample (at 300 °/s and
    100 Hz a step is 3°); 0 for isometric contractions (the arm is still). White noise
    is assumed (a low-passed noise tilts the smooth more). On simulated sessions the
    result is within a factor of 1.8 of the spread of the angle errors (60–180 °/s,
    100 Hz and 1 kHz).
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0)
    th = np.asarray(angle_rad, float)
    s = np.asarray(smooth_nm, float) * 1.0
    p = np.asarray(index, dtype=np.int64)
    a, b = seg.starts, seg.stops - 1
    q = np.maximum(np.asarray(widths, dtype=np.int64) // 2, 1)
    lo = np.maximum(p - q, a)
    hi = np.minimum(p + q, b)
    sgn = seg.direction
    d_lo, d_hi = th[p] - th[lo], th[hi] - th[p]
    with np.errstate(invalid="ignore", divide="ignore"):
        # second derivative of the signed smooth from three unequally spaced points
        curv = 2.0 * (sgn * (s[hi] - s[p]) / d_hi - sgn * (s[p] - s[lo]) / d_lo) / (d_lo + d_hi)
        step = np.abs(th[np.minimum(p + 1, b)] - th[np.maximum(p - 1, a)]) / np.maximum(
            np.minimum(p + 1, b) - np.maximum(p - 1, a), 1)
        factor = np.array([_slope_noise_factor(int(w)) for w in np.asarray(widths)])  # per movement
        sd = np.asarray(noise_sd_nm, float) * factor / (step * np.abs(curv))
    span = np.abs(th[b] - th[a]) / math.sqrt(12.0)
    sd = np.where(np.isfinite(sd) & (curv < 0), np.minimum(sd, span), span)
    sd = np.hypot(sd, step / math.sqrt(12.0))  # the peak is a sample: known to a step
    sd = np.where(seg.kind == "iso", 0.0, sd)
    return sd / DEG


def peak_at(seg: Segmentation, torque_nm: np.ndarray, index: np.ndarray, *, smooth_n: int = 1,
            smooth_n_iso: int | None = None,
            arc_deg: float | None = PEAK_SMOOTH_ARC_DEG, smoothed: bool = True) -> np.ndarray:
    """The torque, signed by each movement's direction, at given samples (one per movement).

    How a peak moves when the torque curve is perturbed: with ``smoothed`` (default) the
    same smooth and cap as :func:`peak_values`; without, the recorded samples.
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0)
    c = np.asarray(torque_nm, float)
    if not smoothed:
        return seg.direction * c[np.asarray(index, dtype=np.int64)]
    n = c.size
    index = np.asarray(index, dtype=np.int64)
    out = c[index].copy()
    widths = peak_widths(seg, smooth_n, arc_deg)
    for w in np.unique(widths):  # one pass per distinct window
        if w > 4 and n >= w:
            sel = np.flatnonzero(widths == w)
            out[sel] = _window_smooth(c, seg, index[sel], int(w), sel)
    if _smoothers(seg, smooth_n, smooth_n_iso):
        iso = seg.kind == "iso"
        half = int(smooth_n_iso) // 2
        cs = np.concatenate(([0.0], np.cumsum(c)))
        lo = np.maximum(index - half, 0)
        hi = np.minimum(index + half + 1, n)
        out[iso] = ((cs[hi] - cs[lo]) / (hi - lo))[iso]
    return np.minimum(seg.direction * out, peak_max_values(seg, c))


def work_values(seg: Segmentation, angle_rad: np.ndarray, torque_nm: np.ndarray,
                time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Work ∫ C dθ over each movement's active (con/ecc) samples, and their duration.

    Trapezoidal over consecutive active samples of the same movement; NaN for
    isometric contractions and for movements without active samples (passive).
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0), np.zeros(0)
    c = np.asarray(torque_nm, float)
    th = np.asarray(angle_rad, float)
    same = seg.active_pairs
    dw = np.where(same, 0.5 * (c[1:] + c[:-1]) * np.diff(th), 0.0)
    dtt = np.where(same, np.diff(time_s), 0.0)
    cw = np.concatenate(([0.0], np.cumsum(dw)))
    ct = np.concatenate(([0.0], np.cumsum(dtt)))
    a, b = seg.starts, seg.stops - 1
    iso = seg.kind == "iso"
    dur = np.where(iso, 0.0, ct[b] - ct[a])
    # no active sample (a passive CPM sweep): no work by the muscle to report, not a zero
    work = np.where(iso | (dur <= 0), np.nan, cw[b] - cw[a])
    return work, dur


def outcomes(seg: Segmentation, angle_rad: np.ndarray, torque_nm: np.ndarray,
             time_s: np.ndarray, *, smooth_n: int = 1,
             smooth_n_iso: int | None = None,
             arc_deg: float | None = PEAK_SMOOTH_ARC_DEG) -> dict[str, np.ndarray]:
    """Peak, angle of peak, work and mean power of every movement.

    Parameters
    ----------
    seg : Segmentation
    angle_rad : ndarray
        The angle the torque works through: α for the raw reading, β for the
        corrected torque.
    torque_nm : ndarray
        Raw reading or corrected torque, N·m.
    time_s : ndarray
    smooth_n : int
        Savitzky–Golay (cubic) window for the peak, samples: the time bound.
    arc_deg : float or None
        Largest arc of rotation the peak's window spans, degrees
        (:func:`peak_widths`; None: the time bound alone).
    smooth_n_iso : int, optional
        Moving-average window for isometric contractions (default: the
        Savitzky–Golay smooth): a plateau lets noise inflate the maximum most,
        and a moving average cannot overshoot it as a local cubic does at the
        plateau's corners.

    Returns
    -------
    dict of ndarray (one value per movement)
        ``peak_nm`` (magnitude, on the smooth), ``peak_index``, ``peak_angle_deg``,
        ``peak_max_nm`` (the largest sample, unsmoothed), ``peak_smooth_nm`` (the
        smoothed curve, per sample), ``peak_window_n`` (each movement's window),
        ``work_j`` = ∫ C dθ over the active samples (trapezoidal; positive
        concentric), ``power_w`` = work / active duration, ``duration_s``;
        ``peak_max_index`` (the sample of ``peak_max_nm``, the largest recorded sample, as
        vendor reports give it); for isometric contractions (NaN for the others)
        ``rfd_0_50_nm_s``, ``rfd_0_100_nm_s``, ``rfd_0_200_nm_s``
        (:func:`isocorrect.segment.contraction_timing`); ``time_to_peak_s`` for every
        movement (isometric: from the contraction's onset; dynamic: :func:`time_to_peak`,
        to the largest sample).
    """
    th = np.asarray(angle_rad, float)
    peak, pidx, sm = peak_values(seg, torque_nm, smooth_n=smooth_n, smooth_n_iso=smooth_n_iso,
                                 arc_deg=arc_deg, _return_smooth=True)
    work, dur = work_values(seg, th, torque_nm, time_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        power = np.where(dur > 0, work / np.where(dur > 0, dur, 1.0), np.nan)
    out = {"peak_nm": peak, "peak_index": pidx, "peak_angle_deg": th[pidx] / DEG,
           "peak_max_nm": peak_max_values(seg, torque_nm),
           "peak_max_index": peak_max_index(seg, torque_nm),
           "peak_smooth_nm": sm, "peak_window_n": peak_widths(seg, smooth_n, arc_deg),
           "work_j": work, "power_w": power, "duration_s": dur}
    out.update(_iso_timing(seg, time_s, torque_nm))
    dyn = np.asarray(seg.kind) != "iso"
    ttp = time_to_peak(np.asarray(time_s, float), seg.starts, out["peak_max_index"])
    out["time_to_peak_s"] = np.where(dyn, ttp, out["time_to_peak_s"])
    return out


def _iso_timing(seg: Segmentation, time_s: np.ndarray, torque_nm: np.ndarray):
    """Time to peak and RFD windows per movement: isometric contractions only (NaN else)."""
    iso = np.flatnonzero(seg.kind == "iso")
    t = np.asarray(time_s, float)
    timing = contraction_timing(t, np.asarray(torque_nm, float), seg.starts[iso],
                                seg.stops[iso], seg.direction[iso])
    out = {}
    for key, v in timing.items():
        col = np.full(seg.n_movements, np.nan)
        col[iso] = v
        out[key] = col
    return out

def speed_group_labels(speed_dps: np.ndarray) -> np.ndarray:
    """Group label per movement: target speeds within 10 % of each other are one speed.

    The label is the group's median speed, rounded to 5 °/s above 20 °/s
    (178 °/s measured on a 180 °/s protocol → 180), to 1 °/s below.
    """
    out = np.zeros(speed_dps.size)
    if speed_dps.size == 0:
        return out
    order = np.argsort(speed_dps, kind="stable")
    v = speed_dps[order]
    new = np.concatenate(([True], v[1:] > (1 + SPEED_GROUP_REL) * np.maximum(v[:-1], 1e-9)))
    gid = np.cumsum(new) - 1
    for g in np.unique(gid):  # per group
        med = float(np.median(v[gid == g]))
        out[order[gid == g]] = round(med / 5.0) * 5.0 if med > 20 else round(med)
    return out


def ratios(seg: Segmentation, peak_nm: np.ndarray) -> list[dict[str, Any]]:
    """Largest cw peak / largest ccw peak, per target speed and mode.

    Only movements that can be compared: dynamic movements with a
    concentric or eccentric majority phase that agrees with their programmed
    mode (when the protocol names one) and is not passive; isometric
    contractions only in a file without dynamic contractions (speed 0). Per
    speed, one ratio per phase both directions share (con/con, ecc/ecc);
    when they share none, a mixed ratio (e.g. ecc/con) only where the
    protocol programmed those modes (never from the measured phases alone: a
    passive sweep with some residual torque would pass for one).

    Returns
    -------
    list of dict
        ``speed_dps``, ``ratio``, ``cw_peak_nm``, ``ccw_peak_nm``,
        ``cw_phase``, ``ccw_phase`` and the movement indices used
        (``cw_index``, ``ccw_index``).
    """
    out: list[dict[str, Any]] = []
    k = seg.n_movements
    if k == 0:
        return out
    mph = (seg.movement_phase if seg.movement_phase is not None
           else majority_phases(seg.phase, seg.movement, k))
    mode = seg.mode if seg.mode is not None else np.full(k, "")
    dyn = (seg.kind == "dynamic") & np.isin(mph, ("con", "ecc"))
    dyn &= (mode == "") | (mode == mph)
    if np.any((seg.kind == "dynamic") & np.isin(mph, ("con", "ecc"))):
        ok = dyn
    else:
        ok = (seg.kind == "iso") & (mph == "iso")
    if seg.after_set is not None:
        ok = ok & ~np.asarray(seg.after_set, bool)  # efforts after the set are not the set's
    if not np.any(ok):
        return out
    groups = np.full(k, np.nan)
    groups[ok] = speed_group_labels(seg.target_speed_dps[ok])
    for key in np.unique(groups[ok]):
        sel = ok & (groups == key)
        cw_all = sel & (seg.direction < 0)
        ccw_all = sel & (seg.direction > 0)
        if not (np.any(cw_all) and np.any(ccw_all)):
            continue
        shared = [p for p in ("con", "ecc", "iso")
                  if np.any(cw_all & (mph == p)) and np.any(ccw_all & (mph == p))]
        pairs = [(cw_all & (mph == p), ccw_all & (mph == p)) for p in shared]
        if not pairs and np.all(mode[cw_all] != "") and np.all(mode[ccw_all] != ""):
            pairs = [(cw_all, ccw_all)]  # programmed modes that differ (con/ecc protocol)
        for cw_sel, ccw_sel in pairs:
            cw = np.flatnonzero(cw_sel)
            ccw = np.flatnonzero(ccw_sel)
            i = int(cw[np.argmax(peak_nm[cw])])
            j = int(ccw[np.argmax(peak_nm[ccw])])
            out.append({"speed_dps": float(key), "cw_index": i, "ccw_index": j,
                        "cw_phase": str(mph[i]), "ccw_phase": str(mph[j]),
                        "cw_peak_nm": float(peak_nm[i]), "ccw_peak_nm": float(peak_nm[j]),
                        "ratio": float(peak_nm[i] / peak_nm[j]) if peak_nm[j] > 0
                        else float("nan")})
    return out



def time_to_peak(time_s: np.ndarray, starts: np.ndarray, peak_index: np.ndarray) -> np.ndarray:
    """Time from each movement's first sample to its peak sample.

    ``TTP_i = t[p_i] − t[a_i]``, with ``a_i`` the movement's first sample (the
    segmentation's start: the arm leaving rest, or the reversal) and ``p_i`` its peak
    sample (the largest sample in the torque's direction, as vendor reports give the peak).

    Parameters
    ----------
    time_s : ndarray
        Sample times, s.
    starts, peak_index : ndarray of int
        Each movement's first sample and peak sample.

    Returns
    -------
    ndarray
        Seconds, one per movement.
    """
    t = np.asarray(time_s, float)
    a = np.asarray(starts, dtype=np.int64)
    p = np.asarray(peak_index, dtype=np.int64)
    if a.size == 0:
        return np.zeros(0)
    return t[p] - t[a]


__all__ = ["time_to_peak", "outcomes", "ratios", "peak_values", "peak_at", "peak_widths",
           "peak_max_values", "work_values", "peak_angle_noise_sd", "movement_smooth",
           "PEAK_SMOOTH_ARC_DEG"]
