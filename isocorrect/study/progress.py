"""Has this patient improved? Change across visits, with the set-up corrected and the smallest
real difference.

For each series (subject × side × joint × measure × muscle × contraction × speed) of
:func:`~isocorrect.study.visits.visit_values`, every later visit is compared with the
baseline (the first visit, or the one given), and, with three visits or more, each visit with
the one before. A change Δ = b − a (and 100·Δ/a %) carries two uncertainties, kept apart:

- the **measurement**: σ_m² = σ_a² + σ_b², each visit's standard uncertainty from its
  corrected bounds (sensor noise and that visit's calibration). Two visits corrected with one
  calibration share its error, which then cancels to first order:
  σ_m² = n_a² + n_b² + (c_b − c_a)², n the noise part, c = √(σ² − n²) the calibration part;
- the **patient's repeatability**: SEM, from the clinic (a test–retest SEM or SRD, in % of the
  baseline) or else from this patient's within-session variation, the pooled SD of the
  repetitions of the two visits, SEM² = Σ (n_i − 1) s_i² / Σ (n_i − 1). The smallest real
  difference is SRD = q·√2·SEM: q = 1.96 for the clinic's figures; for an SEM from a handful
  of repetitions, Student's t quantile with their Σ (n_i − 1) degrees of freedom (the SEM is
  itself uncertain: 1.96 would call a change where there is none too often).

The call: *improved* when Δ > D, *worse* when Δ < −D, else *no detectable change*, with
D = √(SRD² + (z σ_m)²): the change exceeds the SRD and its 95 % bounds, measurement and
repeatability combined, exclude zero. The raw values get the same call with their own
variation and sensor noise only; where the two calls differ, the correction changed it: the
difference of the raw and corrected % changes is what the set-up moved (``setup_pct``).
See docs/commands/progress.md.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Mapping

from scipy.stats import t as student_t

from isocorrect import __version__
from isocorrect.errors import InputError, UsageError
from isocorrect.messages import note, warning
from isocorrect.study.peaks import z_of
from isocorrect.study.table import table_frame, write_study_table
from isocorrect.study.visits import (MEASURES, Setup, VisitFile, VisitValue,
                                        files_from_folder, files_from_table, visit_values)

#: Option key → the measures a clinic's SEM or SRD applies to (``all``: every measure).
MEASURE_GROUPS = {"peak": ("peak_torque", "peak_per_kg"), "work": ("work",),
                  "hq": ("hq_conventional", "hq_functional"), "lsi": ("lsi",),
                  "all": tuple(MEASURES)}
#: The calls.
IMPROVED, WORSE, NO_CHANGE, NOT_JUDGED = ("improved", "worse", "no detectable change",
                                          "not judged")
#: Where the SRD comes from (``srd_source``).
WITHIN = ("SRD from this patient's within-session variation, not a test–retest study "
          "(q·√2·SEM, q Student's t for the repetitions' degrees of freedom)")

#: Column → arrow type of the progress table (docs/commands/progress.md).
PROGRESS_SCHEMA = {
    "subject": "string", "side": "string", "joint": "string", "measure": "string",
    "unit": "string", "muscle": "string", "contraction": "string", "speed_dps": "double",
    "comparison": "string", "from_visit": "string", "to_visit": "string",
    "from_raw": "double", "to_raw": "double", "from_value": "double", "to_value": "double",
    "change_raw": "double", "change_raw_pct": "double",
    "change": "double", "change_pct": "double", "change_lo": "double", "change_hi": "double",
    "change_pct_lo": "double", "change_pct_hi": "double",
    "sem": "double", "sem_pct": "double", "srd": "double", "srd_quantile": "double",
    "srd_pct": "double", "srd_raw_pct": "double",
    "srd_source": "string", "within_sd_from": "double", "within_sd_to": "double",
    "n_reps_from": "int64", "n_reps_to": "int64", "detectable": "double",
    "call_raw": "string", "call": "string", "call_changed": "bool", "reason": "string",
    "setup_pct": "double", "same_calibration": "bool", "calibration_from": "string",
    "calibration_to": "string", "level": "double", "tool_version": "string",
}


@dataclass(frozen=True)
class Repeatability:
    """A clinic's test–retest figures, in % of the baseline value, per measure group of
    :data:`MEASURE_GROUPS` (``{"peak": 12}``; ``all`` for every measure). An SRD wins over an
    SEM given for the same measure; neither: the patient's within-session variation."""

    sem_pct: Mapping[str, float] = field(default_factory=dict)
    srd_pct: Mapping[str, float] = field(default_factory=dict)

    def for_measure(self, measure: str) -> tuple[str, float] | None:
        """(``"sem"`` or ``"srd"``, %) the clinic gives for ``measure``, or None."""
        for kind, given in (("srd", self.srd_pct), ("sem", self.sem_pct)):
            for key in (k for k, ms in MEASURE_GROUPS.items() if measure in ms and k != "all"):
                if key in given:
                    return kind, float(given[key])
            if "all" in given:
                return kind, float(given["all"])
        return None


def check_repeatability(rep: Repeatability) -> None:
    """Raise :class:`UsageError` for an unknown measure or a value that is not a positive %."""
    for name, given in (("sem_pct", rep.sem_pct), ("srd_pct", rep.srd_pct)):
        for k, v in given.items():
            if k not in MEASURE_GROUPS:
                raise UsageError(f"`{name}` {k}={v}: the measure is one of "
                                 f"{', '.join(MEASURE_GROUPS)}", param=name)
            if not (isinstance(v, (int, float)) and 0 < v < 100):
                raise UsageError(f"`{name}` {k}={v}: give a percentage in (0, 100)", param=name)


@dataclass
class Progress:
    """Everything :func:`progress` found.

    Attributes
    ----------
    visits : list of dict
        Per subject and visit: ``subject``, ``visit``, ``files``, ``setups`` (one
        :class:`~isocorrect.study.visits.Setup` per file), ``baseline`` (bool).
    values : list of VisitValue
    changes : list of dict
        One row per change (:data:`PROGRESS_SCHEMA`).
    notes : list of Message
        The notes of the reading and of the comparison, and its warnings
        (``progress.gravity_differs``).
    level : float
    """

    visits: list[dict[str, Any]]
    values: list[VisitValue]
    changes: list[dict[str, Any]]
    notes: list = field(default_factory=list)
    level: float = 0.95


def pooled_sd(a: VisitValue, b: VisitValue, raw: bool = False) -> tuple[float, int]:
    """The within-session SD of two visits pooled, √(Σ (n_i − 1) s_i² / Σ (n_i − 1)), and its
    degrees of freedom Σ (n_i − 1).

    A visit with one repetition adds nothing; (NaN, 0) when neither has two.
    """
    num, df = 0.0, 0
    for v in (a, b):
        s = v.within_sd_raw if raw else v.within_sd
        if v.n_reps > 1 and math.isfinite(s):
            num += (v.n_reps - 1) * s * s
            df += v.n_reps - 1
    return (math.sqrt(num / df) if df else math.nan), df


def measurement_sd(a: VisitValue, b: VisitValue) -> float:
    """σ of b − a from the measurement: independent for two calibrations; the shared error
    of one calibration cancels to first order (module docstring)."""
    if a.calibration_id == b.calibration_id and math.isfinite(a.noise_sd) and \
            math.isfinite(b.noise_sd):
        ca = math.sqrt(max(a.sd ** 2 - a.noise_sd ** 2, 0.0))
        cb = math.sqrt(max(b.sd ** 2 - b.noise_sd ** 2, 0.0))
        return math.sqrt(a.noise_sd ** 2 + b.noise_sd ** 2 + (cb - ca) ** 2)
    return math.hypot(a.sd, b.sd)


def smallest_real_difference(a: VisitValue, b: VisitValue, rep: Repeatability,
                             raw: bool = False, level: float = 0.95
                             ) -> tuple[float, float, float, str]:
    """(SEM, SRD, q, source) of the change from visit ``a`` to ``b``, in the measure's unit.

    SRD = q·√2·SEM. From the clinic's test–retest SEM or SRD (% of the baseline) where
    given, q = 1.96 (at 95 %). Else the SEM is the pooled within-session SD of the two visits
    (:func:`pooled_sd`), itself estimated from a handful of repetitions: q is then Student's
    t quantile with their degrees of freedom (2.78 for two visits of three repetitions), so
    that no true change is called a change more often than 1 − ``level``.
    """
    base = a.raw if raw else a.value
    given = rep.for_measure(a.measure)
    z = z_of(level)
    if given is not None:
        kind, pct = given
        if kind == "srd":
            return pct / 100 * abs(base) / (z * math.sqrt(2.0)), pct / 100 * abs(base), z, \
                f"SRD given by the clinic ({pct:g} % of the baseline)"
        return pct / 100 * abs(base), z * math.sqrt(2.0) * pct / 100 * abs(base), z, \
            f"SRD = 1.96·√2·SEM from the clinic's test–retest SEM ({pct:g} % of the baseline)"
    sem, df = pooled_sd(a, b, raw)
    q = float(student_t.ppf(0.5 + level / 2, df)) if df else math.nan
    return sem, q * math.sqrt(2.0) * sem, q, WITHIN


def call_of(delta: float, detectable: float) -> str:
    """improved, worse or no detectable change (not judged without a finite threshold)."""
    if not (math.isfinite(delta) and math.isfinite(detectable)):
        return NOT_JUDGED
    return IMPROVED if delta > detectable else WORSE if delta < -detectable else NO_CHANGE


def reason_of(call: str, delta: float, srd: float, detectable: float, unit: str) -> str:
    """Why a change got its call, in words."""
    u = f" {unit}" if unit and unit != "%" else (" points" if unit == "%" else "")
    if call == NOT_JUDGED:
        return ("not judged: no SRD (one repetition per visit, and no test–retest SEM or SRD "
                "given)" if not math.isfinite(srd) else "not judged: a value is missing")
    if call in (IMPROVED, WORSE):
        return (f"exceeds the SRD ({srd:.3g}{u}) and its 95 % bounds, measurement and "
                "repeatability combined, exclude zero")
    if abs(delta) <= srd:
        return f"within the SRD ({srd:.3g}{u})"
    return (f"exceeds the SRD ({srd:.3g}{u}) but not the measurement's uncertainty as well "
            f"({detectable:.3g}{u}): its 95 % bounds include zero")


def _pct(x: float, base: float) -> float:
    return 100.0 * x / base if base and math.isfinite(base) else math.nan


def change_row(a: VisitValue, b: VisitValue, rep: Repeatability = Repeatability(),
               level: float = 0.95, comparison: str = "baseline") -> dict[str, Any]:
    """One change, from visit ``a`` to visit ``b`` of one series, raw and corrected, with its
    bounds, SRD and call (a row of :data:`PROGRESS_SCHEMA`)."""
    z = z_of(level)
    d, d_raw = b.value - a.value, b.raw - a.raw
    sd_m = measurement_sd(a, b)
    sem, srd, q, source = smallest_real_difference(a, b, rep, level=level)
    _, srd_raw, _, _ = smallest_real_difference(a, b, rep, raw=True, level=level)
    det = math.hypot(srd, z * sd_m)
    raw_m = math.hypot(a.raw_sd, b.raw_sd) if math.isfinite(a.raw_sd + b.raw_sd) else 0.0
    call, call_raw = call_of(d, det), call_of(d_raw, math.hypot(srd_raw, z * raw_m))
    unit = MEASURES[a.measure][0]
    return {
        "subject": a.subject, "side": a.side, "joint": a.joint, "measure": a.measure,
        "unit": unit or "ratio", "muscle": a.muscle, "contraction": a.contraction,
        "speed_dps": a.speed_dps, "comparison": comparison, "from_visit": a.visit,
        "to_visit": b.visit, "from_raw": a.raw, "to_raw": b.raw, "from_value": a.value,
        "to_value": b.value, "change_raw": d_raw, "change_raw_pct": _pct(d_raw, a.raw),
        "change": d, "change_pct": _pct(d, a.value), "change_lo": d - z * sd_m,
        "change_hi": d + z * sd_m, "change_pct_lo": _pct(d - z * sd_m, a.value),
        "change_pct_hi": _pct(d + z * sd_m, a.value), "sem": sem,
        "sem_pct": _pct(sem, a.value), "srd": srd, "srd_quantile": q,
        "srd_pct": _pct(srd, a.value), "srd_raw_pct": _pct(srd_raw, a.raw),
        "srd_source": source, "within_sd_from": a.within_sd, "within_sd_to": b.within_sd,
        "n_reps_from": a.n_reps, "n_reps_to": b.n_reps, "detectable": det,
        "call_raw": call_raw, "call": call,
        "call_changed": call != call_raw and NOT_JUDGED not in (call, call_raw),
        "reason": reason_of(call, d, srd, det, unit) + (
            "; the set-ups differ, and with them the joint's excursion: part of a work change "
            "may be the set-up" if a.measure == "work" and a.calibration_id != b.calibration_id
            else ""),
        "setup_pct": _pct(d_raw, a.raw) - _pct(d, a.value),
        "same_calibration": a.calibration_id == b.calibration_id,
        "calibration_from": a.calibration_id, "calibration_to": b.calibration_id,
        "level": level, "tool_version": __version__}


def series_changes(values: list[VisitValue], rep: Repeatability = Repeatability(),
                   level: float = 0.95, baseline: str | None = None) -> list[dict[str, Any]]:
    """Every change of one series: each visit after the baseline against it, and with three
    visits or more each against the one before (``comparison`` ``previous``)."""
    ordered = sorted(values, key=lambda v: v.visit)
    visits = [v.visit for v in ordered]
    i0 = visits.index(baseline) if baseline in visits else 0
    base, later = ordered[i0], ordered[i0 + 1:]
    rows = [change_row(base, b, rep, level) for b in later]
    rows += [change_row(a, b, rep, level, "previous")
             for a, b in zip(later[:-1], later[1:])]
    return rows


def _series(values: list[VisitValue]) -> dict[tuple, list[VisitValue]]:
    out: dict[tuple, list[VisitValue]] = {}
    for v in values:
        out.setdefault(v.series, []).append(v)
    return out


def changes(values: list[VisitValue], rep: Repeatability = Repeatability(),
            level: float = 0.95, baseline: str | None = None) -> list[dict[str, Any]]:
    """The changes of every series (:func:`series_changes`), those whose call the correction
    changes first, then in the series' order."""
    rows = [r for vs in _series(values).values() for r in series_changes(vs, rep, level,
                                                                         baseline)]
    order = {m: i for i, m in enumerate(MEASURES)}
    return sorted(rows, key=lambda r: (not r["call_changed"], r["subject"], r["side"],
                                       order[r["measure"]], r["muscle"], r["contraction"],
                                       r["speed_dps"], r["comparison"], r["to_visit"]))


def _visits(files: list[VisitFile], baseline: str | None) -> list[dict[str, Any]]:
    by: dict[tuple, list[VisitFile]] = {}
    for f in files:
        if f.visit:
            by.setdefault((f.peaks.subject, f.visit), []).append(f)
    firsts: dict[str, str] = {}
    for subject, visit in sorted(by):
        firsts.setdefault(subject, visit)
    return [{"subject": s, "visit": v, "files": [f.peaks.source for f in fs],
             "sides": sorted({f.peaks.side or "unknown" for f in fs}),
             "setups": {f.peaks.source: f.setup for f in fs},
             "baseline": v == (baseline if baseline else firsts[s])}
            for (s, v), fs in sorted(by.items())]


def _check_baseline(files: list[VisitFile], baseline: str | None) -> None:
    dates = sorted({f.visit for f in files if f.visit})
    if baseline is not None and baseline not in dates:
        raise UsageError(f"`baseline` {baseline}: no visit on that day (visits: "
                         f"{', '.join(dates) or 'none'})", param="baseline")


def _notes(files: list[VisitFile], visits: list[dict], values: list[VisitValue],
           rows: list[dict[str, Any]]) -> list:
    out = []
    undated = [f.peaks.source for f in files if not f.visit]
    if undated:
        out.append(note("progress.undated", f"{len(undated)} output(s) give no test date nor "
                        f"session key (first: {undated[0]}): they are on no visit (a session key "
                        "given when correcting them names their visit)",
                        value=len(undated)))
    subjects = {v["subject"] for v in visits}
    lone = sorted(s for s in subjects if sum(v["subject"] == s for v in visits) < 2)
    if lone:
        out.append(note("progress.one_visit", f"{len(lone)} subject(s) with one visit only: "
                        "no change to give (visits corrected into folders of their own are "
                        "tagged as subjects of their own: `one_subject` makes them one "
                        "patient's)", value=len(lone), params=("one_subject",)))
    for subject in sorted(subjects):
        handled = sorted({s.gravity_model for v in visits if v["subject"] == subject
                          for s in v["setups"].values()})
        if len(handled) > 1:
            out.append(warning("progress.gravity_differs", f"subject {subject}: the visits "
                               f"handle gravity differently ({', '.join(handled)}): part of a "
                               "change may be the gravity handling, not the patient",
                               value=handled))
    moved = sorted({r["to_visit"] for r in rows if r["measure"] == "work"
                    and not r["same_calibration"]})
    if moved:
        out.append(note("progress.work_range", "work is over each visit's own joint excursion: "
                        "the correction leaves it as read (the muscle's work over the limb's "
                        "angle is the arm's over its own), and where the set-up differs, the "
                        "same arm range is another joint range, so part of a work change may "
                        f"be the set-up (visits {', '.join(moved)})", value=len(moved)))
    one_rep = {v.series for v in values if v.n_reps < 2}
    if one_rep:
        out.append(note("progress.one_repetition", f"{len(one_rep)} series with one repetition "
                        "at a visit: their SRD comes from the other visit's repetitions, or "
                        "none (give a test–retest `sem_pct` or `srd_pct`)",
                        value=len(one_rep), params=("sem_pct", "srd_pct")))
    return out


def progress(files: list[VisitFile], *, baseline: str | None = None,
             repeatability: Repeatability = Repeatability(),
             body_mass_kg: float | Mapping[str, float] | None = None,
             involved: str | None = None, level: float | None = None,
             notes: list | None = None) -> Progress:
    """Changes across the visits of each subject, raw and corrected, with bounds and calls.

    Parameters
    ----------
    files : list of VisitFile
        From :func:`~isocorrect.study.visits.files_from_folder` or
        :func:`~isocorrect.study.visits.files_from_table`.
    baseline : str, optional
        The baseline visit (its test date); default each subject's first.
    repeatability : Repeatability
        The clinic's test–retest SEM or SRD (default: none, the within-session variation).
    body_mass_kg : float or mapping, optional
        The body mass, or visit → body mass: adds the peak per kg.
    involved : str, optional
        ``left``/``right``: the LSI's involved side (default: the weaker at the baseline).
    level : float, optional
        Coverage of the bounds (default: the files').
    notes : list, optional
        Notes of the reading, kept first in the result's.

    Returns
    -------
    Progress

    Raises
    ------
    UsageError
        A baseline that is no visit's date, a bad repeatability figure.
    """
    check_repeatability(repeatability)
    _check_baseline(files, baseline)
    masses = body_mass_kg if isinstance(body_mass_kg, Mapping) else None
    values = visit_values(files, body_mass=lambda v: masses.get(v) if masses is not None
                          else body_mass_kg, involved=involved, baseline=baseline)
    level = level or (files[0].peaks.level if files else 0.95)
    visits = _visits(files, baseline)
    rows = changes(values, repeatability, level, baseline)
    return Progress(visits=visits, values=values, changes=rows,
                    notes=list(notes or []) + _notes(files, visits, values, rows), level=level)


def read_visits(path: Path, *, salt: str = "", sides: Mapping[str, str] | None = None,
                inputs: Path | None = None, one_subject: bool = False,
                notes: list | None = None) -> list[VisitFile]:
    """The files of a corrected output folder or of a study table (CSV or Parquet);
    ``one_subject``: every output of the folder is one patient's
    (:func:`~isocorrect.study.visits.files_from_folder`).

    Raises
    ------
    InputError
        Neither a folder nor a readable table.
    """
    path = Path(path)
    if path.is_dir():
        return files_from_folder(path, salt=salt, sides=sides, inputs=inputs,
                                 one_subject=one_subject, notes=notes)
    if not path.is_file():
        raise InputError("no such folder or table", path=path)
    return files_from_table(path, notes=notes)


def call_change_sentences(rows: list[dict[str, Any]], setups: Mapping[str, Setup] | None = None
                          ) -> list[str]:
    """One sentence per change whose call the correction changes: what raw said, what the
    corrected values say (each with its SRD: the corrected repetitions may vary otherwise than
    the raw ones), and how much of the raw change is the set-up."""
    out = []
    for r in rows:
        if not r["call_changed"]:
            continue
        where = " ".join(str(x) for x in (r["side"], r["muscle"], r["contraction"]) if x)
        out.append(f"{r['measure'].replace('_', ' ')} ({where}, {r['speed_dps']:g} °/s, "
                   f"{r['from_visit']} → {r['to_visit']}): raw says '{r['call_raw']}' "
                   f"({r['change_raw_pct']:+.1f} %, SRD {r['srd_raw_pct']:.1f} %), corrected "
                   f"'{r['call']}' ({r['change_pct']:+.1f} %, SRD {r['srd_pct']:.1f} %): "
                   f"{r['setup_pct']:+.1f} percentage points of the raw change are the set-up, "
                   "not the patient")
    return out


def progress_record(result: Progress) -> dict[str, Any]:
    """The result as plain dicts and lists (``--json``): visits with each file's set-up,
    values per visit, changes, notes."""
    visits = [{**{k: v[k] for k in ("subject", "visit", "files", "sides", "baseline")},
               "setups": {src: asdict(s) for src, s in v["setups"].items()}}
              for v in result.visits]
    return {"level": result.level, "visits": visits,
            "values": [asdict(v) for v in result.values], "changes": result.changes,
            "call_changes": call_change_sentences(result.changes), "notes": result.notes}


def progress_frame(result: Progress):
    """The changes as a DataFrame with exactly :data:`PROGRESS_SCHEMA`."""
    return table_frame(result.changes, PROGRESS_SCHEMA)


def write_progress_table(result: Progress, path: Path, inputs: Mapping[str, str]) -> Path:
    """Write the changes as Parquet (provenance in the schema metadata) or CSV (provenance in
    a ``.provenance.json`` sidecar), atomically."""
    prov = {"tool": "isocorrect", "version": __version__, "command": "progress",
            "table": "changes across visits", "inputs": dict(inputs),
            "visits": [{k: v[k] for k in ("subject", "visit", "files", "baseline")}
                       for v in result.visits],
            "level": result.level, "notes": [str(n) for n in result.notes]}
    return write_study_table(progress_frame(result), path, PROGRESS_SCHEMA, prov)


__all__ = ["PROGRESS_SCHEMA", "MEASURE_GROUPS", "Repeatability", "Progress", "progress",
           "read_visits", "changes", "series_changes", "change_row", "pooled_sd",
           "measurement_sd", "smallest_real_difference", "call_of", "reason_of",
           "call_change_sentences", "progress_record", "progress_frame", "write_progress_table",
           "check_repeatability", "WITHIN", "IMPROVED", "WORSE", "NO_CHANGE", "NOT_JUDGED"]
