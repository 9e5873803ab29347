"""Differences between repetitions: the noise of a reading with its systematic part cancelled.

Two repetitions of the same condition (same set, same direction of motion, same place in
the repetition) read the same systematic torque at the same arm angle, whatever it is: the
muscle's, every modelled or unmodelled effect. Each sample of a repetition is paired with
the sample of the previous repetition of its condition nearest in angle (nearest in time
since the start within an isometric hold), never interpolated, and their difference keeps
only the two noise samples: σ̂² = mean(d²) / 2. See docs/uncertainty.md (sensor noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from isocorrect.signal.stats import median, robust_sd

#: The smallest noise SD a repetition difference reports, N·m (a noise-free file's rounding).
MIN_FLOOR_NM = 1e-6
#: Differences beyond this many robust SDs are mismatched pairs, not noise: dropped.
OUTLIER_SDS = 5.0
#: Fewest differences that give an SD.
MIN_DIFFERENCES = 20


@dataclass(frozen=True)
class RepeatDifferences:
    """The differences between repetitions of a run, and the noise SD they give.

    Attributes
    ----------
    differences : list of ndarray
        One series per pair of consecutive repetitions of a condition (reading of the
        later minus the earlier, N·m), in the order the pairs occur.
    sd_nm : float
        √(mean(d²) / 2) over the differences within :data:`OUTLIER_SDS` robust SDs.
    n_used : int
        Differences that entered ``sd_nm``.
    dropped : int
        Differences left out as mismatched pairs.
    """

    differences: list
    sd_nm: float
    n_used: int
    dropped: int

    @property
    def floor_sd_nm(self) -> float:
        """``sd_nm``, but never below :data:`MIN_FLOOR_NM`."""
        return max(self.sd_nm, MIN_FLOOR_NM)


def label_codes(x) -> np.ndarray:
    """Labels as floats: numbers as they are, anything else by its rank among the texts."""
    arr = np.asarray(x)
    if arr.dtype.kind in "fiub":
        return arr.astype(float)
    _, inv = np.unique(arr.astype(str), return_inverse=True)
    return inv.astype(float)


def run_index(keys: np.ndarray) -> np.ndarray:
    """Run index per sample: it increments wherever a row of ``keys`` differs from the one
    before (a NaN always counts as a change)."""
    if keys.shape[0] == 0:
        return np.zeros(0, dtype=int)
    change = np.any(keys[1:] != keys[:-1], axis=1)
    return np.concatenate([[0], np.cumsum(change)]).astype(int)


def _ordinals(starts, ends, run_cond, run_rep, run_dir, a, has_rep: bool) -> np.ndarray:
    """Per run: its place within its repetition (with repetitions), else the angle (whole
    degrees) of an isometric hold, which keeps holds at different angles apart (NaN for a
    hold whose angle is not known: it pairs with none)."""
    if has_rep:
        new_rep = np.concatenate([[True], (run_rep[1:] != run_rep[:-1])
                                  | (run_cond[1:] != run_cond[:-1])])
        grp = np.cumsum(new_rep)
        first = np.flatnonzero(new_rep)
        return (np.arange(starts.size) - first[grp - 1]).astype(float)
    ordinal = np.zeros(starts.size)
    for i in np.flatnonzero(run_dir == 0):
        mean = float(np.mean(a[starts[i]:ends[i]]))
        ordinal[i] = round(mean / (math.pi / 180)) if math.isfinite(mean) else math.nan
    return ordinal


def _consecutive_pairs(eligible: np.ndarray, key: np.ndarray, lone: np.ndarray):
    """(earlier, later) run indices of consecutive members of each group of equal ``key``
    rows among the ``eligible`` runs; groups in the order they first occur. A run flagged
    ``lone`` (its condition or hold angle NaN) is a group of its own."""
    if eligible.size < 2:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    _, g = np.unique(key, axis=0, return_inverse=True)
    g = np.asarray(g).ravel()
    lone = np.flatnonzero(lone)
    g[lone] = g.max() + 1 + np.arange(lone.size)
    first = np.full(g.max() + 1, eligible.size)
    np.minimum.at(first, g, np.arange(eligible.size))
    order = np.lexsort((np.arange(eligible.size), first[g]))  # by group's first run, then run
    same = g[order][1:] == g[order][:-1]
    return eligible[order[:-1][same]], eligible[order[1:][same]]


def _ranges(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices of every range ``starts[k]:ends[k]``, joined, and the range of each."""
    lens = ends - starts
    which = np.repeat(np.arange(lens.size), lens)
    first = np.concatenate([[0], np.cumsum(lens)[:-1]])
    return starts[which] + np.arange(which.size) - first[which], which


def _pair_keys(a, t, idx, which, start, hold) -> np.ndarray:
    """The pairing key of each sample: its angle, or within a hold its time since the
    hold's first sample."""
    return np.where(hold[which], t[idx] - t[start[which]], a[idx])


def _sortable(pair: np.ndarray, key: np.ndarray) -> np.ndarray:
    """(pair, key) as complex numbers, which numpy orders lexicographically; a NaN key
    placed last within its pair."""
    z = np.empty(key.size, dtype=complex)
    z.real = pair
    z.imag = np.where(np.isnan(key), np.inf, key)
    return z


def paired_differences(r, a, t, runs_a, runs_b, hold, tol) -> list[np.ndarray]:
    """Reading differences r_b − r_a of pairs of runs, all pairs at once.

    Each sample of run b is paired with the sample of run a nearest in key (angle, or time
    since the run's start within a hold), the earlier one on a tie, and kept when they lie
    within the pair's ``tol``; a pair with fewer than 3 such samples gives nothing, and
    differences that are not finite are left out.

    Parameters
    ----------
    r, a, t : ndarray
        Reading, angle (rad) and time (s) per sample.
    runs_a, runs_b : tuple of ndarray
        (starts, ends) of the earlier and the later run of each pair (at least 3 samples).
    hold : ndarray of bool
        Per pair: the runs are isometric holds (paired by time).
    tol : ndarray
        Per pair: the largest key mismatch of a paired sample.

    Returns
    -------
    list of ndarray
        One series per pair that gave one, in the pairs' order.
    """
    ia, pa = _ranges(*runs_a)
    ib, pb = _ranges(*runs_b)
    ka = _pair_keys(a, t, ia, pa, runs_a[0], hold)
    kb = _pair_keys(a, t, ib, pb, runs_b[0], hold)
    order = np.argsort(_sortable(pa, ka), kind="stable")  # within each pair, by key
    ks = ka[order]
    offset = np.concatenate([[0], np.cumsum(runs_a[1] - runs_a[0])])
    # np.searchsorted within each pair's sorted keys, side="left", clipped to [1, size − 1]
    pos = np.searchsorted(_sortable(pa[order], ks), _sortable(pb, kb)) - offset[pb]
    pos = offset[pb] + np.clip(pos, 1, (offset[1:] - offset[:-1])[pb] - 1)
    pick = np.where(np.abs(kb - ks[pos - 1]) <= np.abs(ks[pos] - kb), pos - 1, pos)
    ok = np.abs(ks[pick] - kb) <= tol[pb]
    enough = np.bincount(pb[ok], minlength=hold.size) >= 3
    ok &= enough[pb]
    dd = r[ib[ok]] - r[ia[order[pick[ok]]]]
    finite = np.isfinite(dd)
    dd = dd[finite]
    ends = np.cumsum(np.bincount(pb[ok][finite], minlength=hold.size)).tolist()
    return [dd[a:b] for a, b, e in zip([0] + ends[:-1], ends, enough.tolist()) if e and b > a]


def repetition_differences(reading_nm, alpha_rad, direction, time_s, *, condition=None,
                           rep=None, angle_tol_rad: float | None = None
                           ) -> RepeatDifferences | None:
    """Differences between consecutive repetitions of each condition, and their noise SD.

    Parameters
    ----------
    reading_nm : array_like
        The reading (or a model residual), N·m.
    alpha_rad : array_like
        Arm angle, rad.
    direction : array_like of int
        −1, 0, +1 per sample: the direction of motion inside each sweep, 0 in holds and
        rests (:func:`isocorrect.segment.motion_direction`).
    time_s : array_like
        Sample times, s.
    condition : array_like, optional
        A label per sample, equal for samples of one condition (the set).
    rep : array_like, optional
        Repetition number per sample (numbers: 0 is no repetition). Without it every run
        of one condition and direction counts as a repetition, and holds at different
        angles are kept apart.
    angle_tol_rad : float, optional
        Largest angle mismatch of a pair (default: the larger of 0.5° and the median angle
        step of moving samples).

    Returns
    -------
    RepeatDifferences or None
        None when fewer than :data:`MIN_DIFFERENCES` differences pair.
    """
    r = np.asarray(reading_nm, dtype=float)
    a = np.asarray(alpha_rad, dtype=float)
    t = np.asarray(time_s, dtype=float)
    d = np.asarray(direction).astype(int)
    n = r.size
    if n < MIN_DIFFERENCES:
        return None
    cond = np.zeros(n) if condition is None else label_codes(condition)
    repc = np.zeros(n) if rep is None else label_codes(rep)
    tol = angle_tol_rad
    if tol is None:
        moving = d != 0
        steps = np.abs(np.diff(a))[moving[1:] & moving[:-1]]
        tol = max(0.5 * math.pi / 180, median(steps) if steps.size else 0.0)
    run = run_index(np.column_stack([cond, repc, d]))
    starts = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    ends = np.concatenate([starts[1:], [n]])
    run_cond, run_rep, run_dir = cond[starts], repc[starts], d[starts]
    ordinal = _ordinals(starts, ends, run_cond, run_rep, run_dir, a, rep is not None)
    eligible = np.arange(starts.size)
    if rep is not None and np.asarray(rep).dtype.kind in "fiub":
        eligible = eligible[run_rep != 0.0]  # not in a repetition (rests, moves between holds)
    key = np.column_stack([run_cond[eligible], run_dir[eligible], ordinal[eligible]])
    i, j = _consecutive_pairs(eligible, np.nan_to_num(key), np.isnan(key).any(axis=1))
    dt = median(np.diff(t)) if n > 1 else 1.0
    diffs = _pairs_differences(r, a, t, starts, ends, i, j, run_dir, tol, dt)
    return repeat_sd(diffs)


def _pairs_differences(r, a, t, starts, ends, i, j, run_dir, tol, dt) -> list[np.ndarray]:
    """:func:`paired_differences` of the run pairs (i, j) that can pair: both runs at
    least 3 samples long, holds only at the same angle (within ``tol``)."""
    hold = run_dir[i] == 0
    keep = (ends[i] - starts[i] >= 3) & (ends[j] - starts[j] >= 3)
    held = np.flatnonzero(keep & hold)
    if held.size:
        mean = {k: np.add.reduce(a[starts[k]:ends[k]]) / (ends[k] - starts[k])  # = np.mean
                for k in np.union1d(i[held], j[held])}
        keep[held] = [not abs(float(mean[i[k]] - mean[j[k]])) > tol for k in held]
    i, j, hold = i[keep], j[keep], hold[keep]
    if not i.size:
        return []
    tols = np.where(hold, 0.5 * dt, tol)
    return paired_differences(r, a, t, (starts[i], ends[i]), (starts[j], ends[j]), hold, tols)


def repeat_sd(diffs: list[np.ndarray]) -> RepeatDifferences | None:
    """The noise SD of differences between repetitions: √(mean(d²) / 2), differences
    beyond :data:`OUTLIER_SDS` robust SDs (mismatched pairs: run edges, a repetition that
    differs) dropped first; no Gaussian sample is lost.

    Returns
    -------
    RepeatDifferences or None
        None when fewer than :data:`MIN_DIFFERENCES` differences are left.
    """
    if sum(x.size for x in diffs) < MIN_DIFFERENCES:
        return None
    allv = np.concatenate(diffs)
    scale = robust_sd(allv)
    keep = np.abs(allv) <= OUTLIER_SDS * scale if scale > 0 else np.abs(allv) == 0
    dropped = int(allv.size - np.count_nonzero(keep))
    allv = allv[keep]
    if allv.size < MIN_DIFFERENCES:
        return None
    return RepeatDifferences(diffs, math.sqrt(float(np.mean(allv ** 2)) / 2.0),
                             int(allv.size), dropped)


__all__ = ["RepeatDifferences", "repetition_differences", "paired_differences", "repeat_sd",
           "label_codes", "run_index", "MIN_FLOOR_NM", "OUTLIER_SDS", "MIN_DIFFERENCES"]
