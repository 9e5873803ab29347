"""Segmentation of whole protocols: mixed speeds, con-ecc, torque held at reversals,
machine returns, torque vs motion direction, isometric files (simulated truth)."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.segment import program_modes, segment
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session
from isocorrect.units import DEG

M = Model("offset", E=0.06, phi_deg=95, arm_length_m=0.4)


def _unmarked(df):
    """The simulated table without the simulator's own labels (what a bare export holds)."""
    return df.drop(columns=["rep", "phase", "speed_dps", "set", "torque_level_nm"])


def _correct(df, noise=0.5):
    return correct_session(session_from_frame(df), M, Uncertainty(noise_nm=noise))


def test_mixed_speeds_keep_every_sweep_whole():
    # 3 cycles at 30 °/s then 3 at 300 °/s in one file: the slow sweeps run at a tenth of
    # the file's top speed, where a file-wide "moving" threshold would cut them to pieces
    df = simulate_session(M, SimulationSpec(speeds_dps=[30.0, 300.0], torques_nm=[120.0],
                                            contraction="concentric", reps=3, noise_nm=0.5,
                                            seed=3))
    res = _correct(_unmarked(df))
    reps = res.reps
    assert len(reps) == 12  # 2 speeds × 3 cycles × 2 sweeps
    assert set(reps["kind"]) == {"dynamic"} and set(reps["phase"]) == {"con"}
    slow = reps[reps["speed_dps"] < 100]
    fast = reps[reps["speed_dps"] >= 100]
    assert len(slow) == 6 and len(fast) == 6
    np.testing.assert_allclose(slow["measured_speed_dps"], 30.0, rtol=0.03)
    np.testing.assert_allclose(fast["measured_speed_dps"], 300.0, rtol=0.03)
    # each slow sweep spans the whole range of motion in one movement
    lo, hi = SimulationSpec().range_deg
    span = (slow["end_s"] - slow["start_s"]).to_numpy()
    np.testing.assert_allclose(span, (hi - lo) / 30.0, rtol=0.1)
    # concentric work: every sweep does positive work close to the truth (∫ C dβ > 0)
    assert (reps["work_j"] > 0).all()
    speeds = sorted(r["speed_dps"] for r in res.summary["ratios"])
    assert speeds == [30.0, 300.0]
    assert all(r["cw_phase"] == r["ccw_phase"] == "con" for r in res.summary["ratios"])


def test_con_ecc_ratios_only_between_the_same_mode():
    df = simulate_session(M, SimulationSpec(speeds_dps=[60.0], torques_nm=[100.0],
                                            contraction="con-ecc", reps=3, noise_nm=0.5, seed=5))
    res = _correct(_unmarked(df))
    reps = res.reps
    assert len(reps) == 12
    # concentric: torque with the motion; eccentric: against it
    con = reps[reps["phase"] == "con"]
    ecc = reps[reps["phase"] == "ecc"]
    assert len(con) == 6 and len(ecc) == 6
    assert (con["torque_direction"] == con["motion_direction"]).all()
    assert (ecc["torque_direction"] != ecc["motion_direction"]).all()
    pairs = sorted((r["cw_phase"], r["ccw_phase"]) for r in res.summary["ratios"])
    assert pairs == [("con", "con"), ("ecc", "ecc")]
    assert {r["speed_dps"] for r in res.summary["ratios"]} == {60.0}


def test_eccentric_torque_and_motion_directions_are_both_reported():
    df = simulate_session(M, SimulationSpec(speeds_dps=[30.0], torques_nm=[150.0],
                                            contraction="eccentric", reps=2, noise_nm=0.3,
                                            seed=2))
    res = _correct(_unmarked(df), noise=0.3)
    reps = res.reps
    assert len(reps) == 4
    vel = df["velocity_deg_s"].to_numpy()
    ref = df["reference_torque_nm"].to_numpy()
    t = df["time_s"].to_numpy()
    for _, r in reps.iterrows():
        mid = np.searchsorted(t, 0.5 * (r["start_s"] + r["end_s"]))
        motion = "ccw" if vel[mid] > 0 else "cw"
        torque = "ccw" if ref[mid] > 0 else "cw"
        assert r["motion_direction"] == motion and r["torque_direction"] == torque
        assert motion != torque and r["phase"] == "ecc"


def test_torque_held_at_the_reversals_is_not_an_isometric_contraction():
    # the subject keeps pushing while the arm waits 0.4 s at each end of the range
    df = simulate_session(M, SimulationSpec(speeds_dps=[60.0], torques_nm=[100.0],
                                            contraction="concentric", reps=3, pause_s=0.4,
                                            noise_nm=0.3, seed=7))
    vel = df["velocity_deg_s"].to_numpy()
    ref = df["reference_torque_nm"].to_numpy().copy()
    still = np.abs(vel) < 1e-9
    moving = ~still
    # torque in each pause: the torque the previous sweep ended with, held
    last = np.maximum.accumulate(np.where(moving, np.arange(len(df)), 0))
    sign_prev = np.sign(vel[last])
    started = np.cumsum(moving) > 0
    ended = np.cumsum(moving[::-1])[::-1] > 0
    hold = still & started & ended
    ref[hold] = 60.0 * sign_prev[hold]
    df = df.assign(reference_torque_nm=ref,
                   torque_nm=M.forward(session_from_frame(df).kinematics(), ref))
    res = _correct(_unmarked(df), noise=0.3)
    reps = res.reps
    assert len(reps) == 6 and set(reps["kind"]) == {"dynamic"}
    assert all(r["speed_dps"] > 0 for r in res.summary["ratios"])
    assert any("reversal" in n for n in res.summary["notes"])


def _sweeps(parts, fs=100.0, ramp_s=0.05):
    """Trapezoidal sweeps back to back: (speed_dps signed, angle span deg, torque_nm)."""
    t_all, v_all, c_all = [], [], []
    t0 = 0.0
    for v, span, c in parts:
        dur = abs(span / v) + ramp_s
        t = np.arange(0.0, dur, 1.0 / fs)
        env = np.clip(np.minimum(t, dur - t) / ramp_s, 0.0, 1.0)
        t_all.append(t0 + t)
        v_all.append(v * env)
        c_all.append(c * np.sin(np.pi * t / dur) ** 2)
        t0 += dur + 1.0 / fs
    return np.concatenate(t_all), np.concatenate(v_all), np.concatenate(c_all)


def test_fast_returns_are_left_out_as_returns():
    # 60 °/s extensions with effort, 180 °/s machine returns with some torque of unknown sign
    parts = []
    for _ in range(4):
        parts += [(60.0, 80.0, 100.0), (-180.0, 80.0, -25.0)]
    t, v, c = _sweeps(parts)
    extra = {"speed_dps": np.full(t.size, 60.0)}
    seg = segment(t, v * DEG, c, extra, noise_nm=0.3)
    assert seg.n_movements == 4 and seg.n_returns == 4
    assert np.all(seg.motion == 1) and np.all(seg.direction == 1)
    assert set(seg.movement_phase) == {"con"}
    fast = np.abs(v) > 100
    assert np.all(seg.phase[fast] == "return") and np.all(seg.movement[fast] == 0)
    # without the programmed speed nothing tells a return from a test movement
    seg2 = segment(t, v * DEG, c, {}, noise_nm=0.3)
    assert seg2.n_movements == 8 and seg2.n_returns == 0


def test_programmed_modes_and_speeds_from_the_metadata():
    assert program_modes("isokin. ballistinen CPM/eks") == ["passive", "ecc"]
    assert program_modes("isokin. ballistinen kons/kons") == ["con", "con"]
    assert program_modes("con/ecc") == ["con", "ecc"]
    assert program_modes(None) == [] and program_modes("isokinetic") == []
    # passive 30 °/s extensions (a residual torque from the limb) and eccentric 300 °/s
    # flexions, marked as movement kinds 1 and 2: the passive ones never enter a ratio
    parts = []
    for _ in range(3):
        parts += [(30.0, 80.0, -15.0), (-300.0, 80.0, 180.0)]
    t, v, c = _sweeps(parts, fs=256.0)
    fast = np.abs(v) > 100
    kind = np.where(fast, 2, 1)
    seg = segment(t, v * DEG, c, {"move": kind}, noise_nm=0.3,
                  metadata={"speeds_dps": [30.0, 300.0], "program": "CPM/eks"})
    assert seg.n_movements == 6
    assert list(seg.mode) == ["passive", "ecc"] * 3
    assert list(seg.programmed_speed_dps) == [30.0, 300.0] * 3
    from isocorrect.correct.outcomes import ratios

    assert ratios(seg, np.full(6, 10.0)) == []


def test_isometric_file_still_gives_isometric_contractions_and_a_ratio():
    # holds in both directions at 3 angles: isometric contractions, ratio at 0 °/s allowed
    df = simulate_session(M, SimulationSpec(protocol="isometric", n_angles=3,
                                            torques_nm=[90.0, -45.0], reps=1, noise_nm=0.3,
                                            seed=1))
    res = _correct(_unmarked(df), noise=0.3)
    reps = res.reps
    assert len(reps) == 6 and set(reps["kind"]) == {"iso"}
    assert set(reps["motion_direction"]) == {"still"}
    (r,) = res.summary["ratios"]
    assert r["speed_dps"] == 0.0 and r["cw_phase"] == r["ccw_phase"] == "iso"
    assert r["ratio_cw_ccw"] == pytest.approx(0.5, abs=0.02)
