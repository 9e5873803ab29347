"""``isocorrect estimate-offset`` end to end: files, exit codes, nothing written on failure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from isocorrect.calibrate.schema import load_calibration
from isocorrect.cli.main import main
from isocorrect.io.write import write_table

from _helpers_calib import gravity_run, iso_run


def _cli(args, capsys):
    with pytest.raises(SystemExit) as ei:
        main(args)
    out = capsys.readouterr()
    return ei.value.code, out.out, out.err


def _save(df, path):
    write_table(df, path, {"command": "test"})
    return path


@pytest.fixture
def good_run(tmp_path):
    return _save(iso_run(n_angles=7, range_deg=(-100, 20), seed=3), tmp_path / "run 1.csv")


def test_writes_calibration_and_report(tmp_path, good_run, capsys):
    out = tmp_path / "cal.toml"
    code, stdout, stderr = _cli(["estimate-offset", str(good_run), "--arm-length-cm", "40",
                                 "-o", str(out)], capsys)
    assert code == 0, stderr
    cal = load_calibration(out)
    assert abs(cal.E - 0.08) < 0.005 and abs(cal.phi_deg - 110) < 5
    assert cal.arm_length_m == 0.4 and cal.method == "reference"
    assert cal.d_cm == pytest.approx(cal.E * 40)
    assert cal.cov.shape == (2, 2) and cal.cov[0, 0] > 0
    assert cal.provenance["inputs"]["run 1.csv"]
    assert cal.fit["noise_floor_nm"] > 0 and cal.identifiable
    assert "cm posterior" in stdout and "superior of the axis" in stdout
    assert "by arm angle" in stdout
    assert "method: reference (auto" in stderr and "wrote" in stderr


def test_json_output_keys(tmp_path, good_run, capsys):
    out = tmp_path / "cal.json"
    code, stdout, _ = _cli(["estimate-offset", str(good_run), "--arm-length-cm", "40",
                            "--json", "-o", str(out)], capsys)
    assert code == 0
    rec = json.loads(stdout)
    for k in ("E", "E_lo", "E_hi", "phi_deg", "phi_lo_deg", "phi_hi_deg", "d_cm", "d_lo_cm",
              "d_hi_cm", "residual_rms_nm", "warnings", "method", "n_samples", "n_eff"):
        assert k in rec
    assert rec["E_lo"] < rec["E"] < rec["E_hi"]
    assert load_calibration(out).E == pytest.approx(rec["E"])


def test_gravity_json_has_mgl(tmp_path, capsys):
    p = _save(gravity_run(seed=2), tmp_path / "sweep.csv")
    code, stdout, _ = _cli(["estimate-offset", str(p), "--method", "gravity",
                            "--arm-length-cm", "40", "--json"], capsys)
    assert code == 0
    rec = json.loads(stdout)
    assert rec["mgl_lo_nm"] < 4.5 * 9.80665 * 0.2 < rec["mgl_hi_nm"]


def test_plot(tmp_path, good_run, capsys):
    png = tmp_path / "res.png"
    code, _, _ = _cli(["estimate-offset", str(good_run), "--arm-length-cm", "40",
                       "--plot", str(png)], capsys)
    assert code == 0 and png.read_bytes()[:4] == b"\x89PNG"


def _fails(tmp_path, capsys, args, code=1, words=""):
    out = tmp_path / "cal.toml"
    c, stdout, stderr = _cli(["estimate-offset", *args, "--arm-length-cm", "40",
                              "-o", str(out)], capsys)
    assert c == code, stderr
    assert not out.exists()
    assert "Traceback" not in stderr
    err_lines = [ln for ln in stderr.splitlines() if ln.startswith("error:")]
    assert len(err_lines) == 1 and words in err_lines[0], stderr
    return stderr


def test_missing_reference_column(tmp_path, capsys):
    df = iso_run().drop(columns=["reference_torque_nm"])
    p = _save(df, tmp_path / "noref.csv")
    _fails(tmp_path, capsys, [str(p), "--method", "reference"], 1, "no reference torque")


def test_constant_angle(tmp_path, capsys):
    p = _save(iso_run(range_deg=(-45, -44), n_angles=1), tmp_path / "one.csv")
    _fails(tmp_path, capsys, [str(p), "--method", "reference"], 1, "constant")


def test_fit_runs_to_E_bound(tmp_path, capsys):
    df = iso_run()
    df["torque_nm"] = df["torque_nm"] * 20.0  # reading 20× the reference: no E < 1 explains it
    p = _save(df, tmp_path / "scaled.csv")
    _fails(tmp_path, capsys, [str(p)], 1, "bound E → 1")


def test_fit_does_not_converge(tmp_path, capsys):
    p = _save(iso_run(), tmp_path / "run.csv")
    _fails(tmp_path, capsys, [str(p), "--max-nfev", "1"], 1, "did not converge")


def test_not_identifiable_writes_nothing_unless_forced(tmp_path, capsys):
    p = _save(iso_run(n_angles=2), tmp_path / "two.csv")
    stderr = _fails(tmp_path, capsys, [str(p)], 1, "cannot pin E and φ")
    assert "problem: only 2 hold angles" in stderr
    out = tmp_path / "forced.toml"
    code, _, stderr = _cli(["estimate-offset", str(p), "--arm-length-cm", "40", "--force",
                            "-o", str(out)], capsys)
    assert code == 0
    cal = load_calibration(out)
    assert cal.identifiable is False
    assert any("only 2 hold angles" in w for w in cal.warnings)


def test_not_identifiable_json_has_no_numbers(tmp_path, capsys):
    p = _save(iso_run(n_angles=2), tmp_path / "two.csv")
    code, stdout, _ = _cli(["estimate-offset", str(p), "--arm-length-cm", "40", "--json"],
                           capsys)
    assert code == 1
    rec = json.loads(stdout)
    assert rec["E"] is None and rec["identifiable"] is False and rec["problems"]


def test_usage_errors_exit_2(tmp_path, good_run, capsys):
    _fails(tmp_path, capsys, [str(good_run), "--method", "magic"], 2, "--method")
    _fails(tmp_path, capsys, [str(good_run), "--loss", "l3"], 2, "--loss")
    code, _, _ = _cli(["estimate-offset", str(good_run), "--arm-length-cm", "-5"], capsys)
    assert code == 2


def test_missing_file(tmp_path, capsys):
    _fails(tmp_path, capsys, [str(tmp_path / "nope.csv")], 1, "nope.csv")


def test_several_files_one_fit(tmp_path, capsys):
    paths = [str(_save(iso_run(range_deg=(a, a + 1), n_angles=1, seed=k), tmp_path / f"h{k}.csv"))
             for k, a in enumerate(np.linspace(-90, 0, 6))]
    out = tmp_path / "cal.toml"
    code, _, stderr = _cli(["estimate-offset", *paths, "--arm-length-cm", "40", "-o", str(out)],
                           capsys)
    assert code == 0, stderr
    cal = load_calibration(out)
    assert len(cal.provenance["inputs"]) == 6 and abs(cal.E - 0.08) < 0.005


def test_real_exports_without_calibration_evidence_fail_cleanly(tmp_path, real_data, capsys):
    # clinical exports carry no reference torque, no β and no passive sweep: a clear
    # one-line refusal, exit 1, nothing written, and no personal data echoed
    cybex = sorted((real_data / "cybex").glob("*.csv"))[0]
    contrex = sorted((real_data / "contrex").glob("*.CTM"))[0]
    from isocorrect.io.privacy import personal_prefix, public_file_name

    for f in (cybex, contrex):
        stderr = _fails(tmp_path, capsys, [str(f)], 1, public_file_name(f.name))
        assert "Traceback" not in stderr
        if personal_prefix(f.name):
            assert personal_prefix(f.name) not in stderr
