"""The cross-check "largest |torque| outside every scored movement" compares the file's own
reading: the file's largest raw value against the largest raw value inside the movements
(not the corrected torque, which the offset and gravity change). Checked on the segmentation
directly and on simulated sessions (a CON-TREX-like return whose largest reading lies
outside every movement) corrected with `correct_session`."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.segment import segment
from isocorrect.segment.checks import largest_torque_check
from isocorrect.physics.simulation import SimulationSpec, simulate_session


def _session(seed: int, speed: float):
    model = Model("offset", E=0.1, phi_deg=90)
    spec = SimulationSpec(speeds_dps=[speed], torques_nm=[150.0], reps=3, fs_hz=200.0,
                          noise_nm=0.3, seed=seed, contraction="concentric")
    return session_from_frame(simulate_session(model, spec))


def _outside_spike(s, factor: float, rng) -> tuple[int, float]:
    """A short burst of the reading outside every movement, ``factor`` × the file's largest."""
    seg = segment(s.time_s, s.alpha_dot_rad_s, s.torque_nm, s.extra)
    rest = np.flatnonzero(seg.movement == 0)
    rest = rest[(rest > 10) & (rest < len(s) - 10)]
    i = int(rng.choice(rest))
    value = -factor * float(np.max(np.abs(s.torque_nm)))
    s.torque_nm = s.torque_nm.copy()
    s.torque_nm[i] = value
    return i, value


def test_the_check_reads_the_raw_torque_when_given():
    t = np.arange(1000) * 0.01
    vel = np.where((t > 2) & (t < 4), 1.0, 0.0)  # one sweep at 57 °/s
    raw = np.where(vel > 0, 100.0, 1.0)
    raw[800] = 120.0  # the file's largest, outside the sweep
    corrected = raw.copy()
    corrected[800] = 90.0  # the correction lowers it below the peak inside
    seg_c = segment(t, vel, corrected)
    assert not seg_c.checks["outside"]
    seg_r = segment(t, vel, corrected, raw_torque_nm=raw)
    assert seg_r.checks["outside"] and seg_r.checks["largest_nm"] == 120.0
    assert seg_r.checks["largest_in_movements_nm"] == 100.0
    assert any("120.0 N·m" in w and "outside every scored movement" in w
               for w in seg_r.warnings)


@pytest.mark.parametrize("seed,speed", [(0, 180.0), (1, 240.0), (2, 60.0)])
def test_apply_warns_with_the_files_own_values(seed, speed):
    rng = np.random.default_rng(seed)
    s = _session(seed, speed)
    i, value = _outside_spike(s, 1.2, rng)
    raw = np.asarray(s.torque_nm)
    model = Model("offset", E=0.1, phi_deg=90)
    res = correct_session(s, model)
    movement = res.columns["movement"]
    assert movement[i] == 0
    big = largest_torque_check(res.columns["time_s"], raw, movement)
    assert big["largest_nm"] == pytest.approx(abs(value))
    want = f"({abs(value):.1f} N·m at {res.columns['time_s'][i]:.2f} s)"
    inside = float(np.max(np.abs(raw[movement > 0])))
    warn = [w for w in res.summary["warnings"] if "outside every scored movement" in w]
    assert len(warn) == 1 and want in warn[0] and f"largest inside: {inside:.1f} N·m" in warn[0]
    # the largest raw peak reported is the largest raw value inside
    assert np.nanmax(np.abs(res.rep_columns["peak_torque_raw_nm"])) <= inside + 1e-9


@pytest.mark.parametrize("seed", [3, 4])
def test_no_warning_when_the_largest_reading_is_inside(seed):
    s = _session(seed, 180.0)
    res = correct_session(s, Model("offset", E=0.1, phi_deg=90))
    assert not any("outside every scored movement" in w for w in res.summary["warnings"])


@pytest.mark.parametrize("outside,said", [(100.5, False), (101.2, True), (100.0 + 3.0, False)])
def test_an_edge_sample_within_the_margin_is_not_said(outside, said):
    t = np.arange(1000) * 0.01
    vel = np.where((t > 2) & (t < 4), 1.0, 0.0)
    raw = np.where(vel > 0, 100.0, 1.0)
    raw[800] = outside
    noise = 1.01 if outside == 103.0 else 0.0  # 3 SD = 3.03 N·m covers a 3 N·m excess
    seg = segment(t, vel, raw, noise_nm=noise)
    assert seg.checks["outside"] is said
