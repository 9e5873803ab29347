"""``isocorrect summarize``: a folder of corrected outputs as one study table.

Reads the per-repetition tables ``apply`` writes (``<name>_corrected_reps.csv``)
with their provenance (a sidecar ``.provenance.json`` first, else the CSV's
``# isocorrect-provenance:`` line) and writes two tidy tables: one row per file ×
movement (:data:`OUTCOME_SCHEMA`) and one row per subject × speed × ratio
(:data:`RATIO_SCHEMA`). The schema is documented in docs/summarize.md.
"""

from __future__ import annotations

import math

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from isocorrect import __version__
from isocorrect.batch import discover
from isocorrect.errors import InputError, IsocorrectError
from isocorrect.io.frames import joint_angle_deg
from isocorrect.io.privacy import personal_prefix
from isocorrect.io.atomic import all_or_none
from isocorrect.io.identity import IDENTITY_KEYS, SESSION, identity, session_identity
from isocorrect.io.readers import read_session
from isocorrect.io.write import PROVENANCE_PREFIX, atomic_write, file_sha256
from isocorrect.study.peaks import (KNEE_MUSCLES, FilePeaks, facts_from_name, file_peaks,
                                       session_facts, speed_label, subject_tag)
from isocorrect.messages import note
from isocorrect.study.ratios import UNDATED_NOTE, Thresholds, subject_ratios

#: Written when a text value is unknown (never an empty cell: not one of pandas' or R's NA words).
MISSING = "unknown"
#: Written when a text value does not apply (the involved side of an H:Q; no note).
NOT_APPLICABLE = "none"
#: Text columns where an absent value means "does not apply" rather than "unknown".
_NOT_APPLICABLE_COLUMNS = ("involved", "note", "session_key")
#: What ``apply`` names a per-repetition table.
REPS_SUFFIX = "_corrected_reps.csv"

#: Column → arrow type of the per-movement table.
OUTCOME_SCHEMA = {
    "subject": "string", "source": "string", "input_sha256": "string", "output": "string",
    "side": "string", "joint": "string", "test_date": "string", "test_time": "string",
    "protocol": "string", "set": "string", "session_key": "string",
    "rep": "int64", "movement": "int64",
    "speed_dps": "double", "direction": "string", "muscle": "string",
    "contraction": "string", "kind": "string", "after_set": "bool",
    "peak_torque_raw_nm": "double", "peak_torque_nm": "double",
    "peak_torque_lo_nm": "double", "peak_torque_hi_nm": "double",
    "angle_of_peak_raw_deg": "double", "angle_of_peak_deg": "double",
    "angle_of_peak_joint_deg": "double", "peak_torque_cv_pct": "double",
    "work_cv_pct": "double",
    "work_raw_j": "double", "work_j": "double", "work_lo_j": "double", "work_hi_j": "double",
    "power_raw_w": "double", "power_w": "double", "power_lo_w": "double",
    "power_hi_w": "double", "level": "double", "calibration_id": "string",
    "gravity_model": "string", "tool_version": "string",
}

#: Column → arrow type of the ratio table.
RATIO_SCHEMA = {
    "subject": "string", "measure": "string", "side": "string", "involved": "string",
    "speed_dps": "double", "test_date": "string", "test_time": "string",
    "session_key": "string", "muscle": "string", "contraction": "string",
    "numerator": "string", "denominator": "string",
    "raw": "double", "raw_lo": "double", "raw_hi": "double",
    "corrected": "double", "corrected_lo": "double", "corrected_hi": "double",
    "threshold": "double", "call_raw": "string", "call_corrected": "string",
    "call_changed": "bool", "bounds_straddle": "bool", "variation_sd": "double",
    "call_vs_variation": "string", "note": "string",
    "tool_version": "string",
}

#: Repetition-table column → study column (the same values, renamed).
_FROM_REPS = {"rep": "rep", "movement": "movement", "kind": "kind",
              "peak_torque_raw_nm": "peak_torque_raw_nm", "peak_torque_nm": "peak_torque_nm",
              "peak_torque_lo_nm": "peak_torque_lo_nm", "peak_torque_hi_nm": "peak_torque_hi_nm",
              "angle_of_peak_raw_file_deg": "angle_of_peak_raw_deg",
              "angle_of_peak_limb_file_deg": "angle_of_peak_deg",
              "angle_of_peak_joint_deg": "angle_of_peak_joint_deg",
              "peak_torque_cv_pct": "peak_torque_cv_pct", "work_cv_pct": "work_cv_pct",
              "work_raw_j": "work_raw_j", "work_j": "work_j", "work_lo_j": "work_lo_j",
              "work_hi_j": "work_hi_j", "power_raw_w": "power_raw_w", "power_w": "power_w",
              "power_lo_w": "power_lo_w", "power_hi_w": "power_hi_w"}


@dataclass
class CorrectedOutput:
    """One per-repetition table read back with its provenance and facts."""

    path: Path
    reps: Any
    provenance: dict[str, Any]
    source: str
    sha256: str
    side: str | None
    joint: str | None
    subject: str
    session: dict


def sidecar_paths(path: Path) -> list[Path]:
    """Where a table's provenance sidecar may be: ``NAME.provenance.json`` with or
    without the table's extension in NAME."""
    path = Path(path)
    return [path.with_name(path.name + ".provenance.json"),
            path.with_name(path.stem + ".provenance.json")]


def output_provenance(path: Path) -> dict[str, Any]:
    """The provenance of a corrected output: its sidecar first, else its CSV comment line.

    Raises
    ------
    InputError
        A sidecar that is not JSON, or no provenance at all.
    """
    for side in sidecar_paths(path):
        if side.is_file():
            try:
                return _record(side.read_text(encoding="utf-8"), side)
            except UnicodeDecodeError as exc:
                raise InputError(f"provenance sidecar is not JSON: {exc}", path=side) from None
    with open(path, encoding="utf-8", errors="replace") as fh:
        for n, line in enumerate(fh, 1):
            if not line.startswith("#"):
                break
            if line.startswith(PROVENANCE_PREFIX):
                return _record(line[len(PROVENANCE_PREFIX):], path, n)
    raise InputError("no isocorrect provenance (neither a sidecar nor a comment line): "
                     "not a table 'apply' wrote", path=path)


def _record(text: str, path: Path, line: int | None = None) -> dict[str, Any]:
    """A provenance record: a JSON object, else one error line naming where it is."""
    try:
        rec = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"provenance is not JSON: {exc}", path=path, line=line) from None
    if not isinstance(rec, dict):
        raise InputError(f"provenance is a JSON {type(rec).__name__}, not an object: not a "
                         "record 'apply' wrote", path=path, line=line)
    return rec


def read_reps_table(path: Path):
    """A per-repetition CSV without its comment lines, as a DataFrame.

    Raises
    ------
    InputError
        Not a table, or without the columns the study needs.
    """
    import pandas as pd

    skip = 0
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            skip += 1
    try:
        df = pd.read_csv(path, skiprows=skip)
    except (ValueError, pd.errors.ParserError) as exc:
        raise InputError(f"not a readable table: {exc}", path=path) from None
    missing = [c for c in ("rep", "torque_direction", "phase", "speed_dps", "peak_torque_nm")
               if c not in df.columns]
    if missing:
        raise InputError(f"not a per-repetition table: no column {missing[0]!r}", path=path)
    return df


def index_inputs(folder: Path | None) -> dict[str, Path]:
    """SHA-256 → path of every readable file under ``folder`` (empty without one)."""
    if folder is None:
        return {}
    return {file_sha256(p): p for p in discover(Path(folder))}


def _facts(prov: Mapping[str, Any], source: str, original: Path | None,
           sides: Mapping[str, str]) -> dict[str, Any]:
    """Side, joint and session identity: the original input's reader, else the provenance
    (its ``session``, as the reader gave it) and the name; ``sides`` (public name → side)
    overrides."""
    recorded = dict(prov.get(SESSION) or {})
    metadata = {**(prov.get("metadata") or {}), SESSION: recorded}
    facts = session_facts(metadata, str(prov.get("dialect", "")), source)
    if original is not None:
        try:
            ses = read_session(original)
        except IsocorrectError:  # e.g. read with options the study does not know: name only
            ses = None
        if ses is not None:
            facts = session_facts(ses.metadata, ses.dialect, source)
            # the reader's identity, with the key the output was made with
            recorded = session_identity(ses.metadata, recorded.get("key"))
    if source in sides or Path(source).stem in sides:
        facts["side"] = (sides.get(source) or sides[Path(source).stem]).lower()
    facts[SESSION] = identity(**{k: v for k, v in recorded.items() if k in IDENTITY_KEYS})
    facts[SESSION]["side"] = facts["side"]
    return facts


def read_output(path: Path, root: Path, inputs: Mapping[str, Path], sides: Mapping[str, str],
                salt: str) -> CorrectedOutput:
    """One corrected output, with side, joint and subject tag.

    The subject is keyed on the original input's personal prefix where the
    input is found (``inputs``), else on the output's folder under ``root``
    (``apply`` mirrors the input tree, one folder per subject).
    """
    prov = output_provenance(path)
    reps = read_reps_table(path)
    named = prov.get("inputs") or {}
    source, sha = next(iter(named.items())) if named else (path.name, "")
    original = inputs.get(sha)
    facts = _facts(prov, source, original, sides)
    key = (personal_prefix(original.name) if original is not None else "") or \
        str(path.parent.resolve().relative_to(root.resolve()))
    return CorrectedOutput(path=path, reps=reps, provenance=prov, source=source, sha256=sha,
                           side=facts["side"], joint=facts["joint"],
                           subject=subject_tag(key, salt), session=facts[SESSION])


def once_per_input(outputs: list[CorrectedOutput]) -> tuple[list[CorrectedOutput], list]:
    """The outputs with each input (its SHA-256) once: the first in path order is kept.

    Returns
    -------
    (outputs, notes)
        The outputs kept, and one note (``outcomes.duplicate_input``) per output left out.
    """
    kept: dict[str, CorrectedOutput] = {}
    out, notes = [], []
    for o in outputs:
        first = kept.get(o.sha256) if o.sha256 else None
        if first is None:
            if o.sha256:
                kept[o.sha256] = o
            out.append(o)
            continue
        notes.append(note("outcomes.duplicate_input",
                          f"{o.source} is the same input as {first.source} (same SHA-256): "
                          "counted once", value=o.sha256))
    return out, notes


def outcome_rows(out: CorrectedOutput, root: Path, peaks: FilePeaks) -> list[dict[str, Any]]:
    """The study rows of one output: one per movement."""
    prov = out.provenance
    rel = str(out.path.resolve().relative_to(root.resolve()))
    ses = out.session
    when = {"test_date": ses.get("test_date"), "test_time": ses.get("test_time"),
            "protocol": ses.get("protocol"), "session_key": ses.get("key"),
            "set": None if ses.get("set") is None else str(ses["set"])}
    rows = []
    for _, r in out.reps.iterrows():
        d = str(r["torque_direction"])
        row = {"subject": out.subject, "source": out.source, "input_sha256": out.sha256 or MISSING,
               "output": rel, "side": out.side or MISSING, "joint": out.joint or MISSING, **when,
               "speed_dps": speed_label(r["speed_dps"]), "direction": d,
               "muscle": KNEE_MUSCLES.get(d, d) if out.joint == "knee" else d,
               "contraction": str(r["phase"]), "level": peaks.level,
               "calibration_id": peaks.calibration_id,
               "gravity_model": str(prov.get("gravity_model") or MISSING),
               "tool_version": str(prov.get("version") or MISSING)}
        for src, dst in _FROM_REPS.items():
            row[dst] = r[src] if src in r else float("nan")
        row["after_set"] = str(r.get("after_set", "")).lower() in ("true", "1", "1.0")
        if not _finite(row["angle_of_peak_joint_deg"]) and "angle_of_peak_limb_deg" in r:
            # an output made before the column, or in the model frame: the joint's angle
            # from the model-frame angle and the joint the session states
            row["angle_of_peak_joint_deg"] = float(joint_angle_deg(out.joint,
                                                                   r["angle_of_peak_limb_deg"]))
        rows.append(row)
    return rows


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def table_frame(rows: list[dict[str, Any]], schema: Mapping[str, str]):
    """A DataFrame with exactly the schema's columns and dtypes."""
    import pandas as pd

    df = pd.DataFrame(rows, columns=list(schema))
    for col, typ in schema.items():
        if typ == "string":
            fill = NOT_APPLICABLE if col in _NOT_APPLICABLE_COLUMNS else MISSING
            df[col] = df[col].astype(object).where(df[col].notna(), fill).astype(str)
        elif typ == "int64":
            df[col] = df[col].astype("int64")
        elif typ == "double":
            df[col] = df[col].astype("float64")
        else:
            df[col] = df[col].astype(bool)
    return df


def write_study_table(df, path: Path, schema: Mapping[str, str], prov: dict[str, Any]) -> Path:
    """Write a study table as Parquet (provenance in the schema metadata) or CSV
    (plain, provenance in a ``.provenance.json`` sidecar), atomically."""
    import pyarrow as pa

    path = Path(path)
    text = json.dumps(prov, sort_keys=True, default=str)
    if path.suffix.lower() in (".parquet", ".pq"):
        import pyarrow.parquet as pq

        arrow = pa.schema([(c, getattr(pa, {"double": "float64", "bool": "bool_"}.get(t, t))()) for c, t in
                           schema.items()], metadata={b"isocorrect": text.encode()})
        table = pa.Table.from_pandas(df, schema=arrow, preserve_index=False)
        return atomic_write(path, lambda tmp: pq.write_table(table, tmp))
    with all_or_none() as written:
        written.append(atomic_write(path, lambda tmp: df.to_csv(tmp, index=False)))
        atomic_write(sidecar_paths(path)[0],
                     lambda tmp: tmp.write_text(text + "\n", encoding="utf-8"))
    return path


def ratios_path(out: Path) -> Path:
    """The ratio table beside the outcome table: ``<stem>_ratios<ext>``."""
    out = Path(out)
    return out.with_name(out.stem + "_ratios" + out.suffix)


def summarize_folder(folder: Path, out: Path, *, inputs: Path | None = None,
                     sides: Mapping[str, str] | None = None, salt: str = "",
                     thresholds: Thresholds = Thresholds(),
                     involved: str | None = None, notes: list | None = None) -> list[Path]:
    """Write the study table of ``folder`` to ``out`` and its ratios beside it.

    Parameters
    ----------
    folder : Path
        Corrected outputs (``*_corrected_reps.csv``, in sub-folders too).
    out : Path
        ``.parquet`` or ``.csv``.
    inputs : Path, optional
        The original inputs, matched by the SHA-256 each output records: side,
        joint and the subject come from them.
    sides : dict, optional
        Input public name (or its stem) → ``left``/``right``.
    salt : str
        Mixed into the subject tags (:func:`~isocorrect.study.peaks.subject_tag`).
    thresholds : Thresholds
    involved : str, optional
        See :func:`isocorrect.study.ratios.symmetry`.
    notes : list, optional
        Gets the notes of the run (also in the tables' provenance, ``notes``): each
        output left out as the same input as another (``outcomes.duplicate_input``),
        whether undated files were paired (``outcomes.undated_pairing``), and how many
        outputs give no side (``outcomes.side_unknown``).

    Returns
    -------
    list of Path
        The outcome table and the ratio table.

    Raises
    ------
    InputError
        No corrected output in ``folder``, or one that cannot be read (nothing is
        written then).
    """
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*" + REPS_SUFFIX) if p.is_file())
    if not files:
        raise InputError(f"no corrected outputs (*{REPS_SUFFIX}) in this folder", path=folder)
    index = index_inputs(inputs)
    outputs, said = once_per_input([read_output(p, folder, index, sides or {}, salt)
                                    for p in files])
    rows, by_subject = [], {}
    for o in outputs:
        fp = file_peaks(o.reps, o.provenance, source=o.source, side=o.side, joint=o.joint,
                        subject=o.subject, session=o.session)
        rows.extend(outcome_rows(o, folder, fp))
        by_subject.setdefault(o.subject, []).append(fp)
    ratio_rows = []
    for group in by_subject.values():
        for r in subject_ratios(group, thresholds, involved):
            if r["measure"] in ("lsi", "deficit"):  # two sessions: no one time of day
                r = r | {"test_time": NOT_APPLICABLE}
            ratio_rows.append(r | {"tool_version": __version__})
    if any(r.get("note") and UNDATED_NOTE in r["note"] for r in ratio_rows):
        said.append(UNDATED_NOTE)
    sideless = [o.source for o in outputs if not o.side]
    if sideless:
        said.append(note("outcomes.side_unknown",
                         f"{len(sideless)} output(s) give no side (first: {sideless[0]}): they "
                         "enter no side-to-side ratio; give their side with `sides` (or the "
                         "original inputs with `inputs`)", value=len(sideless)))
    if notes is not None:
        notes.extend(said)
    prov = {"tool": "isocorrect", "version": __version__, "command": "summarize",
            "inputs": {o.source: o.sha256 for o in outputs},
            "thresholds": vars(thresholds), "involved": involved, "salted": bool(salt),
            "notes": [str(n) for n in said]}
    with all_or_none() as written:  # both tables, with their sidecars, or none
        a = write_study_table(table_frame(rows, OUTCOME_SCHEMA), out, OUTCOME_SCHEMA,
                              prov | {"table": "outcomes per movement"})
        written += [a, *sidecar_paths(a)[:1]]
        b = write_study_table(table_frame(ratio_rows, RATIO_SCHEMA), ratios_path(out), RATIO_SCHEMA,
                              prov | {"table": "ratios per subject and speed"})
    return [a, b]


__all__ = ["OUTCOME_SCHEMA", "RATIO_SCHEMA", "MISSING", "NOT_APPLICABLE", "summarize_folder", "output_provenance",
           "read_reps_table", "read_output", "write_study_table", "ratios_path",
           "sidecar_paths", "facts_from_name", "once_per_input"]
