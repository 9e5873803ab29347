"""Small array helpers of the segmentation: runs, interval labels, per-label medians and maxima.

See docs/segmentation.md for the rules these helpers serve.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from isocorrect.signal.smooth import moving_average, segment_max  # noqa: F401  (re-exported)


def runs(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of runs of equal values.

    Parameters
    ----------
    values : ndarray

    Returns
    -------
    (starts, stops) : ndarray of int
        Run ``i`` covers ``values[starts[i]:stops[i]]``; empty arrays for an empty input.
    """
    n = values.size
    if n == 0:
        return np.zeros(0, int), np.zeros(0, int)
    cut = np.flatnonzero(values[1:] != values[:-1]) + 1
    return np.concatenate(([0], cut)), np.concatenate((cut, [n]))


def as_int_array(extra: dict[str, Any], key: str, n: int) -> np.ndarray | None:
    """``extra[key]`` as integers when it is a finite per-sample array of length ``n``, else None."""
    try:
        arr = np.asarray(extra[key], dtype=float)
    except (KeyError, TypeError, ValueError):
        return None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        return None
    return arr.astype(int)


def label(n: int, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """1-based interval number per sample (0 outside); the intervals must not overlap."""
    lab = np.zeros(n, int)
    if starts.size:
        mark = np.zeros(n + 1, int)
        ids = np.arange(1, starts.size + 1)
        np.add.at(mark, starts, ids)
        np.add.at(mark, stops, -ids)
        lab = np.cumsum(mark[:-1])
    return lab


def order_within_labels(values: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """``np.lexsort((values, labels))``: the samples by label, then by value (ties in their
    order), several times faster: one stable sort of (label, value) as complex numbers,
    which numpy orders lexicographically. A NaN value is sorted last within its label."""
    if values.dtype.kind == "f" and np.isnan(values).any():
        return np.lexsort((values, labels))  # (a complex NaN sorts after every label)
    z = np.empty(values.size, dtype=complex)
    z.real = labels
    z.imag = values
    return np.argsort(z, kind="stable")


def label_median(values: np.ndarray, label0: np.ndarray, k: int,
                 default: np.ndarray) -> np.ndarray:
    """Median of ``values`` per 0-based label (``k`` labels; ``default`` where a label is empty)."""
    out = np.asarray(default, float).copy()
    if values.size == 0:
        return out
    order = order_within_labels(values, label0)
    v, lab = values[order], label0[order]
    cnt = np.bincount(lab, minlength=k)
    first = np.concatenate(([0], np.cumsum(cnt)[:-1]))
    has = cnt > 0
    lo = first[has] + (cnt[has] - 1) // 2
    hi = first[has] + cnt[has] // 2
    out[has] = 0.5 * (v[lo] + v[hi])
    return out


def mode_positive(x: np.ndarray) -> int:
    """Most frequent positive value of ``x`` (0 when there is none)."""
    x = x[x > 0]
    if x.size == 0:
        return 0
    vals, counts = np.unique(x, return_counts=True)
    return int(vals[np.argmax(counts)])


def majority_phases(phase: np.ndarray, movement: np.ndarray, k: int) -> np.ndarray:
    """Most frequent of con/ecc/iso among each movement's samples (``passive`` if none)."""
    if k == 0:
        return np.zeros(0, dtype=str)
    codes = ("con", "ecc", "iso")
    code = np.full(phase.size, -1)
    for i, name in enumerate(codes):
        code[phase == name] = i
    sel = (movement > 0) & (code >= 0)
    counts = np.bincount((movement[sel] - 1) * 3 + code[sel], minlength=3 * k).reshape(k, 3)
    out = np.array(codes, dtype=object)[np.argmax(counts, axis=1)]
    out[counts.sum(axis=1) == 0] = "passive"
    return out.astype(str)
