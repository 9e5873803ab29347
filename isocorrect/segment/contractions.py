"""Isometric contractions: found from the torque against its resting level on a still arm.

Also the per-contraction timing outcomes (time to peak, rate of torque development). See
docs/segmentation.md (isometric contractions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from isocorrect.messages import note, warning
from isocorrect.segment.arrays import label, label_median, moving_average, runs
from isocorrect.segment.result import (ISO_ACTIVE_FRACTION, ISO_MIN_S, ISO_PLATEAU_FACTOR,
                                       ISO_SEPARATION_S, ISO_VALLEY_FRACTION, ISO_WARN_S,
                                       REST_FRACTION, RFD_WINDOWS_S)
from isocorrect.signal.stats import robust_sd

#: Onset and offset of a contraction: |C − rest| above this fraction of the file's scale.
ISO_EDGE_FRACTION = 0.025
#: Shortest stretch of rest whose median gives the resting level (s).
REST_MIN_S = 0.1
#: Width of the smooth the peaks on either side of a valley are read on (s).
VALLEY_SMOOTH_S = 0.02


@dataclass
class StillTorque:
    """The torque on a still arm against its resting level.

    Attributes
    ----------
    rest_nm : ndarray
        Resting level per sample (interpolated in time between rest stretches).
    excess_nm : ndarray
        |C − rest| per sample.
    core_nm, edge_nm : float
        Thresholds of a contraction's core and of its onset/offset, N·m.
    noise_nm : float
        The noise SD used (the given one, or that of the rest stretches if larger).
    """

    rest_nm: np.ndarray
    excess_nm: np.ndarray
    core_nm: float
    edge_nm: float
    noise_nm: float


def _rest_noise(c: np.ndarray, rest: np.ndarray) -> float:
    """Noise SD of the rest samples from the median absolute first difference (0 if few)."""
    d = np.diff(c)[rest[1:] & rest[:-1]]
    if d.size < 10:
        return 0.0
    return robust_sd(d) / float(np.sqrt(2.0))


def still_torque(t: np.ndarray, c: np.ndarray, still: np.ndarray, noise_nm: float) -> StillTorque:
    """Resting level and thresholds of the torque on a still arm.

    Rest candidates are still samples with |C| below :data:`REST_FRACTION` of the
    file's 99th-percentile |C|; each run of them gives its median at its
    middle time, interpolated in between (a drifting zero is followed).

    Parameters
    ----------
    t, c : ndarray
        Sample times (s) and torque (N·m).
    still : ndarray of bool
        Samples outside every sweep.
    noise_nm : float
        Sensor-noise SD (0: not known).

    Returns
    -------
    StillTorque
    """
    n = c.size
    a = np.abs(c)
    scale = float(np.percentile(a, 99)) if n else 0.0
    limit = max(0.5, 5.0 * noise_nm, REST_FRACTION * scale)
    rest = still & (a < limit)
    s, e = runs(rest.astype(int))
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    min_rest = max(3, int(round(REST_MIN_S / dt))) if dt > 0 else 3
    keep = rest[s] & (e - s >= min_rest) if s.size else np.zeros(0, bool)
    s, e = s[keep], e[keep]
    if s.size:
        # a run that straddles a contraction's rise or fall sits near the limit, not at rest
        lab = label(n, s, e)
        med_abs = label_median(a[lab > 0], lab[lab > 0] - 1, s.size, np.zeros(s.size))
        calm = med_abs < 0.5 * limit
        if calm.any():
            s, e = s[calm], e[calm]
    if s.size:
        lab = label(n, s, e)
        med = label_median(c[lab > 0], lab[lab > 0] - 1, s.size, np.zeros(s.size))
        level = np.interp(t, 0.5 * (t[s] + t[e - 1]), med)
    else:
        level = np.zeros(n)
    excess = np.abs(c - level)
    sd = max(float(noise_nm), _rest_noise(c, rest))
    top = float(np.percentile(excess, 99)) if n else 0.0
    core = max(0.5, 5.0 * sd, ISO_ACTIVE_FRACTION * top)
    edge = min(core, max(0.25, 3.0 * sd, ISO_EDGE_FRACTION * top))
    return StillTorque(level, excess, core, edge, sd)


def _split_at_valleys(x: np.ndarray, a: int, b: int, min_n: int, w: int, sd: float,
                      core: float, out: list[tuple[int, int]]) -> None:
    """Split [a, b) where the smoothed |C − rest| falls below a fraction of the peaks on both
    sides, each of them a contraction (above the ``core`` threshold): a noisy rise or fall is
    never a valley."""
    while True:
        seg = x[a:b]
        if seg.size < 2 * min_n + 1:
            break
        sm = moving_average(seg, w)
        left = np.maximum.accumulate(sm)
        right = np.maximum.accumulate(sm[::-1])[::-1]
        peaks = np.minimum(left, right)
        with np.errstate(divide="ignore", invalid="ignore"):
            score = (sm + 2.0 * sd) / peaks
        score[peaks < core] = np.inf
        score[:min_n] = np.inf
        score[seg.size - min_n:] = np.inf
        i = int(np.argmin(score))
        if not score[i] < ISO_VALLEY_FRACTION:
            break
        _split_at_valleys(x, a, a + i, min_n, w, sd, core, out)
        a = a + i + 1
    out.append((a, b))


def still_contractions(t: np.ndarray, still: np.ndarray, st: StillTorque):
    """Isometric contraction candidates: runs on a still arm with |C − rest| above the edge
    threshold, holding at least :data:`ISO_MIN_S` above the core threshold, split at valleys.

    Parameters
    ----------
    t : ndarray
        Sample times, s.
    still : ndarray of bool
    st : StillTorque

    Returns
    -------
    (starts, stops) : ndarray of int
    """
    n = t.size
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    min_n = max(1, int(round(ISO_MIN_S / dt))) if dt > 0 else 1
    on = (still & (st.excess_nm > st.edge_nm)).astype(int)
    s, e = runs(on)
    keep = on[s] == 1 if s.size else np.zeros(0, bool)
    w = max(1, int(round(VALLEY_SMOOTH_S / dt))) if dt > 0 else 1
    parts: list[tuple[int, int]] = []
    for a, b in zip(s[keep], e[keep]):  # per run above the edge threshold
        _split_at_valleys(st.excess_nm, int(a), int(b), min_n, w, st.noise_nm, st.core_nm,
                          parts)
    core = np.concatenate(([0], np.cumsum(st.excess_nm > st.core_nm)))
    out = [(a, b) for a, b in parts if core[b] - core[a] >= min_n]
    if not out:
        return np.zeros(0, int), np.zeros(0, int)
    arr = np.array(out, dtype=int)
    return arr[:, 0], arr[:, 1]


def contraction_timing(t: np.ndarray, c: np.ndarray, starts: np.ndarray, stops: np.ndarray,
                       direction: np.ndarray, windows_s=RFD_WINDOWS_S) -> dict[str, np.ndarray]:
    """Time to peak and rate of torque development of contractions from their onset.

    The onset is each contraction's first sample; the peak its largest sample in its
    torque direction. RFD over 0–w s is (C(onset + w) − C(onset)) / w in the torque's
    direction, C read by linear interpolation; NaN when the contraction ends before
    onset + w.

    Parameters
    ----------
    t, c : ndarray
        Sample times (s) and torque (N·m).
    starts, stops : ndarray of int
        The contractions' sample ranges.
    direction : ndarray of int
        Torque direction of each contraction (±1).
    windows_s : sequence of float

    Returns
    -------
    dict of ndarray
        ``time_to_peak_s`` and ``rfd_0_<ms>_nm_s`` per window, one value per contraction.
    """
    k = starts.size
    out = {"time_to_peak_s": np.full(k, np.nan)}
    keys = [f"rfd_0_{int(round(w * 1000))}_nm_s" for w in windows_s]
    for key in keys:
        out[key] = np.full(k, np.nan)
    for i in range(k):  # per contraction
        a, b = int(starts[i]), int(stops[i])
        tt, cc = t[a:b], direction[i] * c[a:b]
        if tt.size == 0:
            continue
        out["time_to_peak_s"][i] = tt[int(np.argmax(cc))] - tt[0]
        for key, w in zip(keys, windows_s):
            if tt[-1] - tt[0] >= w:
                out[key][i] = (np.interp(tt[0] + w, tt, cc) - cc[0]) / w
    return out



def _plateaus(abs_c: np.ndarray, s2: np.ndarray, e2: np.ndarray, cand: np.ndarray) -> np.ndarray:
    """Median |C| of the candidate runs ``cand`` (0 for the others)."""
    plateau = np.zeros(s2.size)
    if cand.size:
        run_lab = label(abs_c.size, s2[cand], e2[cand])
        inside = run_lab > 0
        plateau[cand] = label_median(abs_c[inside], run_lab[inside] - 1, cand.size,
                                     np.zeros(cand.size))
    return plateau


def separate_from_sweeps(t: np.ndarray, abs_c: np.ndarray, s2: np.ndarray, e2: np.ndarray,
                         sw_starts: np.ndarray, sw_stops: np.ndarray, sw_peak: np.ndarray,
                         largest: float, markers_rep: np.ndarray | None, notes: list[str],
                         warnings: list[str]) -> np.ndarray:
    """Which still contractions of a file with dynamic contractions are isometric ones.

    A contraction must be :data:`ISO_SEPARATION_S` away from every sweep on both sides,
    unless its plateau (median |C|) is more than :data:`ISO_PLATEAU_FACTOR` times the
    largest |C| of the sweep(s) next to it: torque held against the end stop at a
    reversal is not an isometric contraction. Long stretches left out that way give a
    warning (they may be holds).

    Parameters
    ----------
    t, abs_c : ndarray
        Sample times (s) and |C| (N·m).
    s2, e2 : ndarray of int
        Candidate contractions.
    sw_starts, sw_stops, sw_peak : ndarray
        The sweeps (returns included) and their largest |C|.
    largest : float
        The file's largest contraction |C|.
    markers_rep : ndarray of int or None
        Repetition number per sample from the file's markers.
    notes, warnings : list of str
        Appended to.

    Returns
    -------
    ndarray of bool, one per candidate: kept
    """
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    j = np.searchsorted(sw_starts, s2)  # first sweep starting at or after the run's start
    jp, jn = np.maximum(j - 1, 0), np.minimum(j, sw_starts.size - 1)
    prev_stop = np.where(j > 0, t[np.maximum(sw_stops[jp] - 1, 0)], -np.inf)
    next_start = np.where(j < sw_starts.size, t[sw_starts[jn]], np.inf)
    prev_near = t[s2] - prev_stop < ISO_SEPARATION_S
    next_near = next_start - t[np.maximum(e2 - 1, 0)] < ISO_SEPARATION_S
    sep = ~prev_near & ~next_near
    adjacent = np.maximum(np.where(prev_near, sw_peak[jp], 0.0),
                          np.where(next_near, sw_peak[jn], 0.0))
    plateau = _plateaus(abs_c, s2, e2, np.flatnonzero(~sep))
    held = ~sep & (plateau > ISO_PLATEAU_FACTOR * adjacent)
    dropped = ~sep & ~held
    # a warning for what looks like a real hold: long, with a plateau comparable to the
    # file's contractions, inside the file's markers (not positioning before the test)
    long_drop = dropped & ((e2 - s2) * dt >= ISO_WARN_S) & (plateau >= 0.5 * largest)
    if markers_rep is not None:
        long_drop &= markers_rep[(s2 + e2) // 2] > 0
    n_near = int(np.sum(dropped & ~long_drop))
    if n_near:
        notes.append(note("segment.reversal_torque_not_iso",
                          f"{n_near} still stretch(es) with torque next to a reversal not "
                          "counted as isometric contractions", value=n_near))
    if np.any(long_drop):
        dur = (e2 - s2)[long_drop] * dt
        warnings.append(warning(
            "segment.holds_left_out",
            f"{int(long_drop.sum())} still stretch(es) with torque of "
            f"{float(dur.min()):.1f}–{float(dur.max()):.1f} s (isometric holds?) within "
            f"{ISO_SEPARATION_S:g} s of a movement left out: taken as torque kept at a "
            "reversal; check the per-sample phases", value=int(long_drop.sum())))
    return sep | held


def cut_contractions(c: np.ndarray, starts: np.ndarray, stops: np.ndarray, kind: np.ndarray,
                     rep: np.ndarray) -> list:
    """Warnings for isometric contractions the recording cut while the torque still rose.

    A contraction whose largest |C| is one of its last two samples, followed at once by a
    drop to less than half of it (the device ended its window: the torque never fell on
    its own), did not show the subject's maximum: its peak is where the recording stopped.

    Parameters
    ----------
    c : ndarray
        Torque, N·m.
    starts, stops : ndarray of int
        Movements' sample ranges.
    kind : ndarray of str
        ``iso`` or ``dynamic`` per movement.
    rep : ndarray of int
        Repetition number per movement.

    Returns
    -------
    list of Message
        One ``segment.contraction_cut`` warning per such contraction (its value: the
        repetition number).
    """
    out = []
    n = c.size
    for a, b, k, r in zip(starts.tolist(), stops.tolist(), kind, rep.tolist()):
        if k != "iso" or b - a < 3 or b >= n:
            continue
        seg = np.abs(c[a:b])
        top = float(seg.max())
        if int(np.argmax(seg)) >= b - a - 2 and abs(float(c[b])) < 0.5 * top:
            out.append(warning(
                "segment.contraction_cut",
                f"isometric contraction {r} was still rising when the recording's window ended "
                f"(its largest |torque|, {top:.1f} N·m, is at its last samples): the subject's "
                "maximum was not reached or not recorded; compare it with the others with care",
                value=int(r)))
    return out
