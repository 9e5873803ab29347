"""Opening input files safely: regular files only, text judged from the first block.

A path is looked at (``stat``) before anything opens it: a folder, FIFO, socket or
device is refused with its kind (a FIFO would block a reader forever); a file is
opened non-blocking, checked again, and refused as binary from its first block
rather than after it was read whole. See docs/guarantees.md.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from isocorrect.errors import InputError
from isocorrect.io.atomic import node_kind, os_reason, stat_or_fail

#: The first block of a file, read (and judged text or not) before the rest.
FIRST_BLOCK = 65536

NOT_TEXT = ("not a text export (binary data); isocorrect reads CSV/TSV, CON-TREX .CTM, "
            "Cybex, Biodex, IsoMed text exports and Parquet")


def check_regular(path: Path) -> os.stat_result:
    """``os.stat(path)``, for a regular file only (nothing is opened).

    Raises
    ------
    InputError
        Missing, a folder, a FIFO, socket or device, or the path cannot be looked at.
    """
    st = stat_or_fail(path, "file not found", "cannot read")
    if stat.S_ISDIR(st.st_mode):
        raise InputError("is a folder, not a file", path=path)
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"is {node_kind(st.st_mode)}, not a regular file: not read",
                         path=path)
    return st


def read_regular(p: Path) -> bytes:
    """The bytes of the regular file ``p``, opened without blocking; refused after the first
    block if binary (:func:`binary_head`).

    Raises
    ------
    InputError
        As :func:`check_regular`; binary; or unreadable (one line naming the file).
    """
    check_regular(p)
    try:
        return _read(p)
    except OSError as exc:
        raise InputError(f"cannot read: {os_reason(exc)}", path=p) from None


def open_nonblocking(p: Path):
    """``p`` opened for reading in binary, never blocking on a FIFO or a terminal."""
    fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    return os.fdopen(fd, "rb")


def _read(p: Path) -> bytes:
    with open_nonblocking(p) as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # replaced since the stat
            raise InputError("is not a regular file: not read", path=p)
        head = fh.read(FIRST_BLOCK)
        if binary_head(head, p.suffix):
            raise InputError(NOT_TEXT, path=p)
        return head + fh.read()


#: The control bytes a text export does not hold (tab, line ends, form feed and Ctrl-Z do).
_CONTROL = bytes(c for c in range(32) if c not in (9, 10, 11, 12, 13, 26))


def binary_head(head: bytes, suffix: str = "") -> bool:
    """True when a file's first block is not text nor a format isocorrect reads.

    Parquet (``PAR1``), C3D (``.c3d``) and UTF-16/32 text with a byte-order mark are
    not binary here; other bytes with NUL or many control characters are.
    """
    if head.startswith((b"PAR1", b"\xff\xfe", b"\xfe\xff", b"\xef\xbb\xbf")):
        return False
    if suffix.lower() == ".c3d":
        return False
    if b"\x00" in head:
        return True
    ctrl = len(head) - len(head.translate(None, _CONTROL))  # control bytes, one pass
    return ctrl > max(2, 0.01 * len(head))


def parse_document(text: str, fmt: str, path=None, what: str = "") -> object:
    """JSON or TOML text parsed, with one :class:`InputError` naming ``path`` (and the line
    and column where the parser says them) for text that is not valid, nested too deeply
    to read, or too large.

    Parameters
    ----------
    text : str
    fmt : {"json", "toml"}
    path : path, optional
    what : str
        What the file is, for the message (``"calibration file "``).

    Returns
    -------
    object
        The parsed document (any JSON value; a dict for TOML).
    """
    import tomllib

    try:
        if fmt == "json":
            return json.loads(text)
        return tomllib.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{what}not valid JSON: {exc.msg}", path=path, line=exc.lineno,
                         column=exc.colno) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what}not valid TOML: {exc}", path=path) from None
    except (RecursionError, MemoryError):
        raise InputError(f"{what}nested too deeply (or too large) to be read as "
                         f"{fmt.upper()}", path=path) from None


__all__ = ["parse_document", "check_regular", "read_regular", "open_nonblocking", "binary_head",
           "FIRST_BLOCK",
           "NOT_TEXT"]
