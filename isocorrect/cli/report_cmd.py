"""``isocorrect report``: one self-contained HTML page per session."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.apply_settings import FLAGS, REWORD, SETTINGS_OPTIONS, settings_from_options
from isocorrect.cli.common import (STATE, command_class, handle_errors, message, plugin_effects, register_inputs, worded)

REPORT_HELP = (
    "Correct sessions and write one self-contained HTML report per session (no network; "
    "'print to PDF' gives clean pages): torque-angle curves raw and corrected with the error "
    "band per repetition and direction, the per-repetition table, H:Q and side-to-side "
    "ratios with bounds (between the inputs of one subject), settings, calibration, warnings "
    "and provenance. Takes the options of 'isocorrect apply'. Exit codes: 0 ok, 1 input "
    "error, 2 usage error."
)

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


@O.shared_options(SETTINGS_OPTIONS)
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
    from isocorrect.errors import UsageError
    from isocorrect.io.atomic import check_output_folder
    from isocorrect.report.session import write_reports

    if involved is not None and involved.lower() not in ("left", "right"):
        raise UsageError(f"--involved {involved!r}: choose left or right")
    th = checks.thresholds(deficit_pct, hq_conv, hq_func)
    with plugin_effects(kw.pop("effect_file", None)):
        settings = settings_from_options(kw)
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


def register(app: typer.Typer) -> None:
    app.command("report", help=REPORT_HELP, cls=command_class())(
        handle_errors(report, flags=FLAGS, reword=REWORD))  # a report speaks apply's options
