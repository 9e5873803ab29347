"""Shared machinery of the readers: bytes, text, tables of numbers, checks.

Readers never modify their input: a file is read once into memory (its
SHA-256 is taken from those bytes) and parsed from there.
"""

from __future__ import annotations

import csv
import hashlib
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.frames import get_frame
from isocorrect.io.inputs import FIRST_BLOCK, NOT_TEXT as _NOT_TEXT, read_regular
from isocorrect.io.session import SAMPLE_INDEX_TIME, Session, angle_range_warning
from isocorrect.messages import Message, warning
from isocorrect.signal.derivative import derivative
from isocorrect.units import DEG, canonical

#: Dimension of each canonical unit.
UNIT_KIND = {"nm": "torque", "ftlbf": "torque", "dnm": "torque",
             "rad": "angle", "deg": "angle", "ddeg": "angle",
             "rad/s": "velocity", "deg/s": "velocity", "ddeg/s": "velocity",
             "s": "time", "ms": "time"}

#: The dimension each role must have.
ROLE_KIND = {"time": "time", "angle": "angle", "velocity": "velocity", "torque": "torque",
             "reference_torque": "torque", "limb_angle": "angle"}

ROLES = tuple(ROLE_KIND)

#: Units assumed when a header does not say.
DEFAULT_UNITS = {"time": "s", "angle": "deg", "velocity": "deg/s", "torque": "nm",
                 "reference_torque": "nm", "limb_angle": "deg"}

#: How units are printed.
UNIT_LABEL = {"nm": "N·m", "ftlbf": "ft·lbf", "dnm": "0.1 N·m", "rad": "rad", "deg": "deg",
              "ddeg": "0.1 deg", "rad/s": "rad/s", "deg/s": "deg/s", "ddeg/s": "0.1 deg/s",
              "s": "s", "ms": "ms"}


@dataclass
class RawInput:
    """The bytes of one input and how to name it in messages."""

    data: bytes
    name: str
    path: Path | None
    sha256: str


def load(path) -> RawInput:
    """Read a file (``-``: stdin; bytes: used as they are) into memory.

    The file is looked at (``stat``) before it is opened: a folder, FIFO, socket or
    device is refused without being opened (a FIFO would block), and a binary file
    is refused from its first block (:func:`binary_head`).

    Raises
    ------
    InputError
        Missing file, not a regular file, binary, or unreadable (permission, a name
        too long, a link loop): one line naming the file.
    """
    if isinstance(path, (bytes, bytearray, memoryview)):
        data = bytes(path)
        return RawInput(data, "<bytes>", None, hashlib.sha256(data).hexdigest())
    if str(path) == "-":
        data = sys.stdin.buffer.read()
        return RawInput(data, "<stdin>", None, hashlib.sha256(data).hexdigest())
    p = Path(path)
    data = read_regular(p)
    return RawInput(data, str(p), p, hashlib.sha256(data).hexdigest())


def decode(raw: RawInput) -> tuple[str, str]:
    """Bytes → text: UTF-8 (with or without BOM), UTF-16 with BOM, else cp1252.

    Returns
    -------
    (text, encoding)

    Raises
    ------
    InputError
        Empty input, or bytes that are not text (NUL bytes, control characters).
    """
    data = raw.data
    if not data[:4096].strip() and not data.strip():  # (no copy of a large file)
        raise InputError("the file is empty", path=raw.name)
    if data.startswith(b"\xef\xbb\xbf"):
        text, enc = data[3:].decode("utf-8", errors="replace"), "utf-8-sig"
    elif data.startswith((b"\xff\xfe", b"\xfe\xff")):
        text, enc = data.decode("utf-16", errors="replace"), "utf-16"
    else:
        if b"\x00" in data[:FIRST_BLOCK]:
            raise InputError(_NOT_TEXT, path=raw.name)
        try:
            text, enc = data.decode("utf-8"), "utf-8"
        except UnicodeDecodeError:
            try:
                text, enc = data.decode("cp1252"), "cp1252"
            except UnicodeDecodeError:
                text, enc = data.decode("latin-1"), "latin-1"
    sample = text[:65536]
    ctrl = sum(1 for ch in sample if ord(ch) < 32 and ch not in "\t\r\n\f\v")
    if ctrl > max(2, 0.01 * len(sample)):
        raise InputError(_NOT_TEXT, path=raw.name)
    return text, enc


# --------------------------------------------------------------------------- tables

@dataclass
class Table:
    """A delimited text table: header names, cell strings, source line numbers."""

    header: list[str]
    rows: list[list[str]]
    line_no: np.ndarray
    header_line: int
    delimiter: str
    decimal_comma: bool = False
    comments: list[str] = field(default_factory=list)
    preamble: list[str] = field(default_factory=list)


_NUMLIKE = re.compile(r'^[\s"\'0-9.,;:|+\-eE\t]*[0-9][\s"\'0-9.,;:|+\-eE\t]*$')


def is_number(cell: str) -> bool:
    try:
        float(cell.strip().strip('"').replace(",", "."))
        return True
    except ValueError:
        return False


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    try:
        return next(csv.reader([line], delimiter=delim, quotechar='"', skipinitialspace=True))
    except csv.Error:  # e.g. a field over the csv module's size limit: not a table line
        return [line]


def sniff_delimiter(lines: list[str]) -> str | None:
    """Pick ``\\t``, ``;``, ``,`` or ``|`` (None: whitespace) from a header and data lines."""
    best, best_n = None, 0
    for d in ("\t", ";", ",", "|"):
        counts = [len(_split(ln, d)) for ln in lines]
        n = counts[0]
        if n >= 2 and all(c == n for c in counts) and n > best_n:
            best, best_n = d, n
    if best is None:
        # a header with the delimiter and data with the same count but trailing junk
        for d in ("\t", ";", ","):
            if lines and len(_split(lines[0], d)) >= 2 and len(lines) > 1 and \
                    len(_split(lines[1], d)) == len(_split(lines[0], d)):
                return d
    return best


#: Lines looked at as header candidates.
_HEADER_SEARCH = 200


def _wide_split(line: str) -> list[str]:
    """Fields of a whitespace table's header whose names hold single spaces (2+ apart)."""
    return [h.strip() for h in re.split(r"\s{2,}", line.strip()) if h.strip()]


def _numbers_row(cells: list[str]) -> bool:
    """At least two cells, more than half of them numbers."""
    return len(cells) >= 2 and 2 * sum(is_number(c) for c in cells) > len(cells)


def _data_like(line: str) -> bool:
    """A line that reads as a row of numbers with any of the delimiters (or whitespace)."""
    if _NUMLIKE.match(line):
        return True
    return any(_numbers_row(_split(line, d)) for d in (None, "\t", ";", ",", "|"))


def _find_header(body: list[tuple[int, str]]) -> int | None:
    """Index in ``body`` of the header line, None if no line qualifies.

    A candidate is a line that is not all numbers, read with the delimiter
    sniffed from it and the three lines after it:

    - with a delimiter, the next line must have as many fields (at least two)
      and a number. The first candidate whose fields are all words and whose
      count every following line matches wins; failing that, the first
      candidate that only matches the next line (so that a table with a bad
      row still gets its precise error).
    - without one (whitespace), the lines after it must all be rows of numbers
      of one length, matched by the candidate's fields (split at blanks, or at
      runs of two or more blanks), which must not be numbers themselves. A
      preamble line such as ``Weight: 72 kg`` followed by ``Height: 180 cm``
      is therefore not a header.
    """
    weak = None
    for k in range(min(len(body) - 1, _HEADER_SEARCH)):
        probe = [body[k][1]] + [t for _, t in body[k + 1:k + 4]]
        if _NUMLIKE.match(probe[0]):
            continue
        d = sniff_delimiter(probe)
        f0 = _split(probe[0], d)
        after = [_split(t, d) for t in probe[1:]]
        n = len(after[0])
        words = not any(is_number(c) for c in f0)
        if d is None:
            if n >= 2 and words and all(len(r) == n and _numbers_row(r) for r in after) and (
                    len(f0) == n or len(_wide_split(probe[0])) == n):
                return k
            continue
        if n >= 2 and len(f0) == n and any(is_number(c) for c in after[0]):
            if words and all(len(r) == n for r in after):
                return k
            if weak is None:
                weak = k
    return weak


def split_table(text: str, name: str, first_line: int = 1) -> Table:
    """Split text into a header and data rows.

    Comment lines (``#`` first) are kept aside; blank lines skipped. The header
    is found by :func:`_find_header`: a line of names with as many fields as
    the data rows after it, preceded by any preamble (in ``Table.preamble``;
    readers never put it in a Session).

    Raises
    ------
    InputError
        Empty file, a header without data rows, no header at all, or no line
        that reads as a row of numbers (a letter, a note: not a table).
    """
    all_lines = text.splitlines()
    comments, body = [], []  # body: (line_no, text)
    for i, ln in enumerate(all_lines, start=first_line):
        s = ln.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(ln)
            continue
        body.append((i, ln))
    if not body:
        raise InputError("the file holds no data (only comments or blank lines)", path=name)
    # header: a line with words, as many fields as the data rows after it, preceded by any
    # preamble (skipped, never kept: it may hold the subject's name and body data)
    if _NUMLIKE.match(body[0][1]):
        raise InputError("no header line: the first line already holds numbers; add a header "
                         "naming the columns (e.g. time_s,angle_deg,torque_nm)",
                         path=name, line=body[0][0])
    hdr_idx = _find_header(body)
    if hdr_idx is None:
        if len(body) > 1 and not any(_data_like(t) for _, t in body[:_HEADER_SEARCH + 1]):
            raise InputError("no table of numbers found (not a dynamometer export isocorrect "
                             "knows)", path=name)
        hdr_idx = 0  # the checks below then name what is wrong with the first line's table
    header_line_no, header_text = body[hdr_idx]
    data = body[hdr_idx + 1:]
    if not data:
        raise InputError("a header but no data rows", path=name, line=header_line_no)
    probe = [header_text] + [t for _, t in data[:5]]
    delim = sniff_delimiter(probe)
    header = [h.strip().strip('"').strip() for h in _split(header_text, delim)]
    if delim is None:
        n_data = len(data[0][1].split())
        if len(header) != n_data:
            alt = [h.strip() for h in re.split(r"\s{2,}", header_text.strip()) if h.strip()]
            if len(alt) == n_data:
                header = alt
    if delim is None:
        rows = [t.split() for _, t in data]
    else:
        reader = csv.reader([t for _, t in data], delimiter=delim, quotechar='"',
                            skipinitialspace=True)
        try:
            rows = list(reader)
        except csv.Error as exc:
            raise InputError(f"cannot split this line into cells: {exc}", path=name,
                             line=data[max(reader.line_num - 1, 0)][0]) from None
    line_no = np.array([i for i, _ in data], dtype=int)
    # decimal comma: data cells like 12,5 when the delimiter is not a comma
    dec = False
    if delim != ",":
        sample = [c for r in rows[:50] for c in r]
        dec = any(re.fullmatch(r"\s*[+-]?\d+,\d+\s*", c) for c in sample) and not any(
            re.fullmatch(r"\s*[+-]?\d+\.\d+\s*", c) for c in sample)
    return Table(header, rows, line_no, header_line_no, delim or "whitespace", dec, comments,
                 [t for _, t in body[:hdr_idx]])


def check_row_lengths(table: Table, name: str) -> None:
    """Every data row as long as the header (a short last row: a truncated file)."""
    n = len(table.header)
    lens = np.fromiter((len(r) for r in table.rows), dtype=int, count=len(table.rows))
    bad = np.flatnonzero(lens != n)
    if bad.size:
        i = int(bad[0])
        what = "the file looks truncated (cut mid-row)" if i == len(lens) - 1 and lens[i] < n \
            else "a row does not match the header"
        raise InputError(f"{what}: {lens[i]} fields where the header has {n}",
                         path=name, line=int(table.line_no[i]))


def column_values(table: Table, j: int, name: str, *, required: bool,
                  allow_empty: bool = False) -> np.ndarray | None:
    """Column ``j`` as floats.

    Required (role) columns must be all numbers and finite: otherwise an
    InputError names the line and column. Other columns return None if any
    cell is not a number (the caller keeps them as text).
    """
    import pandas as pd

    cells = pd.Series([r[j] for r in table.rows], dtype=object).astype(str).str.strip()
    if table.decimal_comma:
        cells = cells.str.replace(",", ".", regex=False)
    vals = pd.to_numeric(cells, errors="coerce").to_numpy(dtype=float)
    empty = (cells == "").to_numpy()
    colname = table.header[j] if j < len(table.header) else str(j + 1)
    nan_text = cells.str.lower().isin(["nan", "-nan", "+nan", "inf", "-inf", "+inf", "infinity",
                                        "-infinity", "na", "n/a", "null"]).to_numpy()
    notnum = np.isnan(vals) & ~empty & ~nan_text
    if not required:
        if notnum.any():
            return None
        return vals
    if notnum.any():
        i = int(np.flatnonzero(notnum)[0])
        raise InputError(f"not a number in column {colname!r} ({cell_shape(cells.iloc[i])})",
                         path=name, line=int(table.line_no[i]), column=j + 1)
    if empty.any() and not allow_empty:
        i = int(np.flatnonzero(empty)[0])
        raise InputError(f"empty cell in column {colname!r}", path=name,
                         line=int(table.line_no[i]), column=j + 1)
    check_finite(vals, colname, name, table.line_no, j + 1)
    return vals


def cell_shape(cell) -> str:
    """What a bad cell looks like, without its text (it may be a personal word):
    ``"a cell of 4 characters, with letters"``."""
    text = str(cell)
    kind = ("with letters" if any(ch.isalpha() for ch in text)
            else "without letters or digits" if not any(ch.isdigit() for ch in text)
            else "digits and symbols")
    return f"a cell of {len(text)} character{'' if len(text) == 1 else 's'}, {kind}"


def auxiliary_column(table: Table, j: int, name: str, warnings: list[str]) -> np.ndarray | None:
    """An auxiliary column (markers, events, status) as floats, NaN where blank.

    Auxiliary columns never make a file unreadable: a column holding a cell
    that is not a number (or infinite) is ignored, with one warning naming it
    and the first bad line, and None is returned. Blank cells are NaN.
    """
    vals = column_values(table, j, name, required=False)
    colname = table.header[j] if j < len(table.header) else str(j + 1)
    if vals is not None and not np.isinf(vals).any():
        return vals
    cells = [r[j].strip() for r in table.rows]
    i = 0
    for i, c in enumerate(cells):
        v = _to_float(c, table.decimal_comma)
        if c and (v is None or not np.isfinite(v)):
            break
    warnings.append(warning("read.column_ignored",
                            f"column {colname!r} ignored: it holds a cell that is not a number "
                            f"(line {int(table.line_no[i])}); the samples are read without it",
                            value=colname))
    return None


def _to_float(cell: str, decimal_comma: bool) -> float | None:
    try:
        return float(cell.replace(",", ".") if decimal_comma else cell)
    except ValueError:
        return None


def check_finite(vals: np.ndarray, colname: str, name: str, line_no=None, column=None) -> None:
    """InputError at the first NaN/inf (with how many there are)."""
    bad = ~np.isfinite(vals)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        n = int(bad.sum())
        line = None if line_no is None else int(line_no[i])
        raise InputError(f"column {colname!r} is not finite (NaN or inf) in {n} sample"
                         f"{'s' if n > 1 else ''}, first here; remove or fill those rows",
                         path=name, line=line, column=column)


def check_time(t: np.ndarray, name: str, line_no=None, column=None) -> None:
    """Time must be strictly increasing: duplicated or decreasing stamps are errors."""
    if t.size < 2:
        raise InputError("fewer than two samples", path=name)
    d = np.diff(t)
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        i = int(bad[0]) + 1
        kind = "duplicated" if d[bad[0]] == 0 else "decreasing"
        line = None if line_no is None else int(line_no[i])
        raise InputError(f"time is {kind} here ({t[i - 1]:g} then {t[i]:g}); "
                         f"samples must be in time order", path=name, line=line, column=column)


def parse_unit_override(units: dict | None) -> dict[str, str]:
    """``{"torque": "ft-lb"}`` → ``{"torque": "ftlbf"}`` (ParameterError on nonsense)."""
    out = {}
    for role, u in (units or {}).items():
        if role not in ROLE_KIND:
            raise ParameterError(f"`units` {role}=...: unknown role; roles are "
                                 f"{', '.join(ROLES)}", param="units", value=role)
        try:
            c = canonical(str(u))
        except KeyError:
            raise ParameterError(f"`units` {role}={u}: unknown unit", param="units",
                                 value=f"{role}={u}") from None
        if UNIT_KIND.get(c) != ROLE_KIND[role]:
            raise ParameterError(f"`units` {role}={u}: a {UNIT_KIND.get(c, '?')} unit, "
                                 f"not a {ROLE_KIND[role]} unit", param="units",
                                 value=f"{role}={u}")
        out[role] = c
    return out


def unit_override_warning(role: str, column: str, written: str | None,
                          given: str) -> Message | None:
    """A warning when ``--unit ROLE=UNIT`` contradicts the unit written in the column's
    header (``angle_deg`` read as rad, ``torque_nm`` as ft-lb...), else None.

    Parameters
    ----------
    role : str
        The role (``angle``, ``torque``...).
    column : str
        The column's header, as written.
    written : str or None
        Canonical unit the header states (None: it states none).
    given : str
        Canonical unit of the override.

    Returns
    -------
    Message or None
        Code ``read.unit_overridden``; its value: the unit given (``rad``, ``ft·lbf``).
    """
    if written is None or written == given:
        return None
    label = UNIT_LABEL.get(given, given)
    return warning(
        "read.unit_overridden",
        f"`units` {role}={label} overrides the unit written in the "
        f"header of {column!r} ({UNIT_LABEL.get(written, written)}): the column is read "
        f"as {label}; drop `units` {role} if the header is right", value=label)


def frame_override_warning(frame, file_frame) -> Message | None:
    """A warning when the angle frame given replaces the one the file itself states.

    ``file_frame`` is the frame the reader took from the file (e.g. a CON-TREX
    pattern naming the knee: ``contrex-knee``), not one it assumed; None when
    the file states none. Frames with the same sign and zero map angles alike
    and give no warning. The warning's code: ``read.frame_overridden``, its value the
    name of the frame given.
    """
    if file_frame is None:
        return None
    ff = get_frame(file_frame)
    if ff.sign == frame.sign and ff.zero_deg == frame.zero_deg:
        return None
    return warning(
        "read.frame_overridden",
        f"`angle_frame` {frame.name} ({frame.formula()}) replaces the file's own frame "
        f"{ff.name} ({ff.formula()}): angles, velocities and torques are mapped by the "
        f"frame given; drop `angle_frame` to use the file's", value=frame.name)


def check_roles(columns: dict | None) -> dict[str, str]:
    """Validate a ``columns`` override's roles."""
    out = {}
    for role, col in (columns or {}).items():
        if role not in ROLE_KIND:
            raise ParameterError(f"`columns` {role}=...: unknown role; roles are "
                                 f"{', '.join(ROLES)}", param="columns", value=role)
        out[role] = str(col)
    return out


def radians_suspect(angle_deg: np.ndarray) -> bool:
    """An angle said to be degrees that spans less than 1.2·2π and stays within ±1.2·2π."""
    lim = 2 * np.pi * 1.2
    span = float(np.nanmax(angle_deg) - np.nanmin(angle_deg))
    return span < lim and float(np.nanmax(np.abs(angle_deg))) < lim and span > 0.05


def direction_from_speed(speed: np.ndarray) -> tuple[np.ndarray, bool]:
    """Sign of the speed with zero-speed samples taking the last non-zero sign (then the next).

    Returns (signs, known): ``known`` is False when the speed is zero throughout.
    """
    s = np.sign(np.asarray(speed, dtype=float))
    nz = s != 0
    if not nz.any():
        return np.ones_like(s), False
    idx = np.where(nz, np.arange(s.size), -1)
    idx = np.maximum.accumulate(idx)
    first = int(np.flatnonzero(nz)[0])
    idx[idx < 0] = first
    return s[idx], True


def assemble(*, raw: RawInput, dialect: str, time_s, angle_file_deg, torque_file_nm,
             frame, velocity_file_deg_s=None, reference_torque_file_nm=None,
             limb_angle_file_deg=None, columns=None, units=None, extra=None,
             metadata=None, warnings=None, gravity_corrected=None, gravity_table=None,
             provenance=None, file_frame=None, gravity_table_candidates=None):
    """Apply the angle frame and build the :class:`~isocorrect.io.session.Session`.

    α = frame.to_model_rad(angle_file); α̇ = sign·velocity_file (or dα/dt by
    its Savitzky–Golay derivative, :func:`isocorrect.signal.derivative.derivative`, when
    the file has no velocity); torque = sign·torque_file.

    ``file_frame`` is the frame the file itself states (a preset name), if any:
    a different ``frame`` (given by the user) is warned about. An arm angle
    beyond ±360° or spanning more than a turn is warned about too
    (:func:`~isocorrect.io.session.angle_range_warning`).
    """
    warnings = list(warnings or [])
    t = np.asarray(time_s, dtype=float)
    alpha = frame.to_model_rad(angle_file_deg)
    for w in (frame_override_warning(frame, file_frame), angle_range_warning(alpha)):
        if w:
            warnings.append(w)
    if velocity_file_deg_s is None:
        alpha_dot = derivative(alpha, t) if t.size >= 2 else np.zeros_like(alpha)
        warnings.append(warning("read.velocity_derived",
                                "no velocity column: velocity derived from the angle "
                                "(Savitzky–Golay derivative)"))
    else:
        alpha_dot = frame.rate_to_model(velocity_file_deg_s) * DEG
    torque = frame.rate_to_model(torque_file_nm)
    ref = None if reference_torque_file_nm is None else frame.rate_to_model(
        reference_torque_file_nm)
    limb = None if limb_angle_file_deg is None else frame.to_model_rad(limb_angle_file_deg)
    md = dict(metadata or {})
    if t.size >= 2 and not md.get(SAMPLE_INDEX_TIME):
        md.setdefault("sampling_rate_hz", float(1.0 / np.median(np.diff(t))))
    return Session(
        time_s=t, alpha_rad=alpha, alpha_dot_rad_s=alpha_dot, torque_nm=torque,
        reference_torque_nm=ref, limb_angle_rad=limb, source=raw.path, dialect=dialect,
        columns=dict(columns or {}), units=dict(units or {}), frame=frame.as_dict(),
        gravity_corrected=gravity_corrected, gravity_table=gravity_table,
        gravity_table_candidates=gravity_table_candidates, extra=dict(extra or {}), metadata=md, warnings=warnings, sha256=raw.sha256,
        provenance=dict(provenance or {}),
    )
