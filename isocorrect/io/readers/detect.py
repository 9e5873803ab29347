"""Which export a file is, from its first bytes.

================  ===============================================================
dialect           recognised by
================  ===============================================================
``parquet``       the ``PAR1`` magic bytes (a Parquet table; read as plain columns)
``c3d``           a C3D header: byte 0 points at the parameter block, byte 1 is 0x50
``contrex-ctm``   a ``[Measurement]`` section and a ``[data]`` section marker
``cybex-5col``     a header with ``Time(Seconds)``, ``Position(Degrees)``, ``Torque(...)`` (N·m)
``cybex-16col``     the same with ``Torque(Foot-Pounds)`` or ``End Pnt 0``
``biodex``        a line ``Set Rep mSec TORQUE POSITION POS_ANAT VELOCITY``
``isomed``        an ``IsoMed`` mention in the first lines and 10 numeric columns
``plain``         anything else that is text (a table with a header is expected)
================  ===============================================================
"""

from __future__ import annotations

import re
from pathlib import Path

from isocorrect.errors import InputError
from isocorrect.io.atomic import os_reason
from isocorrect.io.inputs import check_regular, open_nonblocking

DIALECTS = ("plain", "simulated", "parquet", "contrex-ctm", "cybex-5col", "cybex-16col",
            "biodex", "isomed", "c3d")

_BIODEX = re.compile(r"^\s*set\s+rep\s+msec\s+torque\s+position\s+pos_anat\s+velocity\b",
                     re.I | re.M)


def _is_c3d(head: bytes) -> bool:
    """A C3D header: byte 0 is the parameter block's 512-byte record number (1–127), byte 1
    is 0x50, and that block's 4th byte names a processor (84 Intel, 85 DEC, 86 MIPS)."""
    if len(head) < 512 or head[1] != 0x50 or not 1 <= head[0] <= 127:
        return False
    at = (head[0] - 1) * 512 + 3
    return at >= len(head) or head[at] in (84, 85, 86)


def _head(path_or_bytes, n: int = 65536) -> tuple[bytes, str]:
    if isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
        return bytes(path_or_bytes[:n]), "<bytes>"
    p = Path(path_or_bytes)
    check_regular(p)  # a FIFO or device is never opened
    try:
        with open_nonblocking(p) as fh:
            return fh.read(n), str(p)
    except OSError as exc:
        raise InputError(f"cannot read: {os_reason(exc)}", path=p) from None


def detect_dialect(path_or_bytes) -> str:
    """Name the export dialect of a file (or of its bytes).

    Parameters
    ----------
    path_or_bytes : str, Path or bytes

    Returns
    -------
    str
        One of :data:`DIALECTS` (``plain`` for any other text table).

    Raises
    ------
    InputError
        The file is missing or empty.
    """
    head, name = _head(path_or_bytes)
    if head.startswith(b"PAR1"):
        return "parquet"
    if _is_c3d(head):
        return "c3d"
    if not head.strip():
        raise InputError("the file is empty", path=name)
    text = head.decode("cp1252", errors="replace") if not head.startswith(b"\xef\xbb\xbf") \
        else head[3:].decode("utf-8", errors="replace")
    low = text.lower()
    if re.search(r"^\[measurement\]", low, re.M) and (
            "[data]" in low or "[configuration]" in low or "samplingrate" in low):
        return "contrex-ctm"
    first = low.lstrip().splitlines()[0] if low.strip() else ""
    if "time(seconds)" in first and "position(degrees)" in first and "torque(" in first:
        # in any column order, with or without the auxiliary columns (Status, End Pnt 0...)
        if "end pnt" in first or "foot-pounds" in first:
            return "cybex-16col"
        return "cybex-5col"
    if _BIODEX.search(text):
        return "biodex"
    if "isomed" in low[:4096]:
        return "isomed"
    if first and re.fullmatch(r"(\s*[+-]?\d+(?:[.,]\d+)?){10}\s*", first):
        return "isomed"  # ten bare numeric columns and no header: the IsoMed layout
    return "plain"
