"""Movements put together and numbered into repetitions: from the file's markers, else from
the motion. See docs/segmentation.md (repetitions).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from isocorrect.messages import note
from isocorrect.segment.arrays import as_int_array, mode_positive


@dataclass
class Movements:
    """Per-movement arrays, in time order (one entry per movement)."""

    start: np.ndarray
    stop: np.ndarray
    kind: np.ndarray
    motion: np.ndarray
    measured_dps: np.ndarray
    programmed_dps: np.ndarray
    mode: np.ndarray
    weak: np.ndarray

    def take(self, sel: np.ndarray) -> "Movements":
        """The movements ``sel`` (a boolean mask or an index order)."""
        return Movements(**{f.name: getattr(self, f.name)[sel] for f in fields(self)})

    @property
    def size(self) -> int:
        return int(self.start.size)


def marker_array(extra: dict[str, Any], n: int):
    """Repetition number per sample from the reader's markers (0: outside), or None.

    Parameters
    ----------
    extra : dict
        ``rep``: 1-based repetition numbers as written (simulated files, Biodex).
        ``rep_marker``: 0-based movement (half-repetition) index, negative before
        the first marker (CON-TREX movement markers, Cybex "End Pnt 0"); two
        movements make one repetition.
    n : int
        Samples in the session.

    Returns
    -------
    (rep, movement_index) or None
        ``movement_index`` (−1 outside) only for ``rep_marker``.
    """
    if "rep" in extra:
        arr = as_int_array(extra, "rep", n)
        if arr is not None and np.any(arr > 0):
            return np.maximum(arr, 0), None
    if "rep_marker" in extra:
        arr = as_int_array(extra, "rep_marker", n)
        if arr is not None and np.any(arr >= 0):
            return np.where(arr >= 0, arr // 2 + 1, 0), np.where(arr >= 0, arr, -1)
    return None


def _marker_limit(metadata: dict[str, Any], marked: np.ndarray) -> int | None:
    """Movement-marker index from which movements are past the last complete repetition."""
    reps_md = metadata.get("repetitions")
    try:
        limit = 2 * int(reps_md) if reps_md else None
    except (TypeError, ValueError):
        limit = None
    if limit is None and marked.size > 1 and marked.size % 2 == 1:
        limit = int(marked.max())
    return limit


def _longest_per_marker(mv: Movements, keep: np.ndarray, mi: np.ndarray) -> np.ndarray:
    """Dynamic movements to drop: all but the longest inside each movement marker."""
    dyn = keep & (mv.kind == "dynamic")
    extra_mv = np.zeros(mv.size, bool)
    if np.any(dyn):
        length = mv.stop - mv.start
        best: dict[int, int] = {}
        for i in np.flatnonzero(dyn):  # per movement
            if mi[i] not in best or length[i] > length[best[mi[i]]]:
                best[mi[i]] = i
        extra_mv = dyn.copy()
        extra_mv[list(best.values())] = False
    return extra_mv


#: A movement after the repetitions the file states is an effort (scored) when its peak |C|
#: reaches this fraction of the median peak of the set's movements in the same direction;
#: below it, it is the return to the end position.
EFFORT_FRACTION = 0.5


def by_markers(mv: Movements, markers, metadata: dict[str, Any], notes: list[str],
               peak_nm: np.ndarray):
    """Repetition numbers from the file's markers; movements outside them left out.

    Movements after the last repetition the file states are scored when they are efforts
    (:func:`efforts_after_set`) and flagged ``after_set``; the others are the return to the
    end position and left out, with a note. Isometric contractions are never returns.

    Parameters
    ----------
    mv : Movements
    markers : (rep, movement_index)
        From :func:`marker_array`.
    metadata : dict
        ``repetitions``: the repetitions the file states.
    notes : list of str
        Appended to.
    peak_nm : ndarray
        Largest |C| per movement, N·m.

    Returns
    -------
    (Movements, rep, after_set) : the movements kept, their repetition numbers, and per
    movement kept: an effort after the repetitions the file states
    """
    rep_mark, mov_mark = markers
    mid = (mv.start + mv.stop) // 2
    m_rep = rep_mark[mid] if mid.size else np.zeros(0, int)
    for i in np.flatnonzero(m_rep == 0):  # rare: the middle sample is unmarked
        m_rep[i] = mode_positive(rep_mark[mv.start[i]:mv.stop[i]])
    keep = m_rep > 0
    if np.any(~keep):
        notes.append(note("segment.outside_markers",
                          f"{int((~keep).sum())} movement(s) outside the file's repetition "
                          "markers left out (positioning before the test)",
                          value=int((~keep).sum())))
    after_set = np.zeros(mv.size, bool)
    if mov_mark is not None and mv.size:
        mi = mov_mark[mid]
        limit = _marker_limit(metadata, np.unique(mov_mark[mov_mark >= 0]))
        if limit is not None:
            # an isometric contraction is never a return; a dynamic movement is one only when
            # its torque is not an effort (returns faster than the test speed were told apart
            # before, from their speed)
            after = keep & (mi >= limit) & (mv.kind == "dynamic")
            effort = after & efforts_after_set(mv, keep & ~after, peak_nm)
            returns = after & ~effort
            if np.any(returns):
                notes.append(note("segment.after_last_repetition",
                                  f"{int(returns.sum())} movement(s) after the last complete "
                                  "repetition left out (the return to the end position: "
                                  f"{_speeds(mv.measured_dps[returns])}, torque below "
                                  f"{EFFORT_FRACTION:.0%} of the set's)",
                                  value=int(returns.sum())))
            keep &= ~returns
            after_set = effort
        extra_mv = _longest_per_marker(mv, keep, mi)  # one dynamic movement per marker
        if np.any(extra_mv):
            notes.append(note("segment.short_sweeps_left_out",
                              f"{int(extra_mv.sum())} short sweep(s) inside a marked movement "
                              "left out", value=int(extra_mv.sum())))
        keep &= ~extra_mv
        after_set &= keep
    return mv.take(keep), m_rep[keep], after_set[keep]


def _speeds(dps: np.ndarray) -> str:
    """Measured speeds as words: ``35 °/s`` or ``35–90 °/s``."""
    lo, hi = float(np.min(dps)), float(np.max(dps))
    return f"{lo:.0f} °/s" if round(lo) == round(hi) else f"{lo:.0f}–{hi:.0f} °/s"


def efforts_after_set(mv: Movements, in_set: np.ndarray, peak_nm: np.ndarray) -> np.ndarray:
    """Which movements are efforts by their torque: a peak |C| of at least
    :data:`EFFORT_FRACTION` of the median peak of the set's movements in the same motion
    direction (of all the set's movements where none moves that way).

    Parameters
    ----------
    mv : Movements
    in_set : ndarray of bool
        The set's own movements (the repetitions the file states).
    peak_nm : ndarray
        Largest |C| per movement, N·m.

    Returns
    -------
    ndarray of bool, one per movement
    """
    out = np.zeros(mv.size, bool)
    not_passive = ~mv.weak & (mv.mode != "passive")
    for i in range(mv.size):  # per movement (a handful)
        ref = in_set & not_passive & (mv.motion == mv.motion[i])
        if not np.any(ref):
            ref = in_set & not_passive
        if not np.any(ref) or not not_passive[i]:
            continue
        out[i] = peak_nm[i] >= EFFORT_FRACTION * float(np.median(peak_nm[ref]))
    return out


def split_at_markers(starts: np.ndarray, stops: np.ndarray, rep_mark: np.ndarray,
                     min_n: int) -> tuple[np.ndarray, np.ndarray]:
    """Isometric contractions split where the file's repetition markers start a new window.

    The file delimits its contractions: torque held across a window boundary (one
    contraction following the next without a return to rest) is two contractions.
    Pieces shorter than ``min_n`` samples (a rise or a fall cut off by the boundary)
    are dropped.

    Parameters
    ----------
    starts, stops : ndarray of int
        Sample ranges [start, stop) of the contractions.
    rep_mark : ndarray of int
        Repetition number per sample from the markers (:func:`marker_array`).
    min_n : int
        Shortest piece kept, samples.

    Returns
    -------
    (starts, stops) : ndarray of int
    """
    out_s: list[int] = []
    out_e: list[int] = []
    for a, b in zip(starts.tolist(), stops.tolist()):  # per contraction
        r = rep_mark[a:b]
        edges = [a, *(np.flatnonzero(r[1:] != r[:-1]) + 1 + a).tolist(), b]
        for x, y in zip(edges[:-1], edges[1:]):
            if y - x >= min_n or len(edges) == 2:
                out_s.append(x)
                out_e.append(y)
    return np.asarray(out_s, dtype=int), np.asarray(out_e, dtype=int)


def by_motion(mv: Movements) -> np.ndarray:
    """Repetition numbers from the motion: a new repetition each time the arm moves again in
    the direction of the session's first movement; each isometric contraction is one.

    Parameters
    ----------
    mv : Movements

    Returns
    -------
    ndarray of int, one per movement
    """
    m_rep = np.zeros(mv.size, int)
    first = None
    rep = 0
    passive_mv = mv.weak | (mv.mode == "passive")
    contractions = 0
    for i in range(mv.size):  # per movement, not per sample
        key = (mv.kind[i], int(mv.motion[i]))
        if passive_mv[i]:  # a passive sweep joins the repetition it is in
            rep = max(rep, 1)
        else:
            if mv.kind[i] == "iso" or first is None or key == first:
                rep = rep if (contractions == 0 and rep == 1) else rep + 1
                if first is None and mv.kind[i] != "iso":
                    first = key
            contractions += 1
        m_rep[i] = rep
    return m_rep
