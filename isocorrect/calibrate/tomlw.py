"""A tiny TOML writer for isocorrect's own files (the standard library only reads TOML).

It writes exactly what the calibration file needs: strings, booleans, integers,
floats (``nan``/``inf`` included), arrays of those (nested arrays too), inline
tables inside arrays, and nested tables (``[a.b]``). Reading back with
:mod:`tomllib` gives the same values (tested by round trip).

References
----------
TOML v1.0.0, https://toml.io/en/v1.0.0
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    k = str(k)
    return k if _BARE_KEY.fullmatch(k) else _string(k)


def _string(s: str) -> str:
    out = ['"']
    for ch in s:
        code = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif ch == "\r":
            out.append("\\r")
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _value(v: Any) -> str:
    # numpy scalars and arrays without importing numpy
    if hasattr(v, "tolist") and not isinstance(v, (str, bytes)):
        v = v.tolist()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)  # shortest repr that round-trips; always has '.', 'e' or is special
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()
                               if x is not None) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if v is None:
        raise TypeError("TOML has no null; leave the key out")
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dumps(doc: Mapping[str, Any], header: str = "") -> str:
    """Serialise a nested mapping as TOML text.

    Keys whose value is ``None`` are left out (TOML has no null). Scalars and
    arrays of a table come before its sub-tables, as TOML requires.

    Parameters
    ----------
    doc : mapping
        Nested dicts of str keys and TOML-able values.
    header : str
        Comment lines to put first (each line gets ``# ``).

    Returns
    -------
    str
    """
    lines: list[str] = [f"# {h}".rstrip() for h in header.splitlines()] if header else []

    def emit(table: Mapping[str, Any], path: list[str]) -> None:
        subs = []
        for k, v in table.items():
            if v is None:
                continue
            if isinstance(v, Mapping):
                subs.append((k, v))
            else:
                lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in subs:
            p = [*path, _key(k)]
            if lines:
                lines.append("")
            lines.append("[" + ".".join(p) + "]")
            emit(v, p)

    emit(doc, [])
    return "\n".join(lines) + "\n"
