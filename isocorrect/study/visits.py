"""A patient's visits: each measure's value per test day, with its bounds and the patient's
own repetition variation.

A *visit* is one test day of one subject (its test date; a session key where the files give
no date). Per visit, side, joint, muscle group, contraction and speed, :func:`visit_values`
gives one :class:`VisitValue` per measure: the best repetition's corrected and raw value, the
standard uncertainty of the measurement (from the corrected bounds: sensor noise and that
visit's calibration), and the within-session SD of the repetitions (the patient's own
variation, from the repetition table). Each visit also says what it assumed
(:class:`Setup`: its offset E, φ with their SDs, gravity handling, warnings).

Inputs are the corrected outputs ``apply`` writes (:func:`files_from_folder`) or the
outcome table ``summarize`` writes (:func:`files_from_table`). See docs/commands/progress.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from isocorrect.errors import InputError
from isocorrect.messages import note
from isocorrect.study.peaks import (KNEE_MUSCLES, FilePeaks, comparable_movements, calibration_id,
                                       file_peaks, speed_label, subject_tag, z_of)
from isocorrect.study.ratios import hq_ratios, side_to_side
from isocorrect.study.table import (REPS_SUFFIX, index_inputs, once_per_input, read_output)

#: Measures, their unit and the repetition-table columns (value, raw, lo, hi) they come from.
MEASURES = {"peak_torque": ("N·m", ("peak_torque_nm", "peak_torque_raw_nm",
                                    "peak_torque_lo_nm", "peak_torque_hi_nm")),
            "work": ("J", ("work_j", "work_raw_j", "work_lo_j", "work_hi_j")),
            "peak_per_kg": ("N·m/kg", None),
            "hq_conventional": ("", None), "hq_functional": ("", None), "lsi": ("%", None)}


@dataclass(frozen=True)
class Setup:
    """What one corrected file assumed: its set-up calibration and gravity handling.

    Attributes
    ----------
    calibration_id : str
        :func:`~isocorrect.study.peaks.calibration_id`.
    E, phi_deg, E_sd, phi_sd_deg, arm_length_m : float
        The offset the file was corrected with (NaN where unknown, e.g. read from a study
        table).
    gravity_model : str
    warnings : tuple of str
        The file's warnings, as its provenance records them.
    """

    calibration_id: str
    E: float = math.nan
    phi_deg: float = math.nan
    E_sd: float = math.nan
    phi_sd_deg: float = math.nan
    arm_length_m: float = math.nan
    gravity_model: str = "unknown"
    warnings: tuple = ()


@dataclass
class VisitFile:
    """One corrected file of a visit: its peaks, its comparable repetitions and its set-up."""

    peaks: FilePeaks
    reps: Any
    setup: Setup
    visit: str | None = None
    sha256: str = ""


@dataclass(frozen=True)
class VisitValue:
    """One measure of one visit.

    Attributes
    ----------
    subject, side, joint, muscle, contraction : str
    speed_dps : float
    measure : str
        A key of :data:`MEASURES`.
    visit : str
        The test date (``YYYY-MM-DD``) or the session key.
    value, raw : float
        Corrected and raw values (the best repetition's).
    sd, raw_sd : float
        Standard uncertainty of the measurement: corrected (noise and calibration, from the
        corrected bounds), raw (sensor noise only; NaN where unknown).
    noise_sd : float
        The part of ``sd`` a second visit with the same calibration does not share (sensor
        noise); NaN where unknown (the whole of ``sd`` is then taken as independent).
    within_sd, within_sd_raw : float
        SD of the repetitions of the visit (corrected, raw): the patient's own variation; NaN
        with fewer than two repetitions.
    n_reps : int
    calibration_id : str
    sources : tuple of str
        The files the value comes from.
    """

    subject: str
    side: str
    joint: str
    muscle: str
    contraction: str
    speed_dps: float
    measure: str
    visit: str
    value: float
    raw: float
    sd: float
    raw_sd: float
    noise_sd: float
    within_sd: float
    within_sd_raw: float
    n_reps: int
    calibration_id: str
    sources: tuple = field(default=())

    @property
    def series(self) -> tuple:
        """The key of the series this value belongs to (everything but the visit)."""
        return (self.subject, self.side, self.joint, self.measure, self.muscle,
                self.contraction, self.speed_dps)


def _num(x: Any) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


def setup_of(provenance: Mapping[str, Any]) -> Setup:
    """The :class:`Setup` a corrected output's provenance records."""
    st = provenance.get("settings") or {}
    params = (provenance.get("model") or {}).get("params") or st.get("params") or {}
    sd = ((provenance.get("uncertainty") or {}).get("sd") or st.get("sd") or {})
    return Setup(calibration_id=calibration_id(provenance), E=_num(params.get("E")),
                 phi_deg=_num(params.get("phi_deg")), E_sd=_num(sd.get("E")),
                 phi_sd_deg=_num(sd.get("phi_deg")),
                 arm_length_m=_num(params.get("arm_length_m")),
                 gravity_model=str(provenance.get("gravity_model") or "unknown"),
                 warnings=tuple(str(w) for w in provenance.get("warnings") or ()))


def visit_of(session: Mapping[str, Any]) -> str | None:
    """A file's visit: its test date, else its session key, else None."""
    return session.get("test_date") or session.get("key") or None


def files_from_folder(folder: Path, *, salt: str = "", sides: Mapping[str, str] | None = None,
                      inputs: Path | None = None, one_subject: bool = False,
                      notes: list | None = None) -> list[VisitFile]:
    """The corrected outputs of ``folder`` (``apply``'s ``*_corrected_reps.csv``, sub-folders
    too), read with their provenance.

    Subjects are tagged as ``summarize`` tags them (the input's subject prefix, else the
    output's folder under ``folder``); ``one_subject``: every output is one patient's (visits
    in folders of their own), tagged by ``folder``.

    Raises
    ------
    InputError
        No corrected output, or one that cannot be read.
    """
    folder = Path(folder)
    paths = sorted(p for p in folder.rglob("*" + REPS_SUFFIX) if p.is_file())
    if not paths:
        raise InputError(f"no corrected outputs (*{REPS_SUFFIX}) in this folder", path=folder)
    outputs, said = once_per_input([read_output(p, folder, index_inputs(inputs), sides or {},
                                                salt) for p in paths])
    if notes is not None:
        notes.extend(said)
    out = []
    for o in outputs:
        subject = subject_tag(folder.resolve().name, salt) if one_subject else o.subject
        fp = file_peaks(o.reps, o.provenance, source=o.source, side=o.side, joint=o.joint,
                        subject=subject, session=o.session)
        out.append(VisitFile(peaks=fp, reps=o.reps[comparable_movements(o.reps)], setup=setup_of(
            o.provenance), visit=visit_of(o.session), sha256=o.sha256))
    return out


#: Study-table column → repetition-table column.
_TABLE_TO_REPS = {"direction": "torque_direction", "contraction": "phase"}


def files_from_table(path: Path, notes: list | None = None) -> list[VisitFile]:
    """The files of a study table ``summarize`` wrote (its outcome table, CSV or Parquet).

    The table keeps each file's calibration id and gravity model, not its E and φ: a note
    (``progress.from_table``) says so.

    Raises
    ------
    InputError
        Not readable, or not an outcome table.
    """
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_parquet(path) if path.suffix.lower() in (".parquet", ".pq") \
            else pd.read_csv(path, keep_default_na=False, na_values=["", "nan", "NaN"])
    except (OSError, ValueError, ImportError) as exc:
        raise InputError(f"not a readable study table: {exc}", path=path) from None
    need = ("subject", "source", "side", "joint", "test_date", "speed_dps", "direction",
            "contraction", "kind", "rep", "peak_torque_nm", "calibration_id")
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"not an outcome table of 'summarize': no column {missing[0]!r}",
                         path=path)
    out = []
    for (subject, output), grp in df.groupby(["subject", "output" if "output" in df else
                                              "source"], sort=True):
        reps = grp.rename(columns=_TABLE_TO_REPS)
        first = grp.iloc[0]
        session = {k: (None if str(first.get(k)) in ("unknown", "none", "nan") else
                       str(first.get(k))) for k in ("test_date", "test_time", "set")}
        session["key"] = None if str(first.get("session_key", "none")) in ("none", "nan") \
            else str(first["session_key"])
        side = None if first["side"] == "unknown" else str(first["side"])
        joint = None if first["joint"] == "unknown" else str(first["joint"])
        prov = {"uncertainty": {"level": _num(first.get("level")) or 0.95}}
        fp = file_peaks(reps, prov, source=str(first["source"]), side=side, joint=joint,
                        subject=str(subject), session=session)
        fp.calibration_id = str(first["calibration_id"])
        out.append(VisitFile(peaks=fp, reps=reps[comparable_movements(reps)], visit=visit_of(session),
                             sha256=str(first.get("input_sha256", "")),
                             setup=Setup(calibration_id=fp.calibration_id,
                                         gravity_model=str(first.get("gravity_model")))))
    if notes is not None:
        notes.append(note("progress.from_table",
                          "read from a study table: each visit's calibration is known by its "
                          "id and gravity model, not its E and φ (give the corrected folder "
                          "for them)"))
    return out


def _group_values(vf: VisitFile, measure: str) -> dict[tuple, dict[str, Any]]:
    """Per (speed, muscle, contraction): the best repetition's value, raw value and SDs, and
    the SDs of the repetitions, for a repetition-table measure."""
    cols = MEASURES[measure][1]
    reps = vf.reps
    if len(reps) == 0 or any(c not in reps for c in cols):
        return {}
    z = z_of(vf.peaks.level)
    val, raw, lo, hi = (reps[c].to_numpy(float) for c in cols)
    speeds = np.array([speed_label(s) for s in reps["speed_dps"].to_numpy(float)])
    dirs = reps["torque_direction"].astype(str).to_numpy()
    phases = reps["phase"].astype(str).to_numpy()
    out = {}
    for key in sorted(set(zip(speeds, dirs, phases))):
        sel = (speeds == key[0]) & (dirs == key[1]) & (phases == key[2]) & np.isfinite(val)
        if not sel.any():
            continue
        i = np.flatnonzero(sel)[int(np.argmax(val[sel]))]
        muscle = KNEE_MUSCLES.get(key[1], key[1]) if vf.peaks.joint == "knee" else key[1]
        n = int(sel.sum())
        out[(float(key[0]), muscle, key[2])] = dict(
            value=float(val[i]), raw=float(np.nanmax(raw[sel])),
            sd=0.5 * (hi[i] - lo[i]) / z,
            within_sd=float(np.std(val[sel], ddof=1)) if n > 1 else math.nan,
            within_sd_raw=float(np.std(raw[sel], ddof=1)) if n > 1 else math.nan, n_reps=n)
    return out


def _value(vf: VisitFile, measure: str, key: tuple, d: Mapping[str, Any]) -> VisitValue:
    noise = vf.peaks.peaks[0].raw_sd_nm if vf.peaks.peaks and measure == "peak_torque" \
        else math.nan
    return VisitValue(subject=vf.peaks.subject or "unknown", side=vf.peaks.side or "unknown",
                      joint=vf.peaks.joint or "unknown", muscle=key[1], contraction=key[2],
                      speed_dps=key[0], measure=measure, visit=str(vf.visit),
                      value=d["value"], raw=d["raw"], sd=d["sd"], raw_sd=noise, noise_sd=noise,
                      within_sd=d["within_sd"], within_sd_raw=d["within_sd_raw"],
                      n_reps=d["n_reps"], calibration_id=vf.setup.calibration_id,
                      sources=(vf.peaks.source,))


def per_kg(v: VisitValue, body_mass_kg: float) -> VisitValue:
    """A peak torque as peak per body mass (N·m/kg): every value and SD divided by it."""
    k = 1.0 / body_mass_kg
    return VisitValue(**{**vars(v), "measure": "peak_per_kg", "value": v.value * k,
                         "raw": v.raw * k, "sd": v.sd * k, "raw_sd": v.raw_sd * k,
                         "noise_sd": v.noise_sd * k, "within_sd": v.within_sd * k,
                         "within_sd_raw": v.within_sd_raw * k})


def best_values(files: list[VisitFile], body_mass: Callable[[str], float | None]
                ) -> list[VisitValue]:
    """Peak torque and work (and peak per kg where ``body_mass(visit)`` gives one) per
    subject, visit, side, muscle, contraction and speed: the file with the largest value
    where a visit holds several."""
    best: dict[tuple, VisitValue] = {}
    for vf in files:
        for measure in ("peak_torque", "work"):
            for key, d in _group_values(vf, measure).items():
                v = _value(vf, measure, key, d)
                k = (*v.series, v.visit)
                if k not in best or v.value > best[k].value:
                    best[k] = v
    out = list(best.values())
    for v in [v for v in out if v.measure == "peak_torque"]:
        mass = body_mass(v.visit)
        if mass:
            out.append(per_kg(v, mass))
    return out


def _cv(v: VisitValue | None, raw: bool = False) -> float:
    """Relative within-session SD of a value (NaN where unknown)."""
    if v is None:
        return math.nan
    return (v.within_sd_raw / v.raw) if raw else (v.within_sd / v.value)


def ratio_value(row: Mapping[str, Any], num: VisitValue, den: VisitValue, level: float,
                **where: Any) -> VisitValue:
    """A ratio row of :mod:`isocorrect.study.ratios` as a :class:`VisitValue`.

    Its within-session SD is first order from the two peaks' relative ones,
    ``sd_r = r √(cv_num² + cv_den²)`` (raw and corrected alike).
    """
    z = z_of(level)
    r, raw = float(row["corrected"]), float(row["raw"])
    fields = dict(subject=num.subject, joint=num.joint, speed_dps=num.speed_dps,
                  visit=num.visit, value=r, raw=raw,
                  sd=0.5 * (row["corrected_hi"] - row["corrected_lo"]) / z,
                  raw_sd=0.5 * (row["raw_hi"] - row["raw_lo"]) / z, noise_sd=math.nan,
                  within_sd=abs(r) * math.hypot(_cv(num), _cv(den)),
                  within_sd_raw=abs(raw) * math.hypot(_cv(num, True), _cv(den, True)),
                  n_reps=min(num.n_reps, den.n_reps),
                  calibration_id=num.calibration_id if num.calibration_id ==
                  den.calibration_id else f"{num.calibration_id}+{den.calibration_id}",
                  sources=tuple(dict.fromkeys(num.sources + den.sources)))
    return VisitValue(**(fields | where))


def _peak_of(files: list[VisitFile], v: VisitValue):
    """The (FilePeaks, Peak) a peak-torque value comes from."""
    for vf in files:
        if vf.peaks.source in v.sources:
            for p in vf.peaks.peaks:
                if (p.speed_dps, p.muscle, p.contraction) == (v.speed_dps, v.muscle,
                                                               v.contraction):
                    return vf.peaks, p
    return None


def hq_values(files: list[VisitFile], peaks: Mapping[tuple, VisitValue]) -> list[VisitValue]:
    """Conventional and functional H:Q of one subject's visit, per side and speed (the first
    session's where the visit holds several)."""
    out, seen = [], set()
    for row in hq_ratios([vf.peaks for vf in files]):
        k = (row["measure"], row["side"], row["speed_dps"])
        h_kind = row["contraction"].split("/")[0]
        side = row["side"] or "unknown"  # the peaks of a file without a side are keyed so
        num = peaks.get((side, "flexor", h_kind, row["speed_dps"]))
        den = peaks.get((side, "extensor", "con", row["speed_dps"]))
        if k in seen or num is None or den is None:
            continue
        seen.add(k)
        out.append(ratio_value(row, num, den, files[0].peaks.level, side=side,
                               measure=row["measure"], muscle="flexor/extensor",
                               contraction=row["contraction"]))
    return out


def lsi_values(files: list[VisitFile], peaks: Mapping[tuple, VisitValue],
               involved: Callable[[tuple], str | None]) -> list[VisitValue]:
    """The limb symmetry index of one subject's visit per muscle, contraction and speed, the
    involved side fixed across visits (``involved((muscle, contraction, speed))``)."""
    out = []
    for (side, muscle, contraction, speed), a in sorted(peaks.items(), key=lambda kv: str(kv[0])):
        other = "right" if side == "left" else "left"
        b = peaks.get((other, muscle, contraction, speed))
        if side != involved((muscle, contraction, speed)) or b is None:
            continue
        pa, pb = _peak_of(files, a), _peak_of(files, b)
        if pa is None or pb is None:
            continue
        row = side_to_side(pa, pb)[0]
        out.append(ratio_value(row, a, b, pa[0].level, side=side, measure="lsi",
                               muscle=muscle, contraction=contraction))
    return out


def visit_values(files: list[VisitFile], *, body_mass: Callable[[str], float | None] =
                 lambda visit: None, involved: str | None = None,
                 baseline: str | None = None) -> list[VisitValue]:
    """Every measure of every visit of every subject.

    Parameters
    ----------
    files : list of VisitFile
        Files with a visit (:func:`visit_of`); others are left out.
    body_mass : callable
        Visit → body mass in kg (or None): gives the peak per kg.
    involved : str, optional
        ``left`` or ``right``: the involved side of the LSI; default, per muscle,
        contraction and speed, the weaker side (corrected) at ``baseline`` (default: the
        first visit with both sides).
    baseline : str, optional

    Returns
    -------
    list of VisitValue
    """
    dated = [f for f in files if f.visit]
    values = best_values(dated, body_mass)
    out = list(values)
    by_visit: dict[tuple, list[VisitFile]] = {}
    for vf in dated:
        by_visit.setdefault((vf.peaks.subject, vf.visit), []).append(vf)
    for (subject, visit), group in sorted(by_visit.items(), key=lambda kv: str(kv[0])):
        peaks = {(v.side, v.muscle, v.contraction, v.speed_dps): v for v in values
                 if v.measure == "peak_torque" and (v.subject, v.visit) == (subject, visit)}
        out += hq_values(group, peaks)
        out += lsi_values(group, peaks, _involved_rule(values, subject, involved, baseline))
    return out


def _involved_rule(values: list[VisitValue], subject: str, involved: str | None,
                   baseline: str | None) -> Callable[[tuple], str | None]:
    """(muscle, contraction, speed) → the involved side: the one given, else the weaker at the
    baseline (else the first visit with both sides)."""
    if involved:
        return lambda key: involved
    by: dict[tuple, dict[str, dict[str, float]]] = {}
    for v in values:
        if v.measure == "peak_torque" and v.subject == subject:
            by.setdefault((v.muscle, v.contraction, v.speed_dps), {}).setdefault(
                v.visit, {})[v.side] = v.value

    def rule(key: tuple) -> str | None:
        visits = by.get(key, {})
        both = [d for d in sorted(visits) if {"left", "right"} <= set(visits[d])]
        if not both:
            return None
        day = baseline if baseline in both else both[0]
        return min(("left", "right"), key=lambda s: visits[day][s])

    return rule


__all__ = ["MEASURES", "Setup", "VisitFile", "VisitValue", "setup_of", "visit_of",
           "files_from_folder", "files_from_table", "best_values", "visit_values",
           "ratio_value", "per_kg"]
