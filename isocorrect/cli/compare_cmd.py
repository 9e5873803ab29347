"""``isocorrect compare`` and ``isocorrect diagnose``: fit a model to a run with a
reference, say where it fails, find the missing effect and watch the error fall."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import apply_hint, handle_errors, message, parse_set


def register(app: typer.Typer) -> None:
    app.command("compare", help=(
        "Fit a model to a run that has a reference (reference torque or limb angle) and show "
        "the residual against the run's noise floor, where the model fails (angle × direction "
        "× speed × torque level) and a whiteness test. Repeat --model to compare a ladder of "
        "models."))(compare)
    app.command("diagnose", help=(
        "Find the effect a model is missing: fit every catalogue effect (and --effect-file "
        "plug-ins) not in the model, rank them by ΔBIC and cross-validated error on held-out "
        "repetitions, flag implausible fits, and say when nothing in the catalogue reaches the "
        "noise floor."))(diagnose)


_RUN = typer.Argument(..., help="Run file with a reference (e.g. from 'isocorrect simulate').")
_SET = typer.Option(None, "--set", metavar="NAME=VALUE",
                    help="Fix a parameter, e.g. --set arm_length_m=0.4 (repeatable).")
_FREE = typer.Option(None, "--free", metavar="NAME", help="Also fit this parameter (repeatable).")
_EFILE = typer.Option(None, "--effect-file", metavar="FILE.py",
                      help="Load user effects from a Python file (repeatable; docs/plugins.md).")
_JSON = typer.Option(False, "--json", help="Machine-readable output on stdout.")
_LADDER = typer.Option(None, "--ladder", metavar="FILE", help="Save the model ladder as JSON.")
_REPORT = typer.Option(None, "--report", metavar="DIR",
                       help="Write PNG figures and report.html into DIR.")
_BIN = typer.Option(15.0, "--bin-deg", help="Angle bin width of the failure table, deg.")
_FRAME = typer.Option(None, "--angle-frame", help="Angle frame preset or 'sign,zero' (readers).")


def _setup(run_path: Path, specs: list[str], set_: list[str] | None, effect_files, frame):
    """Read the run, build the models, split --set between models and candidates."""
    from isocorrect import effects as fx
    from isocorrect.diagnose.plugins import load_effects
    from isocorrect.diagnose.run import load_run
    from isocorrect.errors import ParameterError
    from isocorrect.model import Model

    plugins = load_effects(effect_files or [])
    by_name = {p.name: p for p in plugins}
    values = parse_set(set_)
    models = []
    for spec in specs:
        items = []
        for part in spec.replace(",", "+").split("+"):
            part = part.strip()
            if not part:
                continue
            if part in by_name:
                items.append(by_name[part])
            elif part.lower() in fx.CATALOGUE:
                items.append(part.lower())
            else:
                raise ParameterError(f"--model {spec}: unknown effect {part!r}; choose from "
                                     f"{', '.join([*fx.CATALOGUE, *by_name])}")
        if not items:
            raise ParameterError("--model is empty: give e.g. --model offset")
        probe = Model(items)
        mine = {k: v for k, v in values.items() if k in probe._specs(probe.effects)}
        models.append((Model(items, **mine), sorted(mine)))
    known = set()
    for cls in [*fx.CATALOGUE.values(), *(type(p) for p in plugins)]:
        known |= {p.name for p in (*cls.parameters, *cls.options)}
    unknown = [k for k in values if k not in known]
    if unknown:
        raise ParameterError(f"--set {unknown[0]}: unknown parameter")
    run = load_run(run_path, angle_frame=frame)
    return run, models, values, plugins


def _prov(command: str, run, model, **extra):
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import provenance

    return provenance(command=command, inputs={public_file_name(Path(run.source).name): run.sha256},
                      model=model.describe(), **extra)


def _print_comparison(c, out) -> None:
    out(f"model {c.model.spec}: {len(c.fit.free)} free parameter(s) fitted on {c.fit.n} samples "
        f"(effective {c.fit.n_eff:.0f})")
    from isocorrect.diagnose.compare import fit_params

    for name, p in fit_params(c.fit).items():
        flag = "" if p["plausible"] else "   NOT PLAUSIBLE (range "
        flag += "" if p["plausible"] else f"{p['plausible_range'][0]:g}…{p['plausible_range'][1]:g})"
        unit = "" if p["unit"] == "1" else f" {p['unit']}"
        out(f"  {name:<22s} = {p['value']:.5g} ± {p['stderr']:.2g}{unit}   "
            f"[95%: {p['ci95'][0]:.5g}, {p['ci95'][1]:.5g}]{flag}")
    nf = c.noise
    out(f"residual RMS {c.rms_nm:.3g} N·m; noise floor {nf.sd_nm:.3g} N·m "
        f"({nf.method}{', lower bound' if nf.lower_bound else ''}); "
        f"{c.ratio:.2f}× the noise floor"
        + (" — reaches it" if c.reaches_floor else ""))
    w = c.whiteness
    if w["q"] == w["q"]:
        p = "p < 0.001" if w["p_value"] < 1e-3 else f"p = {w['p_value']:.3f}"
        every = "all samples" if w["step"] == 1 else f"one sample in {w['step']}"
        out(f"whiteness (Ljung–Box on {every}, {w['lags']} lags): "
            f"Q = {w['q']:.0f}, {p}: {'white' if w['white'] else 'NOT white (structure left)'}")
    if c.worst:
        out("where it fails (model − measured, mean per cell):")
        for line in c.worst:
            out(f"  {line}")
    if c.signature is not None and c.signature.words:
        out("what the residual looks like:")
        for line in c.signature.words:
            out(f"  {line}")
    for n in c.notes:
        out(f"note: {n}")


def _diagnose_hint(run_path: Path, spec: str, set_, free, effect_files) -> str:
    """``next: isocorrect diagnose RUN --model SPEC ...`` with the user's own options."""
    from shlex import quote

    parts = ["isocorrect diagnose", quote(str(run_path)), "--model", quote(spec)]
    for v in set_ or []:
        parts += ["--set", quote(v)]
    for v in free or []:
        parts += ["--free", quote(v)]
    for f in effect_files or []:
        parts += ["--effect-file", quote(str(f))]
    return "next: " + " ".join(parts) + "   # which effect is missing?"


@handle_errors
def compare(
    run_path: Path = _RUN,
    model: Optional[List[str]] = typer.Option(None, "--model", "-m",
                                              help="Effects, e.g. offset+gravity (repeatable: a ladder)."),
    set_: Optional[List[str]] = _SET,
    free: Optional[List[str]] = _FREE,
    effect_file: Optional[List[Path]] = _EFILE,
    bin_deg: float = _BIN,
    json_: bool = _JSON,
    ladder: Optional[Path] = _LADDER,
    report: Optional[Path] = _REPORT,
    angle_frame: Optional[str] = _FRAME,
) -> None:
    import json
    import sys

    from isocorrect.diagnose.compare import compare_model, fit_limb_angle, free_parameters
    from isocorrect.diagnose.diagnose import cross_validated_rms
    from isocorrect.diagnose.ladder import ladder_document, ladder_text
    from isocorrect.io.write import check_output_path, to_plain, write_json

    if ladder is not None:
        check_output_path(ladder, [run_path])
    run, models, _, _ = _setup(run_path, list(model or ["offset"]), set_, effect_file,
                               angle_frame)
    if run.reference_nm is None:
        if run.limb_angle_rad is None:
            from isocorrect.errors import InputError

            raise InputError("the run has no reference torque and no limb-angle channel: "
                             "compare needs one of them", path=run_path)
        m, fixed = models[0]
        res = fit_limb_angle(run, m, fixed)
        doc = {"model": m.spec, "observable": "limb_angle", "rms_deg": res["rms_deg"],
               "params": res["params"], "provenance": _prov("compare", run, res["model"])}
        if json_:
            write_json(doc, "-")
        else:
            print(f"limb-angle fit of {m.spec}: RMS {res['rms_deg']:.3g}°")
            for k, p in res["params"].items():
                print(f"  {k:<10s} = {p['value']:.5g} ± {p['stderr']:.2g}  "
                      f"[95%: {p['ci95'][0]:.5g}, {p['ci95'][1]:.5g}]")
        return
    comps = []
    noise = None
    folds = run.folds(5)
    rows = []
    for m, fixed in models:
        # the previous rung's fit is one more start (the same starts as diagnose)
        c = compare_model(run, m, fixed=fixed, extra_free=free or [], noise=noise,
                          bin_deg=bin_deg,
                          previous=dict(comps[-1].fit.values) if comps else None)
        noise = c.noise  # one noise floor (and n_eff) for every model of the ladder
        cv = cross_validated_rms(run, c.model, free_parameters(c.model, fixed, free or []),
                                 dict(c.fit.values), folds)
        comps.append(c)
        rows.append({"model": c.model.spec, "added": None,
                     "params": {k: v for k, v in c.fit.values.items()},
                     "rms_nm": c.rms_nm, "noise_floor_nm": c.noise.sd_nm,
                     "delta_bic": float(c.fit.bic - comps[0].fit.bic), "cv_rms_nm": cv,
                     "reaches_noise_floor": c.reaches_floor})
    prov = _prov("compare", run, comps[-1].model, models=[c.model.spec for c in comps])
    if json_:
        doc = {"comparisons": [c.to_dict() for c in comps], "ladder": rows, "provenance": prov}
        sys.stdout.write(json.dumps(to_plain(doc, nan_to_none=True), indent=2, default=str) + "\n")
    else:
        for i, c in enumerate(comps):
            if i:
                print()
            _print_comparison(c, print)
        if len(comps) > 1:
            print()
            print(ladder_text(rows))
    if ladder is not None:
        write_json(to_plain(ladder_document(rows, prov), nan_to_none=True), ladder)
        message(f"wrote {ladder}")
    if report is not None:
        from isocorrect.diagnose.report import write_report

        out = write_report(report, run, [(c.model.spec, c) for c in comps], prov=prov,
                           ladder=rows,
                           summary=[f"{c.model.spec}: RMS {c.rms_nm:.3g} N·m "
                                    f"({c.ratio:.2f}× the noise floor)" for c in comps])
        message(f"wrote {out} and its PNG figures")
    last = comps[-1]
    if last.reaches_floor:
        message(apply_hint(last.model))
    else:
        message(_diagnose_hint(run_path, last.model.spec, set_, free, effect_file))


@handle_errors
def diagnose(
    run_path: Path = _RUN,
    model: str = typer.Option("offset", "--model", "-m", help="The starting model, e.g. offset."),
    set_: Optional[List[str]] = _SET,
    free: Optional[List[str]] = _FREE,
    effect_file: Optional[List[Path]] = _EFILE,
    folds: int = typer.Option(5, "--folds", help="Cross-validation folds (whole repetitions)."),
    steps: int = typer.Option(2, "--steps", help="At most this many effects added in turn."),
    bin_deg: float = _BIN,
    json_: bool = _JSON,
    ladder: Optional[Path] = _LADDER,
    report: Optional[Path] = _REPORT,
    angle_frame: Optional[str] = _FRAME,
) -> None:
    import json
    import sys

    from isocorrect.diagnose.diagnose import diagnose_run
    from isocorrect.diagnose.ladder import ladder_document, ladder_text
    from isocorrect.errors import UsageError
    from isocorrect.io.write import check_output_path, to_plain, write_json

    if folds < 2:
        raise UsageError(f"--folds {folds}: at least 2")
    if ladder is not None:
        check_output_path(ladder, [run_path])
    run, models, values, plugins = _setup(run_path, [model], set_, effect_file, angle_frame)
    m, fixed = models[0]
    extra = {k: v for k, v in values.items() if k not in fixed}
    d = diagnose_run(run, m, fixed=fixed, extra_free=free or [], extra_params=extra,
                     plugins=plugins, folds=folds, steps=steps, bin_deg=bin_deg)
    prov = _prov("diagnose", run, d.final.model, start_model=m.spec,
                 plugins=[str(p) for p in (effect_file or [])])
    doc = d.to_dict()
    doc["provenance"] = prov
    if json_:
        sys.stdout.write(json.dumps(to_plain(doc, nan_to_none=True), indent=2, default=str) + "\n")
    else:
        _print_comparison(d.base, print)
        print()
        print("candidate effects (ranked; ΔBIC < −10 is strong evidence):")
        print(f"  {'effect':<16s} {'ΔBIC':>9s} {'CV RMS':>8s} {'RMS':>8s}  plausible  fitted")
        for c in d.candidates:
            if c.fit is None:
                print(f"  {c.effect:<16s} fit failed: {c.error}")
                continue
            new = {k: v for k, v in c.params.items() if k not in ("E", "phi_deg")}
            shown = ", ".join(
                f"{k} = {v['value']:.4g} [{v['ci95'][0]:.4g}, {v['ci95'][1]:.4g}]"
                for k, v in new.items())
            # an effect that fits to nothing (every interval holds zero) is absent, not implausible
            absent = bool(new) and all(v["ci95"][0] <= 0 <= v["ci95"][1] for v in new.values())
            verdict = "yes" if c.plausible else ("no effect" if absent else "NO")
            print(f"  {c.label:<16s} {c.delta_bic:9.1f} {c.cv_rms_nm:8.3f} {c.rms_nm:8.3f}  "
                  f"{verdict:<9s}  {shown}")
        print()
        for line in d.words:
            print(line)
        print()
        print(ladder_text([s.row() for s in d.steps]))
    rows = [s.row() for s in d.steps]
    if ladder is not None:
        write_json(to_plain(ladder_document(rows, prov), nan_to_none=True), ladder)
        message(f"wrote {ladder}")
    if report is not None:
        from isocorrect.diagnose.report import write_report

        stages = [(s.model.spec, s.comparison) for s in d.steps]
        out = write_report(report, run, stages, prov=prov, ladder=rows,
                           candidates=[c.to_dict() for c in d.candidates if c.fit is not None],
                           summary=d.words)
        message(f"wrote {out} and its PNG figures")
    if d.explained:
        message(apply_hint(d.final.model))
