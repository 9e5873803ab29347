"""Long sessions block by block: the model's inverse on contiguous blocks of samples.

A long session's inverse, evaluated over the whole of it at once, makes a dozen
temporaries of the session's length per model; evaluated block by block, each thread's
temporaries stay a block's worth. Used only where the inverse at a sample depends on
that sample alone (:func:`pointwise`), so that the values are the same as one
evaluation over the whole session. See docs/speed.md.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from isocorrect.physics.effects.base import is_pointwise
from isocorrect.physics.kinematics import Kinematics

#: Rows of one block of the model's inverse.
BLOCK_ROWS = 1 << 16

def pointwise(model) -> bool:
    """Whether ``model``'s inverse at each sample depends on that sample alone.

    True when every effect is pointwise (:func:`isocorrect.physics.effects.base.is_pointwise`:
    as it declares, a built-in one unless it says otherwise) and none adds a reading term
    (those are removed by an iteration whose stopping rule looks at every sample).

    Parameters
    ----------
    model : Model

    Returns
    -------
    bool
    """
    return all(is_pointwise(e) and not e.has_reading_term for e in model.effects)


def kinematics_block(kin: Kinematics, lo: int, hi: int) -> Kinematics:
    """Samples ``lo:hi`` of ``kin``."""
    def cut(x):
        return None if x is None else x[lo:hi]

    return Kinematics(kin.alpha_rad[lo:hi], kin.alpha_dot_rad_s[lo:hi],
                      kin.alpha_ddot_rad_s2[lo:hi], cut(kin.time_s),
                      cut(kin.alpha_ddot_sd_rad_s2))


def map_blocks(fn, n: int, widths: list[int], side=None, threads: int | None = None):
    """Arrays of length ``n`` filled block by block by ``fn(lo, hi)``.

    Parameters
    ----------
    fn : callable
        ``fn(lo, hi)`` returns, for rows ``lo:hi``, one tuple of arrays per output
        group (as many arrays in group ``j`` as ``widths[j]``).
    n : int
        Rows.
    widths : list of int
        Arrays in each output group.
    side : callable, optional
        One more task run on the same threads (its result is returned too).
    threads : int, optional
        Default: the CPUs, at most 4.

    Returns
    -------
    (list of tuple of ndarray, object)
        The output groups, and ``side()`` (None without it).
    """
    out = [tuple(np.empty(n) for _ in range(w)) for w in widths]

    def fill(lo: int) -> None:
        hi = min(lo + BLOCK_ROWS, n)
        for dst, src in zip(out, fn(lo, hi)):
            for d, s in zip(dst, src):
                d[lo:hi] = s

    workers = threads or min(os.cpu_count() or 1, 4)
    with ThreadPoolExecutor(max_workers=max(1, workers)) as ex:
        side_job = ex.submit(side) if side is not None else None
        for f in [ex.submit(fill, lo) for lo in range(0, n, BLOCK_ROWS)]:
            f.result()
        side_out = side_job.result() if side_job is not None else None
    return out, side_out


__all__ = ["BLOCK_ROWS", "pointwise", "kinematics_block", "map_blocks"]

