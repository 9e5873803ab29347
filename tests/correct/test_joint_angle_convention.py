"""One angle convention per joint across vendors: knee flexion, 0 = full extension, flexion
positive, whether the file counts flexion (Cybex/HUMAC) or extension (CON-TREX, negative in
flexion); the file's own angle stays in its columns. Anatomical words name each movement's
torque and motion. Checked against the files' own columns read with the csv module, with no
offset (E = 0, so the limb angle is the arm angle)."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from isocorrect.cli.main import main
from isocorrect.io.frames import joint_angle_deg

NO_OFFSET = ["--E", "0", "--phi-deg", "90", "--gravity", "perfect"]


def _apply(path, out, capsys):
    with pytest.raises(SystemExit) as ex:
        main(["apply", str(path), "-o", str(out), *NO_OFFSET])
    assert ex.value.code == 0, capsys.readouterr().err
    capsys.readouterr()
    with open(out, newline="") as fh:
        samples = list(csv.DictReader(fh))
    with open(out.with_name(out.stem + "_reps.csv"), newline="") as fh:
        reps = list(csv.DictReader(fh))
    return samples, reps


def _cybex_positions(path):
    rows = list(csv.reader(path.read_text(encoding="utf-8-sig").splitlines()))
    j = next(k for k, h in enumerate(rows[0]) if h.startswith("Position("))
    body = [r for r in rows[1:] if r]
    if all(float(x or 0) == 0 for x in body[-1][2:]):  # the closing row: zero after the time
        body = body[:-1]
    return np.array([float(r[j]) for r in body])


def _contrex_angles(path):
    lines = path.read_text(encoding="cp1252").splitlines()
    data = lines[lines.index("[data]") + 1:]
    return np.array([float(r[2]) for r in csv.reader(data, delimiter="\t")
                     if r and any(c.strip() for c in r)])


def _check_words(reps):
    for r in reps:
        assert r["torque_action"] == {"ccw": "extension", "cw": "flexion"}[r["torque_direction"]]
        if r["kind"] == "dynamic":
            assert r["motion_action"] == {"ccw": "extension", "cw": "flexion"}[
                r["motion_direction"]]


def test_cybex_knee_is_flexion_positive_as_the_file(real_data, tmp_path, capsys):
    path = real_data / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    samples, reps = _apply(path, tmp_path / "c.csv", capsys)
    want = _cybex_positions(path)
    got = np.array([float(s["joint_angle_deg"]) for s in samples])
    assert got.size == want.size
    np.testing.assert_allclose(got, want, atol=1e-6)
    _check_words(reps)


def test_contrex_knee_is_flexion_positive_against_the_file(real_data, tmp_path, capsys):
    path = real_data / "contrex" / "CTM905.CTM"
    samples, reps = _apply(path, tmp_path / "k.csv", capsys)
    file_angle = _contrex_angles(path)
    got = np.array([float(s["joint_angle_deg"]) for s in samples])
    kept = np.array([float(s["angle_file_deg"]) for s in samples])
    # the file's own angle is kept; the joint angle is its negative (CON-TREX counts extension)
    assert np.isin(np.round(kept, 3), np.round(file_angle, 3)).all()
    np.testing.assert_allclose(got, -kept, atol=1e-6)
    assert got.min() > -5 and got.max() > 60  # 0 near full extension, flexion positive
    _check_words(reps)
    for r in reps:
        assert float(r["angle_of_peak_joint_deg"]) == pytest.approx(
            -float(r["angle_of_peak_limb_file_deg"]), abs=1e-6)


def test_frames_that_name_no_joint_give_no_joint_angle():
    assert np.isnan(joint_angle_deg("model", [10.0, 20.0])).all()
    assert np.isnan(joint_angle_deg(None, 5.0))
    # elbow: α = flexion − 90 in the model frame, so flexion = α + 90
    assert joint_angle_deg("elbow", -90.0) == pytest.approx(0.0)
    assert joint_angle_deg("ankle", -20.0) == pytest.approx(20.0)  # plantar flexion positive
