"""``isocorrect inspect``: what isocorrect reads in a file, before anything is computed."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import handle_errors, parse_pairs


def register(app: typer.Typer) -> None:
    app.command("inspect", help=(
        "Show what was detected in an export: dialect, columns and units, sampling rate, "
        "duration, repetitions and phases, angle range in the file and in the model frame, "
        "the angle-frame mapping, gravity correction, warnings. Personal data (names, birth "
        "dates, body data) are not shown unless --show-personal."
    ))(inspect)


@handle_errors
def inspect(
    file: str = typer.Argument(..., help="The export ('-' for stdin)."),
    as_json: bool = typer.Option(False, "--json", help="Print a JSON dict instead of a table."),
    angle_frame: Optional[str] = typer.Option(
        None, "--angle-frame",
        help="model | knee | contrex-knee | elbow | ankle | 'sign,zero' (default per dialect)."),
    column: Optional[List[str]] = typer.Option(None, "--column", metavar="ROLE=NAME",
                                               help="Name the column for a role (repeatable)."),
    unit: Optional[List[str]] = typer.Option(None, "--unit", metavar="ROLE=UNIT",
                                             help="Unit for a role, e.g. torque=ft-lb."),
    fs: Optional[float] = typer.Option(None, "--fs", help="Sampling rate, Hz, for files "
                                                          "without a time column."),
    show_personal: bool = typer.Option(False, "--show-personal",
                                       help="Also show the subject's personal data."),
) -> None:
    import json
    import sys

    from isocorrect.io.readers import read_session
    from isocorrect.io.readers.summary import summarize

    s = read_session(file, columns=parse_pairs(column, "--column"),
                     units=parse_pairs(unit, "--unit"), angle_frame=angle_frame,
                     include_personal=show_personal, fs_hz=fs)
    info = summarize(s, include_personal=show_personal)
    if info["source"] is None:
        info["source"] = "<stdin>" if file == "-" else file
    elif s.source is not None:  # no subject name from a vendor's file name unless asked
        info["source"] = s.public_name(show_personal, full_path=True)
    if as_json:
        from isocorrect.io.write import _json_default

        sys.stdout.write(json.dumps(info, indent=2, default=_json_default,
                                    ensure_ascii=False) + "\n")
        return
    _print_human(info)


def _fmt_range(r, unit="", digits=4):
    return f"{r[0]:.{digits}g} … {r[1]:.{digits}g}{(' ' + unit) if unit else ''}"


def _print_human(info: dict) -> None:
    from rich.table import Table

    from isocorrect.cli.common import out_console

    from rich.text import Text

    con = out_console()

    class _T(Table):
        def __init__(self, **kw):
            super().__init__(**kw)
            self.labels: list[str] = []

        def add_row(self, *cells):  # plain text: no rich markup from file contents
            self.labels.append(str(cells[0]))
            super().add_row(*(Text(str(c)) for c in cells))

    t = _T(show_header=False, box=None, pad_edge=False)
    t.add_column(style="bold")
    t.add_column()
    dialect = info["dialect"]
    if not info["verified"]:
        dialect += "  (NOT VERIFIED against a real export)"
    t.add_row("dialect", dialect)
    cols = ", ".join(f"{r}: {c} [{info['units'].get(r, '-')}]" for r, c in info["columns"].items()
                     if r in info["units"])
    t.add_row("columns", cols)
    fr = info["frame"]
    t.add_row("angle frame", f"{fr.get('name')}: {fr.get('formula', '')}  "
                             f"(sign {fr.get('sign'):+g}, zero {fr.get('zero_deg'):g}°)")
    if fr.get("description"):
        t.add_row("", fr["description"])
    t.add_row("samples", f"{info['samples']}  at {info['sampling_rate_hz']:.6g} Hz, "
                         f"{info['duration_s']:.4g} s")
    reps = info["repetitions"]
    t.add_row("repetitions", f"{reps if reps is not None else '?'}  ({info['repetitions_from']})")
    stated = info.get("repetitions_stated") or {}
    if stated:
        t.add_row("stated", "; ".join(f"{v} by {k}" for k, v in stated.items()))
    t.add_row("phases", ", ".join(f"{k} {v}" for k, v in info["phases"].items()))
    t.add_row("angle (file)", _fmt_range(info["angle_file_deg"], "deg"))
    t.add_row("angle (model)", _fmt_range(info["angle_model_deg"], "deg"))
    t.add_row("velocity", _fmt_range(info["velocity_deg_s"], "deg/s (model)"))
    t.add_row("torque", _fmt_range(info["torque_nm"], "N·m (model, + counter-clockwise)"))
    gc = info["gravity_corrected"]
    t.add_row("gravity corrected", {True: "yes", False: "no", None: "unknown"}[gc])
    gt = info["gravity_table"]
    if gt:
        t.add_row("gravity table", f"{gt['points']} points, G_erg {gt['torque_min_nm']:.3g} … "
                                   f"{gt['torque_max_nm']:.3g} N·m (model frame)")
    else:
        t.add_row("gravity table", "none")
    if info["reference_torque"] or info["limb_angle"]:
        t.add_row("known truth", ", ".join(k for k in ("reference_torque", "limb_angle")
                                           if info[k]))
    md = info["metadata"]
    for key in ("side", "program", "speeds_dps", "protocol_name", "anatomical_zero_deg",
                "speed_sense"):
        if md.get(key) not in (None, "", []):
            t.add_row(key.replace("_", " "), str(md[key]))
    if "personal" in md:
        for k, v in md["personal"].items():
            t.add_row(f"personal: {k}", str(v))
    if info["provenance_command"]:
        t.add_row("written by", f"isocorrect {info['provenance_command']}")
    # The path goes on a line of its own, never wrapped: a reader can copy it whole.
    width = max(len(x) for x in t.labels)
    t.columns[0].min_width = width
    con.print(Text(f"{'file':<{width}}  {info['source']}"), soft_wrap=True)
    con.print(t)
    for w in info["warnings"]:
        con.print(Text(f"warning: {w}"))
