"""Option values checked before any work: one clear line naming the option, exit 2.

A bad value is a usage error, said before a file is read or a fit is run, never a
fit failure or a silent default later.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from isocorrect.errors import UsageError

#: The names an option may be typed with, where more than one (``-o`` for ``--out``).
_ALIASES = {"--out": ("--out", "-o")}


def _number(flag: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise UsageError(f"{flag} {value!r}: not a number") from None
    if not math.isfinite(x):
        raise UsageError(f"{flag} {value}: must be a finite number")
    return x


def positive(flag: str, value) -> None:
    """``value`` (if given) is a finite number above zero."""
    if value is not None and not _number(flag, value) > 0:
        raise UsageError(f"{flag} {value:g}: must be above zero")


def finite(flag: str, value) -> None:
    """``value`` (if given) is a finite number."""
    if value is not None:
        _number(flag, value)


def sampling_rate(flag: str, value) -> None:
    """``value`` (if given) is a sampling rate a recording can have
    (:data:`isocorrect.io.session.RATE_RANGE_HZ`)."""
    if value is None:
        return
    from isocorrect.io.session import RATE_RANGE_HZ

    x = _number(flag, value)
    lo, hi = RATE_RANGE_HZ
    if not lo <= x <= hi:
        raise UsageError(f"{flag} {value:g}: give a sampling rate from {lo:g} to {hi:g} Hz")


def typed(flag: str, value) -> str:
    """``value`` as the user typed it after ``flag`` (``--out x.csv/`` keeps its '/', which
    a path loses), else ``str(value)``."""
    text = str(value)
    from isocorrect.cli.common import STATE

    argv = STATE.get("argv") or []
    names = _ALIASES.get(flag, (flag,))
    for i, a in enumerate(argv):
        raw = None
        if a in names and i + 1 < len(argv):
            raw = argv[i + 1]
        elif "=" in a and a.split("=", 1)[0] in names:
            raw = a.split("=", 1)[1]
        if raw is not None and raw.endswith(("/", "\\")) and \
                os.path.normpath(raw) == os.path.normpath(text):
            return raw
    return text


def file_not_folder(flag: str, value, named: str) -> str:
    """The text of ``value`` (as typed); refused when it names a folder (ends with '/' or
    is one): a file is written there, never a folder's worth."""
    text = typed(flag, value)
    if text.endswith(("/", "\\")) or os.path.isdir(text):
        raise UsageError(f"{flag} {text}: names a folder; give a file name ({named})")
    return text


def at_least(flag: str, value, low: int) -> None:
    """``value`` (if given) is a whole number of at least ``low``."""
    if value is not None and value < low:
        raise UsageError(f"{flag} {value}: give at least {low}")


def out_file(out, suffixes: tuple[str, ...], *, fmt: str | None = None,
             allow_stdout: bool = False) -> None:
    """``--out`` names a file (not a folder) whose extension says a format written here.

    Parameters
    ----------
    out : str or Path or None
    suffixes : tuple of str
        Extensions the command writes (lower case, with the dot).
    fmt : str, optional
        ``--format`` as given: then the extension need not say it.
    allow_stdout : bool
        ``-`` (standard output) is allowed.
    """
    if out is None:
        return
    named = " or ".join(x for x in suffixes if x)
    if str(out) == "-":
        if not allow_stdout:
            raise UsageError("--out -: this command writes a file; give its name")
        return
    text = file_not_folder("--out", out, named)
    if fmt is None and Path(text).suffix.lower() not in suffixes:
        raise UsageError(f"--out {text}: unknown output format "
                         f"{Path(text).suffix or '(no extension)'}; use {named}")


def out_folder_or_file(out: str | None, suffixes: tuple[str, ...], fmt: str | None) -> None:
    """``--out`` of ``apply``: a folder (ends with '/', or exists as one), ``-``, or a file
    whose extension (or ``--format``) is a format written here."""
    if out is None or out == "-":
        return
    if out.endswith(("/", "\\")):
        base = Path(out.rstrip("/\\") or "/")
        if os.path.exists(base) and not os.path.isdir(base):
            raise UsageError(f"--out {out}: {base} is a file, not a folder")
        return
    if os.path.isdir(out):
        return
    out_file(out, suffixes, fmt=fmt)


def output_suffix(path, suffixes: tuple[str, ...], flag: str) -> None:
    """A figure or report file whose extension is one this command writes."""
    if path is None:
        return
    text = file_not_folder(flag, path, " or ".join(suffixes))
    if Path(text).suffix.lower() not in suffixes:
        raise UsageError(f"{flag} {text}: unknown format {Path(text).suffix or '(none)'}; "
                         f"use {' or '.join(suffixes)}")


def choice(flag: str, value: str | None, choices: tuple[str, ...]) -> None:
    """``value`` (if given) is one of ``choices`` (case-insensitive)."""
    if value is not None and value.lower() not in choices:
        raise UsageError(f"{flag} {value!r}: choose {', '.join(choices[:-1])} or {choices[-1]}")


def session_key(value: str | None) -> str | None:
    """``--session KEY``: a non-empty key of at most 64 printable characters (or None)."""
    if value is None:
        return None
    key = value.strip()
    if not key or len(key) > 64 or not key.isprintable():
        raise UsageError(f"--session {value!r}: give a short key such as 2025-08-21 or visit-2")
    return key


def thresholds(deficit_pct: float, hq_conv: float, hq_func: float):
    """The ratios' thresholds from the options (``--deficit-threshold-pct``,
    ``--hq-threshold``, ``--hq-functional-threshold``), checked.

    Raises
    ------
    UsageError
        A deficit threshold outside (0, 100) or an H:Q threshold that is not positive.
    """
    from isocorrect.errors import UsageError
    from isocorrect.study.ratios import Thresholds

    if not 0 < deficit_pct < 100:
        raise UsageError(f"--deficit-threshold-pct {deficit_pct:g}: give a value in (0, 100)")
    if hq_conv <= 0 or hq_func <= 0:
        raise UsageError("--hq-threshold and --hq-functional-threshold must be positive")
    return Thresholds(deficit_pct=deficit_pct, hq_conventional=hq_conv, hq_functional=hq_func)
