"""The ergometer's gravity table checked against the passive movement of its own file."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.io.gravity_table import check_table, session_table_evidence
from isocorrect.segment import segment
from isocorrect.io.frames import get_frame
from isocorrect.io.readers import read_session
from isocorrect.io.readers.contrex import LEFT_RULE, RIGHT_RULE, table_mappings


def _machine_table(zero_deg: float, side: str, mgl: float = 20.0) -> np.ndarray:
    """A 360-value table as a machine would store it: the limb weight per system degree."""
    k = np.arange(360.0)
    a_anat = (k - zero_deg) if side == "right" else (zero_deg - k)
    a_anat = (a_anat + 180) % 360 - 180
    w = np.where((a_anat > -100) & (a_anat < 10), mgl * np.cos(np.radians(a_anat)), 0.0)
    return w if side == "right" else -w


@pytest.mark.parametrize("side,zero", [("right", 260.0), ("left", 100.0), ("right", 40.0)])
@pytest.mark.parametrize("truth", ["rule", "other"])
def test_the_mapping_that_made_the_reading_is_found(side, zero, truth):
    rng = np.random.default_rng(int(zero) + (truth == "rule"))
    frame = get_frame("contrex-knee")
    cands = table_mappings(_machine_table(zero, side), zero, frame)
    rule = RIGHT_RULE if side == "right" else LEFT_RULE
    true_label = rule if truth == "rule" else next(
        k for k, (a, g) in cands.items() if k != rule and np.ptp(g) > 0)
    alpha = np.radians(np.linspace(-85, -5, 1500))
    ang, g = cands[true_label]
    reading = np.interp(np.degrees(alpha), ang, g) * 0.9 + 1.0 + rng.normal(0, 0.8, alpha.size)
    ev = check_table(alpha, reading, np.ones(alpha.size, bool), cands, rule)
    assert ev.best is not None and ev.best.mapping == true_label
    assert ev.verdict == ("rule confirmed" if truth == "rule" else "another mapping fits")
    assert bool(ev.warnings()) == (truth != "rule")
    for w in ev.warnings():  # the mapping that fits, named in the words and as the value
        assert (w.kind, w.code, w.value) == ("warning", "read.gravity_table_other_mapping",
                                             true_label)
        assert f"; {true_label} fits" in w


def test_a_corrected_or_active_reading_fits_no_mapping():
    frame = get_frame("contrex-knee")
    cands = table_mappings(_machine_table(260.0, "right"), 260.0, frame)
    alpha = np.radians(np.linspace(-85, -5, 1500))
    rng = np.random.default_rng(3)
    for reading in (rng.normal(0, 1.0, alpha.size),                      # corrected already
                    5 + 8 * np.sin(np.linspace(0, 9, alpha.size))):        # not relaxed
        ev = check_table(alpha, reading, np.ones(alpha.size, bool), cands, RIGHT_RULE)
        assert ev.verdict == "none fits"
        assert "none of this file's passive movement" in ev.warnings()[0]
        assert ev.warnings()[0].code == "read.gravity_table_fits_none"
        assert ev.warnings()[0].value == ev.rms_raw_nm


def test_too_little_passive_movement_gives_no_verdict():
    frame = get_frame("contrex-knee")
    cands = table_mappings(_machine_table(260.0, "right"), 260.0, frame)
    alpha = np.radians(np.linspace(-50, -40, 1000))  # a 10° arc only
    ev = check_table(alpha, np.zeros(alpha.size), np.ones(alpha.size, bool), cands, RIGHT_RULE)
    assert ev.verdict == "no passive segment" and not ev.warnings()


def _evidence(path):
    s = read_session(path)
    seg = segment(s.time_s, s.alpha_dot_rad_s, s.torque_nm, s.extra, metadata=s.metadata)
    return session_table_evidence(s, seg)


def test_real_right_cpm_trial_confirms_the_right_rule(real_data):
    ev = _evidence(real_data / "contrex" / "CTM387.CTM")
    assert ev.verdict == "rule confirmed" and ev.best.mapping == RIGHT_RULE
    assert ev.best.rms_after_nm < 0.6 * ev.rms_raw_nm


def test_real_left_cpm_trial_fits_no_mapping_and_says_so(real_data):
    ev = _evidence(real_data / "contrex" / "CTM397.CTM")
    assert ev.verdict == "none fits"
    by_rule = next(c for c in ev.candidates if c.mapping == LEFT_RULE)
    assert by_rule.rms_after_nm > ev.rms_raw_nm  # removing the table makes the passive worse
    assert ev.warnings()


def test_real_files_without_passive_movement_give_no_verdict(real_data):
    for name in ("CTM380.CTM", "CTM389.CTM"):
        assert _evidence(real_data / "contrex" / name).verdict == "no passive segment"


def test_inspect_and_apply_say_what_the_check_found(real_data, tmp_path, capsys):
    from _cli import run

    for name, warned in (("CTM387.CTM", False), ("CTM397.CTM", True)):
        path = real_data / "contrex" / name
        code, out, err = run(["inspect", path, "--json"], capsys)
        assert code == 0, err
        import json

        info = json.loads(out)
        assert info["gravity_table"]["check"]["verdict"] == (
            "none fits" if warned else "rule confirmed")
        code, _, err = run(["apply", path, "--E", "0.05", "--phi-deg", "90", "--arm-length-cm",
                            "40", "-o", tmp_path / f"{name}.csv"], capsys)
        assert code == 0, err
        assert ("fits none of this file's passive movement" in err) == warned, err
