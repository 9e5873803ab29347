"""``isocorrect estimate-offset``: calibrate E and φ from calibration runs."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import handle_errors, message, parse_pairs

HELP = (
    "Estimate the joint-centre offset (E = d/l_e and direction φ) from calibration runs and "
    "write the calibration file that 'isocorrect apply --calibration' reads. Methods: "
    "reference (reading vs a known reference torque), limb-angle (a measured limb angle β), "
    "gravity (a slow passive sweep with the ergometer's gravity correction off), auto (picks "
    "from the columns present and says which). Several runs (e.g. one file per isometric "
    "angle) combine into one fit. Exit codes: 0 ok; 1 bad input, fit failed, or the runs "
    "cannot pin E and φ (nothing is written unless --force); 2 usage error."
)


def register(app: typer.Typer) -> None:
    app.command("estimate-offset", help=HELP)(estimate_offset)


@handle_errors
def estimate_offset(
    runs: List[Path] = typer.Argument(..., help="Calibration run files (combined into one fit)."),
    method: str = typer.Option("auto", help="auto | reference | limb-angle | gravity | points "
                               "(points files of photos: see calibrate-photo)."),
    arm_length_cm: float = typer.Option(..., "--arm-length-cm",
                                        help="Axis-to-pad distance l_e, cm (d = E·l_e)."),
    angle_frame: Optional[str] = typer.Option(
        None, "--angle-frame", help="Angle frame of the files (model, knee, contrex-knee, elbow, ankle, or 'sign,zero'); "
        "φ is reported in the model frame reached through it."),
    column: Optional[List[str]] = typer.Option(None, "--column", metavar="ROLE=NAME",
                                               help="Map a file column to a role."),
    out: Optional[Path] = typer.Option(None, "--out", "-o",
                                       help="Calibration file to write (.toml or .json)."),
    as_json: bool = typer.Option(False, "--json", help="Print the result as JSON on stdout."),
    loss: str = typer.Option("linear", help="linear | soft_l1 | huber | cauchy (robust)."),
    f_scale_nm: Optional[float] = typer.Option(
        None, "--f-scale", help="Residual scale of a robust loss (default 3 × noise floor)."),
    min_reference_nm: Optional[float] = typer.Option(
        None, "--min-reference-nm", help="Reference method: ignore samples with |C_ref| below "
        "this (default 10 % of the 99th percentile, at least 1 N·m)."),
    uncertainty: str = typer.Option("ess", help="ess (effective sample size) | bootstrap "
                                    "(moving-block bootstrap)."),
    n_boot: int = typer.Option(200, "--bootstrap", help="Bootstrap replicates."),
    seed: int = typer.Option(0, help="Bootstrap random seed."),
    fit_zero: bool = typer.Option(False, "--fit-zero",
                                  help="Limb-angle: also fit a zero offset of the β channel."),
    force: bool = typer.Option(False, "--force", help="Write the file even when the runs cannot "
                               "pin E and φ (marked identifiable = false)."),
    plot: Optional[Path] = typer.Option(None, "--plot", help="PNG of residual against angle."),
    bins: int = typer.Option(8, help="Angle bins of the residual table."),
    max_nfev: Optional[int] = typer.Option(None, "--max-nfev", hidden=True,
                                           help="Evaluation budget per start (advanced)."),
    limb_mass_kg: Optional[float] = typer.Option(
        None, "--limb-mass-kg", help="Reference method: mass of the limb on the pad, kg (with "
        "--limb-com-cm). The fit then models its weight and the gravity residual the "
        "ergometer's own weighing leaves with the offset present."),
    limb_com_cm: Optional[float] = typer.Option(
        None, "--limb-com-cm", help="Joint centre to the limb's centre of mass, cm."),
    gravity: Optional[str] = typer.Option(
        None, "--gravity", help="What the ergometer did about gravity in the runs: none "
        "(weight left in the reading) | perfect | weigh (one-angle weighing, "
        "--weigh-angle-deg). Default as apply: none when the files say they are not "
        "gravity-corrected, perfect otherwise."),
    weigh_angle_deg: Optional[float] = typer.Option(
        None, "--weigh-angle-deg", help="Arm angle of the ergometer's weighing (--gravity "
        "weigh), model frame, deg."),
    fit_limb_weight: bool = typer.Option(
        False, "--fit-limb-weight", help="Reference method: fit m·g·l_G as well (needs holds "
        "at several torque levels or a wide range; refused when it is entangled with E)."),
) -> None:
    import json
    import math

    from isocorrect.calibrate.estimate import estimate_offset as run_estimate
    from isocorrect.calibrate.runs import read_runs
    from isocorrect.errors import UsageError
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import check_output_path, file_sha256, provenance

    if not (arm_length_cm > 0 and math.isfinite(arm_length_cm)):
        raise UsageError(f"--arm-length-cm {arm_length_cm:g}: must be a positive length")
    if method.lower() == "points":  # clicked points (photos, motion capture): a closed form
        from isocorrect.cli.calibrate_photo_cmd import estimate_from_points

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
        if out.suffix.lower() not in (".toml", ".json"):
            raise UsageError(f"--out {out}: use a .toml or .json name")
    if plot is not None:
        check_output_path(plot, list(runs))
    sessions = read_runs(runs, angle_frame=angle_frame, columns=parse_pairs(column, "--column"))
    for s in sessions:
        for w in getattr(s, "warnings", []) or []:
            message(f"warning: {s.source}: {w}")
    method = method.lower()
    auto_note = None
    if method == "auto":
        from isocorrect.calibrate.estimate import choose_method

        method, why = choose_method(sessions)
        auto_note = f"method: {method} (auto: {why})"
        message(auto_note)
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
        message(n)
    for w in est.warnings:
        message(f"warning: {w}")
    if est.problems:
        for p in est.problems:
            message(f"problem: {p}")
        if not force:
            if as_json:
                rec = est.to_dict()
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
    if as_json:
        rec = est.to_dict()
        if out is not None:
            rec["calibration_file"] = str(out)
        typer.echo(json.dumps(rec, indent=2))
    else:
        typer.echo(report(est, bins))
    if out is not None:
        message(f"wrote {out}")
        message(f"next: isocorrect apply SESSION --calibration {out}")
    else:
        message("nothing written: add -o calibration.toml to keep this calibration for "
                "'isocorrect apply --calibration'")


def report(est, bins: int = 8) -> str:
    """The human-readable report."""
    u = est.residual_unit
    E_lo, E_hi = est.E_interval
    d_lo, d_hi = est.d_interval_cm
    p_lo, p_hi = est.phi_interval_deg
    lines = [
        f"method       {est.method} ({est.n_samples} samples, {est.n_eff:.0f} effective; "
        f"95 % intervals by {est.uncertainty})",
        f"E            {100 * est.E:.2f} %   [{100 * E_lo:.2f}, {100 * E_hi:.2f}]",
        f"d            {est.d_cm:.2f} cm  [{d_lo:.2f}, {d_hi:.2f}]   (l_e = "
        f"{100 * est.arm_length_m:.1f} cm)",
        f"phi          {est.phi_deg:.1f}°   [{p_lo:.1f}, {p_hi:.1f}]   (model frame: x horizontal, "
        "y up, counter-clockwise)",
        f"in words     {est.anatomy_words()}",
        "             (knee set-up: +x anterior = direction the extended shank points, "
        "+y superior)",
    ]
    if est.mgl_nm is not None:
        lo, hi = est.mgl_interval_nm
        lines.append(f"m·g·l_G      {est.mgl_nm:.3f} N·m  [{lo:.3f}, {hi:.3f}]")
    g = est.gravity
    if g:
        from isocorrect.calibrate.estimate import GRAVITY_WORDS
    if g.get("modelled"):
        words = GRAVITY_WORDS[g["model"]]
        if g["model"] == "weigh":
            words += f" at {g['weigh_angle_deg']:g}°"
        if g.get("fitted"):
            lines.append(f"gravity      m·g·l_G fitted; {words}")
        else:
            lines.append(f"gravity      limb {g['limb_mass_kg']:g} kg at "
                         f"{100 * g['limb_com_m']:g} cm (m·g·l_G = {g['mgl_nm']:.2f} N·m, held)")
            lines.append(f"             {words}")
    elif g:
        lines.append("gravity      NOT modelled (no --limb-mass-kg/--limb-com-cm): a "
                     f"{g['example_limb_mass_kg']:g} kg limb at {100 * g['example_limb_com_m']:g} cm")
        lines.append(f"             would leave up to {g['example_peak_nm']:.2g} N·m and move E by "
                     f"{100 * g['example_dE']:+.2f} % points, φ by {g['example_dphi_deg']:+.1f}°")
        lines.append(f"             (assuming {GRAVITY_WORDS[g['example_model']]})")
    lines.append(f"corr(E, φ)   {est.correlation:+.3f}")
    ratio = est.residual_rms / est.noise_floor if est.noise_floor > 0 else float("nan")
    lines.append(f"residual     RMS {est.residual_rms:.3g} {u}; noise floor {est.noise_floor:.3g} "
                 f"{u} (ratio {ratio:.2f})")
    lines.append("")
    lines.append(f"residual (model − measured, {u}) by arm angle:")
    lines.append(f"  {'angle, deg':>16}  {'n':>6}  {'mean':>9}  {'rms':>9}")
    for row in est.residual_table(bins):
        lines.append(f"  {row['lo_deg']:7.1f} … {row['hi_deg']:6.1f}  {row['n']:6d}  "
                     f"{row['mean']:+9.3f}  {row['rms']:9.3f}")
    return "\n".join(lines)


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
