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


def by_markers(mv: Movements, markers, metadata: dict[str, Any], notes: list[str]):
    """Repetition numbers from the file's markers; movements outside them left out.

    Parameters
    ----------
    mv : Movements
    markers : (rep, movement_index)
        From :func:`marker_array`.
    metadata : dict
        ``repetitions``: the repetitions the file states.
    notes : list of str
        Appended to.

    Returns
    -------
    (Movements, rep) : the movements kept and their repetition numbers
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
    if mov_mark is not None and mv.size:
        mi = mov_mark[mid]
        limit = _marker_limit(metadata, np.unique(mov_mark[mov_mark >= 0]))
        if limit is not None:
            after = keep & (mi >= limit)
            if np.any(after):
                notes.append(note("segment.after_last_repetition",
                                  f"{int(after.sum())} movement(s) after the last complete "
                                  "repetition left out (the return to the end position)",
                                  value=int(after.sum())))
            keep &= ~after
        extra_mv = _longest_per_marker(mv, keep, mi)  # one dynamic movement per marker
        if np.any(extra_mv):
            notes.append(note("segment.short_sweeps_left_out",
                              f"{int(extra_mv.sum())} short sweep(s) inside a marked movement "
                              "left out", value=int(extra_mv.sum())))
        keep &= ~extra_mv
    return mv.take(keep), m_rep[keep]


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
