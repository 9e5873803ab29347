"""``isocorrect summarize``: gather a folder of corrected outputs into one study table."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import STATE, command_class, handle_errors, message, parse_pairs, worded

SUMMARIZE_HELP = (
    "Gather a folder of corrected outputs ('apply' writes NAME_corrected_reps.csv) into one "
    "tidy table per study: one row per file x movement, and beside it (STEM_ratios) one row "
    "per subject x speed x ratio. Output .parquet or .csv (schema: docs/summarize.md). "
    "Exit codes: 0 ok, 1 input error, 2 usage error."
)


def register(app: typer.Typer) -> None:
    app.command("summarize", help=SUMMARIZE_HELP, cls=command_class())(summarize)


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
    from isocorrect.cli import checks
    from isocorrect.errors import InputError, UsageError
    from isocorrect.study.table import summarize_folder

    if not folder.is_dir():
        raise InputError("not a folder of corrected outputs", path=folder)

    checks.out_file(out, (".parquet", ".csv", ".pq"))
    th = checks.thresholds(deficit_pct, hq_conv, hq_func)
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
