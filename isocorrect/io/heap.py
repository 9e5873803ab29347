"""Handing freed memory back to the system between the stages of a long read or correction.

The command line keeps freed memory for reuse (:mod:`isocorrect.cli.apply_cmd` tunes
glibc's allocator so), which is fast while the arrays freed fit the next ones asked for;
a stage whose temporaries came in other sizes (a CSV parse, a segmentation) leaves holes
the next stage's arrays do not fit, and those would count in the process's memory for
the rest of the run. See docs/speed.md.
"""

from __future__ import annotations

import ctypes
import sys

#: Rows from which a table is long enough for its holes to matter.
LONG_ROWS = 1 << 16


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    try:
        lib = ctypes.CDLL("libc.so.6")
    except OSError:
        return None
    return lib if hasattr(lib, "malloc_trim") else None


_LIBC = _libc()


def release_free_memory(rows: int | None = None) -> None:
    """Hand the heap's free pages back to the system (glibc's ``malloc_trim``).

    A later array that reuses a hole takes its pages afresh. No-op off glibc, and for a
    table of fewer than :data:`LONG_ROWS` rows (a short file's holes are small, and the
    call would cost more than it saves over a batch of many small files).

    Parameters
    ----------
    rows : int, optional
        The rows of the table being worked on (None: release whatever the length).
    """
    if _LIBC is not None and (rows is None or rows >= LONG_ROWS):
        _LIBC.malloc_trim(0)


__all__ = ["release_free_memory", "LONG_ROWS"]
