"""How ``estimate-offset`` gives an estimate: on stdout, and on stderr where its calibration
file went; and its ``--method points`` (the calibration from points clicked on the page
``calibrate-photo`` writes), kept apart from both command modules so that neither imports
the other."""

from __future__ import annotations

import json
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import message, worded


def say_calibration(record, report, out: Optional[Path], as_json: bool) -> None:
    """An estimate on stdout (``record()`` as JSON, or the ``report()`` text) and, on stderr,
    where the calibration file went and the next command."""
    if as_json:
        rec = record()
        if out is not None:
            rec["calibration_file"] = str(out)
        typer.echo(json.dumps(rec, indent=2))
    else:
        typer.echo(report())
    if out is not None:
        message(f"wrote {out}")
        message(f"next: isocorrect apply SESSION --calibration {out}")
    else:
        message("nothing written: add -o calibration.toml to keep this calibration for "
                "'isocorrect apply --calibration'")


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
