"""``isocorrect progress``: has this patient improved? Change across visits, the set-up
corrected, against the smallest real difference."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import (STATE, command_class, handle_errors, message, out_console,
                                   parse_pairs, wide_when_piped, worded, worded_record)

HELP = (
    "Compare a patient's visits (test days): change of corrected peak torque, work, peak per "
    "body mass, H:Q and LSI between the baseline and each later visit, raw and corrected, with "
    "95 % bounds from each visit's measurement and calibration and the smallest real "
    "difference (SRD = 1.96·√2·SEM from the clinic's test-retest figure; else from this "
    "patient's within-session variation, Student's t in place of 1.96). Each change is called "
    "improved, worse or no detectable change; a call the correction changes (the set-up moved "
    "between visits) comes first. INPUT: a "
    "folder 'apply' wrote, or a table 'summarize' wrote. Exit codes: 0 ok, 1 input error, "
    "2 usage error."
)

#: Library keywords → this command's options.
FLAGS = {"sem_pct": "--sem-pct", "srd_pct": "--srd-pct", "baseline": "--baseline",
         "sides": "--side", "inputs": "--inputs", "body_mass_kg": "--body-mass-kg",
         "one_subject": "--patient"}


def _percentages(items: list[str] | None, flag: str) -> dict[str, float]:
    """``["12"]`` → ``{"all": 12}``; ``["peak=12", "lsi=8"]`` → ``{"peak": 12, "lsi": 8}``."""
    from isocorrect.errors import UsageError

    out: dict[str, float] = {}
    for item in items or []:
        key, _, value = item.rpartition("=")
        try:
            out[key.strip() or "all"] = float(value)
        except ValueError:
            raise UsageError(f"{flag} {item!r}: expected PCT or MEASURE=PCT "
                             f"(e.g. {flag} peak=12)") from None
    return out


def _masses(items: list[str] | None):
    """``["72"]`` → 72.0; ``["2025-08-21=72", ...]`` → {date: kg}; none → None."""
    from isocorrect.errors import UsageError
    from isocorrect.io.identity import parse_date

    if not items:
        return None
    if len(items) == 1 and "=" not in items[0]:
        items = ["=" + items[0]]
    out = {}
    for item in items:
        day, _, value = item.rpartition("=")
        try:
            kg = float(value)
        except ValueError:
            kg = -1.0
        if not kg > 0 or (day and parse_date(day) is None):
            raise UsageError(f"--body-mass-kg {item!r}: expected KG or DATE=KG "
                             "(e.g. --body-mass-kg 2025-08-21=72)")
        out[parse_date(day) if day else ""] = kg
    return out.get("") if set(out) == {""} else out


def _setup(s) -> str:
    """A visit's set-up in a few words (E and φ where known)."""
    if s.E != s.E:
        return f"calibration {s.calibration_id}, gravity {s.gravity_model}"
    sd = f" ± {s.E_sd:.3f}" if s.E_sd == s.E_sd else ""
    return (f"E {s.E:.3f}{sd}, φ {s.phi_deg:.0f}° (calibration {s.calibration_id}), "
            f"gravity {s.gravity_model}")


def _table(result, console) -> None:
    from isocorrect.cli.render import PlainTable, fmt

    for v in result.visits:
        console.print(f"visit {v['visit']}{' (baseline)' if v['baseline'] else ''}: "
                      f"{len(v['files'])} file(s), {', '.join(v['sides'])}; "
                      + "; ".join(dict.fromkeys(_setup(s) for s in v["setups"].values())))
    if not result.changes:
        console.print("no change to give: no series (side, muscle, contraction, speed) has a "
                      "visit after the baseline")
        return
    t = PlainTable(title="change across visits (corrected; 95 % bounds; SRD)")
    for col in ("side · muscle · contraction", "°/s", "measure", "visits", "raw %",
                "corrected %", "[95 %]", "SRD %", "call"):
        t.add_column(col, justify="left" if col in ("side · muscle · contraction", "measure",
                                                    "visits", "call") else "right")
    for r in result.changes:
        call = r["call"] if not r["call_changed"] else f"{r['call']} (raw: {r['call_raw']})"
        t.add_row(f"{r['side']} · {r['muscle']} · {r['contraction']}", fmt(r["speed_dps"], 0),
                  r["measure"].replace("_", " "), f"{r['from_visit']} → {r['to_visit']}",
                  fmt(r["change_raw_pct"]), fmt(r["change_pct"]),
                  f"[{fmt(r['change_pct_lo'])}, {fmt(r['change_pct_hi'])}]",
                  fmt(r["srd_pct"]), call)
    console.print(t)
    sources = sorted({r["srd_source"] for r in result.changes})
    for s in sources:
        console.print(f"SRD: {s}")


@handle_errors(flags=FLAGS)
def progress(
    path: Path = typer.Argument(..., metavar="INPUT",
                                help="Folder of corrected outputs ('apply'), or the outcome "
                                     "table 'summarize' wrote (.parquet or .csv)."),
    baseline: Optional[str] = typer.Option(None, "--baseline", metavar="DATE",
                                           help="The baseline visit (its test date, "
                                                "YYYY-MM-DD); default: the first."),
    sem_pct: Optional[List[str]] = typer.Option(
        None, "--sem-pct", metavar="[MEASURE=]PCT",
        help="The clinic's test-retest SEM, % of the baseline (MEASURE: peak, work, hq, lsi; "
             "none: all)."),
    srd_pct: Optional[List[str]] = typer.Option(
        None, "--srd-pct", metavar="[MEASURE=]PCT",
        help="The clinic's smallest real difference, % of the baseline (e.g. peak=12)."),
    body_mass: Optional[List[str]] = typer.Option(
        None, "--body-mass-kg", metavar="[DATE=]KG",
        help="Body mass (one value, or one per visit): adds peak torque per kg."),
    involved: Optional[str] = typer.Option(None, "--involved",
                                           help="Involved side for the LSI (left|right); "
                                                "default: the weaker at the baseline."),
    inputs: Optional[Path] = typer.Option(None, "--inputs", help="Folder of the original "
                                          "inputs (side and joint from their readers)."),
    side: Optional[List[str]] = typer.Option(None, "--side", metavar="NAME=SIDE",
                                             help="Side of an output whose files do not say "
                                                  "it."),
    salt: str = typer.Option("", "--salt", help="A study secret mixed into the subject tags."),
    patient: bool = typer.Option(False, "--patient", help="Every output of the folder is one "
                                 "patient's (visits corrected into folders of their own)."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Write the changes as a "
                                       "tidy table: progress.parquet or progress.csv."),
    report: Optional[Path] = typer.Option(None, "--report", metavar="DIR",
                                          help="Write a printable HTML page (progress.html)."),
    json_: bool = typer.Option(False, "--json", help="Print the result as JSON."),
) -> None:
    from isocorrect.cli import checks
    from isocorrect.errors import UsageError
    from isocorrect.io.identity import parse_date
    from isocorrect.study import progress as P

    checks.out_file(out, (".parquet", ".csv", ".pq"))
    checks.choice("--involved", involved, ("left", "right"))
    day = parse_date(baseline) if baseline is not None else None
    if baseline is not None and day is None:
        raise UsageError(f"--baseline {baseline!r}: give a date (YYYY-MM-DD)")
    rep = P.Repeatability(sem_pct=_percentages(sem_pct, "--sem-pct"),
                          srd_pct=_percentages(srd_pct, "--srd-pct"))
    notes: list = []
    files = P.read_visits(path, salt=salt, sides=parse_pairs(side, "--side"), inputs=inputs,
                          one_subject=patient, notes=notes)
    result = P.progress(files, baseline=day, repeatability=rep, body_mass_kg=_masses(body_mass),
                        involved=involved.lower() if involved else None, notes=notes)
    _write(result, files, out, report)
    if json_:
        import json

        from isocorrect.io.write import to_plain

        doc = worded_record(P.progress_record(result))
        sys.stdout.write(json.dumps(to_plain(doc, nan_to_none=True), indent=2) + "\n")
    else:
        con = out_console()
        wide_when_piped(con)
        for s in P.call_change_sentences(result.changes):
            con.print(f"the correction changes a call: {s}")
        _table(result, con)
    if not STATE["quiet"]:
        for n in result.notes:
            message(f"{getattr(n, 'kind', None) or 'note'}: {worded(n)}")


def _write(result, files, out, report) -> None:
    from isocorrect.study.progress import write_progress_table
    from isocorrect.report.progress_page import write_progress_page

    inputs = {f.peaks.source: f.sha256 for f in files}
    if out is not None:
        message(f"wrote {write_progress_table(result, out, inputs)}")
    if report is not None:
        message(f"wrote {write_progress_page(result, report, words=worded, inputs=inputs)} (open in a "
                "browser; print to PDF for paper)")


def register(app: typer.Typer) -> None:
    app.command("progress", help=HELP, cls=command_class())(progress)
