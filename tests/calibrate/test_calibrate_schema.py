"""The calibration file: TOML writer round trip, loader validation."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from isocorrect.calibrate.schema import Calibration, load_calibration
from isocorrect.calibrate.tomlw import dumps
from isocorrect.errors import InputError


def _cal(**kw):
    base = dict(E=0.08, phi_deg=110.0, cov=np.array([[1e-6, 2e-5], [2e-5, 0.25]]),
                arm_length_m=0.4, angle_frame="model", method="reference",
                frame={"name": "model", "sign": 1.0, "zero_deg": 0.0},
                interval={"level": 0.95, "E": [0.078, 0.082], "phi_deg": [109.0, 111.0]},
                fit={"residual_rms_nm": 0.3, "noise_floor_nm": 0.29, "n_samples": 1000,
                     "n_eff": 800.5},
                warnings=['a "quoted" warning\nwith a newline'],
                provenance={"tool": "isocorrect", "inputs": {"run 1 (left).csv": "ab" * 32}})
    base.update(kw)
    return Calibration(**base)


@pytest.mark.parametrize("suffix", [".toml", ".json", ".cal"])
def test_round_trip(tmp_path, suffix):
    cal = _cal()
    path = tmp_path / f"c{suffix}"
    cal.write(path, fmt="json" if suffix == ".cal" else None)
    back = load_calibration(path)
    assert back.E == cal.E and back.phi_deg == cal.phi_deg
    np.testing.assert_array_equal(back.cov, cal.cov)
    assert back.arm_length_m == 0.4 and back.method == "reference"
    assert back.angle_frame == "model"
    assert back.d_cm == pytest.approx(3.2)
    assert back.warnings == cal.warnings
    assert back.provenance["inputs"] == cal.provenance["inputs"]
    assert back.fit["n_eff"] == 800.5 and back.fit["n_samples"] == 1000


def test_toml_file_is_plain_toml(tmp_path):
    path = tmp_path / "c.toml"
    _cal().write(path)
    doc = tomllib.loads(path.read_text())
    assert doc["schema_version"] == 1
    assert doc["kind"] == "isocorrect-calibration"
    assert doc["interval"]["E"] == [0.078, 0.082]


_scalars = st.one_of(
    st.booleans(), st.integers(-2**62, 2**62), st.text(max_size=12),
    st.floats(allow_nan=False, allow_infinity=True))
_keys = st.text(min_size=1, max_size=8)


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.dictionaries(_keys, st.one_of(
    _scalars, st.lists(st.floats(allow_nan=False), max_size=4),
    st.lists(st.lists(st.integers(-9, 9), max_size=3), max_size=3),
    st.dictionaries(_keys, st.one_of(_scalars, st.dictionaries(_keys, _scalars, max_size=3)),
                    max_size=4)), max_size=6))
def test_toml_writer_round_trips_anything_it_accepts(doc):
    assert tomllib.loads(dumps(doc)) == doc


def test_toml_writer_nan():
    out = tomllib.loads(dumps({"x": float("nan"), "y": [float("-inf")]}))
    assert math.isnan(out["x"]) and out["y"] == [-math.inf]


def _write(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, words", [
    ("E = 0.1\nphi_deg = 90\narm_length_m = 0.4\n", "no schema_version"),
    ("schema_version = 2\nE = 0.1\nphi_deg = 90\narm_length_m = 0.4\n", "newer"),
    ("schema_version = 0\nE = 0.1\nphi_deg = 90\narm_length_m = 0.4\n", "unknown schema_version"),
    ("schema_version = 1\nphi_deg = 90\narm_length_m = 0.4\n", "missing key 'E'"),
    ("schema_version = 1\nE = 1.0\nphi_deg = 90\narm_length_m = 0.4\n", "out of range"),
    ("schema_version = 1\nE = 0.1\nphi_deg = nan\narm_length_m = 0.4\n", "not finite"),
    ("schema_version = 1\nE = 0.1\nphi_deg = 90\narm_length_m = -1\n", "positive"),
    ("schema_version = 1\nE = 0.1\nphi_deg = 90\narm_length_m = 0.4\ncov = [1, 2]\n", "2×2"),
    ("schema_version = 1\nE = 0.1\nphi_deg = 90\narm_length_m = 0.4\nmethod = 'x'\n", "method"),
    ("schema_version = 1\nE = 'big'\nphi_deg = 90\narm_length_m = 0.4\n", "not a number"),
    ("schema_version = \n", "not valid TOML"),
])
def test_bad_files_raise_one_line_input_error(tmp_path, text, words):
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as ei:
        load_calibration(p)
    msg = str(ei.value)
    assert words in msg and str(p) in msg and "\n" not in msg


def test_bad_json_names_line(tmp_path):
    p = _write(tmp_path, '{"schema_version": 1,\n "E": }', "c.json")
    with pytest.raises(InputError) as ei:
        load_calibration(p)
    assert f"{p}:2:" in str(ei.value)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_calibration(tmp_path / "nope.toml")


def test_hand_written_minimal_file(tmp_path):
    p = _write(tmp_path, "schema_version = 1\nE = 0.05\nphi_deg = 90\narm_length_m = 0.38\n")
    cal = load_calibration(p)
    assert cal.method == "manual" and cal.angle_frame == "model"
    np.testing.assert_array_equal(cal.cov, np.zeros((2, 2)))
    assert any("no covariance" in w for w in cal.warnings)
    assert cal.d_cm == pytest.approx(1.9)
    assert cal.model_params() == {"E": 0.05, "phi_deg": 90.0, "arm_length_m": 0.38}


def test_json_and_toml_hold_the_same_keys(tmp_path):
    cal = _cal()
    a = tomllib.loads(cal.dumps("toml"))
    b = json.loads(cal.dumps("json"))
    assert a == b
