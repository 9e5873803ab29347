"""``isocorrect report``: one self-contained HTML page per session, and
``isocorrect summarize``: the study table of a folder of corrected outputs."""

from __future__ import annotations

import inspect
import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import (STATE, command_class, handle_errors, message, parse_pairs,
                                   plugin_effects, register_inputs, worded)

REPORT_HELP = (
    "Correct sessions and write one self-contained HTML report per session (no network; "
    "'print to PDF' gives clean pages): torque-angle curves raw and corrected with the error "
    "band per repetition and direction, the per-repetition table, H:Q and side-to-side "
    "ratios with bounds (between the inputs of one subject), settings, calibration, warnings "
    "and provenance. Takes the options of 'isocorrect apply'. Exit codes: 0 ok, 1 input "
    "error, 2 usage error."
)

SUMMARIZE_HELP = (
    "Gather a folder of corrected outputs ('apply' writes NAME_corrected_reps.csv) into one "
    "tidy table per study: one row per file x movement, and beside it (STEM_ratios) one row "
    "per subject x speed x ratio. Output .parquet or .csv (schema: docs/summarize.md). "
    "Exit codes: 0 ok, 1 input error, 2 usage error."
)

#: ``apply`` options a report does not take (it writes pages, not tables).
_NOT_FOR_REPORT = ("inputs", "out", "fmt", "json_", "force", "workers", "glob", "scheduler",
                   "report")


def _apply_options() -> tuple:
    """The options of ``apply`` a report takes too, in apply's order: (name, type, option)
    for :func:`~isocorrect.cli.options.shared_options`."""
    from isocorrect.cli.apply_cmd import apply

    return tuple((p.name, p.annotation, p.default)
                 for p in inspect.signature(apply, eval_str=True).parameters.values()
                 if p.name not in _NOT_FOR_REPORT)


def _files(inputs: list[Path], out: Path) -> list[Path]:
    from isocorrect import batch as B
    from isocorrect.errors import InputError

    files: list[Path] = []
    from isocorrect.io.atomic import stat_or_fail

    for p in inputs:
        stat_or_fail(p, "no such file or folder", "cannot read")
        files.extend(B.discover(p, None, exclude=[out]) if p.is_dir() else [p])
    if not files:
        raise InputError("no readable files found", path=inputs[0])
    return files


def _thresholds(deficit_pct: float, hq_conv: float, hq_func: float):
    from isocorrect.errors import UsageError
    from isocorrect.outcomes.ratios import Thresholds

    if not 0 < deficit_pct < 100:
        raise UsageError(f"--deficit-threshold-pct {deficit_pct:g}: give a value in (0, 100)")
    if hq_conv <= 0 or hq_func <= 0:
        raise UsageError("--hq-threshold and --hq-functional-threshold must be positive")
    return Thresholds(deficit_pct=deficit_pct, hq_conventional=hq_conv, hq_functional=hq_func)


@O.shared_options(_apply_options())
def report(
    inputs: List[Path] = typer.Argument(..., metavar="INPUT...",
                                        help="Session files or folders."),
    out: Path = typer.Option(..., "--out", "-o", help="Folder for the reports "
                                                       "(NAME_report.html)."),
    involved: Optional[str] = typer.Option(
        None, "--involved", help="The involved side (left|right) for the limb symmetry "
                                 "index; default: the weaker side of each pair."),
    deficit_pct: float = typer.Option(10.0, "--deficit-threshold-pct",
                                      help="A side-to-side deficit above this is a deficit, %."),
    hq_conv: float = typer.Option(0.6, "--hq-threshold",
                                  help="A conventional H:Q below this is low."),
    hq_func: float = typer.Option(1.0, "--hq-functional-threshold",
                                  help="A functional H:Q below this is low."),
    **kw,
) -> None:
    from isocorrect.cli import checks
    from isocorrect.cli.apply_cmd import build_settings
    from isocorrect.errors import UsageError
    from isocorrect.io.atomic import check_output_folder
    from isocorrect.report.session import write_reports

    if involved is not None and involved.lower() not in ("left", "right"):
        raise UsageError(f"--involved {involved!r}: choose left or right")
    th = _thresholds(deficit_pct, hq_conv, hq_func)
    show_personal = kw.pop("show_personal")
    session_key = kw.pop("session")
    kw["columns"] = parse_pairs(kw.pop("column"), "--column")
    kw["units"] = parse_pairs(kw.pop("unit"), "--unit")
    with plugin_effects(kw.pop("effect_file", None)):
        settings = build_settings(**kw)
        settings.include_personal = show_personal
        settings.session_key = checks.session_key(session_key)
        check_output_folder(out)
        files = _files(inputs, out)
        register_inputs(files)
        written = write_reports(files, settings, out, thresholds=th,
                                involved=involved.lower() if involved else None, words=worded)
    for p in written:
        sys.stdout.write(f"{p}\n")
    if not STATE["quiet"]:
        message(f"wrote {len(written)} report(s) under {out}/ (open in a browser; print to PDF "
                "for paper)")


@handle_errors(flags={"sides": "--side", "inputs": "--inputs"})  # the words of its notes
def summarize(
    folder: Path = typer.Argument(..., metavar="CORRECTED_DIR",
                                  help="Folder of corrected outputs (from 'apply')."),
    out: Path = typer.Option(..., "--out", "-o", help="outcomes.parquet or outcomes.csv; the "
                             "ratios go beside it (STEM_ratios.EXT)."),
    inputs: Optional[Path] = typer.Option(None, "--inputs", help="Folder of the original "
                                          "inputs: side and joint read from the file whose "
                                          "SHA-256 each output records."),
    side: Optional[List[str]] = typer.Option(None, "--side", metavar="NAME=SIDE",
                                             help="Side of an output whose files do not say "
                                                  "it (NAME: its input's public name)."),
    salt: str = typer.Option("", "--salt", help="A study secret mixed into the subject tags."),
    involved: Optional[str] = typer.Option(None, "--involved",
                                           help="Involved side for the LSI (left|right)."),
    deficit_pct: float = typer.Option(10.0, "--deficit-threshold-pct",
                                      help="Deficit threshold, %."),
    hq_conv: float = typer.Option(0.6, "--hq-threshold", help="Conventional H:Q threshold."),
    hq_func: float = typer.Option(1.0, "--hq-functional-threshold",
                                  help="Functional H:Q threshold."),
) -> None:
    from isocorrect.errors import InputError, UsageError
    from isocorrect.outcomes.study import summarize_folder

    if not folder.is_dir():
        raise InputError("not a folder of corrected outputs", path=folder)
    from isocorrect.cli import checks

    checks.out_file(out, (".parquet", ".csv", ".pq"))
    th = _thresholds(deficit_pct, hq_conv, hq_func)
    if involved is not None and involved.lower() not in ("left", "right"):
        raise UsageError(f"--involved {involved!r}: choose left or right")
    sides = parse_pairs(side, "--side") or {}
    bad = [v for v in sides.values() if v.lower() not in ("left", "right")]
    if bad:
        raise UsageError(f"--side ...={bad[0]}: choose left or right")
    notes: list = []
    paths = summarize_folder(folder, out, inputs=inputs, sides=sides, salt=salt,
                             thresholds=th, involved=involved.lower() if involved else None,
                             notes=notes)
    for p in paths:
        sys.stdout.write(f"{p}\n")
    if not STATE["quiet"]:
        for n in notes:
            message(f"note: {worded(n)}")


def register(app: typer.Typer) -> None:
    from isocorrect.cli.apply_cmd import FLAGS, REWORD  # a report speaks apply's options

    app.command("report", help=REPORT_HELP, cls=command_class())(
        handle_errors(report, flags=FLAGS, reword=REWORD))
    app.command("summarize", help=SUMMARIZE_HELP, cls=command_class())(summarize)
