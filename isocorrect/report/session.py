"""Session reports: correct files, gather their ratios, write one HTML page each.

:func:`write_reports` is what ``isocorrect report`` runs: each input is corrected
through :func:`isocorrect.correct.correct_file`, the inputs of one subject are
compared (:mod:`isocorrect.study.ratios`), and each page shows the ratios its
file enters. See docs/report.md.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from isocorrect import __version__
from isocorrect.correct import ApplySettings, CorrectionResult, correct_file
from isocorrect.physics.effects import CATALOGUE
from isocorrect.correct.assumptions import (Alternative, assumption_calls, correct_alternatives,
                                            ratio_alternatives)
from isocorrect.errors import UsageError
from isocorrect.io.atomic import output_set
from isocorrect.io.frames import direction_words
from isocorrect.io.privacy import SHORTENED, Scrubber, personal_prefix, public_file_name
from isocorrect.io.readers import read_session
from isocorrect.io.write import atomic_write
from isocorrect.study.peaks import FilePeaks, file_peaks, session_facts, subject_tag
from isocorrect.study.ratios import UNDATED_NOTE, Thresholds, call_changes, subject_ratios
from isocorrect.report import figures as F
from isocorrect.report import html as H


@dataclass
class CorrectedSession:
    """One corrected input with what its file says about it.

    Attributes
    ----------
    path : Path
    result : CorrectionResult
    facts : dict
        ``side``, ``joint`` (from the reader's metadata or the file name).
    peaks : FilePeaks
    """

    path: Path
    result: CorrectionResult
    facts: dict[str, Any]
    peaks: FilePeaks


def subject_key(path: Path) -> str:
    """Who a file belongs to, for grouping only (hashed before use, never shown):
    the subject prefix of a Cybex/HUMAC export name, else the file's folder."""
    return personal_prefix(Path(path).name) or str(Path(path).resolve().parent)


def correct_one(path, settings: ApplySettings, salt: str = "") -> CorrectedSession:
    """Correct one input and read its side and joint.

    Raises
    ------
    InputError, ParameterError
        As :func:`isocorrect.correct.correct_file`.
    """
    path = Path(path)
    res = correct_file(path, settings)
    ses = read_session(path, columns=settings.columns, angle_frame=settings.angle_frame,
                       units=settings.units)
    facts = session_facts(ses.metadata, ses.dialect, res.summary["input"])
    cs = CorrectedSession(path=path, result=res, facts=facts, peaks=None)
    cs.peaks = _peaks(cs, res, salt)
    return cs


def _peaks(cs: CorrectedSession, res: CorrectionResult, salt: str) -> FilePeaks:
    """The peaks of ``res``, a correction of ``cs``'s file (its own or an alternative's)."""
    prov = dict(res.provenance) | {"ratios": res.summary["ratios"]}
    return file_peaks(res.reps, prov, source=res.summary["input"], side=cs.facts["side"],
                      joint=cs.facts["joint"], subject=subject_tag(subject_key(cs.path), salt))


def alternative_peaks(cs: CorrectedSession, settings: ApplySettings,
                      salt: str = "") -> list[tuple[Alternative, FilePeaks]]:
    """The file's peaks under each alternative to an assumption its warnings state
    (:func:`isocorrect.correct.assumptions.correct_alternatives`)."""
    return [(alt, _peaks(cs, res, salt)) for alt, res in
            correct_alternatives(cs.path, settings, cs.result.summary["warnings"])]


def _facts(cs: CorrectedSession) -> dict[str, Any]:
    s = cs.result.summary
    speeds = sorted({p.speed_dps for p in cs.peaks.peaks})
    ses = cs.peaks.session
    return {"input": s["input"], "dialect": s["dialect"], "side": cs.facts["side"] or "not stated",
            "joint": cs.facts["joint"] or "not stated",
            "test date": ses.get("test_date") or "not stated",
            "test time": ses.get("test_time") or "not stated",
            **({"protocol": ses["protocol"]} if ses.get("protocol") else {}),
            **({"session key": ses["key"]} if ses.get("key") else {}),
            "sampling rate": f"{s['sampling_rate_hz']:.0f} Hz, {s['n_samples']} samples",
            "repetitions": f"{s['n_repetitions']} ({s['n_movements']} movements)",
            "speeds": ", ".join(f"{v:g} °/s" for v in speeds) or "–",
            "angle frame": s["frame"].get("description", s["frame"].get("name", "")),
            "calibration": cs.peaks.calibration_id}


def _catalogue_parameters() -> dict[str, Any]:
    """Every catalogue parameter by name (its description and unit)."""
    return {p.name: p for cls in CATALOGUE.values() for p in cls.parameters}


def _in_units(value: float, unit: str) -> str:
    """A value as a clinic reads it: lengths in cm, the others in their unit."""
    if unit == "m":
        return f"{value * 100:.3g} cm"
    if unit in ("1", ""):
        return f"{value:.4g}"
    if unit == "deg":
        return f"{value:.4g}°"
    return f"{value:.4g} {unit}"


def human_parameters(params: dict[str, Any], sds: dict[str, Any] | None = None) -> list[str]:
    """Model parameters in words: what each is, its value in the clinic's units, its SD.

    Parameters
    ----------
    params : dict
        Library name → value (SI: m, kg; angles in degrees where the name says so).
    sds : dict, optional
        Library name → standard uncertainty, same units.

    Returns
    -------
    list of str
        One phrase per parameter, e.g. ``"distance from the ergometer axis to the pad:
        40 cm (arm_length_m)"``.
    """
    known = _catalogue_parameters()
    sds = sds or {}
    out = []
    for name, value in params.items():
        p = known.get(name)
        unit = p.unit if p is not None else ""
        what = p.description if p is not None else name
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            out.append(f"{what}: {value} ({name})")
            continue
        text = _in_units(float(value), unit)
        if name in sds and sds[name] is not None:
            text += f" ± {_in_units(float(sds[name]), unit)} (SD)"
        out.append(f"{what}: {text} ({name})")
    return out


def _settings(cs: CorrectedSession, words: Callable[[str], str] = str) -> dict[str, Any]:
    s, prov = cs.result.summary, cs.result.provenance
    model = s["model"]
    params = {k: v for k, v in model.get("params", {}).items()
              if v is not None and k != "gravity_table"}
    unc = s["uncertainty"]
    out = {"effects": ", ".join(model.get("effects", [])),
           "parameters": "; ".join(human_parameters(params, unc.get("sd") or {})),
           "parameter SDs": ", ".join(f"{k} = {v:.3g}" for k, v in (unc.get("sd") or {}).items())
           or "none given (E and φ taken as exact)",
           "gravity model": s["gravity_model"], "bounds": words(s["bounds_scope"]),
           "uncertainty method": unc.get("method", ""),
           "sensor noise": (f"{unc['noise_nm']:.3f} N·m ({words(unc.get('noise_source', ''))})"
                            if unc.get("noise_nm") is not None
                            else words(unc.get("noise_source", ""))),
           "coverage": f"{unc.get('level', 0.95):.0%}",
           "calibration file": prov.get("calibration_sha256") or "none (values given)",
           "correction factor V": "{:.3f} – {:.3f}".format(*s["correction_factor_range"])}
    return out


#: Warnings about one repetition (their value: its number) and the words beside its row.
ROW_WARNINGS = {"segment.contraction_cut": "cut by the recording's window: see the warning"}


def sets_in_words(summary) -> list[dict[str, Any]]:
    """The sets a page lists, each with its torque in the joint's words (``torque_action``):
    the dynamic sets with their CVs, or, in a file of isometric contractions only, each
    group's variation between its contractions."""
    frame = summary.get("frame") or {}
    words = direction_words(frame.get("name"))
    if words == ("ccw", "cw"):  # a frame that names no joint: the session's joint
        words = direction_words(frame.get("joint"))
    named = {"ccw": words[0], "cw": words[1]}
    rows = summary.get("sets") or [r for r in summary.get("variation", [])
                                   if r.get("phase") == "iso"]
    return [{**r, "torque_action": named.get(r.get("torque_direction"), r.get("torque_direction"))}
            for r in rows]


def with_row_notes(reps, warnings):
    """The repetition table with ``row_note``: the words of each warning about one
    repetition (:data:`ROW_WARNINGS`), so that the page shows it beside that row."""
    notes: dict[int, list[str]] = {}
    for w in warnings:
        code = getattr(w, "code", None)
        if code in ROW_WARNINGS and getattr(w, "value", None) is not None:
            notes.setdefault(int(w.value), []).append(ROW_WARNINGS[code])
    out = reps.copy()
    out["row_note"] = [", ".join(notes.get(int(r), [])) for r in out["rep"]]
    return out


def session_page(cs: CorrectedSession, ratios: list[dict[str, Any]], *,
                 scrub: Scrubber | None = None, created_utc: str | None = None,
                 words: Callable[[str], str] = str) -> str:
    """The HTML report of one corrected session.

    Parameters
    ----------
    cs : CorrectedSession
    ratios : list of dict
        The ratios this file enters (with ``alternatives`` where a file they use rests on
        an assumption: :func:`isocorrect.correct.assumptions.ratio_alternatives`).
    scrub : Scrubber, optional
        Replaces any input name that carries a subject's name (a last guard).
    created_utc : str, optional
        The report's date (default: now).
    words : callable, optional
        Rewords each warning and note (and the bounds' scope) for the page: the command line
        names its options there; by default the library's words (parameters in backticks).

    Returns
    -------
    str
    """
    res = cs.result
    figs = F.session_figures(res.samples, res.reps, cs.facts["joint"],
                             cs.peaks.level, (res.summary.get("frame") or {}).get("name"))
    when = created_utc or _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    text = H.page(
        title="Isokinetic session report", subtitle=res.summary["input"], facts=_facts(cs),
        changes=call_changes(ratios), ratios=ratios, figures=figs,
        reps=with_row_notes(res.reps, res.summary["warnings"]),
        assumed=assumption_calls(ratios, H.MEASURE_NAMES), sets=sets_in_words(res.summary),
        settings=_settings(cs, words), warnings=[words(w) for w in res.summary["warnings"]],
        notes=[words(n) for n in res.summary["notes"] + ratio_notes(ratios)],
        provenance=res.provenance,
        footer=f"isocorrect {__version__} · report made {when} UTC · input SHA-256 "
               + ", ".join(res.provenance.get("inputs", {}).values()))
    return scrub(text) if scrub is not None else text


def ratio_notes(ratios: list[dict[str, Any]]) -> list[str]:
    """The notes a page gives about its ratios: that undated files were paired, once."""
    return [UNDATED_NOTE] if any(UNDATED_NOTE in str(r.get("note") or "") for r in ratios) \
        else []


def report_name(cs: CorrectedSession) -> str:
    """The report's file name: the input's public stem + ``_report.html`` (unmarked, as the
    other outputs' names are: the subject's name left out, no shortening mark)."""
    if cs.result.summary["input"].startswith(SHORTENED):
        return Path(public_file_name(cs.path.name)).stem + "_report.html"
    return Path(cs.result.summary["input"]).stem + "_report.html"


def write_reports(paths: Sequence[Path], settings: ApplySettings, out_dir: Path, *,
                  thresholds: Thresholds = Thresholds(), involved: str | None = None,
                  salt: str = "", words: Callable[[str], str] = str) -> list[Path]:
    """Correct ``paths`` and write one report per file into ``out_dir`` (atomically).

    The files of one subject (:func:`subject_key`) are compared with each other;
    ``words`` rewords the warnings and notes of each page (:func:`session_page`).

    Returns
    -------
    list of Path
        The pages written, in the order of ``paths``.

    Raises
    ------
    InputError, ParameterError, UsageError
        A file that cannot be corrected (nothing is written then), two inputs
        with one report name.
    """
    sessions = [correct_one(p, settings, salt) for p in paths]
    names = [report_name(cs) for cs in sessions]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise UsageError(f"two inputs would both write {sorted(dup)[0]}: report them apart")
    by_subject: dict[str, list[CorrectedSession]] = {}
    for cs in sessions:
        by_subject.setdefault(cs.peaks.subject or "", []).append(cs)
    ratios: dict[str, list] = {}
    for group in by_subject.values():
        files = [g.peaks for g in group]
        rows = subject_ratios(files, thresholds, involved)
        alts = {g.peaks.source: alternative_peaks(g, settings, salt) for g in group}
        alts = {k: v for k, v in alts.items() if v}
        if alts:  # each call beside its value under each alternative assumption
            rows = ratio_alternatives(
                rows, files, alts,
                lambda fs, inv: subject_ratios(fs, thresholds, inv or involved))
        for g in group:
            src = g.peaks.source
            ratios[src] = [r for r in rows if src in (r.get("numerator"), r.get("denominator"))]
    scrub = None if settings.include_personal else Scrubber(paths)
    out_dir = Path(out_dir)
    with output_set(out_dir) as written:
        for cs, name in zip(sessions, names):
            text = session_page(cs, ratios[cs.peaks.source], scrub=scrub, words=words)
            written.append(atomic_write(out_dir / name,
                                        lambda tmp, t=text: tmp.write_text(t, encoding="utf-8")))
    return written


__all__ = ["CorrectedSession", "correct_one", "alternative_peaks", "session_page", "write_reports",
           "report_name", "ratio_notes",
           "subject_key"]
