"""``isocorrect inspect``: what isocorrect reads in a file, before anything is computed."""

from __future__ import annotations

from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import command_class, handle_errors, parse_pairs


def register(app: typer.Typer) -> None:
    app.command("inspect", cls=command_class(), help=(
        "Show what was detected in an export: dialect, columns and units, sampling rate, "
        "duration, repetitions and phases, angle range in the file and in the model frame, "
        "the angle-frame mapping, gravity correction, warnings. Personal data (names, birth "
        "dates, body data) are not shown unless --show-personal."
    ))(inspect)


#: Library parameters → the words inspect uses for them (what the gravity table's check
#: says to do is done when correcting).
FLAGS = {"fs_hz": "--fs", "gravity": "isocorrect apply --gravity"}


@handle_errors(flags=FLAGS)
def inspect(
    file: str = typer.Argument(..., metavar="FILE", help="The export ('-' for stdin)."),
    as_json: bool = O.JSON,
    angle_frame: Optional[str] = O.ANGLE_FRAME,
    column: Optional[List[str]] = O.COLUMN,
    unit: Optional[List[str]] = O.UNIT,
    fs: Optional[float] = O.FS,
    show_personal: bool = O.SHOW_PERSONAL,
) -> None:
    import json
    import sys

    from isocorrect.cli import checks
    from isocorrect.io.readers import read_session
    from isocorrect.io.readers.summary import summarize

    checks.sampling_rate("--fs", fs)
    s = read_session(file, columns=parse_pairs(column, "--column"),
                     units=parse_pairs(unit, "--unit"), angle_frame=angle_frame,
                     include_personal=show_personal, fs_hz=fs)
    info = summarize(s, include_personal=show_personal)
    if info["source"] is None:
        info["source"] = "<stdin>" if file == "-" else file
    elif s.source is not None:  # no subject name from a vendor's file name unless asked
        info["source"] = s.public_name(show_personal, full_path=True)
    if as_json:
        from isocorrect.io.write import json_default

        from isocorrect.cli.common import worded_record

        sys.stdout.write(json.dumps(worded_record(info), indent=2, default=json_default,
                                    ensure_ascii=False) + "\n")
        return
    from isocorrect.cli import render
    from isocorrect.cli.common import out_console

    render.session_info(info, out_console())
