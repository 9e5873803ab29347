"""``isocorrect effects``: list the effect catalogue (and plug-ins) and their parameters."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import (command_class, handle_errors, out_console, plugin_effects,
                                   wide_when_piped)


def register(app: typer.Typer) -> None:
    app.command("effects", cls=command_class(),
                help="List the built-in physical effects (and those of --effect-file files) "
                     "and their parameters (names, units, defaults, plausible ranges).")(effects)


def effect_rows(catalogue) -> list[dict]:
    """One row per parameter and option of every effect (JSON-ready: no infinities)."""
    import math

    def finite(x):  # JSON has no infinity: an open end of a range is null
        return x if math.isfinite(x) else None

    rows = []
    for name, cls in catalogue.items():
        for p in cls.parameters:
            rows.append({"effect": name, "parameter": p.name, "unit": p.unit,
                         "default": p.default, "plausible": [finite(x) for x in p.plausible],
                         "meaning": p.description})
        for o in cls.options:
            rows.append({"effect": name, "parameter": o.name, "unit": "",
                         "default": o.default, "plausible": list(o.choices or []),
                         "meaning": o.description})
    return rows


@handle_errors
def effects(json_: bool = O.JSON,
            effect_file: Optional[List[Path]] = O.EFFECT_FILE) -> None:
    import json
    import sys

    from isocorrect.physics.effects import CATALOGUE

    with plugin_effects(effect_file):
        rows = effect_rows(dict(CATALOGUE))
    if json_:
        sys.stdout.write(json.dumps(rows, indent=2, allow_nan=False) + "\n")
        return
    from isocorrect.cli import render

    console = out_console()
    wide_when_piped(console)
    render.effect_catalogue(rows, console)
