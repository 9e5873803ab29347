"""``isocorrect calibrate-photo``: write the page to click the points on a photo; and the
``estimate-offset --method points`` branch that reads the points file it saves."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import command_class, handle_errors, message, worded

HELP = (
    "Write one self-contained HTML page (no network; the photos embedded) to calibrate the "
    "offset from a side photo of the set-up: click the dynamometer axis, the pad and the joint "
    "centre, drag to refine, read E, φ and d with 95 % bounds, and save the calibration file "
    "'isocorrect apply --calibration' reads (and the points file 'isocorrect estimate-offset "
    "--method points' reads). See docs/photo-calibration.md. Exit codes: 0 ok; 1 bad input; "
    "2 usage error."
)
PAGE_NAME = "photo-calibration.html"


def register(app: typer.Typer) -> None:
    app.command("calibrate-photo", help=HELP, cls=command_class())(calibrate_photo)


@handle_errors
def calibrate_photo(
    photos: List[Path] = typer.Argument(..., help="Photos of the set-up (PNG, JPEG, GIF, WebP)."),
    arm_length_cm: float = typer.Option(..., "--arm-length-cm",
                                        help="Axis-to-pad distance l_e, cm (the photo's scale)."),
    out: Path = typer.Option(..., "--out", "-o", help="Folder to write the page into."),
    joint: str = typer.Option("knee", help="knee | ankle | elbow | shoulder (landmark help)."),
    side: str = typer.Option("right", help="right: lateral photo of a right limb (the subject "
                             "faces the image's right); left: of a left limb (mirrored)."),
    precision_px: Optional[float] = typer.Option(
        None, "--precision-px", help="Click precision, px (1 SD of each coordinate); default "
        "2 px per 1000 px of image."),
    level: bool = typer.Option(False, "--level", help="Ask for a level reference (two points "
                               "on a horizontal line) on each photo."),
    alpha_deg: Optional[List[float]] = typer.Option(
        None, "--alpha-deg", help="Arm angle of each photo, model frame, deg (repeat, in the "
        "order of the photos)."),
    condition: Optional[List[str]] = typer.Option(
        None, "--condition", help="rest | effort for each photo (repeat; one value for all)."),
) -> None:
    from isocorrect import __version__
    from isocorrect.calibrate.photo_page import build_page
    from isocorrect.errors import InputError, UsageError
    from isocorrect.io.inputs import check_regular
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.atomic import check_output_folder, output_set
    from isocorrect.io.write import atomic_write

    if not (math.isfinite(arm_length_cm) and arm_length_cm > 0):
        raise UsageError(f"--arm-length-cm {arm_length_cm:g}: must be a positive length")
    if precision_px is not None and not (math.isfinite(precision_px) and precision_px > 0):
        raise UsageError(f"--precision-px {precision_px:g}: must be positive")
    joint, side = joint.lower(), side.lower()
    if joint not in ("knee", "ankle", "elbow", "shoulder"):
        raise UsageError(f"--joint {joint}: use knee, ankle, elbow or shoulder")
    if side not in ("right", "left"):
        raise UsageError(f"--side {side}: use right or left")
    alphas = list(alpha_deg or [])
    if alphas and len(alphas) != len(photos):
        raise UsageError(f"--alpha-deg given {len(alphas)} times for {len(photos)} photos")
    conds = [c.lower() for c in (condition or [])]
    if len(conds) == 1:
        conds = conds * len(photos)
    if conds and (len(conds) != len(photos) or any(c not in ("rest", "effort") for c in conds)):
        raise UsageError("--condition: rest or effort, once for all photos or once per photo")
    check_output_folder(out)
    items = []
    for p in photos:
        if not os.path.lexists(p):
            raise InputError("photo not found", path=p)
        check_regular(p)  # a FIFO or device is refused before it is opened (never blocks)
        try:
            data = p.read_bytes()
        except FileNotFoundError:
            raise InputError("photo not found", path=p) from None
        except OSError as exc:
            raise InputError(f"cannot read photo: {exc.strerror}", path=p) from None
        items.append((public_file_name(p.name), data))
    try:
        html = build_page(items, arm_length_cm=arm_length_cm, joint=joint, side=side,
                          precision_px=precision_px, level=level, alpha_deg=alphas,
                          conditions=conds, version=__version__)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    target = out / PAGE_NAME
    with output_set(out):
        atomic_write(target, lambda tmp: tmp.write_text(html, encoding="utf-8"))
    typer.echo(str(target))
    message(f"wrote {target}: open it in a browser, click the points, save the calibration; "
            "then: isocorrect apply SESSION --calibration calibration.json")


def estimate_from_points(files: List[Path], *, arm_length_cm: float, out: Optional[Path],
                         as_json: bool, force: bool, angle_frame: Optional[str]) -> None:
    """``estimate-offset --method points``: the calibration from points files.

    Raises
    ------
    InputError, UsageError
        Unreadable points files, an export whose time range misses ``time_s``, a
        points file's ``arm_length_cm`` that disagrees with ``--arm-length-cm``.
    """
    from isocorrect.calibrate.photo_page.pointsfile import photo_points, read_points_file
    from isocorrect.calibrate.points import calibrate_points
    from isocorrect.errors import InputError, ParameterError, UsageError
    from isocorrect.io.privacy import public_file_name
    from isocorrect.io.write import check_output_path, file_sha256, provenance

    if out is not None:
        check_output_path(out, list(files))
        if out.suffix.lower() not in (".toml", ".json"):
            raise UsageError(f"--out {out}: use a .toml or .json name")
    photos, inputs = [], {}
    for f in files:
        specs, top = read_points_file(f)
        inputs[public_file_name(f.name)] = file_sha256(f)
        given = top.get("arm_length_cm")
        if isinstance(given, (int, float)) and abs(given - arm_length_cm) > 1e-6 * arm_length_cm:
            raise InputError(f"the points were clicked with arm_length_cm = {given:g} but "
                             f"--arm-length-cm is {arm_length_cm:g}", path=f)
        for spec in specs:
            alpha, src, ex_side = _from_export(spec, f, angle_frame, inputs)
            try:
                photos.append(photo_points(spec, alpha_deg=alpha, alpha_source=src,
                                           export_side=ex_side))
            except ParameterError as exc:
                raise InputError(exc.message, path=f, line=spec["line"]) from None
    try:
        res = calibrate_points(photos, arm_length_cm / 100.0)
    except ParameterError as exc:
        raise InputError(exc.message, path=files[0]) from None
    for w in res.warnings:
        message(f"warning: {worded(w)}")
    for p in res.problems:
        message(f"problem: {worded(p)}")
    if res.problems and not force:
        if as_json:
            typer.echo(json.dumps(points_record(res), indent=2))
        import sys

        sys.stderr.write(f"error: these points cannot pin E and φ ({len(res.problems)} "
                         "problem(s) above); nothing written (--force writes the numbers "
                         "anyway, marked identifiable = false)\n")
        raise typer.Exit(1)
    prov = provenance(command="estimate-offset", inputs=inputs,
                      settings={"method": "points", "arm_length_cm": arm_length_cm,
                                "angle_frame": angle_frame, "condition": res.chosen.condition})
    if out is not None:
        res.to_calibration(prov).write(out)
    from isocorrect.cli.estimate_offset_cmd import say_calibration

    say_calibration(lambda: points_record(res), lambda: points_report(res), out, as_json)


def _from_export(spec, points_path: Path, angle_frame, inputs):
    """α at ``time_s`` and the stated side from the photo's export, if it names one."""
    if spec.get("export") is None:
        return None, "given", None
    from isocorrect.calibrate.runs import read_run
    from isocorrect.errors import InputError
    from isocorrect.io.privacy import public_file_name

    path = Path(spec["export"])
    if not path.is_absolute():
        path = points_path.parent / path
    sess = read_run(path, angle_frame=spec.get("angle_frame") or angle_frame)
    inputs[public_file_name(path.name)] = sess.sha256 or ""
    side = sess.metadata.get("side")
    t = spec.get("time_s")
    if t is None:
        if spec.get("alpha_deg") is None:
            raise InputError(f"{spec['name']}: an export is named but no time_s (the moment "
                             "of the photo) nor alpha_deg", path=points_path, line=spec["line"])
        return None, "given", side
    import numpy as np

    ts = sess.time_s
    if not ts[0] <= t <= ts[-1]:
        raise InputError(f"{spec['name']}: time_s = {t:g} s is outside the export "
                         f"({ts[0]:g}–{ts[-1]:g} s)", path=points_path, line=spec["line"])
    alpha = float(np.degrees(np.interp(t, ts, sess.alpha_rad)))
    return alpha, "export", side


def points_report(res) -> str:
    """The human-readable report of ``estimate-offset --method points``."""
    lines = []

    def block(title, o, indent=""):
        iv = o.intervals()
        e = (f"{100 * o.E:.2f} %   [{100 * iv['E'][0]:.2f}, {100 * iv['E'][1]:.2f}]"
             + ("   (E ≈ 0)" if o.near_zero else ""))
        phi = ("no direction (E ≈ 0)" if o.near_zero else
               f"{o.phi_deg:.1f}°   [{iv['phi_deg'][0]:.1f}, {iv['phi_deg'][1]:.1f}]")
        lines.extend([f"{indent}{title}",
                      f"{indent}  E      {e}",
                      f"{indent}  d      {o.d_cm:.2f} cm  [{iv['d_cm'][0]:.2f}, "
                      f"{iv['d_cm'][1]:.2f}]",
                      f"{indent}  phi    {phi}"])

    c = res.chosen
    lines.append(f"method       points ({sum(len(g.photos) for g in res.groups.values())} "
                 f"photo(s); 95 % bounds from the point precision; l_e = "
                 f"{100 * c.arm_length_m:.1f} cm)")
    block(f"calibration: {c.condition} photos (model frame: x the direction the subject "
          "faces, y up, counter-clockwise)", c)
    for cond, g in res.groups.items():
        spread = f", joint centres up to {g.spread_cm:.2f} cm apart" if len(g.photos) > 1 else ""
        lines.append("")
        lines.append(f"{cond}: {len(g.photos)} photo(s){spread}"
                     + (f"; χ² = {g.chi2:.1f} on {g.dof} dof" if g.dof else ""))
        for p in g.photos:
            block(f"{p.name}  (α = {p.alpha_deg:.1f}° from {p.alpha_source})", p, "  ")
    return "\n".join(lines)


def points_record(res) -> dict:
    """The ``--json`` record of a :class:`~isocorrect.calibrate.points.PointsResult`: the
    chosen offset, each condition's pooled offset and each photo."""
    def offset(o) -> dict:
        iv = o.intervals()
        return {"E": o.E, "E_lo": iv["E"][0], "E_hi": iv["E"][1], "phi_deg": o.phi_deg,
                "phi_lo_deg": iv["phi_deg"][0], "phi_hi_deg": iv["phi_deg"][1],
                "d_cm": o.d_cm, "d_lo_cm": iv["d_cm"][0], "d_hi_cm": iv["d_cm"][1],
                "cov": o.cov.tolist(), "E_near_zero": o.near_zero}
    groups = {}
    for cond, g in res.groups.items():
        groups[cond] = {**offset(g), "n_photos": len(g.photos), "chi2": g.chi2, "dof": g.dof,
                        "p_value": g.p_value, "widened": g.widened, "spread_cm": g.spread_cm,
                        "photos": [{**offset(p), "name": p.name, "alpha_deg": p.alpha_deg,
                                    "alpha_se_deg": p.alpha_se_deg,
                                    "alpha_source": p.alpha_source} for p in g.photos]}
    mv = res.movement_cm()
    return {"method": "points", **offset(res.chosen), "condition": res.chosen.condition,
            "arm_length_m": res.chosen.arm_length_m, "interval_level": 0.95,
            "identifiable": res.identifiable, "problems": [worded(p) for p in res.problems],
            "warnings": [worded(w) for w in res.warnings], "groups": groups,
            "movement_effort_minus_rest_cm": None if mv is None else list(mv)}
