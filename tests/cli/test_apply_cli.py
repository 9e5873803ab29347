"""``isocorrect apply`` through the command line: outputs, provenance, bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from isocorrect.cli.main import main
from isocorrect.io.write import file_sha256, read_provenance

TRUE = dict(E=0.075, phi_deg=100.0, arm_length_m=0.4, limb_mass_kg=4.5, limb_com_m=0.2)
OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100", "--limb-mass-kg", "4.5",
        "--limb-com-cm", "20"]


def run(args, capsys=None):
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    if capsys is not None:
        out, err = capsys.readouterr()
        return code, out, err
    return code, "", ""


@pytest.fixture(scope="module")
def session_csv(tmp_path_factory) -> Path:
    from isocorrect.physics.simulation import simulate

    d = tmp_path_factory.mktemp("in")
    df = simulate("offset+gravity", params=TRUE, protocol="isokinetic", speeds_dps=[60.0],
                  torques_nm=[150.0], profile="physiological", contraction="concentric",
                  reps=3, noise_nm=0.5, lowpass_hz=20.0, seed=1)
    path = d / "knee 60dps.csv"
    df.to_csv(path, index=False)
    return path


def test_single_file_to_a_folder(session_csv, tmp_path, capsys):
    before = file_sha256(session_csv)
    out = tmp_path / "out"
    code, stdout, err = run(["apply", session_csv, *OPTS, "--out", f"{out}/"], capsys)
    assert code == 0, err
    samples = out / "knee 60dps_corrected.csv"
    reps = out / "knee 60dps_corrected_reps.csv"
    assert samples.exists() and reps.exists()
    assert file_sha256(session_csv) == before
    prov = read_provenance(samples)
    assert prov["command"] == "apply" and prov["inputs"] == {"knee 60dps.csv": before}
    assert prov["model"]["params"]["E"] == pytest.approx(0.075)
    assert "created_utc" in prov and "version" in prov
    assert read_provenance(reps)["table"] == "per-movement outcomes"
    import pandas as pd

    df = pd.read_csv(samples)  # no options: the provenance is in the sidecar
    for col in ("time_s", "angle_deg", "velocity_deg_s", "torque_raw_nm", "correction_factor",
                "gravity_residual_nm", "torque_corrected_nm", "torque_lo_nm", "torque_hi_nm",
                "rep", "phase", "constant_velocity"):
        assert col in df.columns
    truth = pd.read_csv(session_csv)["reference_torque_nm"].to_numpy()
    inside = (df["torque_lo_nm"] <= truth) & (truth <= df["torque_hi_nm"])
    assert inside.mean() > 0.9
    r = pd.read_csv(reps)
    assert len(r) == 6 and set(r["rep"]) == {1, 2, 3}
    assert (r["peak_torque_lo_nm"] <= 150.0 + 1e-6).all() and (150.0 <= r["peak_torque_hi_nm"] + 1.5).all()
    assert "per repetition" in stdout and "next:" in err


def test_json_summary_on_stdout(session_csv, capsys):
    code, out, err = run(["apply", session_csv, *OPTS, "--json", "--offset-sd-cm", "0.4",
                          "--phi-sd-deg", "5"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["n_movements"] == 6 and len(doc["repetitions"]) == 6
    assert doc["uncertainty"]["sd"]["E"] == pytest.approx(0.01)
    assert doc["uncertainty"]["sd"]["phi_deg"] == pytest.approx(5.0)
    assert doc["provenance"]["command"] == "apply"


def test_samples_to_stdout(session_csv, capsys):
    code, out, err = run(["apply", session_csv, *OPTS, "--out", "-"], capsys)
    assert code == 0, err
    lines = out.splitlines()
    assert lines[0].startswith("# isocorrect-provenance: ")
    assert "torque_corrected_nm" in lines[1]
    assert len(lines) == 2 + 1070


def test_body_mass_uses_the_named_table(session_csv, capsys):
    code, out, err = run(["apply", session_csv, "--offset-cm", "3", "--arm-length-cm", "40",
                          "--phi-deg", "100", "--body-mass-kg", "80", "--segment-length-cm",
                          "42", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    p = doc["model"]["params"]
    # Winter (2009) Table 4.1, leg and foot: 0.061 M, COM 0.606 L from the knee
    assert p["limb_mass_kg"] == pytest.approx(0.061 * 80)
    assert p["limb_com_m"] == pytest.approx(0.606 * 0.42)
    assert "80" not in json.dumps(doc["notes"])  # body mass itself is not copied


def test_calibration_file_supplies_E_phi_and_covariance(session_csv, tmp_path, capsys):
    from isocorrect.calibrate.schema import Calibration

    cal = Calibration(E=0.075, phi_deg=100.0, cov=np.array([[0.01 ** 2, 0.0], [0.0, 25.0]]),
                      arm_length_m=0.4, angle_frame="model", method="reference")
    path = tmp_path / "rig.toml"
    cal.write(path)
    code, out, err = run(["apply", session_csv, "--calibration", path, "--limb-mass-kg", "4.5",
                          "--limb-com-cm", "20", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["model"]["params"]["E"] == pytest.approx(0.075)
    assert doc["uncertainty"]["sd"]["E"] == pytest.approx(0.01)
    narrow = doc["median_bound_halfwidth_nm"]
    # a moved pad: same joint centre, E scales as 1 / l_e
    code, out, err = run(["apply", session_csv, "--calibration", path, "--arm-length-cm", "30",
                          "--limb-mass-kg", "4.5", "--limb-com-cm", "20", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out)["model"]["params"]["E"] == pytest.approx(0.1)
    # both sources at once is a usage error
    code, _, err = run(["apply", session_csv, "--calibration", path, "--offset-cm", "3",
                        "--arm-length-cm", "40", "--phi-deg", "100"], capsys)
    assert code == 2 and err.strip().startswith("error:") and len(err.strip().splitlines()) == 1
    assert narrow > 0


def _one_line_error(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    return len(lines) == 1 and lines[0].startswith("error:")


@pytest.mark.parametrize("args,code,needle", [
    (["--E", "1.2", "--phi-deg", "90"], 2, "E = 1.2"),
    (["--E", "1", "--phi-deg", "90"], 2, "E = 1"),
    (["--offset-cm", "3", "--phi-deg", "90"], 2, "--arm-length-cm"),
    (["--arm-length-cm", "40"], 2, "give the offset"),
    (["--E", "0.1", "--phi-deg", "90", "--limb-mass-kg", "-3", "--limb-com-cm", "20"], 2,
     "limb_mass_kg"),
    (["--E", "0.1", "--phi-deg", "90", "--gravity", "sideways"], 2, "gravity"),
    (["--E", "0.1", "--phi-deg", "90", "--gravity", "table", "--limb-mass-kg", "4",
      "--limb-com-cm", "20"], 1, "no gravity table"),
    (["--E", "0.1", "--phi-deg", "90", "--E-sd", "-1"], 2, "SD of E"),
])
def test_bad_options_one_line_no_output(session_csv, tmp_path, capsys, args, code, needle):
    before = file_sha256(session_csv)
    out = tmp_path / "o"
    got, _, err = run(["apply", session_csv, *args, "--out", f"{out}/"], capsys)
    assert got == code, err
    assert _one_line_error(err) and needle in err, err
    assert not any(out.glob("*")) if out.exists() else True
    assert file_sha256(session_csv) == before


def test_output_equal_to_input_is_refused(session_csv, capsys):
    before = file_sha256(session_csv)
    code, _, err = run(["apply", session_csv, *OPTS, "--out", session_csv], capsys)
    assert code == 2 and _one_line_error(err) and "input" in err
    assert file_sha256(session_csv) == before


def test_unwritable_output_folder(session_csv, tmp_path, capsys):
    # a path under a regular file cannot be created, even by root
    blocker = tmp_path / "regular_file"
    blocker.write_text("x")
    before = file_sha256(session_csv)
    code, _, err = run(["apply", session_csv, *OPTS, "--out", blocker / "sub.csv"], capsys)
    assert code == 1 and _one_line_error(err), err
    assert file_sha256(session_csv) == before and blocker.read_text() == "x"
    code, _, err = run(["apply", session_csv, *OPTS, "--out", "/proc/isocorrect-test.csv"], capsys)
    assert code == 1 and _one_line_error(err), err


def test_empty_and_missing_inputs(tmp_path, capsys):
    empty = tmp_path / "empty.csv"
    empty.write_bytes(b"")
    code, _, err = run(["apply", empty, *OPTS, "--out", f"{tmp_path}/o/"], capsys)
    assert code == 1 and _one_line_error(err) and "empty.csv" in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    code, _, err = run(["apply", tmp_path / "nope.csv", *OPTS], capsys)
    assert code == 1 and _one_line_error(err) and "nope.csv" in err


def test_real_cybex_export(real_data, tmp_path, capsys):
    f = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    before = file_sha256(f)
    code, out, err = run(["apply", f, "--offset-cm", "2", "--arm-length-cm", "40", "--phi-deg",
                          "100", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["dialect"] == "cybex-5col" and doc["n_movements"] == 4  # 4 extensions; fast returns left out
    assert file_sha256(f) == before


def test_help_is_fast_to_import():
    # the command module imports only typer and the standard library at start-up
    code = ("import sys, isocorrect.cli.apply_cmd as m; "
            "bad = [x for x in ('numpy', 'pandas', 'scipy', 'pyarrow') if x in sys.modules]; "
            "print(','.join(bad))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.stdout.strip() == "", res.stdout


def test_parquet_output_keeps_provenance(session_csv, tmp_path, capsys):
    import pyarrow.parquet as pq

    out = tmp_path / "s.parquet"
    code, _, err = run(["apply", session_csv, *OPTS, "--out", out], capsys)
    assert code == 0, err
    t = pq.read_table(out)
    assert "torque_corrected_nm" in t.column_names and t.num_rows == 1070
    assert read_provenance(out)["command"] == "apply"
    assert (tmp_path / "s_reps.csv").exists()


def test_columns_and_units_go_to_the_reader(session_csv, tmp_path, capsys):
    import pandas as pd

    df = pd.read_csv(session_csv)
    lab = pd.DataFrame({"Zeit": df["time_s"] * 1000, "Winkel": df["angle_deg"],
                        "Geschw": df["velocity_deg_s"], "Moment": df["torque_nm"] / 1.3558179483314004})
    path = tmp_path / "lab export.csv"
    lab.to_csv(path, index=False)
    code, out, err = run(["apply", path, *OPTS, "--column", "time=Zeit", "--column", "angle=Winkel",
                          "--column", "velocity=Geschw", "--column", "torque=Moment",
                          "--unit", "time=ms", "--unit", "torque=ft-lb", "--angle-frame", "model",
                          "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    peaks = [r["peak_torque_nm"] for r in doc["repetitions"]]
    assert len(peaks) == 6 and all(abs(p - 150.0) < 2.0 for p in peaks)


def test_real_contrex_with_its_gravity_table(real_data, capsys):
    f = real_data / "contrex" / "CTM380.CTM"
    before = file_sha256(f)
    code, out, err = run(["apply", f, "--offset-cm", "2", "--arm-length-cm", "40", "--phi-deg",
                          "100", "--limb-mass-kg", "4.5", "--limb-com-cm", "20", "--gravity",
                          "table", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    # "gravity 0 off" in the file: its table is removed from the reading (no limb mass used)
    assert doc["dialect"] == "contrex-ctm" and doc["gravity_model"] == "table_in_reading"
    assert doc["n_repetitions"] >= 3
    assert file_sha256(f) == before
    text = json.dumps(doc)
    # the subject's names, read from the file's [session] section here, never leave the file
    head = f.read_bytes().decode("cp1252").split("[Configuration]")[0]
    names = [ln.split("\t", 1)[1].strip() for ln in head.splitlines()
             if ln.startswith("subject name") and "\t" in ln]
    names = [n for n in names if n]
    assert names
    for n in names:
        assert n.lower() not in text.lower()
