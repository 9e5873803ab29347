"""``isocorrect compare``: fit a model (or a ladder of models) to a run with a reference
and show where it fails."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import (apply_hint, command_class, handle_errors, message,
                                   parse_pairs, parse_set)

HELP = ("Fit a model to a run that has a reference (reference torque or limb angle) and show "
        "the residual against the run's noise floor, where the model fails (angle × direction "
        "× speed × torque level) and a whiteness test. Repeat --model to compare a ladder of "
        "models.")

#: Library parameters → the options of compare and diagnose.
FLAGS = {"arm_length_m": ("--arm-length-cm", 100), "fs_hz": "--fs", "extra_free": "--free",
         "folder": "--report"}

#: What compare and diagnose write their figures as (besides report.html).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def register(app: typer.Typer) -> None:
    app.command("compare", help=HELP, cls=command_class())(compare)


def check_common(o: SimpleNamespace, run_path: Path) -> None:
    """The values of the options compare and diagnose share (:data:`O.FIT_RUN_OPTIONS`),
    checked before the run is read."""
    from isocorrect.cli import checks
    from isocorrect.io.write import check_output_path

    checks.positive("--bin-deg", o.bin_deg)
    checks.positive("--arm-length-cm", o.arm_length_cm)
    checks.sampling_rate("--fs", o.fs)
    if o.ladder is not None:
        checks.output_suffix(o.ladder, (".json",), "--ladder")
        check_output_path(o.ladder, [run_path])
    if o.report is not None:
        from isocorrect.io.atomic import check_output_folder

        check_output_folder(o.report)


def setup(run_path: Path, specs: list[str], o: SimpleNamespace):
    """Read the run and build its models from the shared options ``o``: (run,
    [(model, fixed)], values, plugins)."""
    from isocorrect.effects.registry import load_effects
    from isocorrect.diagnose.run import load_run
    from isocorrect.diagnose.workflow import build_models

    plugins = load_effects(o.effect_file or [])
    values = parse_set(o.set_)
    if "arm_length_m" in values and o.arm_length_cm is not None:
        from isocorrect.errors import UsageError

        raise UsageError("give the arm length once: --arm-length-cm or --set arm_length_m")
    if o.arm_length_cm is not None:
        values["arm_length_m"] = o.arm_length_cm / 100.0
    models = build_models(specs, values, plugins)
    run = load_run(run_path, angle_frame=o.angle_frame,
                   columns=parse_pairs(o.column, "--column"),
                   units=parse_pairs(o.unit, "--unit"), fs_hz=o.fs)
    return run, models, values, plugins


def provenance(command: str, run, model, **extra):
    """The provenance of what compare and diagnose write."""
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import provenance as make

    return make(command=command, inputs={public_file_name(Path(run.source).name): run.sha256},
                model=model.describe(), **extra)


def diagnose_hint(run_path: Path, spec: str, set_, free, effect_files,
                  arm_length_cm=None) -> str:
    """``next: isocorrect diagnose RUN --model SPEC ...`` with the user's own options."""
    from shlex import quote

    parts = ["isocorrect diagnose", quote(str(run_path)), "--model", quote(spec)]
    if arm_length_cm is not None:
        parts += ["--arm-length-cm", f"{arm_length_cm:g}"]
    for v in set_ or []:
        parts += ["--set", quote(v)]
    for v in free or []:
        parts += ["--free", quote(v)]
    for f in effect_files or []:
        parts += ["--effect-file", quote(str(f))]
    return "next: " + " ".join(parts) + "   # which effect is missing?"


def write_extras(ladder, report, run, stages, rows, prov, summary, candidates=None,
                 stop=None) -> None:
    """The ladder JSON and the HTML report, where asked for."""
    from isocorrect.diagnose.ladder import ladder_document
    from isocorrect.io.write import to_plain, write_json

    if ladder is not None:
        write_json(to_plain(ladder_document(rows, prov), nan_to_none=True), ladder)
        message(f"wrote {ladder}")
    if report is not None:
        from isocorrect.diagnose.report import write_report

        kw = {} if candidates is None else {"candidates": candidates}
        if stop is not None:
            kw["stop"] = stop
        out = write_report(report, run, stages, prov=prov, ladder=rows, summary=summary, **kw)
        message(f"wrote {out} and its PNG figures")


def print_json(doc) -> None:
    """A JSON document on stdout (NaN as null), its warnings and notes in the command's
    words (:func:`~isocorrect.cli.common.worded_record`)."""
    import json
    import sys

    from isocorrect.cli.common import worded_record
    from isocorrect.io.write import to_plain

    doc = worded_record(to_plain(doc, nan_to_none=True))
    sys.stdout.write(json.dumps(doc, indent=2, default=str) + "\n")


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
