"""The correction pipeline against simulated sessions with known truth and
against independent formulas (docs/physics.md §1–2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session

from isocorrect.correct.settings import ApplySettings
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.errors import InputError, ParameterError
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

G = 9.80665
TRUE = dict(E=0.09, phi_deg=105.0, arm_length_m=0.38, limb_mass_kg=4.2, limb_com_m=0.21)


def _sim(model=None, **spec):
    base = dict(protocol="isokinetic", speeds_dps=[60.0], torques_nm=[120.0],
                profile="physiological", contraction="concentric", reps=2)
    base.update(spec)
    m = model or Model("offset+gravity", **TRUE)
    return simulate_session(m, SimulationSpec(**base))


def _exact():
    return Uncertainty(noise_nm=0.0)


def test_exact_inverse_recovers_true_torque_and_geometry():
    df = _sim()
    res = correct_session(session_from_frame(df), Model("offset+gravity", **TRUE), _exact())
    c = res.columns
    np.testing.assert_allclose(c["torque_corrected_nm"], df["reference_torque_nm"], atol=1e-9)
    np.testing.assert_allclose(c["limb_angle_deg"], df["limb_angle_deg"], atol=1e-9)
    # correction factor: V written out from docs/physics.md §1, not from the code
    u = np.deg2rad(df["angle_deg"].to_numpy() - TRUE["phi_deg"])
    E = TRUE["E"]
    V = (1 - E * np.cos(u)) / (1 - 2 * E * np.cos(u) + E * E)
    np.testing.assert_allclose(c["correction_factor"], V, rtol=1e-12)
    # gravity residual of a perfect weighing: ΔG = m g l (cos β − cos α / V)
    beta = np.deg2rad(df["limb_angle_deg"].to_numpy())
    alpha = np.deg2rad(df["angle_deg"].to_numpy())
    dg = TRUE["limb_mass_kg"] * G * TRUE["limb_com_m"] * (np.cos(beta) - np.cos(alpha) / V)
    np.testing.assert_allclose(c["gravity_residual_nm"], dg, atol=1e-9)
    # and C = R/V + ΔG (docs/physics.md §2)
    np.testing.assert_allclose(c["torque_corrected_nm"], c["torque_raw_nm"] / V + dg, atol=1e-9)
    # zero-width bounds when nothing is uncertain
    np.testing.assert_allclose(c["torque_hi_nm"], c["torque_corrected_nm"], atol=1e-12)


def test_offset_alone_leaves_work_unchanged_and_fixes_peak():
    # power through the arm equals the muscle's: ∫ R dα = ∫ (R/V) V dα = ∫ C dβ
    m = Model("offset", E=0.1, phi_deg=90, arm_length_m=0.4)
    df = _sim(model=m, contraction="con-ecc")
    res = correct_session(session_from_frame(df), m, _exact(), peak_smooth_s=0.0)
    reps = res.reps
    dyn = reps[reps["kind"] == "dynamic"]
    np.testing.assert_allclose(dyn["work_j"], dyn["work_raw_j"], rtol=1e-3)
    # true peak of each movement
    truth = df["reference_torque_nm"].to_numpy()
    for _, r in dyn.iterrows():
        sel = res.columns["movement"] == r["movement"]
        sign = 1 if r["torque_direction"] == "ccw" else -1
        assert r["peak_torque_nm"] == pytest.approx(np.max(sign * truth[sel]), abs=1e-9)
    # concentric work positive, eccentric negative
    assert (dyn.loc[dyn["phase"] == "con", "work_j"] > 0).all()
    assert (dyn.loc[dyn["phase"] == "ecc", "work_j"] < 0).all()
    assert set(dyn["phase"]) == {"con", "ecc"}


def test_work_of_a_constant_torque_is_torque_times_limb_range():
    # constant C over a sweep: W = C · (β_end − β_start), β from the exact formula
    E, phi = 0.08, 100.0
    m = Model("offset", E=E, phi_deg=phi, arm_length_m=0.4)
    df = _sim(model=m, profile="constant", torques_nm=[80.0], contraction="fixed", reps=1,
              ramp_s=0.0)
    res = correct_session(session_from_frame(df), m, _exact())
    first = res.reps.iloc[0]
    sel = (res.columns["movement"] == first["movement"]) & np.isin(res.columns["phase"], ["con", "ecc"])
    a = np.deg2rad(df["angle_deg"].to_numpy()[sel])
    p = math.radians(phi)
    beta = np.arctan2(np.sin(a) - E * np.sin(p), np.cos(a) - E * np.cos(p))
    assert first["work_j"] == pytest.approx(80.0 * (beta[-1] - beta[0]), rel=1e-6)


def test_peak_torque_ratio_follows_the_muscles():
    # scale the cw (flexion) movements of a linear (offset-only) session by 0.6
    m = Model("offset", E=0.1, phi_deg=90, arm_length_m=0.4)
    df = _sim(model=m, contraction="concentric").copy()
    cw = df["velocity_deg_s"] < 0
    for col in ("torque_nm", "reference_torque_nm"):
        df.loc[cw, col] = df.loc[cw, col] * 0.6
    res = correct_session(session_from_frame(df), m, _exact(), peak_smooth_s=0.0)
    (ratio,) = res.summary["ratios"]
    assert ratio["ratio_cw_ccw"] == pytest.approx(0.6, rel=1e-9)
    assert ratio["cw_phase"] == ratio["ccw_phase"] == "con"


def test_gravity_table_from_the_file():
    ang = np.arange(-180.0, 180.0, 1.0)
    table = (ang, -3.5 * np.cos(np.deg2rad(ang)) * 1.02)  # a machine weighing, slightly off
    truth = dict(TRUE, gravity_model="table", gravity_table=table)
    df = _sim(model=Model("offset+gravity", **truth))
    s = session_from_frame(df)
    s.gravity_table = table
    settings = ApplySettings(params={k: v for k, v in TRUE.items()}, gravity="table",
                             noise_nm=0.0)
    model = settings.model_for(s)
    res = correct_session(s, model, settings.uncertainty())
    np.testing.assert_allclose(res.columns["torque_corrected_nm"], df["reference_torque_nm"],
                               atol=1e-9)
    s.gravity_table = None
    with pytest.raises(InputError, match="no gravity table"):
        settings.model_for(s)


def test_gravity_none_adds_the_limb_weight_back():
    truth = dict(TRUE, gravity_model="none")
    df = _sim(model=Model("offset+gravity", **truth))
    s = session_from_frame(df)
    s.gravity_corrected = False
    settings = ApplySettings(params=dict(TRUE), noise_nm=0.0)  # default: from the file
    model = settings.model_for(s)
    assert model.params["gravity_model"] == "none"
    res = correct_session(s, model, settings.uncertainty())
    np.testing.assert_allclose(res.columns["torque_corrected_nm"], df["reference_torque_nm"],
                               atol=1e-9)


def test_strap_and_friction_effects_are_inverted():
    truth = dict(E=0.08, phi_deg=95.0, arm_length_m=0.4, strap_k_n_per_m=800.0,
                 strap_c_ns_per_m=80.0, friction_coef=0.4)
    m = Model("offset+strap+friction", **truth)
    df = _sim(model=m, contraction="con-ecc")
    settings = ApplySettings(params=dict(truth), effects=("strap", "friction"), noise_nm=0.0)
    model = settings.model_for(session_from_frame(df))
    assert set(model.names) == {"offset", "strap", "friction"}
    res = correct_session(session_from_frame(df), model, settings.uncertainty())
    np.testing.assert_allclose(res.columns["torque_corrected_nm"], df["reference_torque_nm"],
                               atol=1e-7)


def test_constant_velocity_flag_marks_the_cruise_only():
    df = _sim(ramp_s=0.2)
    res = correct_session(session_from_frame(df), Model("offset+gravity", **TRUE), _exact())
    flag = res.columns["constant_velocity"].astype(bool)
    speed = np.abs(df["velocity_deg_s"].to_numpy())
    cruise = np.isclose(speed, 60.0)
    assert flag.sum() > 0
    assert np.all(np.abs(speed[flag] - 60.0) <= 3.0 + 1e-9)
    assert np.mean(flag[cruise]) > 0.99
    ramp = (speed > 1) & (speed < 50)
    assert not np.any(flag[ramp])


def test_uncertainty_for_a_parameter_not_in_the_model_is_refused():
    df = _sim()
    unc = Uncertainty.build({"strap_k_n_per_m": 100.0})
    with pytest.raises(ParameterError, match="not a parameter"):
        correct_session(session_from_frame(df), Model("offset+gravity", **TRUE), unc)


def test_provenance_and_summary_hold_no_personal_data():
    df = _sim()
    s = session_from_frame(df)
    s.metadata["personal"] = {"name": "Jane Doe", "weight_kg": 61}
    res = correct_session(s, Model("offset+gravity", **TRUE), _exact())
    text = repr(res.provenance) + repr(res.summary)
    assert "Jane" not in text and "61" not in repr(res.summary.get("metadata", ""))
    assert res.provenance["command"] == "apply" and "version" in res.provenance
    assert res.provenance["model"]["params"]["E"] == TRUE["E"]
