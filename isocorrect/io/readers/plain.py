"""Plain tables: CSV/TSV from lab software with any column names and units, and Parquet.

Column roles (time, angle, velocity, torque, reference_torque, limb_angle)
come from the header names, and units from what is written in them:
``time_s, angle_deg, velocity_deg_s, torque_nm`` (isocorrect's own names),
``Time (ms)``, ``Torque [ft-lb]``, ``Position(Degrees)``, ``Speed(deg/sec)``,
``Angle (rad)``... A ``columns={"torque": "Moment"}`` override names a column
for a role (a header name, or a 1-based column number); ``units={"torque":
"ft-lb"}`` overrides a unit. A unit that is neither written nor given is
assumed (s, deg, deg/s, N·m) and the assumption is listed in
``Session.warnings``.

Delimiters ``,`` ``;`` tab ``|`` or whitespace; decimal comma (with a non-comma
delimiter); UTF-8 with or without BOM, or cp1252; CRLF; ``#`` comment lines.
isocorrect's provenance (the sidecar ``NAME.provenance.json``, or a
``# isocorrect-provenance: {json}`` line) becomes ``Session.provenance``. Lines before the header (a preamble) are skipped and
never kept: they often hold the subject's name.

Sign convention: the file's torque and velocity are taken in the sense of its
angle column (positive torque pushes the angle up); the angle frame maps all
three to the model frame (:mod:`isocorrect.io.frames`). Files written by
isocorrect are in the model frame already (the default frame, ``model``).

A missing velocity is differentiated from the angle (with a warning). A
missing time column needs the sampling rate (``fs_hz``, CLI ``--fs``), except in an
isometric table (the angle held, :func:`isocorrect.io.session.angle_is_held`): without a
rate it is read sample by sample, ``Session.time_known`` False.
"""

from __future__ import annotations

import re

import numpy as np

from isocorrect.errors import InputError
from isocorrect.io.frames import get_frame
from isocorrect.io.identity import SESSION, identity, identity_from_comments
from isocorrect.io.readers._common import (
    DEFAULT_UNITS, ROLE_KIND, UNIT_KIND, UNIT_LABEL, RawInput, Table, is_number, assemble,
    cell_shape, check_finite, check_roles, check_row_lengths, check_time, column_values,
    parse_unit_override, radians_suspect, split_table, unit_override_warning,
)
from isocorrect.io.readers.headers import find_column, guess_role, unit_from_name
from isocorrect.io.session import SAMPLE_INDEX_TIME, SAMPLE_INDEX_WARNING, angle_is_held
from isocorrect.io.write import PROVENANCE_PREFIX, parse_provenance, sidecar_path
from isocorrect.messages import Message, warning
from isocorrect.units import DEG, TO_SI


def assign_roles(header: list[str], columns: dict | None, units: dict | None,
                 name: str) -> tuple[dict[str, int], dict[str, str], list[Message]]:
    """Roles → column index and canonical unit, from names, overrides and defaults.

    Returns
    -------
    (index, unit, warnings)

    Raises
    ------
    InputError
        An override names a column that is not there, a header carries a unit
        isocorrect does not know (for a role column), or a unit of the wrong kind.
    """
    over_cols = check_roles(columns)
    over_units = parse_unit_override(units)
    index: dict[str, int] = {}
    unit: dict[str, str] = {}
    warnings: list[Message] = []
    for role, col in over_cols.items():
        index[role] = find_column(header, col, role, name)
    taken = set(index.values())
    for j, h in enumerate(header):
        if j in taken:
            continue
        base, _, _ = unit_from_name(h)
        role = guess_role(base)
        if role is not None and role not in index:
            index[role] = j
            taken.add(j)
    for role, j in index.items():
        if not (role in over_cols and over_cols[role].strip().isdigit()):
            same_name(header, j, role, name)
        base, u, text = unit_from_name(header[j])
        if role in over_units:
            unit[role] = over_units[role]
            w = unit_override_warning(role, header[j], u, over_units[role])
            if w:
                warnings.append(w)
            continue
        if u is None and text is not None:
            # the header cell is not quoted (a damaged header may hold a personal word)
            raise InputError(f"unknown unit in the header of column {j + 1} ({role}; "
                             f"{cell_shape(text)}); give it with `units` {role}=UNIT",
                             path=name, column=j + 1, param="units")
        if u is not None and UNIT_KIND.get(u) != ROLE_KIND[role]:
            raise InputError(f"column {header[j]!r} is used as {role} but its unit {text!r} is "
                             f"a {UNIT_KIND.get(u, 'different')} unit", path=name, column=j + 1)
        if u is None:
            tokens = set(base.lower().replace("_", " ").split())
            if role == "time" and tokens & {"msec", "ms", "millisec"}:
                u = "ms"
            else:
                u = DEFAULT_UNITS[role]
                warnings.append(warning("read.unit_assumed",
                                        f"no unit in the header of {header[j]!r}: {role} "
                                        f"taken as {UNIT_LABEL[u]} (override with `units` "
                                        f"{role}=UNIT)", value=UNIT_LABEL[u]))
        unit[role] = u
    return index, unit, warnings


def same_name(header: list[str], j: int, role: str, name: str) -> None:
    """Refuse a role column whose name another column has too: which one is meant?

    Raises
    ------
    InputError
        Naming both columns and the ``--column ROLE=NUMBER`` that picks one.
    """
    key = header[j].strip().lower()
    twins = [k for k, h in enumerate(header) if h.strip().lower() == key]
    if len(twins) > 1:
        raise InputError(f"{len(twins)} columns are named {header[j].strip()!r} (columns "
                         f"{', '.join(str(k + 1) for k in twins)}): say which holds the {role} "
                         f"with `columns` {role}=NUMBER (e.g. `columns` {role}={twins[0] + 1})",
                         path=name, column=j + 1)


def _convert(role: str, values: np.ndarray, u: str) -> np.ndarray:
    """To s, degrees (file frame), deg/s, N·m."""
    si = values * TO_SI[u]
    if ROLE_KIND[role] in ("angle", "velocity"):
        return si / DEG
    return si


def build_from_columns(raw: RawInput, header: list[str], get, *, n: int, columns, units,
                       angle_frame, fs_hz, dialect: str, line_no=None, provenance=None,
                       extra_cols=None, warnings=None, default_frame=None,
                       metadata=None, gravity_corrected=None):
    """Shared back end of the text and Parquet paths.

    ``get(j)`` returns column ``j`` as floats (raising for bad cells).
    ``default_frame`` is the frame without ``angle_frame`` (default: the model
    frame); a table isocorrect wrote is always in the model frame.
    """
    name = raw.name
    index, unit, warn = assign_roles(header, columns, units, name)
    warnings = [*(warnings or []), *warn]
    if "torque" not in index:
        raise InputError(f"no torque column found (columns: {', '.join(header)}); name it "
                         f"with `columns` torque=NAME", path=name, param="columns")
    if "angle" not in index:
        raise InputError(f"no angle column found (columns: {', '.join(header)}); name it "
                         f"with `columns` angle=NAME", path=name, param="columns")
    vals = {role: _convert(role, get(j), unit[role]) for role, j in index.items()}
    if "time" in vals:
        t = vals["time"]
        check_time(t, name, line_no, index["time"] + 1)
    elif fs_hz:
        t = np.arange(n) / float(fs_hz)
        warnings.append(warning("read.time_from_rate",
                                f"no time column: time built from the sampling rate {fs_hz:g} Hz",
                                value=float(fs_hz)))
    elif angle_is_held(vals["angle"], vals.get("velocity")):
        t = np.arange(n, dtype=float)  # sample indices: nothing in seconds is taken from them
        warnings.append(SAMPLE_INDEX_WARNING)
        metadata = {**(metadata or {}), SAMPLE_INDEX_TIME: True}
    else:
        raise InputError(f"no time column found (columns: {', '.join(header)}) and the arm "
                         f"moves: velocity and acceleration need the time; name it with "
                         f"`columns` time=NAME or give the sampling rate with `fs_hz`", path=name,
                         param="fs_hz")
    if unit["angle"] == "deg" and radians_suspect(vals["angle"]):
        lo, hi = float(np.min(vals["angle"])), float(np.max(vals["angle"]))
        warnings.append(warning("read.angle_radians_suspected",
                                f"the angle column {header[index['angle']]!r} is read as "
                                f"degrees but spans only {lo:.3g}..{hi:.3g}: is it in radians? "
                                f"(`units` angle=rad)", value=header[index["angle"]]))
    # a table isocorrect wrote states its frame: the model frame
    file_frame = "model" if (provenance or {}).get("tool") == "isocorrect" else None
    frame = get_frame(angle_frame, default=file_frame or default_frame or "model")
    extra = dict(extra_cols or {})
    md = dict(metadata or {})
    if fs_hz and "time" in vals:
        md["fs_hz_given"] = float(fs_hz)
    return assemble(
        raw=raw, dialect=dialect, time_s=vals["time"] if "time" in vals else t,
        angle_file_deg=vals["angle"], torque_file_nm=vals["torque"], frame=frame,
        velocity_file_deg_s=vals.get("velocity"),
        reference_torque_file_nm=vals.get("reference_torque"),
        limb_angle_file_deg=vals.get("limb_angle"),
        columns={r: header[j] for r, j in index.items()},
        units={r: UNIT_LABEL[u] for r, u in unit.items()},
        extra=extra, metadata=md, warnings=warnings, provenance=provenance,
        gravity_corrected=gravity_corrected, file_frame=file_frame,
    )


def read_plain_text(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                    fs_hz=None, include_personal=False, encoding="utf-8", default_frame=None):
    """Read a delimited text table (see the module docstring).

    Large clean tables (one delimiter, every cell a finite number or a plain
    text cell) are parsed with pyarrow (:func:`_read_plain_fast`); anything
    else, and any table that path cannot take exactly, is read by the exact
    line-by-line path, which also gives every error its line and column.
    """
    if len(text) >= FAST_MIN_CHARS:
        s = _read_plain_fast(raw, text, columns=columns, units=units, angle_frame=angle_frame,
                             fs_hz=fs_hz, encoding=encoding, default_frame=default_frame)
        if s is not None:
            return s
    return _read_plain_exact(raw, text, columns=columns, units=units, angle_frame=angle_frame,
                             fs_hz=fs_hz, encoding=encoding, default_frame=default_frame)


#: Texts shorter than this go straight to the exact path (pyarrow gains nothing there).
FAST_MIN_CHARS = 1 << 16

#: Body lines the header search and the delimiter / decimal-comma sniffing look at
#: (:func:`~isocorrect.io.readers._common.split_table`: up to 200 header candidates,
#: then 50 data rows), with a margin.
_PREFIX_BODY_LINES = 300

#: Characters :meth:`str.splitlines` breaks lines at and pyarrow does not (and NUL,
#: which :mod:`csv` and pyarrow may not treat alike).
_ODD_BREAKS = re.compile("[\v\f\x1c\x1d\x1e\x85\u2028\u2029\x00]")
#: A line that starts with ``#`` (after blanks): a comment, never a data row.
_COMMENT_LINE = re.compile(r"\n[^\S\n]*#")
_ODD_BREAK_BYTES = (b"\x0b", b"\x0c", b"\x1c", b"\x1d", b"\x1e", b"\x00")


def _prefix_table(text: str, name: str):
    """:func:`split_table` on the first lines of ``text``: the same header, delimiter and
    decimal comma as on the whole text, plus where the first data row starts.

    Returns (table, offset of the first data row in ``text``) or None when the prefix
    is too short to decide as the whole text would, or line breaks are unusual.
    """
    n_lines = 4 * _PREFIX_BODY_LINES
    while True:
        end = -1
        for _ in range(n_lines):
            end = text.find("\n", end + 1)
            if end < 0:
                break
        if end < 0:
            return None  # a short text: the exact path is fast enough
        prefix = text[:end + 1]
        if _ODD_BREAKS.search(prefix) or re.search("\r(?!\n)", prefix):
            return None
        table = split_table(prefix, name)
        n_body = len(table.preamble) + 1 + len(table.rows)
        if n_body >= _PREFIX_BODY_LINES:
            break
        if n_lines > 64 * _PREFIX_BODY_LINES:
            return None  # mostly comments or blank lines
        n_lines *= 4
    first = int(table.line_no[0])  # 1-based; lines are "\n"-separated here
    off = 0
    for _ in range(first - 1):
        off = text.index("\n", off) + 1
    return table, off


def _non_empty_lines(data: bytes) -> int:
    """Lines of ``data`` (``\n`` or ``\r\n`` ended) that are not empty."""
    a = np.frombuffer(data, dtype=np.uint8)
    nl = np.flatnonzero(a == 10)
    starts = np.concatenate(([0], nl + 1))
    ends = np.concatenate((nl, [a.size]))
    length = ends - starts
    cr = (length == 1) & (a[np.minimum(starts, a.size - 1)] == 13)
    return int(np.count_nonzero((length > 0) & ~cr))


def _read_plain_fast(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                     fs_hz=None, encoding="utf-8", default_frame=None):
    """The same Session as the exact path, for clean tables, parsed with pyarrow.

    Returns None whenever the table is not one this path reads exactly as the
    exact path does: whitespace-delimited, comment lines (``#`` first, even
    with as many delimiters as a row) or blank-with-spaces lines among the
    data, rows of the wrong length, a cell that is not a number in a role
    column, NaN/inf anywhere, text cells with spaces or quotes, quoted
    line breaks, time not increasing... The caller then reads the file with
    the exact path, which raises the precise error where there is one.
    """
    try:
        return _fast(raw, text, columns=columns, units=units, angle_frame=angle_frame,
                     fs_hz=fs_hz, encoding=encoding, default_frame=default_frame)
    except Exception:  # any surprise: the exact path decides (and names the error)
        return None


def _arrow_values(arrow, table, role_cols: set, name):
    """The columns of the table pyarrow read: (role and other numeric columns by index,
    columns without a role by header), or None when the exact path must decide."""
    import pyarrow as pa

    header = table.header
    vals: dict[int, np.ndarray] = {}
    extra = {}
    for j, h in enumerate(header):
        col = arrow.column(j)
        if pa.types.is_floating(col.type):
            v = col.to_numpy()
            if not np.isfinite(v).all():
                return None
            vals[j] = v
            if j not in role_cols:
                extra[h] = v
            continue
        # a text column without a role: the exact path's own rule (cell by cell) on
        # each distinct cell, then spread over the rows
        col = col.combine_chunks()
        cells = col.dictionary.to_pylist()
        if any(c[:1] == " " or '"' in c for c in cells):
            return None  # cells csv would have cut differently
        codes = col.indices.to_numpy(zero_copy_only=False)
        one = Table([h], [[c] for c in cells], table.line_no[:0], table.header_line,
                    table.delimiter, table.decimal_comma)
        v = column_values(one, 0, name, required=False)
        extra[h] = (v if v is not None else np.array(cells, dtype=object))[codes]
    return vals, extra


def _fast_path_fits(text: str, off: int, data: bytes) -> bool:
    """False when the data rows hold what only the exact path handles: odd line breaks,
    or a comment line among the rows (which the exact path sets aside)."""
    if data.isascii():
        if any(b in data for b in _ODD_BREAK_BYTES):
            return False
    elif _ODD_BREAKS.search(text, off):
        return False
    return not (b"#" in data and _COMMENT_LINE.search(text, off))


def _fast(raw, text, *, columns, units, angle_frame, fs_hz, encoding, default_frame=None):
    import pyarrow as pa
    import pyarrow.csv as pcsv

    name = raw.name
    got = _prefix_table(text, name)
    if got is None:
        return None
    table, off = got
    if table.delimiter == "whitespace" or len(table.header) < 2:
        return None
    data = text[off:].encode("utf-8")
    if not _fast_path_fits(text, off, data):
        return None
    header = table.header
    ncol = len(header)
    index, _, _ = assign_roles(header, columns, units, name)
    role_cols = set(index.values())
    names = [f"c{j}" for j in range(ncol)]

    def read(types):
        return pcsv.read_csv(
            pa.py_buffer(data),
            read_options=pcsv.ReadOptions(column_names=names, block_size=1 << 24),
            parse_options=pcsv.ParseOptions(delimiter=table.delimiter, quote_char='"',
                                            double_quote=True, escape_char=False,
                                            newlines_in_values=False, ignore_empty_lines=True),
            convert_options=pcsv.ConvertOptions(
                column_types=types, null_values=[], strings_can_be_null=False,
                quoted_strings_can_be_null=False,
                decimal_point="," if table.decimal_comma else "."))

    # columns without a role that hold text in the first rows are read as text
    # (a hint only: a wrong guess costs a second read or the exact rule on that column)
    text_cols = {j for j in range(ncol) if j not in role_cols
                 and not all(is_number(r[j]) for r in table.rows)}
    text_type = pa.dictionary(pa.int32(), pa.string())
    try:
        arrow = read({c: text_type if j in text_cols else pa.float64()
                      for j, c in enumerate(names)})
    except pa.ArrowInvalid:
        # text further down in a column without a role? (a cell that is not a number
        # in a role column fails again here, and the exact path names it)
        arrow = read({c: (pa.float64() if j in role_cols else text_type)
                      for j, c in enumerate(names)})
    arrow = arrow.unify_dictionaries()
    n = arrow.num_rows
    if arrow.num_columns != ncol or n < len(table.rows):
        return None
    lines = data.count(b"\n") + (not data.endswith(b"\n"))
    if lines != n and _non_empty_lines(data) != n:
        return None  # a quoted line break (or lone CR line ends): rows are not lines
    got = _arrow_values(arrow, table, role_cols, name)
    if got is None:
        return None
    vals, extra = got
    prov = _provenance(table.comments) or _sidecar(raw)
    dialect, gc = _dialect(prov)
    md = _table_metadata(table, encoding)
    try:
        return build_from_columns(raw, header, vals.__getitem__, n=n, columns=columns,
                                  units=units, angle_frame=angle_frame, fs_hz=fs_hz,
                                  dialect=dialect, line_no=None, provenance=prov,
                                  extra_cols=extra, metadata=md, gravity_corrected=gc,
                                  default_frame=default_frame)
    except InputError:
        return None  # e.g. time not increasing: the exact path names the line


def _table_metadata(table, encoding: str) -> dict:
    """What a table says about itself: its dialect, and the session identity its comment
    lines name (``# test_date: 2025-08-21``...; :func:`isocorrect.io.identity.identity_from_comments`)."""
    md = {"delimiter": table.delimiter, "decimal_comma": table.decimal_comma,
          "encoding": encoding}
    named = identity_from_comments(table.comments)
    if named:
        md[SESSION] = identity(**named)
    return md


def _provenance(comments: list[str]) -> dict:
    """isocorrect's provenance record from the comment lines (the last readable one)."""
    prov = {}
    for c in comments:
        s = c.strip()
        if s.startswith(PROVENANCE_PREFIX.strip()):
            prov = parse_provenance(s[len(PROVENANCE_PREFIX.strip()):].strip()) or prov
    return prov


def _sidecar(raw: RawInput) -> dict:
    """isocorrect's provenance record from the file's sidecar ({} if none, or unreadable)."""
    if raw.path is None:
        return {}
    side = sidecar_path(raw.path)
    try:
        return parse_provenance(side.read_text(encoding="utf-8")) if side.is_file() else {}
    except (OSError, ValueError):
        return {}


def _dialect(prov: dict) -> tuple[str, bool | None]:
    """(dialect, gravity_corrected) from a provenance record."""
    if prov.get("tool") == "isocorrect":
        if prov.get("command") == "simulate":
            return "simulated", True
        return "isocorrect", None
    return "plain", None


def _read_plain_exact(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                      fs_hz=None, encoding="utf-8", default_frame=None):
    """The line-by-line reader: every cell checked, errors with line and column."""
    name = raw.name
    table = split_table(text, name)
    prov = _provenance(table.comments) or _sidecar(raw)
    check_row_lengths(table, name)

    def get(j):
        return column_values(table, j, name, required=True)

    index_preview, _, _ = assign_roles(table.header, columns, units, name)
    role_cols = set(index_preview.values())
    extra = {}
    for j, h in enumerate(table.header):
        if j in role_cols:
            continue
        v = column_values(table, j, name, required=False)
        extra[h] = v if v is not None else np.array([r[j] for r in table.rows], dtype=object)
    dialect, gc = _dialect(prov)
    md = _table_metadata(table, encoding)
    return build_from_columns(raw, table.header, get, n=len(table.rows), columns=columns,
                              units=units, angle_frame=angle_frame, fs_hz=fs_hz,
                              dialect=dialect, line_no=table.line_no, provenance=prov,
                              extra_cols=extra, metadata=md, gravity_corrected=gc,
                              default_frame=default_frame)


def read_parquet(raw: RawInput, *, columns=None, units=None, angle_frame=None, fs_hz=None,
                 include_personal=False, default_frame=None):
    """Read a Parquet table (pyarrow); provenance from the schema metadata key ``isocorrect``."""
    import io

    import pyarrow.parquet as pq

    name = raw.name
    try:
        table = pq.read_table(io.BytesIO(raw.data))
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise InputError(f"cannot read Parquet: {exc}", path=name) from None
    meta = table.schema.metadata or {}
    prov = parse_provenance(meta[b"isocorrect"]) if b"isocorrect" in meta else {}
    df = table.to_pandas()
    header = [str(c) for c in df.columns]
    if len(df) == 0:
        raise InputError("the Parquet table has no rows", path=name)

    def get(j):
        import pandas as pd

        col = df.iloc[:, j]
        v = pd.to_numeric(col, errors="coerce").to_numpy(dtype=float)
        bad = np.isnan(v) & col.notna().to_numpy()
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"not a number in column {header[j]!r} (row {i + 1}: "
                             f"{cell_shape(col.iloc[i])})", path=name, column=j + 1)
        check_finite(v, header[j], name, column=j + 1)
        return v

    index_preview, _, _ = assign_roles(header, columns, units, name)
    role_cols = set(index_preview.values())
    extra = {h: df.iloc[:, j].to_numpy() for j, h in enumerate(header) if j not in role_cols}
    dialect = "plain"
    gc = None
    if prov.get("tool") == "isocorrect":
        dialect = "simulated" if prov.get("command") == "simulate" else "isocorrect"
        gc = True if prov.get("command") == "simulate" else None
    return build_from_columns(raw, header, get, n=len(df), columns=columns, units=units,
                              angle_frame=angle_frame, fs_hz=fs_hz, dialect=dialect,
                              provenance=prov, extra_cols=extra,
                              metadata={"format": "parquet"}, gravity_corrected=gc,
                              default_frame=default_frame)
