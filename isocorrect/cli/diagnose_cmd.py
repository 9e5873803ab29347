"""``isocorrect diagnose``: find the effect a model is missing and watch the error fall."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import apply_hint, command_class, handle_errors, message
from isocorrect.cli.fit_run import (FLAGS, check_common, print_json, provenance, setup,
                                        write_extras)

HELP = ("Find the effect a model is missing: fit every catalogue effect (and --effect-file "
        "plug-ins) not in the model, rank them by ΔBIC and cross-validated error on held-out "
        "repetitions, flag implausible fits, and say when nothing in the catalogue reaches the "
        "noise floor.")


def register(app: typer.Typer) -> None:
    app.command("diagnose", help=HELP, cls=command_class())(diagnose)


@handle_errors(flags=FLAGS)
@O.shared_options()
def diagnose(
    run_path: Path = O.RUN_WITH_REFERENCE,
    model: str = O.fit_model("offset"),
    folds: int = typer.Option(5, "--folds", metavar="N",
                              help="Cross-validation folds (whole repetitions)."),
    steps: int = typer.Option(4, "--steps", metavar="N",
                              help="At most this many effects added in turn."),
    **shared,
) -> None:
    from isocorrect.cli import checks, render
    from isocorrect.diagnose.diagnose import diagnose_run

    o = SimpleNamespace(**shared)
    checks.at_least("--folds", folds, 2)
    checks.at_least("--steps", steps, 0)
    check_common(o, run_path)
    run, models, values, plugins = setup(run_path, [model], o)
    m, fixed = models[0]
    extra = {k: v for k, v in values.items() if k not in fixed}
    d = diagnose_run(run, m, fixed=fixed, extra_free=o.free or [], extra_params=extra,
                     plugins=plugins, folds=folds, steps=steps, bin_deg=o.bin_deg)
    prov = provenance("diagnose", run, d.final.model, start_model=m.spec,
                      plugins=[str(p) for p in (o.effect_file or [])])
    doc = d.to_dict()
    doc["provenance"] = prov
    if o.json_:
        print_json(doc)
    else:
        render.comparison(d.base, print)
        print()
        render.candidates(d, print)
    write_extras(o.ladder, o.report, run, [(s.model.spec, s.comparison) for s in d.steps],
                 [s.row() for s in d.steps], prov, d.words,
                 candidates=[c.to_dict() for c in d.candidates if c.fit is not None],
                 stop=d.stop)
    if d.explained:
        message(apply_hint(d.final.model, effect_files=o.effect_file or ()))
