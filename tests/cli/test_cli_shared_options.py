"""The same options mean the same on every command: --arm-length-cm, --effect-file, --fs;
compare and diagnose describe every option they share in the same words; directions in a
clinician's words; a long session's terminal table; shortened names."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests._cli import run

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "docs" / "examples" / "moving_centre.py"


def _simulate(path, *args, capsys):
    code, _, err = run(["--quiet", "simulate", "-o", path, *args], capsys)
    assert code == 0, err
    return path


# -- --arm-length-cm on compare and diagnose ------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("arm_cm", [30.0, 45.0])
def test_compare_arm_length_cm_is_set_arm_length_m(arm_cm, tmp_path, capsys):
    f = _simulate(tmp_path / "s.csv", "--effects", "offset,strap", "--set", "E=0.08",
                  "--set", f"arm_length_m={arm_cm / 100}", "--set", "strap_k_n_per_m=600",
                  "--noise-nm", "0.2", capsys=capsys)
    docs = []
    for opt in (["--arm-length-cm", f"{arm_cm:g}"], ["--set", f"arm_length_m={arm_cm / 100}"]):
        code, out, err = run(["compare", f, "-m", "offset+strap", *opt, "--json"], capsys)
        assert code == 0, err
        docs.append(json.loads(out)["comparisons"][0]["params"])
    assert docs[0] == docs[1]
    code, out, err = run(["compare", f, "-m", "offset+strap", "--arm-length-cm",
                          f"{arm_cm:g}"], capsys)
    assert code == 0, err
    # the next step carries the same option
    assert f"--arm-length-cm {arm_cm:g}" in err


# -- compare and diagnose: one option, one help text -------------------------------------

def _params(command: str) -> dict[str, object]:
    import click
    import typer.main

    from isocorrect.cli.main import app

    group = typer.main.get_command(app)
    cmd = group.get_command(click.Context(group), command)
    return {name: p for p in cmd.params for name in p.opts}


def test_compare_and_diagnose_say_the_same_of_each_option_they_share():
    compare, diagnose = _params("compare"), _params("diagnose")
    shared = set(compare) & set(diagnose)
    assert {"--model", "--set", "--arm-length-cm", "--free", "--effect-file", "--bin-deg",
            "--json", "--ladder", "--report", "--angle-frame", "--column", "--unit",
            "--fs"} <= shared
    for name in sorted(shared):
        a, b = compare[name], diagnose[name]
        assert getattr(a, "help", None) == getattr(b, "help", None), name
        assert a.metavar == b.metavar, name
        assert a.opts == b.opts, name  # the same short form too (-m)


# -- --fs: isometric tables need no time column (with it, time is built from it) ------

@pytest.mark.slow
@pytest.mark.parametrize("fs", [100.0, 250.0])
def test_estimate_offset_reads_a_table_without_time_at_the_given_rate(fs, tmp_path, capsys):
    f = _simulate(tmp_path / "iso.csv", "--protocol", "isometric", "--n-angles", "6",
                  "--hold-s", "1", "--fs", f"{fs:g}", "--set", "E=0.08", "--set",
                  "phi_deg=110", "--noise-nm", "0.3", capsys=capsys)
    df = pd.read_csv(f, comment="#")
    bare = tmp_path / "iso_no_time.csv"
    df.drop(columns=["time_s"]).to_csv(bare, index=False)
    code, out, err = run(["estimate-offset", f, "--arm-length-cm", "40", "--json"], capsys)
    assert code == 0, err
    with_time = json.loads(out)
    code, out, err = run(["estimate-offset", bare, "--arm-length-cm", "40", "--fs", f"{fs:g}",
                          "--json"], capsys)
    assert code == 0, err
    without = json.loads(out)
    assert without["E"] == pytest.approx(with_time["E"], abs=1e-6)
    assert without["phi_deg"] == pytest.approx(with_time["phi_deg"], abs=1e-3)
    assert "sampling rate" in err
    # without --fs: read sample by sample (holds need no time), the same E and φ
    code, out, err = run(["estimate-offset", bare, "--arm-length-cm", "40", "--json"], capsys)
    assert code == 0, err
    assert "sample by sample" in err
    untimed = json.loads(out)
    assert untimed["E"] == pytest.approx(with_time["E"], rel=1e-3)
    assert untimed["phi_deg"] == pytest.approx(with_time["phi_deg"], abs=0.05)


# -- --effect-file on simulate, apply, effects ----------------------------------------

def test_a_plug_in_effect_works_in_simulate_apply_and_effects(tmp_path, capsys):
    from isocorrect.physics import effects as fx

    before = dict(fx.CATALOGUE)
    f = tmp_path / "mc.csv"
    code, _, err = run(["simulate", "-o", f, "--effects", "offset+moving_centre",
                        "--effect-file", PLUGIN, "--set", "E=0.1", "--set", "phi_deg=90",
                        "--set", "centre_slope_per_rad=0.2", "--torque-nm", "60"], capsys)
    assert code == 0, err
    assert "--effect-file" in err and "--effects moving_centre" in err  # the next step
    df = pd.read_csv(f, comment="#")
    truth = df["reference_torque_nm"].to_numpy()
    common = ["--E", "0.1", "--phi-deg", "90", "--noise-nm", "0.01", "--json", "--out"]
    errors = {}
    for name, extra in (("with", ["--effect-file", PLUGIN, "--effects", "moving_centre",
                                  "--set", "centre_slope_per_rad=0.2"]), ("without", [])):
        out = tmp_path / f"{name}.csv"
        code, _, err = run(["apply", f, *common, out, *extra], capsys)
        assert code == 0, err
        corr = pd.read_csv(out, comment="#")["torque_corrected_nm"].to_numpy()
        active = np.abs(truth) > 5
        errors[name] = float(np.max(np.abs(corr[active] - truth[active])))
    # the plug-in's term is removed: the correction is exact with it, off by far more without
    assert errors["with"] < 0.05 < errors["without"] / 10
    code, out, err = run(["effects", "--effect-file", PLUGIN, "--json"], capsys)
    assert code == 0, err
    rows = json.loads(out)
    assert {"centre_slope_per_rad", "centre_mid_deg"} <= {r["parameter"] for r in rows
                                                          if r["effect"] == "moving_centre"}
    code, out, _ = run(["effects", "--json"], capsys)
    assert "moving_centre" not in out
    assert fx.CATALOGUE == before  # the catalogue is the catalogue again after each command


# -- directions in the words of the joint -----------------------------------------------

@pytest.mark.parametrize("frame,ccw,cw", [("knee", "extension", "flexion"),
                                          ("contrex-knee", "extension", "flexion"),
                                          ("elbow", "flexion", "extension"),
                                          ("ankle", "dorsiflexion", "plantar flexion"),
                                          ("model", "ccw", "cw"), ("-1,0", "ccw", "cw"),
                                          (None, "ccw", "cw")])
def test_direction_words_follow_the_frame(frame, ccw, cw):
    from isocorrect.cli.render import rep_cells
    from isocorrect.io.frames import direction_words, get_frame, PRESETS

    name = None if frame is None else get_frame(frame).name
    assert direction_words(name) == (ccw, cw)
    r = {"rep": 1, "torque_direction": "ccw", "motion_direction": "cw", "phase": "ecc",
         "speed_dps": 60.0, "peak_torque_raw_nm": 1.0, "peak_torque_nm": 1.0,
         "peak_torque_lo_nm": 0.9, "peak_torque_hi_nm": 1.1,
         "angle_of_peak_limb_file_deg": 10.0, "work_raw_j": 1.0, "work_j": 1.0,
         "work_lo_j": 0.9, "work_hi_j": 1.1, "power_raw_w": 1.0, "power_w": 1.0}
    cells = rep_cells(r, direction_words(name))
    assert (cells["torque"], cells["motion"]) == (ccw, cw)
    # the physics behind the words: a knee preset's positive (ccw) turn is extension,
    # i.e. it lowers the flexion angle the file counts
    if frame in ("knee", "ankle"):
        f = PRESETS[frame]
        assert f.from_model_deg(np.radians(10.0)) < f.from_model_deg(0.0)


def test_a_knee_export_is_printed_in_extension_and_flexion(real_data, capsys):
    f = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    code, out, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90"], capsys)
    assert code == 0, err
    table = out[out.index("per repetition"):]
    assert "extension" in table and "flexion" in table
    assert " ccw " not in table and " cw " not in table
    assert "flexion/extension peak ratio" in out
    code, out, err = run(["inspect", f], capsys)
    assert code == 0 and "counter-clockwise = extension" in out


# -- a long session: a screenful on the terminal, everything in the files -----------------

def _records(n):
    return [{"rep": i // 2 + 1, "torque_direction": "ccw" if i % 2 == 0 else "cw",
             "motion_direction": "ccw", "phase": "con", "speed_dps": 60.0,
             "peak_torque_raw_nm": 20000.0 + i, "peak_torque_nm": 20000.25 + i,
             "peak_torque_lo_nm": 20000.1 + i, "peak_torque_hi_nm": 20000.4 + i,
             "angle_of_peak_limb_file_deg": 40.0, "work_raw_j": 50.0, "work_j": 51.0,
             "work_lo_j": 50.5, "work_hi_j": 51.5, "power_raw_w": 40.0, "power_w": 41.0}
            for i in range(n)]


@pytest.mark.parametrize("n", [1, 29, 30, 31, 200, 5000])
@pytest.mark.parametrize("width", [80, 200])
def test_the_terminal_table_shows_at_most_a_screenful(n, width):
    from rich.console import Console

    from isocorrect.cli.render import MAX_TABLE_REPS, rep_table

    con = Console(width=width, record=True, file=open("/dev/null", "w"), color_system=None)
    rep_table(_records(n), con, full_table="out/s_reps.csv")
    text = con.export_text()
    shown = [float(x) for x in re.findall(r"\b(2\d{4})\.0\b", text)]  # the raw peaks
    raw = [20000.0 + i for i in range(n)]
    if n <= MAX_TABLE_REPS:
        assert shown == raw and "left out" not in text
    else:
        half = MAX_TABLE_REPS // 2
        assert shown == raw[:half] + raw[-half:]
        assert f"{n - 2 * half} repetitions left out" in text and "out/s_reps.csv" in text
    assert len(text.splitlines()) <= 2 * MAX_TABLE_REPS + 12


def test_apply_on_a_long_session_keeps_every_repetition_in_its_outputs(tmp_path, capsys):
    f = _simulate(tmp_path / "long.csv", "--reps", "40", "--range-deg", "-30", "0",
                  "--speed-dps", "120", "--noise-nm", "0.2", capsys=capsys)
    out = tmp_path / "o" / "long_corrected.csv"
    out.parent.mkdir()
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out", out],
                            capsys)
    assert code == 0, err
    reps_csv = out.with_name("long_corrected_reps.csv")
    with open(reps_csv, newline="") as fh:
        rows = [r for r in csv.reader(ln for ln in fh if not ln.startswith("#"))][1:]
    assert len(rows) == 80  # 40 repetitions, two movements each
    assert "50 repetitions left out" in stdout and str(reps_csv) in stdout
    code, stdout, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--json"], capsys)
    assert len(json.loads(stdout)["repetitions"]) == 80


# -- shortened names are marked ---------------------------------------------------------

def test_a_shortened_name_is_marked_wherever_it_is_printed(real_data, tmp_path, capsys):
    f = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    code, out, err = run(["inspect", f], capsys)
    assert code == 0, err
    assert "… 10_59_09 AM 60 5 Left 1.csv" in out and "Tim " not in out + err
    code, out, err = run(["apply", f, "--E", "0.05", "--phi-deg", "90", "--out",
                          f"{tmp_path}/"], capsys)
    assert code == 0, err
    assert "… 10_59_09 AM 60 5 Left 1.csv" in out
    # the output file itself has a real name, without the mark
    written = sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".json"))
    assert written == ["10_59_09 AM 60 5 Left 1_corrected.csv",
                       "10_59_09 AM 60 5 Left 1_corrected_reps.csv"]
    assert sorted(p.name for p in tmp_path.glob("*.provenance.json")) == [
        "10_59_09 AM 60 5 Left 1_corrected.csv.provenance.json",
        "10_59_09 AM 60 5 Left 1_corrected_reps.csv.provenance.json"]
    assert f"wrote {tmp_path}/10_59_09 AM 60 5 Left 1_corrected.csv" in err
