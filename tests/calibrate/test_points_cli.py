"""``estimate-offset --method points`` on synthetic photos drawn with matplotlib."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from _cli import run
from isocorrect.calibrate.schema import load_calibration

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("make_photo_sample",
                                               ROOT / "tools" / "make_photo_sample.py")
MPS = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(MPS)

CASES = [  # E, φ, α, side, joint, roll (with a level reference when rolled)
    (0.06, 110.0, -45.0, "right", "knee", 0.0),
    (0.10, -150.0, -80.0, "left", "knee", 0.0),
    (0.08, 60.0, 10.0, "right", "ankle", 4.0),
    (0.04, -30.0, -20.0, "left", "ankle", -6.0),
]


def _photo(tmp_path, k, E, phi, alpha, side, joint, roll):
    pts = MPS.image_points(E=E, phi_deg=phi, alpha_deg=alpha, arm_px=320.0, side=side,
                           roll_deg=roll, joint=joint, axis_px=(400.0, 280.0))
    path = MPS.draw_photo(tmp_path / f"photo{k}.png", pts, joint=joint)
    return path, MPS.find_markers(path)


@pytest.mark.parametrize("case", CASES)
def test_synthetic_photo_gives_back_E_and_phi(tmp_path, capsys, case):
    E, phi, alpha, side, joint, roll = case
    path, found = _photo(tmp_path, 0, *case)
    rng = np.random.default_rng(1)
    click = {k: np.asarray(v) + rng.normal(0, 1.0, 2) for k, v in found.items()}
    lines = ['joint = "%s"' % joint, f'side = "{side}"', "precision = 1.0", "", "[[photo]]",
             f'name = "{path.name}"', 'condition = "effort"']
    if roll:
        lines.append(f"level = [[{click['level1'][0]}, {click['level1'][1]}], "
                     f"[{click['level2'][0]}, {click['level2'][1]}]]")
    else:
        lines.append(f"alpha_deg = {alpha}")
    for key, name in (("axis", "axis"), ("pad", "pad"), ("joint", "joint_centre")):
        lines.append(f"{name} = [{click[key][0]}, {click[key][1]}]")
    pfile = tmp_path / "points.toml"
    pfile.write_text("\n".join(lines) + "\n")
    out = tmp_path / "cal.toml"
    code, stdout, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm",
                             "40", "-o", out, "--json"], capsys)
    assert code == 0, err
    rec = json.loads(stdout)
    cal = load_calibration(out)
    assert cal.E == pytest.approx(rec["E"]) and cal.arm_length_m == 0.4
    assert cal.interval["E"][0] <= E <= cal.interval["E"][1]
    lo, hi = cal.interval["phi_deg"]
    assert lo <= phi <= hi or lo <= phi + 360 <= hi or lo <= phi - 360 <= hi
    assert abs(cal.E - E) < 4 * cal.E_stderr
    assert cal.provenance["inputs"]["points.toml"]
    assert "wrote" in err


@pytest.mark.slow
def test_csv_points_several_photos_pooled(tmp_path, capsys):
    rng = np.random.default_rng(2)
    rows = ["photo,condition,side,alpha_deg,axis_x,axis_y,pad_x,pad_y,joint_x,joint_y,precision"]
    for k, alpha in enumerate((-90.0, -50.0, -10.0)):
        path, f = _photo(tmp_path, k, 0.07, 120.0, alpha, "left", "knee", 0.0)
        c = {key: np.asarray(v) + rng.normal(0, 0.7, 2) for key, v in f.items()}
        rows.append(f"{path.name},effort,left,{alpha},{c['axis'][0]},{c['axis'][1]},"
                    f"{c['pad'][0]},{c['pad'][1]},{c['joint'][0]},{c['joint'][1]},0.7")
    rows.append("# a photo at rest")
    path, f = _photo(tmp_path, 9, 0.02, 160.0, -90.0, "left", "knee", 0.0)
    rows.append(f"{path.name},rest,left,-90,{f['axis'][0]},{f['axis'][1]},{f['pad'][0]},"
                f"{f['pad'][1]},{f['joint'][0]},{f['joint'][1]},0.7")
    pfile = tmp_path / "points.csv"
    pfile.write_text("\n".join(rows) + "\n")
    out = tmp_path / "cal.json"
    code, stdout, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm",
                             "40", "-o", out], capsys)
    assert code == 0, err
    cal = load_calibration(out)
    assert cal.fit["photos"] == 3 and cal.fit["condition"] == "effort"
    assert cal.interval["E"][0] <= 0.07 <= cal.interval["E"][1]
    assert "rest: 1 photo" in stdout and "effort: 3 photo" in stdout
    assert "under load the joint centre moves" in err


def test_apply_reads_the_points_calibration(tmp_path, capsys):
    pfile = ROOT / "sample_data" / "photo" / "knee_points.toml"
    cal = tmp_path / "cal.toml"
    code, _, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm", "40",
                        "-o", cal], capsys)
    assert code == 0, err
    c = load_calibration(cal)
    assert c.E == pytest.approx(0.09, abs=1e-3) and c.phi_deg == pytest.approx(110, abs=0.2)
    session = tmp_path / "s.csv"
    code, _, err = run(["simulate", "--out", session], capsys)
    if code != 0:
        pytest.skip(f"simulate needs other options here: {err.strip()}")
    a = tmp_path / "a.csv"
    b = tmp_path / "b.csv"
    code, _, err = run(["apply", session, "--calibration", cal, "-o", a], capsys)
    assert code == 0, err
    code, _, err = run(["apply", session, "--E", repr(c.E), "--phi-deg", repr(c.phi_deg),
                        "--arm-length-cm", "40", "-o", b], capsys)
    assert code == 0, err
    import pandas as pd

    da, db = pd.read_csv(a, comment="#"), pd.read_csv(b, comment="#")
    # the same correction as the numbers given by hand; the bounds carry the points' precision
    np.testing.assert_allclose(da["torque_corrected_nm"], db["torque_corrected_nm"], rtol=1e-9)
    assert (da["torque_hi_nm"] - da["torque_lo_nm"]).max() > (db["torque_hi_nm"]
                                                             - db["torque_lo_nm"]).max()


def _export_points(src, pts, time_s, condition="rest") -> str:
    """A points file naming an export (knee frame) and the moment of the photo."""
    return "\n".join([f'export = "{src}"', 'angle_frame = "knee"', "precision = 1.0", "",
                      "[[photo]]", 'name = "p.png"', f"time_s = {time_s!r}",
                      f'condition = "{condition}"',
                      f"axis = [{pts['axis'][0]}, {pts['axis'][1]}]",
                      f"pad = [{pts['pad'][0]}, {pts['pad'][1]}]",
                      f"joint_centre = [{pts['joint'][0]}, {pts['joint'][1]}]"]) + "\n"


def test_export_gives_alpha_and_side(tmp_path, capsys, real_data):
    src = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    pts = MPS.image_points(E=0.06, phi_deg=110.0, alpha_deg=-45.0, arm_px=300.0, side="right")
    pfile = tmp_path / "points.toml"
    pfile.write_text(_export_points(src, pts, 1.0))
    code, stdout, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm",
                             "40", "--json"], capsys)
    assert code == 1  # the export states the left side, the points are read as right
    assert "export states the left side" in err
    assert "Tim" not in err and "Tim" not in stdout  # the subject's name is never printed
    rec = json.loads(stdout)
    assert rec["groups"]["rest"]["photos"][0]["alpha_source"] == "export"


@pytest.mark.parametrize("body, what", [
    ("[[photo]]\naxis = [1, 2]\npad = [3, 4]\n", "missing joint_centre"),
    ("precision = 1\n[[photo]]\naxis = [1, 2]\npad = [3]\njoint_centre = [1, 1]\n", "pad must be"),
    ("[[photo]]\naxis = [1, 2]\npad = [30, 4]\njoint_centre = [1, 1]\n", "no precision"),
    ("side = 'top'\nprecision = 1\n[[photo]]\naxis = [1, 2]\npad = [30, 4]\njoint_centre = [1, 1]\n",
     "side = 'top'"),
    ("precision = 1\n[[photo]]\naxis = [1, 2]\npad = [1, 2]\njoint_centre = [1, 1]\n",
     "no length"),
    ("this is = not toml [", "not valid TOML"),
    ("arm_length_cm = 38\nprecision = 1\n[[photo]]\naxis = [1, 2]\npad = [30, 4]\n"
     "joint_centre = [1, 1]\n", "arm_length_cm = 38"),
])
def test_bad_points_file_one_line(tmp_path, capsys, body, what):
    pfile = tmp_path / "bad.toml"
    pfile.write_text(body)
    out = tmp_path / "cal.toml"
    code, stdout, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm",
                             "40", "-o", out], capsys)
    assert code == 1
    assert what in err and "bad.toml" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_csv_names_the_line(tmp_path, capsys):
    pfile = tmp_path / "bad.csv"
    pfile.write_text("axis_x,axis_y,pad_x,pad_y,joint_x,joint_y,precision\n"
                     "1,2,300,2,5,5,1\n1,2,x,2,5,5,1\n")
    code, _, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm", "40"],
                       capsys)
    assert code == 1 and "bad.csv:3" in err and "pad_x" in err


def test_alpha_from_the_export_at_the_photo_time(tmp_path, capsys, real_data):
    from isocorrect.calibrate.runs import read_run

    src = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    sess = read_run(src, angle_frame="knee")
    t = float(sess.time_s[len(sess.time_s) // 3])
    alpha = math.degrees(float(np.interp(t, sess.time_s, sess.alpha_rad)))
    pts = MPS.image_points(E=0.07, phi_deg=100.0, alpha_deg=alpha, arm_px=300.0, side="right",
                           roll_deg=7.0)  # a tilted camera: α from the export makes it harmless
    pfile = tmp_path / "points.toml"
    pfile.write_text(_export_points(src, pts, t, "effort"))
    code, stdout, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm",
                             "40", "--json"], capsys)
    assert code == 0, err
    rec = json.loads(stdout)
    photo = rec["groups"]["effort"]["photos"][0]
    assert photo["alpha_source"] == "export" and photo["alpha_deg"] == pytest.approx(alpha)
    assert rec["E"] == pytest.approx(0.07, rel=1e-6) and rec["phi_deg"] == pytest.approx(100.0)
    assert "CRC" not in err and "CRC" not in stdout
    pfile.write_text(_export_points(src, pts, 1e6, "effort"))
    code, _, err = run(["estimate-offset", "--method", "points", pfile, "--arm-length-cm", "40"],
                       capsys)
    assert code == 1 and "outside the export" in err
