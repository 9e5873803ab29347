"""``isocorrect simulate``: write a virtual session."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from isocorrect.cli import options as O
from isocorrect.cli.common import (apply_hint, command_class, handle_errors, message,
                                   parse_set, plugin_effects)


def register(app: typer.Typer) -> None:
    app.command("simulate", cls=command_class(), help=(
        "Write a virtual session (the built-in virtual ergometer) with any mix of effects. "
        "Columns: time_s, angle_deg (model frame), velocity_deg_s, torque_nm (the reading), "
        "reference_torque_nm (true muscle torque), limb_angle_deg (true β), set, rep, phase."
    ))(simulate)


@handle_errors(flags={"fs_hz": "--fs", "reps": "--reps", "range_deg": "--range-deg"})
def simulate(
    out: Path = O.out("Output file (.csv or .parquet); '-' for stdout.", required=True),
    protocol: str = typer.Option("isokinetic", help="isometric | isokinetic | passive."),
    range_deg: tuple[float, float] = typer.Option((-90.0, 0.0), "--range-deg", metavar="LO HI",
                                                  help="Arm angle range, model frame, deg."),
    speed_dps: Optional[List[float]] = typer.Option(None, "--speed-dps", help="Speed °/s (repeatable: one set each)."),
    torque_nm: Optional[List[float]] = typer.Option(None, "--torque-nm", help="Muscle torque N·m (repeatable: one set each)."),
    profile: str = typer.Option("constant", help="constant | physiological (a torque–angle bell peaking at --peak-angle-deg)."),
    contraction: str = typer.Option("fixed", help="fixed | concentric | eccentric | con-ecc."),
    peak_angle_deg: Optional[float] = typer.Option(None, help="Angle of peak torque (physiological)."),
    reps: float = typer.Option(3, metavar="N", help="Repetitions per set (a whole number; 1e3 is read as 1000)."),
    fs: float = typer.Option(100.0, "--fs", help="Sampling rate, Hz."),
    noise_nm: float = typer.Option(0.0, help="Sensor noise SD as recorded, N·m."),
    lowpass_hz: Optional[float] = typer.Option(None, help="Low-pass corner of the noise (2nd-order Butterworth), Hz."),
    seed: int = typer.Option(0, help="Random seed (same seed, same file)."),
    n_angles: int = typer.Option(7, help="Isometric: number of hold angles over the range."),
    hold_s: float = typer.Option(2.0, help="Isometric plateau, s."),
    ramp_s: float = typer.Option(0.1, help="Isokinetic acceleration ramp, s."),
    rest_s: float = typer.Option(0.5, help="Rest after each set (isometric: between holds), s: the arm still, no muscle torque."),
    lead_s: float = typer.Option(0.0, help="Rest before the first movement, s (the arm still at the start of the range)."),
    effects: str = typer.Option("offset", metavar="NAMES", help="Effects: offset,gravity,inertia,strap,friction or a --effect-file effect (',' or '+')."),
    effect_file: Optional[List[Path]] = O.EFFECT_FILE,
    set_: Optional[List[str]] = O.set_option("E=0.1 --set phi_deg=90"),
    arm_length_cm: Optional[float] = O.arm_length_cm(detail="default 40 cm"),
    fmt: Optional[str] = O.FORMAT,
) -> None:
    from isocorrect.cli import checks

    checks.out_file(out, (".csv", ".parquet", ".pq", ""), fmt=fmt, allow_stdout=True)
    reps = _whole(reps, "--reps")
    checks.positive("--arm-length-cm", arm_length_cm)
    values = parse_set(set_)
    if arm_length_cm is not None:
        if "arm_length_m" in values:
            from isocorrect.errors import UsageError

            raise UsageError("give the arm length once: --arm-length-cm or --set arm_length_m")
        values["arm_length_m"] = arm_length_cm / 100.0
    with plugin_effects(effect_file):
        _simulate(out, fmt, effects, values, effect_file, dict(
            protocol=protocol.lower(), range_deg=tuple(range_deg),
            speeds_dps=list(speed_dps) if speed_dps else [60.0],
            torques_nm=list(torque_nm) if torque_nm else [50.0],
            profile=profile.lower(), contraction=contraction.lower(),
            peak_angle_deg=peak_angle_deg, reps=reps, fs_hz=fs, noise_nm=noise_nm,
            lowpass_hz=lowpass_hz, seed=seed, n_angles=n_angles, hold_s=hold_s,
            ramp_s=ramp_s, rest_s=rest_s, lead_s=lead_s))


def _whole(value: float, flag: str) -> int:
    """A count given as ``3`` or ``1e8``, as an int; a fraction or a value below 1 is refused."""
    from isocorrect.errors import UsageError

    if not (value >= 1 and float(value).is_integer()):
        raise UsageError(f"{flag} {value:g}: give a whole number of at least 1")
    return int(value)


def _simulate(out: Path, fmt, effects: str, values: dict, effect_files, spec_args: dict) -> None:
    """Write the session: the model, the simulation, the file and what to do next."""
    from isocorrect.cli import checks
    from isocorrect.io.write import check_output_path, output_format, provenance, write_table
    from isocorrect.physics.model import Model
    from isocorrect.physics.simulation import SimulationSpec, simulate_session, spec_record

    model = Model(effects, **values)
    spec = SimulationSpec(**spec_args).check()  # first: a session too large says its size
    checks.sampling_rate("--fs", spec.fs_hz)
    output_format(out, fmt)  # before the work: .xlsx and friends are refused
    if str(out) != "-":
        check_output_path(out)
    df = simulate_session(model, spec)
    # No date in simulated files: the same command and seed give the same bytes.
    prov = provenance(command="simulate", model=model.describe(), simulation=spec_record(spec))
    prov.pop("created_utc", None)
    write_table(df, out, prov, fmt=fmt, float_format="%.10g")
    if str(out) != "-":
        message(f"wrote {out} ({len(df)} samples, {df['rep'].max()} repetitions, "
                f"model {model.spec})")
        q = f'"{out}"' if " " in str(out) else str(out)
        message(apply_hint(model, q, out="out/", effect_files=effect_files or ())
                + "   (correct it with the model that made it)")
        extra = "".join(f" --effect-file {f}" for f in effect_files or ())
        message(f"  or: isocorrect diagnose {q} --model offset{extra}   (the file holds the "
                "true muscle torque: find which effect the offset model misses)")
