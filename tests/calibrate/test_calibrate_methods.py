"""Calibration fits against simulated runs with known E and φ."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.calibrate import problems as M
from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.physics.geometry import velocity_ratio
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

from _helpers_calib import TRUE, gravity_run, iso_run, session, with_limb_noise


def _dphi(a, b):
    return abs(float(M.wrap_deg(a - b)))


@pytest.mark.slow
def test_reference_accuracy_paper_protocol():
    # E = 8 %, φ = 110°, l_e = 0.4 m, 0.3 N·m noise at 100 Hz, 25 angles over −100…20°,
    # three torque levels
    df = iso_run(range_deg=(-100.0, 20.0), n_angles=25, torques_nm=[20.0, 50.0, 100.0],
                 hold_s=2.0, rise_s=0.5, rest_s=0.5, seed=11)
    est = estimate_offset([session(df)], method="reference", arm_length_m=0.4)
    assert abs(est.E - 0.08) <= 0.003
    assert _dphi(est.phi_deg, 110.0) <= 3.0
    assert est.identifiable and not est.warnings
    assert est.d_cm == pytest.approx(est.E * 40)
    # residual at the noise level: the model is right
    assert est.residual_rms == pytest.approx(0.3, rel=0.05)


def test_linear_start_is_first_order_truth():
    # T − 1 ≈ E cos(α − φ): on exact, noise-free data the linear start is within O(E²)
    a = np.deg2rad(np.linspace(-100, 20, 50))
    c = np.full_like(a, 40.0)
    r = velocity_ratio(a, 0.05, math.radians(110)) * c
    p = M.reference_problem(a, c, r)
    assert abs(p.linear_start[0] - 0.05) < 0.05 ** 2 * 2
    assert _dphi(math.degrees(p.linear_start[1]), 110) < 5
    sol = M.solve(p)
    assert sol.x[0] == pytest.approx(0.05, abs=1e-9)
    assert _dphi(math.degrees(sol.x[1]), 110) < 1e-6


@pytest.mark.slow
def test_local_minimum_and_multistart():
    df = gravity_run(seed=1)
    s = session(df)
    p = M.gravity_problem(s.alpha_rad, s.torque_nm)
    bad = M.solve(p, [np.array([0.9, math.radians(90), 8.0])])
    good = M.solve(p)  # linear start + ring of φ starts
    # the single start ends in a real, worse local minimum at the bound E → 1
    assert bad.x[0] > 0.95
    assert bad.cost > 1.5 * good.cost
    assert abs(good.x[0] - 0.08) < 0.01 and _dphi(math.degrees(good.x[1]), 110) < 10
    # the multi-start includes that start's basin too: adding it does not change the winner
    both = M.solve(p, [np.array([0.9, math.radians(90), 8.0]), *p.starts()])
    assert both.cost == pytest.approx(good.cost)


def test_limb_angle_accuracy():
    # the same isometric protocol, β channel with 0.5° white noise
    df = with_limb_noise(iso_run(range_deg=(-100.0, 20.0), n_angles=25, seed=2), 0.5, seed=2)
    est = estimate_offset([session(df)], method="limb-angle", arm_length_m=0.4)
    assert abs(est.E - 0.08) <= 0.003
    assert _dphi(est.phi_deg, 110.0) <= 3.0
    assert est.residual_unit == "deg"
    assert est.residual_rms == pytest.approx(0.5, rel=0.05)


def test_limb_angle_with_zero_offset():
    df = with_limb_noise(iso_run(range_deg=(-100.0, 20.0), n_angles=13, seed=3), 0.2, seed=3)
    df["limb_angle_deg"] += 3.0  # a goniometer zeroed 3° off
    plain = estimate_offset([session(df)], method="limb-angle", arm_length_m=0.4)
    fitted = estimate_offset([session(df)], method="limb-angle", arm_length_m=0.4, fit_zero=True)
    assert abs(fitted.E - 0.08) < 0.003 and _dphi(fitted.phi_deg, 110) < 3
    # ignoring the zero biases the fit (here φ) and leaves a misfit the report shows
    assert _dphi(plain.phi_deg, 110) > 20
    assert plain.residual_rms > 2 * fitted.residual_rms
    assert any("zero offset: 3.0" in n for n in fitted.notes)


def test_gravity_accuracy_and_mgl():
    df = gravity_run(seed=4)
    est = estimate_offset([session(df)], method="gravity", arm_length_m=0.4)
    mgl = 4.5 * 9.80665 * 0.2
    # 20 seeds of this run: RMS error of E 0.003, of φ 0.5° (white noise 0.3 N·m)
    assert abs(est.E - 0.08) <= 0.01
    assert _dphi(est.phi_deg, 110.0) <= 3.0
    assert est.mgl_nm == pytest.approx(mgl, rel=0.01)
    lo, hi = est.mgl_interval_nm
    assert lo < mgl < hi
    assert est.identifiable


@pytest.mark.slow
def test_gravity_narrow_sweep_is_flagged():
    df = gravity_run(seed=5, range_deg=(-60.0, -20.0))
    est = estimate_offset([session(df)], method="gravity", arm_length_m=0.4)
    assert any("range of motion too small" in p for p in est.problems)
    assert "passive sweep over ≥ 90°" in " ".join(est.problems)


def test_gravity_leaves_out_acceleration_ramps():
    model = Model("offset+gravity+inertia", **TRUE, limb_mass_kg=4.5, limb_com_m=0.2,
                  gravity_model="none", limb_inertia_kgm2=0.3)
    df = simulate_session(model, SimulationSpec(protocol="passive", range_deg=(-90, 0),
                                                speeds_dps=[10.0], reps=2, ramp_s=0.1,
                                                noise_nm=0.1, seed=6))
    est = estimate_offset([session(df)], method="gravity", arm_length_m=0.4)
    assert any("acceleration ramps left out" in n for n in est.notes)
    assert abs(est.E - 0.08) < 0.01


def test_several_files_combine_one_per_angle():
    runs = []
    for k, ang in enumerate(np.linspace(-90, 0, 6)):
        df = iso_run(range_deg=(ang, ang + 1), n_angles=1, seed=20 + k)
        runs.append(session(df))
    est = estimate_offset(runs, method="reference", arm_length_m=0.4)
    assert len(est.sources) == 6 and est.identifiable
    assert abs(est.E - 0.08) < 0.005 and _dphi(est.phi_deg, 110) < 5


@pytest.mark.slow
def test_robust_loss_resists_spikes():
    df = iso_run(n_angles=8, seed=7)
    rng = np.random.default_rng(7)
    # one-sided artefacts during the holds at the two highest angles
    cand = np.flatnonzero((df["angle_deg"] > -15).to_numpy()
                          & (df["reference_torque_nm"] > 20).to_numpy())
    spikes = rng.choice(cand, 80, replace=False)
    df.loc[spikes, "torque_nm"] += 15.0
    lin = estimate_offset([session(df)], method="reference", arm_length_m=0.4)
    rob = estimate_offset([session(df)], method="reference", arm_length_m=0.4, loss="soft_l1")
    assert abs(rob.E - 0.08) < abs(lin.E - 0.08)
    assert abs(rob.E - 0.08) < 0.003


@pytest.mark.slow
def test_auto_picks_and_says_which():
    est = estimate_offset([session(iso_run())], arm_length_m=0.4)
    assert est.method == "reference" and "auto" in est.notes[0]
    df = gravity_run(seed=8)  # passive: reference is zero everywhere, β is present
    est = estimate_offset([session(df)], arm_length_m=0.4)
    assert est.method == "limb-angle"
    s = session(df)
    s.limb_angle_rad = None
    s.reference_torque_nm = None
    est = estimate_offset([s], arm_length_m=0.4)
    assert est.method == "gravity" and "gravity" in est.notes[0]


@pytest.mark.slow
def test_gravity_method_leaves_out_fast_active_movements():
    """A passive sweep followed by fast active work in one file: only the sweep is fitted."""
    import pandas as pd

    import isocorrect as ic
    from isocorrect.calibrate.estimate import estimate_offset
    from isocorrect.io.session import session_from_frame

    truth = {"E": 0.08, "phi_deg": 110, "limb_mass_kg": 4.5, "limb_com_m": 0.2,
             "gravity_model": "none"}
    sweep = ic.simulate("offset+gravity", params=truth, protocol="passive", speeds_dps=[10],
                        range_deg=(-100, 10), reps=2, noise_nm=0.2, seed=5)
    active = ic.simulate("offset+gravity", params=truth, protocol="isokinetic",
                         speeds_dps=[300], torques_nm=[-60], range_deg=(-100, 10), reps=3,
                         contraction="eccentric", seed=6)
    active["time_s"] = active["time_s"] + sweep["time_s"].iloc[-1] + 0.01
    both = pd.concat([sweep, active], ignore_index=True)
    est = estimate_offset([session_from_frame(both)], method="gravity", arm_length_m=0.4)
    # with the fast eccentric set in the fit, E would be known only to ±0.5 (not identifiable)
    assert not est.problems
    assert abs(est.E - 0.08) < 0.005 and abs(est.phi_deg - 110) < 2
    assert any("faster than 60" in n for n in est.notes)


def test_noise_free_limb_angle_run_has_no_misfit_warning():
    import isocorrect as ic
    from isocorrect.calibrate.estimate import estimate_offset
    from isocorrect.io.session import session_from_frame

    df = ic.simulate("offset", params={"E": 0.08, "phi_deg": 110}, protocol="isometric",
                     n_angles=7, range_deg=(-100, 20), torques_nm=[50], reps=1, hold_s=0.5)
    est = estimate_offset([session_from_frame(df)], method="limb-angle", arm_length_m=0.4)
    assert abs(est.E - 0.08) < 1e-6
    assert not [w for w in est.warnings if "noise floor" in w]


def test_gravity_sweep_over_90_degrees_is_not_called_narrow():
    import isocorrect as ic
    from isocorrect.calibrate.estimate import estimate_offset
    from isocorrect.io.session import session_from_frame

    df = ic.simulate("offset+gravity", params={"E": 0.08, "phi_deg": 110, "limb_mass_kg": 4.5,
                                               "gravity_model": "none"},
                     protocol="passive", speeds_dps=[10], range_deg=(-90, 0), reps=2,
                     noise_nm=0.2, seed=3)
    est = estimate_offset([session_from_frame(df)], method="gravity", arm_length_m=0.4)
    assert not [w for w in est.warnings if "narrow range" in w]
