"""A calibration's angle frame applies only to plain tables without a frame of their own:
vendor exports keep theirs, files isocorrect wrote stay in the model frame, and
--angle-frame still overrides every file."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from _cli import run

CAL = """schema_version = 1
E = 0.05
phi_deg = 90
arm_length_m = 0.4
angle_frame = "knee"
"""


@pytest.fixture
def cal(tmp_path):
    p = tmp_path / "cal_knee.toml"
    p.write_text(CAL, encoding="utf-8")
    return p


def _apply(args, capsys):
    code, out, err = run(["apply", *args, "--json"], capsys)
    assert code == 0, err
    return json.loads(out)


def test_a_plain_table_without_a_frame_takes_the_calibrations(cal, tmp_path, capsys):
    # knee flexion 90 → 0 (a lab table, no provenance): read as α = −flexion
    t = np.arange(0, 3, 0.01)
    flex = 90 - 30 * t
    pd.DataFrame({"time": t, "angle": flex, "torque": 40 + 10 * np.sin(t)}).to_csv(
        tmp_path / "lab.csv", index=False)
    with_cal = _apply([tmp_path / "lab.csv", "--calibration", cal], capsys)
    given = _apply([tmp_path / "lab.csv", "--E", "0.05", "--phi-deg", "90",
                    "--arm-length-cm", "40", "--angle-frame", "knee"], capsys)
    assert with_cal["frame"]["name"] == "knee" == given["frame"]["name"]
    assert with_cal["correction_factor_range"] == pytest.approx(given["correction_factor_range"])


def test_a_vendor_export_keeps_its_own_frame(cal, real_data, capsys):
    doc = _apply([real_data / "contrex" / "CTM380.CTM", "--calibration", cal], capsys)
    assert doc["frame"]["name"] == "contrex-knee"
    assert not any("replaces the file's own frame" in w for w in doc["warnings"])


def test_a_file_isocorrect_wrote_stays_in_the_model_frame(cal, tmp_path, capsys):
    code, _, err = run(["simulate", "-o", tmp_path / "sim.csv", "--reps", "1"], capsys)
    assert code == 0, err
    doc = _apply([tmp_path / "sim.csv", "--calibration", cal], capsys)
    assert doc["frame"]["name"] == "model"


def test_angle_frame_still_overrides(cal, real_data, capsys):
    doc = _apply([real_data / "contrex" / "CTM380.CTM", "--calibration", cal,
                  "--angle-frame", "knee"], capsys)
    assert doc["frame"]["name"] == "knee"


def test_stdin_with_a_calibration_is_read_once(cal, tmp_path, monkeypatch, capsys):
    # the plain table's second parse (in the calibration's frame) must not read stdin again
    import io
    import sys

    t = np.arange(0, 3, 0.01)
    text = pd.DataFrame({"time": t, "angle": 90 - 30 * t,
                         "torque": 40 + 10 * np.sin(t)}).to_csv(index=False)
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(text.encode())))
    doc = _apply(["-", "--calibration", cal], capsys)
    assert doc["frame"]["name"] == "knee" and doc["n_samples"] == t.size
