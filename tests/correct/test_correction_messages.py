"""Every warning and note of a correction is a structured message (isocorrect.messages): a
documented code of the right kind, the keywords its text names, and a value that is the
one the text states. Sessions are built to raise each of the correction's own messages."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from isocorrect.correct import correct_file
from isocorrect.correct.settings import settings_from_values
from isocorrect.messages import Message

DOCS = Path(__file__).resolve().parents[2] / "docs" / "messages.md"


def _documented() -> dict[str, str]:
    return dict(re.findall(r"^\| `([a-z0-9_.]+)` \| (\w+) \|",
                           DOCS.read_text(encoding="utf-8").split("## Codes")[1], flags=re.M))


def _table(path: Path, t, angle, torque, velocity=None) -> Path:
    cols = {"time_s": t, "angle_deg": angle, "torque_nm": torque}
    if velocity is not None:
        cols["velocity_deg_s"] = velocity
    pd.DataFrame(cols).to_csv(path, index=False)
    return path


def _sweeps(tmp_path, n_sweeps=4, fs=100.0) -> Path:
    t = np.arange(0, 2.0 * n_sweeps, 1 / fs)
    angle = -45 + 45 * np.sin(np.pi * t / 2.0)
    torque = 80 * np.abs(np.cos(np.pi * t / 2.0)) + 0.3 * np.random.default_rng(1).normal(
        size=t.size)
    return _table(tmp_path / "sweeps.csv", t, angle, torque)


def _short(tmp_path) -> Path:
    t = np.arange(12) / 100.0
    return _table(tmp_path / "short.csv", t, np.linspace(-90, -80, 12),
                  50 * np.sin(np.linspace(0.2, 3.0, 12)) + 2, velocity=np.full(12, 60.0))


def _flat(tmp_path) -> Path:
    t = np.arange(0, 5, 0.01)
    return _table(tmp_path / "flat.csv", t, np.full(t.size, -45.0),
                  0.2 * np.random.default_rng(2).normal(size=t.size))


def _messages(res) -> list:
    return list(res.summary["warnings"]) + list(res.summary["notes"])


def _check_all(res) -> dict[str, Message]:
    """Every message structured and documented; code → message."""
    doc = _documented()
    out = {}
    for m in _messages(res):
        assert isinstance(m, Message), repr(m)
        assert m.code in doc, m.code
        assert doc[m.code] == m.kind, (m.code, m.kind)
        assert m.params == tuple(dict.fromkeys(re.findall(r"`(\w+)`", m)))
        out.setdefault(m.code, m)
    for key in ("warnings", "notes"):
        assert [x.code for x in res.provenance[key]] == [x.code for x in res.summary[key]]
    return out


def test_a_short_run_says_its_noise_is_not_estimated_and_the_arm_assumed(tmp_path):
    got = _check_all(correct_file(_short(tmp_path), settings_from_values(E=0.05, phi_deg=90)))
    w = got["correct.noise_not_estimated"]
    assert w.kind == "warning" and w.value == 12 and "12 samples are too few" in w
    assert w.params == ("noise_nm",)
    a = got["correct.arm_length_assumed"]
    assert a.kind == "note" and a.value == pytest.approx(0.40) and "40 cm assumed" in a


def test_an_implausible_offset_names_its_value(tmp_path):
    got = _check_all(correct_file(_sweeps(tmp_path),
                                  settings_from_values(E=0.4, phi_deg=0, arm_length_cm=40)))
    w = got["correct.implausible_value"]
    assert w.value == pytest.approx(0.4) and "E = 0.4" in w


def test_a_still_arm_has_no_repetition(tmp_path):
    got = _check_all(correct_file(_flat(tmp_path),
                                  settings_from_values(E=0.05, phi_deg=0, arm_length_cm=40)))
    assert "correct.no_repetition" in got


def test_a_plain_table_with_a_limb_is_assumed_gravity_corrected(tmp_path):
    got = _check_all(correct_file(_sweeps(tmp_path), settings_from_values(
        E=0.05, phi_deg=0, arm_length_cm=40, limb_mass_kg=4.0, limb_com_cm=20)))
    w = got["correct.gravity_assumed_removed"]
    assert w.value == "perfect" and "C = R/V + ΔG" in w and "gravity" in w.params


def test_body_data_give_the_limb_with_a_note(tmp_path):
    got = _check_all(correct_file(_sweeps(tmp_path), settings_from_values(
        E=0.05, phi_deg=0, arm_length_cm=40, body_mass_kg=70, height_cm=175)))
    n = got["correct.limb_from_anthropometry"]
    assert n.kind == "note" and n.value in n


def test_a_calibration_at_another_arm_length_is_rescaled(tmp_path):
    cal = tmp_path / "cal.toml"
    cal.write_text("schema_version = 1\nE = 0.05\nphi_deg = 90\narm_length_m = 0.4\n",
                   encoding="utf-8")
    got = _check_all(correct_file(_sweeps(tmp_path), settings_from_values(
        calibration=cal, arm_length_cm=50)))
    assert got["correct.offset_rescaled"].value == pytest.approx(0.05 * 0.4 / 0.5)
    assert got["correct.offset_from_calibration"].value == pytest.approx(0.04)
    assert "E = 0.0400" in got["correct.offset_from_calibration"]
