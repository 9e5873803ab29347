"""``isocorrect effects``: list the effect catalogue and its parameters."""

from __future__ import annotations

import typer

from isocorrect.cli.common import handle_errors, out_console


def register(app: typer.Typer) -> None:
    app.command("effects", help="List the built-in physical effects and their parameters "
                                "(names, units, defaults, plausible ranges).")(effects)


@handle_errors
def effects(json_: bool = typer.Option(False, "--json", help="Machine-readable output.")) -> None:
    import json
    import sys

    from isocorrect.effects import CATALOGUE

    rows = []
    for name, cls in CATALOGUE.items():
        for p in cls.parameters:
            rows.append({"effect": name, "parameter": p.name, "unit": p.unit,
                         "default": p.default, "plausible": list(p.plausible),
                         "meaning": p.description})
        for o in cls.options:
            rows.append({"effect": name, "parameter": o.name, "unit": "",
                         "default": o.default, "plausible": list(o.choices or []),
                         "meaning": o.description})
    if json_:
        sys.stdout.write(json.dumps(rows, indent=2) + "\n")
        return
    from rich.table import Table

    t = Table(title="isocorrect effect catalogue")
    for c in ("effect", "parameter", "unit", "default", "plausible", "meaning"):
        t.add_column(c)
    for r in rows:
        pl = r["plausible"]
        pl = (" | ".join(pl) if pl and isinstance(pl[0], str)
              else (f"{pl[0]:g} … {pl[1]:g}" if pl else ""))
        t.add_row(r["effect"], r["parameter"], r["unit"], str(r["default"]), pl, r["meaning"])
    out_console().print(t)
