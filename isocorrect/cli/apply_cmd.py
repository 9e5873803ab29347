"""``isocorrect apply``: correct sessions (one file, several, or whole folders)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli.common import (STATE, err_console, handle_errors, message, out_console,
                                   parse_pairs, parse_set, register_inputs,
                                   wide_when_piped)

HELP = (
    "Correct recorded torque for the joint-axis offset (and gravity, inertia, strap, friction): "
    "corrected torque per sample with error bounds, and per repetition peak torque, angle of "
    "peak, work and power, raw and corrected. INPUT may be files or folders (recursed; outputs "
    "mirror the tree under --out). Give the offset with --calibration FILE, or --offset-cm with "
    "--arm-length-cm and --phi-deg (or --E). Exit codes: 0 ok, 1 some file failed, 2 usage error."
)


def register(app: typer.Typer) -> None:
    app.command("apply", help=HELP)(apply)


@handle_errors
def apply(
    inputs: List[Path] = typer.Argument(..., metavar="INPUT...", help="Session files or folders."),
    calibration: Optional[Path] = typer.Option(None, "--calibration", help="Calibration file from 'isocorrect estimate-offset' (E, φ and their covariance)."),
    offset_cm: Optional[float] = typer.Option(None, "--offset-cm", help="Offset d of the joint centre from the axis, cm."),
    arm_length_cm: Optional[float] = typer.Option(None, "--arm-length-cm", help="Axis-to-pad distance l_e, cm."),
    phi_deg: Optional[float] = typer.Option(None, "--phi-deg", help="Direction of the joint centre from the axis, model frame, deg."),
    e_rel: Optional[float] = typer.Option(None, "--E", help="Relative offset E = d/l_e (instead of --offset-cm)."),
    offset_sd_cm: Optional[float] = typer.Option(None, "--offset-sd-cm", help="SD of the offset, cm."),
    e_sd: Optional[float] = typer.Option(None, "--E-sd", help="SD of E."),
    phi_sd_deg: Optional[float] = typer.Option(None, "--phi-sd-deg", help="SD of φ, deg."),
    limb_mass_kg: Optional[float] = typer.Option(None, "--limb-mass-kg", help="Limb (segment + foot) mass, kg."),
    limb_mass_sd_kg: Optional[float] = typer.Option(None, "--limb-mass-sd-kg", help="SD of the limb mass, kg."),
    limb_com_cm: Optional[float] = typer.Option(None, "--limb-com-cm", help="Joint centre to limb centre of mass, cm."),
    limb_com_sd_cm: Optional[float] = typer.Option(None, "--limb-com-sd-cm", help="SD of the centre of mass, cm."),
    body_mass_kg: Optional[float] = typer.Option(None, "--body-mass-kg", help="Body mass, kg: limb mass, COM and inertia from --anthropometry."),
    anthropometry: str = typer.Option("dempster-winter:leg-foot", "--anthropometry", help="Segment table TABLE:SEGMENT (Dempster via Winter 2009, Table 4.1): leg-foot, leg, thigh, forearm-hand, forearm, upper-arm, total-arm."),
    segment_length_cm: Optional[float] = typer.Option(None, "--segment-length-cm", help="Segment length for the table (knee: femoral condyle to malleolus), cm."),
    height_cm: Optional[float] = typer.Option(None, "--height-cm", help="Body height, cm (segment length from it when not measured)."),
    gravity: Optional[str] = typer.Option(None, "--gravity", help="What the ergometer did about gravity: none (limb weight added back from --limb-mass-kg) | perfect | weigh | table. 'table' uses the file's own per-degree table: a file that is not gravity-corrected (CON-TREX 'gravity off') has the table removed from its reading, C = (R - table)/V, no limb mass needed; a file corrected by its table keeps R = M - table and needs the limb. Default: the table removed when the file is not corrected and holds one; none when it is not corrected (warns if no limb mass: the weight stays in the torque); perfect otherwise (warns when the file does not say)."),
    weigh_angle_deg: Optional[float] = typer.Option(None, "--weigh-angle-deg", help="Arm angle of the ergometer's weighing (--gravity weigh), model frame, deg."),
    effects: Optional[str] = typer.Option(None, "--effects", help="More effects: strap,friction,inertia (parameters with --set)."),
    set_: Optional[List[str]] = typer.Option(None, "--set", metavar="NAME=VALUE", help="Any effect parameter, e.g. --set strap_k_n_per_m=500."),
    noise_nm: Optional[float] = typer.Option(None, "--noise-nm", help="Sensor-noise SD, N·m (default: estimated from each file)."),
    level: float = typer.Option(0.95, "--level", help="Coverage of the error bounds."),
    angle_frame: Optional[str] = typer.Option(None, "--angle-frame", help="Angle frame preset or 'sign,zero' (passed to the reader)."),
    column: Optional[List[str]] = typer.Option(None, "--column", metavar="ROLE=NAME", help="Column for a role (time, angle, velocity, torque...)."),
    unit: Optional[List[str]] = typer.Option(None, "--unit", metavar="ROLE=UNIT", help="Unit for a role, overriding the header."),
    out: Optional[str] = typer.Option(None, "--out", "-o", help="Output file (one input), or folder (ends with '/', exists, or several inputs); '-' writes the samples to stdout."),
    fmt: Optional[str] = typer.Option(None, "--format", help="csv | parquet (default from the extension; csv for folders)."),
    json_: bool = typer.Option(False, "--json", help="Machine summary (JSON) on stdout."),
    force: bool = typer.Option(False, "--force", help="Redo every file of a batch, also those whose outputs are current (newer than the input, same input hash, settings and version in their provenance)."),
    workers: int = typer.Option(1, "--workers", "-j", help="Worker processes for folders and several files."),
    glob: Optional[List[str]] = typer.Option(None, "--glob", help="File-name pattern for folders (repeatable); default: readable extensions."),
    show_personal: bool = typer.Option(False, "--show-personal", help="Keep a personal prefix of the input's file name (a Cybex export's subject name) in messages, the summary, the provenance and the output file names. Without it that prefix is left out everywhere."),
) -> None:
    from isocorrect.errors import UsageError

    _tune_malloc()
    settings = build_settings(
        calibration=calibration, offset_cm=offset_cm, arm_length_cm=arm_length_cm,
        phi_deg=phi_deg, e_rel=e_rel, offset_sd_cm=offset_sd_cm, e_sd=e_sd,
        phi_sd_deg=phi_sd_deg, limb_mass_kg=limb_mass_kg, limb_mass_sd_kg=limb_mass_sd_kg,
        limb_com_cm=limb_com_cm, limb_com_sd_cm=limb_com_sd_cm, body_mass_kg=body_mass_kg,
        anthropometry=anthropometry, segment_length_cm=segment_length_cm, height_cm=height_cm,
        gravity=gravity, weigh_angle_deg=weigh_angle_deg, effects=effects, set_=set_,
        noise_nm=noise_nm, level=level, angle_frame=angle_frame,
        columns=parse_pairs(column, "--column"), units=parse_pairs(unit, "--unit"))
    settings.include_personal = show_personal
    if fmt is not None and fmt.lower() not in ("csv", "parquet"):
        raise UsageError(f"--format {fmt!r}: choose csv or parquet")
    stdin = [p for p in inputs if str(p) == "-"]
    if stdin and len(inputs) > 1:
        raise UsageError("'-' (standard input) must be the only input")
    for p in inputs:
        if str(p) == "-" or os.path.isdir(p):
            continue
        from isocorrect.io.inputs import check_regular

        if len(inputs) == 1:
            check_regular(p)  # a FIFO or device is refused before anything opens it
        elif not _listed(p):
            from isocorrect.errors import InputError

            raise InputError("no such file or folder", path=p)
    out_is_dir = out is not None and out.endswith(("/", "\\"))
    out_path = None if out is None else Path(out)
    batch = len(inputs) > 1 or any(os.path.isdir(p) for p in inputs)
    if batch:
        out = out_path if out != "-" else "-"
        code = _run_batch(inputs, settings, out=out, fmt=fmt, json_=json_, force=force,
                          workers=workers, glob=glob)
        raise typer.Exit(code)
    _run_single(inputs[0], settings, out=out_path, out_is_dir=out_is_dir, fmt=fmt, json_=json_,
                force=force)


def _listed(p) -> bool:
    """False only when ``p`` is certainly absent (any other problem fails that file alone)."""
    try:
        os.lstat(p)
    except FileNotFoundError:
        return False
    except OSError:
        pass
    return True


def _tune_malloc() -> None:
    """Keep freed memory for reuse (glibc): a correction allocates and drops many
    large arrays, and returning each to the system makes the next one page-fault
    afresh. Saves about a third of the time on a million rows; no-op elsewhere."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD: large arrays from the heap
        libc.mallopt(-1, 1 << 31)  # M_TRIM_THRESHOLD: do not hand freed memory back at once
        libc.mallopt(-2, 1 << 26)  # M_TOP_PAD: grow the heap in 64 MB steps
    except (OSError, AttributeError):
        pass


# -- settings from the options ------------------------------------------------------

def build_settings(*, calibration, offset_cm, arm_length_cm, phi_deg, e_rel, offset_sd_cm,
                   e_sd, phi_sd_deg, limb_mass_kg, limb_mass_sd_kg, limb_com_cm,
                   limb_com_sd_cm, body_mass_kg, anthropometry, segment_length_cm, height_cm,
                   gravity, weigh_angle_deg, effects, set_, noise_nm, level, angle_frame,
                   columns, units):
    """Turn command-line options into :class:`~isocorrect.correct.apply.ApplySettings`.

    Raises
    ------
    UsageError, ParameterError
        Conflicting or missing options, values out of range (checked before
        any file is read).
    """
    import numpy as np

    from isocorrect.correct.apply import ApplySettings
    from isocorrect.errors import ParameterError, UsageError
    from isocorrect.model import Model

    params: dict = {}
    sd: dict = {}
    blocks: list = []
    notes: list[str] = []
    cal_frame = None
    manual = offset_cm is not None or e_rel is not None
    if calibration is not None and manual:
        raise UsageError("give the offset either with --calibration or with --offset-cm/--E, not both")
    if offset_cm is not None and e_rel is not None:
        raise UsageError("give either --offset-cm (with --arm-length-cm) or --E, not both")
    arm_m = None if arm_length_cm is None else arm_length_cm / 100.0
    if arm_m is not None and not arm_m > 0:
        raise ParameterError(f"--arm-length-cm {arm_length_cm:g}: the arm length must be positive")
    if calibration is not None:
        try:
            from isocorrect.calibrate.schema import load_calibration
        except ImportError:  # pragma: no cover
            raise UsageError("--calibration needs isocorrect.calibrate, which is not installed")
        if phi_deg is not None:
            raise UsageError("--phi-deg conflicts with --calibration (the file holds φ)")
        cal = load_calibration(calibration)
        E, phi, cov = float(cal.E), float(cal.phi_deg), np.asarray(cal.cov, float)
        arm_cal = float(cal.arm_length_m)
        if arm_m is not None and abs(arm_m - arm_cal) > 1e-9:
            # the joint centre stays where it is: E scales with 1 / l_e
            k = arm_cal / arm_m
            E *= k
            cov = cov * np.array([[k * k, k], [k, 1.0]])
            notes.append(f"E rescaled from the calibration's arm length {arm_cal * 100:g} cm "
                         f"to {arm_m * 100:g} cm")
        else:
            arm_m = arm_cal
        params.update(E=E, phi_deg=phi, arm_length_m=arm_m)
        if e_sd is not None or phi_sd_deg is not None or offset_sd_cm is not None:
            raise UsageError("the SDs of E and φ come from --calibration; do not also give "
                             "--E-sd/--phi-sd-deg/--offset-sd-cm")
        blocks.append((("E", "phi_deg"), cov))
        if angle_frame is None and getattr(cal, "angle_frame", None):
            cal_frame = None if cal.angle_frame in ("model", "") else cal.angle_frame
            if cal_frame:
                notes.append(f"the calibration's angle frame {cal_frame} is used for plain "
                             "tables without a frame of their own; vendor exports are read in "
                             "their own frames (φ is in the model frame either way)")
        elif angle_frame is not None and cal.angle_frame and angle_frame != cal.angle_frame:
            # φ is in the model frame whatever the files' frames: a calibration made on one
            # machine applies to files read in another frame
            notes.append(f"--angle-frame {angle_frame} differs from the calibration run's frame "
                         f"{cal.angle_frame}; φ is in the model frame either way")
        notes.append(f"offset from {Path(calibration).name} ({cal.method}): "
                     f"E = {E:.4f}, φ = {phi:.1f}°")
        if not getattr(cal, "identifiable", True):
            notes.append("the calibration says its data could not pin E and φ")
    elif manual:
        if phi_deg is None:
            raise UsageError("--phi-deg is needed with --offset-cm/--E (direction of the joint "
                             "centre from the axis, model frame)")
        if offset_cm is not None:
            if arm_m is None:
                raise UsageError("--offset-cm needs --arm-length-cm (E = offset / arm length)")
            E = offset_cm / 100.0 / arm_m
        else:
            E = float(e_rel)
            if arm_m is None:
                arm_m = 0.40
                notes.append("arm length not given: 40 cm assumed (matters only for strap "
                             "and friction)")
        params.update(E=E, phi_deg=float(phi_deg), arm_length_m=arm_m)
        if offset_sd_cm is not None and e_sd is not None:
            raise UsageError("give either --offset-sd-cm or --E-sd, not both")
        if offset_sd_cm is not None:
            sd["E"] = offset_sd_cm / 100.0 / arm_m
        if e_sd is not None:
            sd["E"] = e_sd
        if phi_sd_deg is not None:
            sd["phi_deg"] = phi_sd_deg
    else:
        raise UsageError("give the offset: --calibration FILE, or --offset-cm D --arm-length-cm "
                         "L --phi-deg PHI (or --E with --phi-deg); --E 0 --phi-deg 0 for none")

    # limb
    if body_mass_kg is not None:
        from isocorrect.correct.anthropometry import get_segment, segment_parameters

        seg = segment_parameters(
            body_mass_kg, anthropometry,
            segment_length_m=None if segment_length_cm is None else segment_length_cm / 100.0,
            height_m=None if height_cm is None else height_cm / 100.0)
        if limb_mass_kg is None:
            params["limb_mass_kg"] = seg["limb_mass_kg"]
            sd.setdefault("limb_mass_kg", seg["limb_mass_sd_kg"])
        if limb_com_cm is None:
            if "limb_com_m" not in seg:
                raise UsageError("--body-mass-kg needs --segment-length-cm or --height-cm for "
                                 "the centre of mass (or give --limb-com-cm)")
            params["limb_com_m"] = seg["limb_com_m"]
            sd.setdefault("limb_com_m", seg["limb_com_sd_m"])
        if "limb_inertia_kgm2" in seg:
            seg_inertia = seg["limb_inertia_kgm2"]
        else:
            seg_inertia = None
        # body data are personal: keep only the derived limb values and the table's name
        notes.append(f"limb from the {get_segment(anthropometry).name} row of Dempster via "
                     "Winter (2009) Table 4.1 (SD 10 % mass, 5 % COM unless given)")
    else:
        seg_inertia = None
    if limb_mass_kg is not None:
        params["limb_mass_kg"] = limb_mass_kg
    if limb_com_cm is not None:
        params["limb_com_m"] = limb_com_cm / 100.0
    if limb_mass_sd_kg is not None:
        sd["limb_mass_kg"] = limb_mass_sd_kg
    if limb_com_sd_cm is not None:
        sd["limb_com_m"] = limb_com_sd_cm / 100.0
    if "limb_mass_kg" in params and "limb_com_m" not in params:
        raise UsageError("--limb-mass-kg needs --limb-com-cm (distance joint centre → limb "
                         "centre of mass)")
    if weigh_angle_deg is not None:
        params["weigh_angle_deg"] = weigh_angle_deg
        if gravity is None:
            gravity = "weigh"
    extra_effects = tuple(e.strip().lower() for e in (effects or "").replace("+", ",").split(",")
                          if e.strip())
    for e in extra_effects:
        if e in ("offset", "gravity"):
            raise UsageError(f"--effects {e}: offset and gravity are set by their own options")
    given = parse_set(set_)
    for name in given:
        if name in DEDICATED:
            raise UsageError(f"--set {name}=…: {name} has its own option ({DEDICATED[name]}); "
                             "give it there")
    params.update(given)
    if any(k in sd for k in ("limb_mass_kg", "limb_com_m")) and "limb_mass_kg" not in params:
        raise UsageError("--limb-mass-sd-kg/--limb-com-sd-cm need the limb: give --limb-mass-kg "
                         "and --limb-com-cm (or --body-mass-kg)")
    if "inertia" in extra_effects and "limb_inertia_kgm2" not in params and seg_inertia:
        params["limb_inertia_kgm2"] = seg_inertia
    if gravity is not None:
        gravity = gravity.strip().lower()
        if gravity not in CLI_GRAVITY:
            # table_in_reading is chosen by 'table' itself, only for a file that is not
            # gravity-corrected: asked for directly it could remove a table twice
            raise ParameterError(f"--gravity {gravity!r}: choose none, perfect, weigh or table "
                                 "('table' removes the file's own table from the reading by "
                                 "itself when the file is not gravity-corrected)")
    cal_sha = None
    if calibration is not None:
        from isocorrect.io.write import file_sha256

        cal_sha = file_sha256(calibration)
    # how each value was typed, for the words of the implausible-value warnings
    sources = {}
    if offset_cm is not None:
        sources["E"] = f"--offset-cm {offset_cm:g} with --arm-length-cm {arm_length_cm:g}"
    elif e_rel is not None:
        sources["E"] = f"--E {e_rel:g}"
    elif calibration is not None:
        sources["E"] = f"the calibration {Path(calibration).name}"
    if body_mass_kg is not None:
        for k in ("limb_mass_kg", "limb_com_m", "limb_inertia_kgm2"):
            sources[k] = f"--body-mass-kg {body_mass_kg:g} and the {anthropometry} table"
        if limb_mass_kg is not None:
            sources.pop("limb_mass_kg")
        if limb_com_cm is not None:
            sources.pop("limb_com_m")
        if "limb_inertia_kgm2" in given:
            sources.pop("limb_inertia_kgm2")
    settings = ApplySettings(params=params, sd=sd, blocks=blocks, effects=extra_effects,
                             gravity=gravity, noise_nm=noise_nm, level=level,
                             columns=columns, angle_frame=angle_frame, units=units, notes=notes,
                             calibration_sha256=cal_sha, sources=sources,
                             calibration_angle_frame=cal_frame)
    # check every value now, before any file is read
    check = dict(params)
    g = gravity or "perfect"
    has_mass = float(check.get("limb_mass_kg", 0) or 0) > 0
    if g == "weigh" and not has_mass:
        raise ParameterError(f"--gravity {g} needs --limb-mass-kg and --limb-com-cm")
    # the same effects as the per-file model (gravity only where it is used), so that an
    # error names the model the user asked for; the table itself comes with each file
    with_gravity = "limb_mass_kg" in check or g != "perfect"
    fx = ["offset", *(["gravity"] if with_gravity else []), *extra_effects]
    if with_gravity:
        check["gravity_model"] = "perfect" if g.startswith("table") else g
    else:
        for k in ("limb_mass_kg", "limb_com_m", "weigh_angle_deg"):
            check.pop(k, None)
    m = Model(fx, **check)
    unc = settings.uncertainty()
    from isocorrect.correct.uncertainty import parameter_steps

    parameter_steps(m, unc)
    return settings


#: What ``--gravity`` accepts (the ergometer's gravity models a user states).
CLI_GRAVITY = ("none", "perfect", "weigh", "table")

#: Parameters with a dedicated option (``--set`` refuses them: no silent override).
DEDICATED = {
    "E": "--E or --offset-cm with --arm-length-cm, or --calibration",
    "phi_deg": "--phi-deg, or --calibration",
    "arm_length_m": "--arm-length-cm",
    "limb_mass_kg": "--limb-mass-kg or --body-mass-kg",
    "limb_com_m": "--limb-com-cm or --body-mass-kg with a segment length",
    "weigh_angle_deg": "--weigh-angle-deg",
    "gravity_model": "--gravity",
    "gravity_table": "--gravity table: the table comes from each file",
}


# -- one file -----------------------------------------------------------------------------

def _fmt(x, nd=1):
    import math

    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def _gravity_text(gravity_model, p) -> str:
    """The gravity part of the model line."""
    if gravity_model == "table_in_reading":
        return ", gravity: the file's own table removed from the reading (no limb mass used)"
    mass = float(p.get("limb_mass_kg", 0.0) or 0.0)
    if not gravity_model or (gravity_model == "perfect" and mass <= 0):
        return ", gravity perfect (the ergometer removed the limb's weight: none modelled)"
    if mass <= 0:
        return f", gravity {gravity_model}, no limb mass (the limb's weight is not removed)"
    return (f", limb {mass:.2f} kg at {p['limb_com_m'] * 100:.1f} cm, gravity "
            f"{gravity_model}")


def _print_result(res, console) -> None:
    s = res.summary
    p = s["model"]["params"]
    unc = s["uncertainty"]
    sdv = unc.get("sd", {})
    head = (f"{s['input']}: {s['n_samples']} samples at {s['sampling_rate_hz']:.0f} Hz, "
            f"dialect {s['dialect']}, angle frame {s['frame'].get('name', 'model')}")
    console.print(head)
    console.print(
        f"model {'+'.join(s['model']['effects'])}: E = {p['E']:.4f}"
        + (f" ± {_sd(sdv['E'], 4)}" if "E" in sdv else "")
        + f", φ = {p['phi_deg']:.1f}°" + (f" ± {_sd(sdv['phi_deg'], 1)}°" if "phi_deg" in sdv
                                          else "")
        + _gravity_text(s["gravity_model"], p)
        + f"; correction factor {s['correction_factor_range'][0]:.3f}–"
          f"{s['correction_factor_range'][1]:.3f}")
    noise = "unknown" if unc["noise_nm"] is None else f"{unc['noise_nm']:.2f} N·m"
    console.print(f"noise {noise} ({unc['noise_source']}); "
                  f"{int(unc['level'] * 100)} % bounds: median half-width "
                  f"{_fmt(s['median_bound_halfwidth_nm'], 2)} N·m; repetitions from "
                  f"{s['segmentation']}")
    console.print(s["bounds_scope"])
    fr = s["frame"] or {}
    frame_txt = fr.get("description") or fr.get("name", "model")
    console.print(f"angle of peak β in the file's frame ({frame_txt}); work ∫C dθ over the "
                  "arm angle α raw, over the limb angle β corrected")
    _print_rep_table(res.rep_records(), console, level=float(unc["level"]))
    for rr in s["ratios"]:
        console.print(f"cw/ccw peak ratio at {rr['speed_dps']:g} °/s ({rr['cw_phase']}/"
                      f"{rr['ccw_phase']}; knee in the model frame: flexor/extensor): raw "
                      f"{rr['ratio_cw_ccw_raw']:.3f} → corrected {rr['ratio_cw_ccw']:.3f} "
                      f"[{rr['lo']:.3f}, {rr['hi']:.3f}]")
    for n in s["notes"]:
        console.print(f"note: {n}")
    for w in s["warnings"]:
        console.print(f"warning: {w}")


def _sd(x: float, decimals: int) -> str:
    """An SD with ``decimals`` decimals, or two significant digits when that would print 0."""
    text = f"{x:.{decimals}f}"
    return f"{x:.2g}" if x > 0 and float(text) == 0 else text


def _rep_cells(r: dict) -> dict[str, str]:
    """One movement's printed values (never cut: the layout adapts to the width)."""
    phase = r["phase"] + (f" ({r['mode']})" if r.get("mode") and r["mode"] != r["phase"] else "")
    return {
        "rep": str(r["rep"]), "torque": r["torque_direction"], "motion": r["motion_direction"],
        "phase": phase, "speed": _fmt(r["speed_dps"], 0),
        "peak_raw": _fmt(r["peak_torque_raw_nm"]), "peak": _fmt(r["peak_torque_nm"]),
        "peak_b": f"[{_fmt(r['peak_torque_lo_nm'])}, {_fmt(r['peak_torque_hi_nm'])}]",
        "angle": _fmt(r["angle_of_peak_limb_file_deg"]),
        "work_raw": _fmt(r["work_raw_j"]), "work": _fmt(r["work_j"]),
        "work_b": f"[{_fmt(r['work_lo_j'])}, {_fmt(r['work_hi_j'])}]",
        "power": f"{_fmt(r['power_raw_w'])} → {_fmt(r['power_w'])}",
    }


def _print_rep_table(records: list[dict], console, level: float = 0.95) -> None:
    """The per-movement outcomes in the layout that fits the console without cutting
    a number: the full table; without the motion and power columns; or, narrower
    than that (an 80-column terminal), two plain lines per movement."""
    from rich.measure import Measurement
    from rich.table import Table

    pct = f"{level * 100:g} %"
    cells = [_rep_cells(r) for r in records]
    layouts = (
        [("rep", "rep"), ("torque", "torque"), ("motion", "motion"), ("phase", "phase"),
         ("°/s", "speed"), ("peak raw", "peak_raw"), (f"peak N·m [{pct}]", "peak+"),
         ("at β°", "angle"), ("work raw", "work_raw"), (f"work J [{pct}]", "work+"),
         ("power raw→corr W", "power")],
        [("rep", "rep"), ("torque", "torque"), ("phase", "phase"), ("°/s", "speed"),
         ("peak raw", "peak_raw"), (f"peak N·m [{pct}]", "peak+"), ("at β°", "angle"),
         ("work raw", "work_raw"), (f"work J [{pct}]", "work+")],
    )
    title = f"per repetition: raw → corrected [{pct} bounds]"
    for cols in layouts:
        t = Table(title=title, title_justify="left")
        for head, _ in cols:
            t.add_column(head, justify="left" if head in ("torque", "motion", "phase")
                         else "right", no_wrap=True)
        for c in cells:
            t.add_row(*[f"{c['peak']} {c['peak_b']}" if k == "peak+" else
                        f"{c['work']} {c['work_b']}" if k == "work+" else c[k] for _, k in cols])
        if Measurement.get(console, console.options.update_width(10_000),
                           t).maximum <= console.width:
            console.print(t)
            return
    console.print(f"per repetition, raw → corrected [{pct} bounds]:")
    for c in cells:
        console.print(f"rep {c['rep']} {c['torque']} {c['phase']} {c['speed']} °/s: peak "
                      f"{c['peak_raw']} → {c['peak']} N·m {c['peak_b']} at β {c['angle']}°")
        console.print(f"    work {c['work_raw']} → {c['work']} J {c['work_b']}; "
                      f"mean power {c['power']} W")


def _single_target(inp: Path, out: Path | None, fmt: str | None, out_is_dir: bool,
                   include_personal: bool = False) -> Path | None:
    if out is None or str(out) == "-":
        return out
    as_dir = os.path.isdir(out) or out_is_dir  # (an unusable path is refused when written)
    if as_dir:
        out.mkdir(parents=True, exist_ok=True)
        ext = ".parquet" if (fmt or "").lower() == "parquet" else ".csv"
        from isocorrect.io.privacy import public_path

        stem = "stdin" if str(inp) == "-" else Path(public_path(inp.name, include_personal)).stem
        return out / f"{stem}_corrected{ext}"
    return out


def _run_single(inp: Path, settings, *, out, out_is_dir, fmt, json_, force) -> None:
    import json

    from isocorrect.correct.apply import correct_file
    from isocorrect.io.write import output_names, write_columns, write_result
    from isocorrect.errors import InputError
    from isocorrect.io.write import check_output_path

    if inp.is_file() and inp.stat().st_size == 0:
        raise InputError("the file is empty (0 bytes)", path=inp)
    target = _single_target(inp, out, fmt, out_is_dir, settings.include_personal)
    if target is not None and str(target) != "-":
        folder = target.parent if str(target.parent) else Path(".")
        if not folder.exists():
            # a mistyped --out: a usage error, like any other bad option value
            from isocorrect.errors import UsageError

            raise UsageError(f"--out {out}: the output folder {folder} does not exist (create "
                             "it, or end --out with '/' to have a folder made)")
        for o in output_names(target):
            check_output_path(o, [inp])
    res = correct_file(inp, settings)
    data_on_stdout = json_ or (target is not None and str(target) == "-")
    console = err_console() if data_on_stdout else out_console()
    wide_when_piped(console)
    if not STATE["quiet"]:
        _print_result(res, console)
    written = []
    if target is not None:
        if str(target) == "-":
            write_columns(res.columns, "-", res.provenance)
        else:
            written = write_result(res, target, fmt)
            message(f"wrote {written[0]} (per sample) and {written[1]} (per repetition)")
    if json_:
        doc = dict(res.summary)
        doc["outputs"] = [str(w) for w in written]
        doc["repetitions"] = res.rep_records()
        doc["provenance"] = res.provenance
        sys.stdout.write(json.dumps(doc, indent=2, default=str) + "\n")
    if target is None:
        message(f"next: add --out out/ to write the corrected samples with bounds and the "
                f"per-repetition table; a whole folder: isocorrect apply FOLDER --out out/ "
                f"--workers 2 (same options)")
    elif str(target) != "-":
        message(f"next: plot {written[0]} (torque_corrected_nm with torque_lo_nm/torque_hi_nm "
                f"against limb_angle_deg), or correct a whole folder: isocorrect apply FOLDER "
                f"--out out/ --workers 2 (same options)")


# -- batches ---------------------------------------------------------------------------

def _run_batch(inputs, settings, *, out, fmt, json_, force, workers, glob) -> int:
    import json

    from isocorrect import batch as B
    from isocorrect.errors import InputError, UsageError

    if out is None or str(out) == "-":
        raise UsageError("a folder or several inputs need --out FOLDER (outputs mirror the tree)")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file; a batch needs a folder")
    B.check_out_folder(inputs, out)
    fmt_ = (fmt or "csv").lower()
    personal = settings.include_personal
    jobs = []
    for p in inputs:
        if os.path.isdir(p):
            files = B.discover(p, glob, exclude=[out])
            jobs.extend(B.plan(files, out / p.resolve().name if len(inputs) > 1 else out,
                               root=p, fmt=fmt_, include_personal=personal))
    loose = [p for p in inputs if not os.path.isdir(p)]
    if loose:
        jobs.extend(B.plan(loose, out, fmt=fmt_, include_personal=personal))
    register_inputs(j.input for j in jobs)
    seen = {}
    for j in jobs:
        if j.output in seen:
            raise UsageError(f"{B.shown_label(str(seen[j.output]), personal)} and "
                             f"{B.shown_label(str(j.input), personal)} would both write "
                             f"{j.output}")
        seen[j.output] = j.input
    if not jobs:
        raise InputError("no readable files found (see --glob)", path=inputs[0])
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder: {exc.strerror}", path=out) from None
    if not os.access(out, os.W_OK):
        raise InputError("output folder is not writable", path=out)

    show = (not STATE["quiet"]) and sys.stderr.isatty()
    progress = None
    task = None
    state = {"n": 0}

    def on_start(n):
        nonlocal progress, task
        if show and n:
            from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                                       TimeRemainingColumn)

            progress = Progress(TextColumn("correcting"), BarColumn(), MofNCompleteColumn(),
                                TimeRemainingColumn(), console=err_console(), transient=True)
            progress.start()
            task = progress.add_task("files", total=n)

    def on_done(o):
        if progress is not None and o.status != "skipped":
            progress.advance(task)

    try:
        outcomes = B.run_batch(jobs, settings, workers=workers, force=force, fmt=fmt_,
                               on_start=on_start, on_done=on_done)
    finally:
        if progress is not None:
            progress.stop()
    counts = {k: sum(o.status == k for o in outcomes) for k in ("ok", "skipped", "failed")}
    if json_:
        sys.stdout.write(json.dumps({"counts": counts, "files": [o.to_dict() for o in outcomes]},
                                    indent=2) + "\n")
    if not STATE["quiet"]:
        from rich.table import Table

        con = err_console()
        wide_when_piped(con)
        t = Table(title=f"{len(outcomes)} files: {counts['ok']} ok, {counts['skipped']} "
                        f"skipped, {counts['failed']} failed", title_justify="left")
        for c in ("file", "status", "detail"):
            t.add_column(c)
        for o in outcomes:
            detail = o.reason
            if o.status == "ok" and "max_peak_nm" in o.info:
                detail += (f"; largest peak {o.info['max_peak_raw_nm']:.1f} → "
                           f"{o.info['max_peak_nm']:.1f} N·m")
            t.add_row(o.label, o.status, detail)
        con.print(t)
        # the warnings the table counts, one line each; one that every corrected file has
        # (from the options, e.g. an implausible value) is said once
        ok = [o for o in outcomes if o.status == "ok"]
        common = set(ok[0].info.get("warnings", [])) if len(ok) > 1 else set()
        for o in ok[1:]:
            common &= set(o.info.get("warnings", []))
        for w in sorted(common):
            message(f"warning: all {len(ok)} corrected files: {w}")
        for o in outcomes:
            for w in o.info.get("warnings", []):
                if not (o.status == "ok" and w in common):
                    message(f"warning: {o.label}: {w}")
        message(f"outputs under {out}/ (<name>_corrected.{fmt_} per sample, "
                f"<name>_corrected_reps.csv per repetition)")
        if counts["failed"]:
            message("next: fix or remove the failed files and run the same command again "
                    "(finished files are skipped)")
    n_int = sum(o.status == "interrupted" for o in outcomes)
    if n_int:
        message(f"interrupted (Ctrl-C): {len(outcomes) - n_int} files done or skipped, {n_int} "
                "not done; run the same command again to finish them")
    return B.exit_code(outcomes)
