"""``isocorrect compare``: fit a model (or a ladder of models) to a run with a reference
and show where it fails."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import apply_hint, command_class, handle_errors, message
from isocorrect.cli.fit_run import (FLAGS, check_common, diagnose_hint,
                                    print_json, provenance, setup, write_extras)

HELP = ("Fit a model to a run that has a reference (reference torque or limb angle) and show "
        "the residual against the run's noise floor, where the model fails (angle × direction "
        "× speed × torque level) and a whiteness test. Repeat --model to compare a ladder of "
        "models.")

def register(app: typer.Typer) -> None:
    app.command("compare", help=HELP, cls=command_class())(compare)


@handle_errors(flags=FLAGS)
@O.shared_options()
def compare(
    run_path: Path = O.RUN_WITH_REFERENCE,
    model: Optional[List[str]] = O.fit_model(None),
    **shared,
) -> None:
    from isocorrect.cli import render
    from isocorrect.diagnose.compare import fit_limb_angle
    from isocorrect.diagnose.ladder import ladder_text
    from isocorrect.diagnose.workflow import run_compare

    o = SimpleNamespace(**shared)
    check_common(o, run_path)
    run, models, _, _ = setup(run_path, list(model or ["offset"]), o)
    if run.reference_nm is None:
        if run.limb_angle_rad is None:
            from isocorrect.errors import InputError

            raise InputError("the run has no reference torque and no limb-angle channel: "
                             "compare needs one of them", path=run_path)
        m, fixed = models[0]
        res = fit_limb_angle(run, m, fixed)
        doc = {"model": m.spec, "observable": "limb_angle", "rms_deg": res["rms_deg"],
               "params": res["params"], "provenance": provenance("compare", run, res["model"])}
        if o.json_:
            print_json(doc)
        else:
            render.limb_angle_fit(m.spec, res, print)
        return
    result = run_compare(run, models, extra_free=o.free or [], bin_deg=o.bin_deg)
    comps, rows = result.comparisons, result.rows
    prov = provenance("compare", run, result.last.model, models=[c.model.spec for c in comps])
    if o.json_:
        print_json({"comparisons": [c.to_dict() for c in comps], "ladder": rows,
                    "provenance": prov})
    else:
        for i, c in enumerate(comps):
            if i:
                print()
            render.comparison(c, print)
        if len(comps) > 1:
            print()
            print(ladder_text(rows))
    write_extras(o.ladder, o.report, run, [(c.model.spec, c) for c in comps], rows, prov,
                 [f"{c.model.spec}: RMS {c.rms_nm:.3g} N·m ({c.ratio:.2f}× the noise floor)"
                  for c in comps])
    if result.last.reaches_floor:
        message(apply_hint(result.last.model, effect_files=o.effect_file or ()))
    else:
        message(diagnose_hint(run_path, result.last.model.spec, o.set_, o.free, o.effect_file,
                              o.arm_length_cm))
