"""compare: where the model fails, whiteness, ladder, report, CLI behaviour."""

import json

import numpy as np
import pytest

from isocorrect import Model, simulate
from isocorrect.cli.main import main
from isocorrect.diagnose.compare import compare_model, whiteness
from isocorrect.diagnose.run import load_run


def _cli(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    out, err = capsys.readouterr()
    return exc.value.code, out, err


@pytest.fixture(scope="module")
def friction_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("runs") / "friction run.csv"
    code = None
    try:
        main(["simulate", "-o", str(path), "--effects", "offset,friction", "--set", "E=0.1",
              "--set", "phi_deg=90", "--set", "friction_coef=0.4", "--noise-nm", "0.2",
              "--torque-nm", "20", "--torque-nm", "60", "--speed-dps", "60", "--speed-dps",
              "300", "--reps", "3", "--seed", "3"])
    except SystemExit as exc:
        code = exc.code
    assert code == 0
    return path


def test_where_it_fails_names_direction_and_sign(friction_csv):
    run = load_run(friction_csv)
    c = compare_model(run, Model("offset"))
    assert not c.reaches_floor and not c.whiteness["white"]
    # friction lowers the reading in concentric work: an offset-only model reads high there
    con = [w for w in c.worst if w.startswith("concentric")]
    ecc = [w for w in c.worst if w.startswith("eccentric")]
    assert con and all(w.endswith("high") for w in con)
    assert ecc and all(w.endswith("low") for w in ecc)
    # the worst cells are at the high-torque level
    assert all("60 N·m" in w for w in c.worst)
    t = c.table
    cell = t[(t.direction == "ecc") & (t.torque_level_nm == 60) & (t.angle_lo_deg == -15)]
    assert (cell["mean_nm"] < -1.0).all()
    assert c.signature.depends_on_direction is True
    assert c.signature.grows_with_torque is True


def test_correct_model_is_white_and_at_floor(friction_csv):
    run = load_run(friction_csv)
    c = compare_model(run, Model("offset+friction"))
    assert c.reaches_floor
    assert c.whiteness["white"]
    assert c.worst == []
    assert c.fit.values["friction_coef"] == pytest.approx(0.4, abs=0.02)


def test_ljung_box_detects_structure():
    rng = np.random.default_rng(1)
    white = rng.normal(size=2000)
    assert whiteness(white)["white"]
    ar = np.convolve(rng.normal(size=2000), np.ones(5) / 5, mode="same")
    assert not whiteness(ar)["white"]
    assert whiteness(ar, step=5)["p_value"] > whiteness(ar)["p_value"]


@pytest.mark.slow
def test_cli_compare_ladder_json_report(friction_csv, tmp_path, capsys):
    lad = tmp_path / "ladder.json"
    rep = tmp_path / "rep"
    code, out, err = _cli(["compare", str(friction_csv), "--model", "offset", "--model",
                           "offset+friction", "--json", "--ladder", str(lad),
                           "--report", str(rep)], capsys)
    assert code == 0, err
    doc = json.loads(out)
    rows = doc["ladder"]
    assert [r["model"] for r in rows] == ["offset", "offset+friction"]
    assert rows[1]["delta_bic"] < -100 and rows[1]["rms_nm"] < rows[0]["rms_nm"]
    assert rows[1]["cv_rms_nm"] < rows[0]["cv_rms_nm"]
    saved = json.loads(lad.read_text())
    assert saved["ladder"][1]["model"] == "offset+friction"
    assert saved["provenance"]["inputs"]
    html = (rep / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4
    assert len(list(rep.glob("*.png"))) == 4
    assert not list(rep.glob(".*.tmp"))


@pytest.mark.slow
def test_cli_diagnose_json_fields(friction_csv, capsys):
    code, out, err = _cli(["diagnose", str(friction_csv), "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    for key in ("model", "rms_nm", "noise_floor_nm", "explained", "candidates"):
        assert key in doc
    assert doc["explained"] is True
    c0 = doc["candidates"][0]
    for key in ("effect", "delta_bic", "cv_rms_nm", "rms_nm", "params", "plausible"):
        assert key in c0
    assert c0["effect"] == "friction"


@pytest.mark.slow
def test_cli_human_output(friction_csv, capsys):
    code, out, err = _cli(["diagnose", str(friction_csv)], capsys)
    assert code == 0
    assert "explained: friction brings the error to the noise floor" in out
    assert "candidate effects" in out


def test_cli_errors_one_line(tmp_path, capsys):
    code, out, err = _cli(["compare", str(tmp_path / "missing.csv")], capsys)
    assert code == 1 and err.count("\n") == 1 and "missing.csv" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,angle_deg,velocity_deg_s,torque_nm\n" +
                   "".join(f"{i/100},{i/10},10,{i}\n" for i in range(50)))
    code, out, err = _cli(["compare", str(bad)], capsys)
    assert code == 1 and "reference" in err and "Traceback" not in err


def test_cli_unknown_effect_and_param(friction_csv, capsys):
    code, _, err = _cli(["compare", str(friction_csv), "--model", "offset+wobble"], capsys)
    assert code == 2 and "wobble" in err
    code, _, err = _cli(["compare", str(friction_csv), "--set", "nonsense=1"], capsys)
    assert code == 2 and "nonsense" in err


def test_user_fixed_parameter_stays_fixed(friction_csv):
    run = load_run(friction_csv)
    c = compare_model(run, Model("offset", E=0.05), fixed=["E"])
    assert "E" not in c.fit.free
    assert c.model.params["E"] == 0.05


def test_limb_angle_only_run(tmp_path, capsys):
    df = simulate("offset", params=dict(E=0.12, phi_deg=70), torques_nm=[30], reps=2)
    df = df.drop(columns=["reference_torque_nm"])
    p = tmp_path / "angle.csv"
    df.to_csv(p, index=False)
    code, out, err = _cli(["compare", str(p), "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["observable"] == "limb_angle"
    assert doc["params"]["E"]["value"] == pytest.approx(0.12, abs=1e-3)
    assert doc["params"]["phi_deg"]["value"] == pytest.approx(70, abs=0.5)
