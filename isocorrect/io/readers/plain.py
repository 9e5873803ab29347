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
delimiter); UTF-8 with or without BOM, or cp1252; CRLF; ``#`` comment lines
(isocorrect's ``# isocorrect-provenance: {json}`` line becomes
``Session.provenance``). Lines before the header (a preamble) are skipped and
never kept: they often hold the subject's name.

Sign convention: the file's torque and velocity are taken in the sense of its
angle column (positive torque pushes the angle up); the angle frame maps all
three to the model frame (:mod:`isocorrect.io.frames`). Files written by
isocorrect are in the model frame already (the default frame, ``model``).

A missing velocity is differentiated from the angle (with a warning). A
missing time column needs the sampling rate (``fs_hz``, CLI ``--fs``).
"""

from __future__ import annotations

import json

import numpy as np

from isocorrect.errors import InputError
from isocorrect.io.frames import get_frame
from isocorrect.io.readers._common import (
    DEFAULT_UNITS, ROLE_KIND, UNIT_KIND, UNIT_LABEL, RawInput, assemble, check_finite,
    check_roles, check_row_lengths, check_time, column_values, find_column, guess_role,
    parse_unit_override, radians_suspect, split_table, unit_from_name,
)
from isocorrect.io.write import PROVENANCE_PREFIX
from isocorrect.units import DEG, TO_SI


def assign_roles(header: list[str], columns: dict | None, units: dict | None,
                 name: str) -> tuple[dict[str, int], dict[str, str], list[str]]:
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
    warnings: list[str] = []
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
        base, u, text = unit_from_name(header[j])
        if role in over_units:
            unit[role] = over_units[role]
            continue
        if u is None and text is not None:
            raise InputError(f"unknown unit {text!r} in column {header[j]!r}; give it with "
                             f"--unit {role}=UNIT", path=name, column=j + 1)
        if u is not None and UNIT_KIND.get(u) != ROLE_KIND[role]:
            raise InputError(f"column {header[j]!r} is used as {role} but its unit {text!r} is "
                             f"a {UNIT_KIND.get(u, 'different')} unit", path=name, column=j + 1)
        if u is None:
            tokens = set(base.lower().replace("_", " ").split())
            if role == "time" and tokens & {"msec", "ms", "millisec"}:
                u = "ms"
            else:
                u = DEFAULT_UNITS[role]
                warnings.append(f"no unit in the header of {header[j]!r}: {role} taken as "
                                f"{UNIT_LABEL[u]} (override with --unit {role}=UNIT)")
        unit[role] = u
    return index, unit, warnings


def _convert(role: str, values: np.ndarray, u: str) -> np.ndarray:
    """To s, degrees (file frame), deg/s, N·m."""
    si = values * TO_SI[u]
    if ROLE_KIND[role] in ("angle", "velocity"):
        return si / DEG
    return si


def build_from_columns(raw: RawInput, header: list[str], get, *, n: int, columns, units,
                       angle_frame, fs_hz, dialect: str, line_no=None, provenance=None,
                       extra_cols=None, warnings=None, default_frame="model",
                       metadata=None, gravity_corrected=None):
    """Shared back end of the text and Parquet paths.

    ``get(j)`` returns column ``j`` as floats (raising for bad cells).
    """
    name = raw.name
    index, unit, warn = assign_roles(header, columns, units, name)
    warnings = list(warnings or []) + warn
    if "torque" not in index:
        raise InputError(f"no torque column found (columns: {', '.join(header)}); name it "
                         f"with --column torque=NAME", path=name)
    if "angle" not in index:
        raise InputError(f"no angle column found (columns: {', '.join(header)}); name it "
                         f"with --column angle=NAME", path=name)
    vals = {role: _convert(role, get(j), unit[role]) for role, j in index.items()}
    if "time" in vals:
        t = vals["time"]
        check_time(t, name, line_no, index["time"] + 1)
    elif fs_hz:
        t = np.arange(n) / float(fs_hz)
        warnings.append(f"no time column: time built from the sampling rate {fs_hz:g} Hz")
    else:
        raise InputError(f"no time column found (columns: {', '.join(header)}); name it with "
                         f"--column time=NAME or give the sampling rate with --fs", path=name)
    if unit["angle"] == "deg" and radians_suspect(vals["angle"]):
        lo, hi = float(np.min(vals["angle"])), float(np.max(vals["angle"]))
        warnings.append(f"the angle column {header[index['angle']]!r} is read as degrees but "
                        f"spans only {lo:.3g}..{hi:.3g}: is it in radians? "
                        f"(--unit angle=rad)")
    frame = get_frame(angle_frame, default=default_frame)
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
        gravity_corrected=gravity_corrected,
    )


def read_plain_text(raw: RawInput, text: str, *, columns=None, units=None, angle_frame=None,
                    fs_hz=None, include_personal=False, encoding="utf-8"):
    """Read a delimited text table (see the module docstring)."""
    name = raw.name
    table = split_table(text, name)
    prov = {}
    for c in table.comments:
        s = c.strip()
        if s.startswith(PROVENANCE_PREFIX.strip()):
            try:
                prov = json.loads(s[len(PROVENANCE_PREFIX.strip()):].strip())
            except json.JSONDecodeError:
                pass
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
    dialect = "plain"
    gc = None
    if prov.get("tool") == "isocorrect":
        dialect = "simulated" if prov.get("command") == "simulate" else "isocorrect"
        gc = True if prov.get("command") == "simulate" else None
    md = {"delimiter": table.delimiter, "decimal_comma": table.decimal_comma,
          "encoding": encoding}
    return build_from_columns(raw, table.header, get, n=len(table.rows), columns=columns,
                              units=units, angle_frame=angle_frame, fs_hz=fs_hz,
                              dialect=dialect, line_no=table.line_no, provenance=prov,
                              extra_cols=extra, metadata=md, gravity_corrected=gc)


def read_parquet(raw: RawInput, *, columns=None, units=None, angle_frame=None, fs_hz=None,
                 include_personal=False):
    """Read a Parquet table (pyarrow); provenance from the schema metadata key ``isocorrect``."""
    import io

    import pyarrow.parquet as pq

    name = raw.name
    try:
        table = pq.read_table(io.BytesIO(raw.data))
    except Exception as exc:  # pyarrow raises several types for damaged files
        raise InputError(f"cannot read Parquet: {exc}", path=name) from None
    meta = table.schema.metadata or {}
    prov = {}
    if b"isocorrect" in meta:
        try:
            prov = json.loads(meta[b"isocorrect"])
        except json.JSONDecodeError:
            prov = {}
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
            raise InputError(f"not a number in column {header[j]!r}: {col.iloc[i]!r} "
                             f"(row {i + 1})", path=name, column=j + 1)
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
                              metadata={"format": "parquet"}, gravity_corrected=gc)
