"""``isocorrect effects``: list the effect catalogue and its parameters."""

from __future__ import annotations

import typer

from isocorrect.cli.common import handle_errors, out_console, wide_when_piped


def register(app: typer.Typer) -> None:
    app.command("effects", help="List the built-in physical effects and their parameters "
                                "(names, units, defaults, plausible ranges).")(effects)


@handle_errors
def effects(json_: bool = typer.Option(False, "--json", help="Machine-readable output.")) -> None:
    import json
    import sys

    from isocorrect.effects import CATALOGUE

    import math

    def finite(x):  # JSON has no infinity: an open end of a range is null
        return x if math.isfinite(x) else None

    rows = []
    for name, cls in CATALOGUE.items():
        for p in cls.parameters:
            rows.append({"effect": name, "parameter": p.name, "unit": p.unit,
                         "default": p.default, "plausible": [finite(x) for x in p.plausible],
                         "meaning": p.description})
        for o in cls.options:
            rows.append({"effect": name, "parameter": o.name, "unit": "",
                         "default": o.default, "plausible": list(o.choices or []),
                         "meaning": o.description})
    if json_:
        sys.stdout.write(json.dumps(rows, indent=2, allow_nan=False) + "\n")
        return
    from rich.table import Table

    def rng(pl):
        if pl and isinstance(pl[0], str):
            return " | ".join(pl)
        if not pl or pl == [None, None]:
            return "any"
        return f"{'…' if pl[0] is None else format(pl[0], 'g')} … {'' if pl[1] is None else format(pl[1], 'g')}"

    console = out_console()
    wide_when_piped(console)
    t = Table(title="isocorrect effect catalogue (set any with --set NAME=VALUE)",
              title_justify="left")
    # names are what users type: never cut them; the meaning column wraps instead
    t.add_column("effect", no_wrap=True)
    t.add_column("parameter", no_wrap=True, min_width=max(len(r["parameter"]) for r in rows))
    t.add_column("unit", no_wrap=True)
    t.add_column("default", no_wrap=True)
    t.add_column("plausible")
    t.add_column("meaning", ratio=1)
    for r in rows:
        t.add_row(r["effect"], r["parameter"], r["unit"], str(r["default"]), rng(r["plausible"]),
                  r["meaning"])
    console.print(t)
