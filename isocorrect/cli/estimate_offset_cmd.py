"""``isocorrect estimate-offset``: calibrate E and φ from calibration runs."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import (command_class, handle_errors, message, parse_pairs, worded,
                                   worded_record)

HELP = (
    "Estimate the joint-centre offset (E = d/l_e and direction φ) from calibration runs and "
    "write the calibration file that 'isocorrect apply --calibration' reads. Methods: "
    "reference (reading vs a known reference torque), limb-angle (a measured limb angle β), "
    "gravity (a slow passive sweep with the ergometer's gravity correction off), auto (picks "
    "from the columns present and says which). Several runs (e.g. one file per isometric "
    "angle) combine into one fit. Exit codes: 0 ok; 1 bad input, fit failed, or the runs "
    "cannot pin E and φ (nothing is written unless --force); 2 usage error."
)


#: Library parameters → this command's options (for the words of errors and warnings).
FLAGS = {"arm_length_m": ("--arm-length-cm", 100), "limb_com_m": ("--limb-com-cm", 100),
         "gravity_model": "--gravity", "f_scale": "--f-scale", "n_boot": "--bootstrap",
         "fs_hz": "--fs", "fit_mgl": "--fit-limb-weight"}

#: The library's hints at a correction, as the ``apply`` command line that makes it.
REWORD = {f"correct with `effects` {e} and `params` {p}=VALUE":
          f"correct with isocorrect apply … --effects {e} --set {p}=VALUE"
          for e, p in (("torque_gain", "torque_gain_error"), ("angle_zero", "angle_zero_deg"))}

#: What --plot writes.
PLOT_SUFFIXES = (".png", ".pdf", ".svg")


def register(app: typer.Typer) -> None:
    app.command("estimate-offset", help=HELP, cls=command_class())(estimate_offset)


@handle_errors(flags=FLAGS, reword=REWORD)
def estimate_offset(
    runs: List[Path] = typer.Argument(..., metavar="RUN",
                                      help="Calibration run files (combined into one fit)."),
    method: str = typer.Option("auto", metavar="auto|reference|limb-angle|gravity|points",
                               help="How E and φ are found (auto: from the columns present; "
                               "points: points files of photos, see calibrate-photo)."),
    arm_length_cm: float = O.arm_length_cm(required=True, detail="d = E·l_e"),
    angle_frame: Optional[str] = O.ANGLE_FRAME,
    column: Optional[List[str]] = O.COLUMN,
    unit: Optional[List[str]] = O.UNIT,
    fs: Optional[float] = O.FS,
    out: Optional[Path] = O.out("Calibration file to write (.toml or .json)."),
    as_json: bool = O.JSON,
    loss: str = typer.Option("linear", metavar="linear|soft_l1|huber|cauchy",
                             help="Loss of the fit (all but linear are robust to outliers)."),
    f_scale_nm: Optional[float] = typer.Option(
        None, "--f-scale", metavar="NM",
        help="Residual scale of a robust loss, N·m (default 3 × noise floor)."),
    min_reference_nm: Optional[float] = typer.Option(
        None, "--min-reference-nm", metavar="NM", help="Reference method: ignore samples with "
        "|C_ref| below this (default 10 % of the 99th percentile, at least 1 N·m)."),
    uncertainty: str = typer.Option("ess", metavar="ess|bootstrap",
                                    help="Intervals from the effective sample size (ess) or "
                                    "a moving-block bootstrap."),
    n_boot: int = typer.Option(200, "--bootstrap", metavar="N", help="Bootstrap replicates."),
    seed: int = typer.Option(0, metavar="N", help="Bootstrap random seed."),
    fit_zero: bool = typer.Option(False, "--fit-zero",
                                  help="Limb-angle: also fit a zero offset of the β channel."),
    force: bool = typer.Option(False, "--force", help="Write the file even when the runs cannot "
                               "pin E and φ (marked identifiable = false)."),
    plot: Optional[Path] = typer.Option(None, "--plot", metavar="FILE.png",
                                        help="Figure of the residual against angle (.png, .pdf "
                                        "or .svg)."),
    bins: int = typer.Option(8, metavar="N", help="Angle bins of the residual table."),
    max_nfev: Optional[int] = typer.Option(None, "--max-nfev", hidden=True,
                                           help="Evaluation budget per start (advanced)."),
    limb_mass_kg: Optional[float] = O.limb_mass_kg(
        "Reference method, with --limb-com-cm: the fit then models the limb's weight and the "
        "gravity residual the ergometer's own weighing leaves with the offset present."),
    limb_com_cm: Optional[float] = O.LIMB_COM_CM,
    gravity: Optional[str] = O.gravity("none | perfect | weigh", "as apply: none when the "
                                       "files say they are not gravity-corrected, perfect "
                                       "otherwise."),
    weigh_angle_deg: Optional[float] = O.WEIGH_ANGLE_DEG,
    fit_limb_weight: bool = typer.Option(
        False, "--fit-limb-weight", help="Reference method: fit m·g·l_G as well (needs holds "
        "at several torque levels or a wide range; refused when it is entangled with E)."),
) -> None:
    import json

    from isocorrect.calibrate.estimate import estimate_offset as run_estimate
    from isocorrect.cli import checks, render
    from isocorrect.errors import UsageError
    from isocorrect.io.readers import read_session
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import check_output_path, file_sha256, provenance

    from isocorrect.calibrate.estimate import LOSSES

    checks.choice("--method", method, ("auto", "reference", "limb-angle", "gravity", "points"))
    checks.choice("--loss", loss, tuple(LOSSES))
    checks.choice("--uncertainty", uncertainty, ("ess", "bootstrap"))
    checks.positive("--arm-length-cm", arm_length_cm)
    checks.sampling_rate("--fs", fs)
    checks.positive("--f-scale", f_scale_nm)
    checks.finite("--min-reference-nm", min_reference_nm)
    checks.at_least("--bootstrap", n_boot, 1)
    checks.at_least("--bins", bins, 1)
    checks.out_file(out, (".toml", ".json"))
    checks.output_suffix(plot, PLOT_SUFFIXES, "--plot")
    if method.lower() == "points":  # clicked points (photos, motion capture): a closed form
        from isocorrect.cli.calibration_output import estimate_from_points

        return estimate_from_points(runs, arm_length_cm=arm_length_cm, out=out, as_json=as_json,
                                    force=force, angle_frame=angle_frame)
    from isocorrect.calibrate.estimate import check_gravity_options

    check_gravity_options(limb_mass_kg, None if limb_com_cm is None else limb_com_cm / 100,
                          gravity, weigh_angle_deg)
    if method.lower() == "gravity" and (gravity or "none").lower() != "none":
        raise UsageError(f"--gravity {gravity}: the gravity method fits a passive sweep "
                         "recorded with the ergometer's gravity correction off (--gravity none)")
    if out is not None:
        check_output_path(out, list(runs))
    if plot is not None:
        check_output_path(plot, list(runs))
    columns, units = parse_pairs(column, "--column"), parse_pairs(unit, "--unit")
    sessions = [read_session(p, columns=columns, units=units, angle_frame=angle_frame,
                             fs_hz=fs) for p in runs]
    for s in sessions:
        for w in getattr(s, "warnings", []) or []:
            message(f"warning: {s.source}: {worded(w)}")
    method = method.lower()
    auto_note = None
    if method == "auto":
        from isocorrect.calibrate.estimate import choose_method, method_note

        method, why = choose_method(sessions)
        auto_note = method_note(method, why)
        message(worded(auto_note))
    est = run_estimate(sessions, method=method, arm_length_m=arm_length_cm / 100,
                       loss=loss, f_scale=f_scale_nm, min_reference_nm=min_reference_nm,
                       uncertainty=uncertainty, n_boot=n_boot, seed=seed, fit_zero=fit_zero,
                       max_nfev=max_nfev, limb_mass_kg=limb_mass_kg,
                       limb_com_m=None if limb_com_cm is None else limb_com_cm / 100,
                       gravity_model=gravity, weigh_angle_deg=weigh_angle_deg,
                       fit_mgl=fit_limb_weight)
    if auto_note:
        est.notes.insert(0, auto_note)
    for n in est.notes[1 if auto_note else 0:]:
        message(worded(n))
    for w in est.warnings:
        message(f"warning: {worded(w)}")
    if est.problems:
        for p in est.problems:
            message(f"problem: {worded(p)}")
        if not force:
            if as_json:
                rec = worded_record(est.to_dict())
                for k in ("E", "E_lo", "E_hi", "phi_deg", "phi_lo_deg", "phi_hi_deg", "d_cm",
                          "d_lo_cm", "d_hi_cm", "cov", "mgl_nm", "mgl_lo_nm", "mgl_hi_nm"):
                    if k in rec:
                        rec[k] = None
                typer.echo(json.dumps(rec, indent=2))
            import sys

            sys.stderr.write(f"error: these runs cannot pin E and φ ({len(est.problems)} "
                             "problem(s) above); nothing written (--force writes the numbers "
                             "anyway, marked identifiable = false)\n")
            raise typer.Exit(1)
        message("warning: --force: writing numbers the runs do not support")
    inputs = {}
    for p, s in zip(runs, sessions):
        inputs[public_file_name(p.name)] = getattr(s, "sha256", "") or file_sha256(p)
    prov = provenance(command="estimate-offset", inputs=inputs,
                      settings={"method": est.method, "loss": loss, "uncertainty": est.uncertainty,
                                "arm_length_cm": arm_length_cm, "angle_frame": angle_frame,
                                "min_reference_nm": est.min_reference_nm, "fit_zero": fit_zero,
                                "limb_mass_kg": limb_mass_kg, "limb_com_cm": limb_com_cm,
                                "gravity": est.gravity.get("model", gravity),
                                "weigh_angle_deg": weigh_angle_deg,
                                "fit_limb_weight": fit_limb_weight})
    if out is not None:
        est.to_calibration(prov).write(out)
    if plot is not None:
        _plot(est, plot)
    from isocorrect.cli.calibration_output import say_calibration

    say_calibration(lambda: worded_record(est.to_dict()),
                    lambda: render.calibration_report(est, bins), out, as_json)


def _plot(est, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from isocorrect.io.write import atomic_write

    a = np.degrees(est.alpha_used_rad)
    fig, ax = plt.subplots(figsize=(7, 4))
    step = max(1, a.size // 5000)
    ax.plot(a[::step], est.residual[::step], ".", ms=2, alpha=0.4, label="residual")
    rows = est.residual_table(12)
    ax.plot([(r["lo_deg"] + r["hi_deg"]) / 2 for r in rows], [r["mean"] for r in rows], "o-",
            color="k", label="binned mean")
    ax.axhline(0, color="grey", lw=0.8)
    ax.set_xlabel("arm angle α, deg (model frame)")
    ax.set_ylabel(f"model − measured, {est.residual_unit}")
    ax.set_title(f"{est.method}: E = {100 * est.E:.2f} %, φ = {est.phi_deg:.1f}°")
    ax.legend(loc="best")
    fig.tight_layout()
    fmt = path.suffix.lstrip(".").lower() or "png"

    def writer(tmp):
        fig.savefig(tmp, format=fmt, dpi=120)

    try:
        atomic_write(path, writer)
    finally:
        plt.close(fig)
