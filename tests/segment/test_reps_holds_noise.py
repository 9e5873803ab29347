"""Segmentation traps: torque building before a hold, velocity noise, peaks that overshoot
their samples, passive sweeps carrying the limb's weight (known truth, built here)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.outcomes import peak_at, peak_values, ratios
from isocorrect.segment import segment
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session
from isocorrect.units import DEG

M = Model("offset", E=0.05, phi_deg=90, arm_length_m=0.4)
FS = 100.0


def _sweep(a0, a1, speed_dps):
    n = int(round(abs(a1 - a0) / speed_dps * FS))
    return np.linspace(a0, a1, n, endpoint=False)


def _session(angle_deg, torque_nm, *, vel_noise_dps=0.0, noise_nm=0.3, seed=0):
    """A bare export (no markers) whose true muscle torque is ``torque_nm``."""
    rng = np.random.default_rng(seed)
    t = np.arange(angle_deg.size) / FS
    vel = np.gradient(angle_deg, t) + vel_noise_dps * rng.standard_normal(t.size)
    df = pd.DataFrame({"time_s": t, "angle_deg": angle_deg, "velocity_deg_s": vel,
                       "torque_nm": 0.0})
    s = session_from_frame(df)
    s.torque_nm = M.forward(s.kinematics(), torque_nm) + noise_nm * rng.standard_normal(t.size)
    return s


def _holds(early_s=0.0, between=None):
    """Holds of 3 s at −90, −60, −30, 0° (150 N·m from 0.2 to 2.5 s into each), 60 °/s
    moves between; the torque rises 0 → 50 N·m over the last ``early_s`` of each move."""
    parts, torque = [], []
    prev = None
    for ang in (-90.0, -60.0, -30.0, 0.0):
        if prev is not None:
            mv = _sweep(prev, ang, 60.0)
            tq = np.zeros(mv.size) if between is None else np.full(mv.size, between)
            m = int(round(early_s * FS))
            if m:
                tq[-m:] = np.linspace(0.0, 50.0, m)
            parts.append(mv)
            torque.append(tq)
        h = np.full(300, ang)
        tq = np.zeros(300)
        tq[20:250] = 150.0
        parts.append(h)
        torque.append(tq)
        prev = ang
    return np.concatenate(parts), np.concatenate(torque)


def test_torque_building_as_the_arm_arrives_keeps_the_isometric_holds():
    # the subject starts pushing 0.1 s before the arm stops: that approach is no movement
    a, c = _holds(early_s=0.1)
    res = correct_session(_session(a, c), M, Uncertainty(noise_nm=0.3))
    reps = res.reps
    assert len(reps) == 4 and set(reps["kind"]) == {"iso"}
    np.testing.assert_allclose(reps["peak_torque_nm"], 150.0, atol=1.0)
    np.testing.assert_allclose(reps["start_s"], 0.2 + np.arange(4) * 3.5, atol=0.02)


def test_a_hold_far_above_the_torque_of_the_sweep_next_to_it_is_kept():
    # a dynamic file (40 N·m concentric sweeps) with 150 N·m holds right after each sweep
    a, c = _holds(between=40.0)
    res = correct_session(_session(a, c), M, Uncertainty(noise_nm=0.3))
    reps = res.reps
    iso = reps[reps["kind"] == "iso"]
    dyn = reps[reps["kind"] == "dynamic"]
    assert len(iso) == 4 and len(dyn) == 3 and set(dyn["phase"]) == {"con"}
    np.testing.assert_allclose(iso["peak_torque_nm"], 150.0, atol=1.0)
    assert not any("hold" in w for w in res.summary["warnings"])


def test_holds_left_out_next_to_sweeps_give_a_warning():
    # the same torque held 2.3 s right after each 150 N·m sweep: taken as torque kept at a
    # reversal, which the user must hear about (it may have been an isometric hold)
    a, c = _holds(between=150.0)
    res = correct_session(_session(a, c), M, Uncertainty(noise_nm=0.3))
    reps = res.reps
    # the first hold comes before any sweep: still an isometric contraction
    assert list(reps["kind"]) == ["iso"] + ["dynamic"] * 3
    (w,) = [w for w in res.summary["warnings"] if "isometric holds?" in w]
    assert w.startswith("3 still stretch(es)")


def test_velocity_noise_does_not_split_an_isometric_hold():
    # a still arm, velocity noise SD 3 °/s: one 3 s hold, no movement
    a = np.full(500, -45.0)
    c = np.r_[np.zeros(100), np.full(300, 150.0), np.zeros(100)]
    res = correct_session(_session(a, c, vel_noise_dps=3.0, seed=3), M,
                          Uncertainty(noise_nm=0.3))
    reps = res.reps
    assert len(reps) == 1 and reps["kind"][0] == "iso"
    assert reps["end_s"][0] - reps["start_s"][0] == pytest.approx(3.0, abs=0.03)
    assert reps["peak_torque_nm"][0] == pytest.approx(150.0, abs=1.0)


def test_velocity_noise_does_not_raise_the_measured_speed():
    # isokinetic con/con at 60 °/s, velocity noise SD 3 °/s (a mean of the fastest samples
    # read 65–70 °/s)
    parts, torque = [], []
    for _ in range(3):
        for a0, a1, sgn in ((-90.0, 0.0, 1.0), (0.0, -90.0, -1.0)):
            mv = _sweep(a0, a1, 60.0)
            parts += [mv, np.full(100, a1)]
            torque += [np.full(mv.size, 100.0 * sgn), np.zeros(100)]
    res = correct_session(_session(np.concatenate(parts), np.concatenate(torque),
                                   vel_noise_dps=3.0, seed=4), M, Uncertainty(noise_nm=0.3))
    reps = res.reps
    assert len(reps) == 6 and set(reps["phase"]) == {"con"}
    np.testing.assert_allclose(reps["measured_speed_dps"], 60.0, atol=1.5)
    (r,) = res.summary["ratios"]
    assert r["speed_dps"] == 60.0


@pytest.mark.parametrize("profile", ["constant", "physiological"])
def test_the_peak_never_exceeds_the_samples_it_comes_from(profile):
    df = simulate_session(M, SimulationSpec(speeds_dps=[60.0], torques_nm=[100.0],
                                            profile=profile, contraction="con-ecc", reps=3,
                                            noise_nm=0.5, seed=1))
    res = correct_session(session_from_frame(df), M, Uncertainty(noise_nm=0.5))
    reps, cols = res.reps, res.columns
    assert len(reps) == 12
    for k in range(len(reps)):
        sel = cols["movement"] == k + 1
        sign = 1.0 if reps["torque_direction"][k] == "ccw" else -1.0
        assert reps["peak_torque_smoothed_nm"][k] <= np.max(sign * cols["torque_corrected_nm"][sel])
        assert reps["peak_torque_raw_smoothed_nm"][k] <= np.max(sign * cols["torque_raw_nm"][sel])
        # the reported peaks are the largest samples themselves
        assert reps["peak_torque_nm"][k] == pytest.approx(np.max(sign * cols["torque_corrected_nm"][sel]))
        assert reps["peak_torque_raw_nm"][k] == pytest.approx(np.max(sign * cols["torque_raw_nm"][sel]))
    # the truth is 100 N·m (constant) or a smooth peak of 100 N·m (physiological)
    np.testing.assert_allclose(reps["peak_torque_smoothed_nm"], 100.0, atol=1.5)


def test_a_step_at_the_start_of_a_movement_does_not_overshoot():
    # noise-free: 0.5 s at rest, a 90° sweep whose torque steps 0 → 100 N·m 3 samples in;
    # the cubic smooth of the step alone overshoots by ≈ 8 %
    a = np.r_[np.full(50, -90.0), _sweep(-90.0, 0.0, 60.0), np.full(50, 0.0)]
    c = np.zeros(a.size)
    c[53:50 + 150] = 100.0
    t = np.arange(a.size) / FS
    seg = segment(t, np.gradient(a, t) * DEG, c, {}, noise_nm=0.0)
    assert seg.n_movements == 1
    peak, idx = peak_values(seg, c, smooth_n=11)
    assert peak[0] == pytest.approx(100.0, abs=1e-9)
    # the perturbation code sees the same smooth and cap
    assert peak_at(seg, c, idx, smooth_n=11, smoothed=True)[0] == pytest.approx(peak[0], abs=1e-9)
    assert peak_at(seg, 1.01 * c, idx, smooth_n=11, smoothed=True)[0] == pytest.approx(101.0, abs=1e-9)


def test_sweeps_carrying_only_the_limb_weight_are_passive_and_out_of_the_ratios():
    # 150 N·m concentric extensions; the flexions are passive but the limb's weight stays
    # in the torque (≈ 8 N·m, cw): no flexor/extensor ratio may come from them
    parts, torque = [], []
    for _ in range(3):
        up, down = _sweep(-90.0, 0.0, 60.0), _sweep(0.0, -90.0, 60.0)
        parts += [up, np.full(50, 0.0), down, np.full(50, -90.0)]
        torque += [np.full(up.size, 150.0), np.zeros(50),
                   -8.0 * np.cos(np.radians(down)) - 0.5, np.zeros(50)]
    res = correct_session(_session(np.concatenate(parts), np.concatenate(torque)), M,
                          Uncertainty(noise_nm=0.3))
    reps = res.reps
    assert len(reps) == 6
    assert list(reps["phase"]) == ["con", "passive"] * 3
    assert list(reps["rep"]) == [1, 1, 2, 2, 3, 3]
    assert res.summary["ratios"] == []
    passive = res.columns["movement"] > 0
    passive &= np.isin(res.columns["movement"], np.flatnonzero(reps["phase"] == "passive") + 1)
    assert set(res.columns["phase"][passive]) <= {"passive", "rest"}


def test_programmed_passive_movements_are_passive_whatever_their_torque():
    # CPM/kons: passive flexions with 40 N·m of residual torque (not small), concentric
    # extensions; the file's program says which are passive
    parts, torque, kind = [], [], []
    for _ in range(3):
        up, down = _sweep(-90.0, 0.0, 60.0), _sweep(0.0, -90.0, 60.0)
        parts += [down, np.full(50, -90.0), up, np.full(50, 0.0)]
        torque += [np.full(down.size, -40.0), np.zeros(50), np.full(up.size, 120.0),
                   np.zeros(50)]
        kind += [np.full(down.size, 1), np.full(50, 1), np.full(up.size, 2), np.full(50, 2)]
    a, c, kind = np.concatenate(parts), np.concatenate(torque), np.concatenate(kind)
    t = np.arange(a.size) / FS
    seg = segment(t, np.gradient(a, t) * DEG, c, {"move": kind}, noise_nm=0.3,
                  metadata={"program": "CPM/kons", "speeds_dps": [60.0]})
    assert list(seg.mode) == ["passive", "con"] * 3
    assert list(seg.movement_phase) == ["passive", "con"] * 3
    moved = seg.movement > 0
    passive_mv = np.isin(seg.movement, np.flatnonzero(seg.mode == "passive") + 1)
    assert not np.any(np.isin(seg.phase[moved & passive_mv], ("con", "ecc")))
    assert ratios(seg, np.full(6, 100.0)) == []
