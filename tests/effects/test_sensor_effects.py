"""Sensor effects (torque gain, torque zero, angle-encoder zero, channel lag):
forward formulas against independent closed forms, exact inverses, and use
through simulate and apply."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from isocorrect import Kinematics, Model, SimulationSpec, simulate_session
from isocorrect.correct import correct_session
from isocorrect.physics.effects.registry import CATALOGUE
from isocorrect.io.session import session_from_frame

G = 9.80665
SENSORS = ("torque_gain", "torque_zero", "angle_zero", "channel_lag")


def v_ratio(alpha, E, phi):
    """V = (1 − E cos u) / (1 − 2E cos u + E²), u = α − φ (written out here)."""
    c = np.cos(alpha - phi)
    return (1 - E * c) / (1 - 2 * E * c + E * E)


def limb_angle(alpha, E, phi):
    """β of the joint centre at E·(cos φ, sin φ): atan2(sin α − E sin φ, cos α − E cos φ)."""
    return np.arctan2(np.sin(alpha) - E * np.sin(phi), np.cos(alpha) - E * np.cos(phi))


A = np.deg2rad(np.linspace(-100, 20, 61))
E, PHI = 0.08, math.radians(100)


def test_every_sensor_effect_is_in_the_catalogue_and_describes_itself():
    for name in SENSORS:
        cls = CATALOGUE[name]
        assert cls.free_parameters and cls.signature
        assert "Separable" in __import__(cls.__module__, fromlist=["x"]).__doc__


def test_gain_and_zero_forward():
    kin = Kinematics.static(A)
    c = np.linspace(10, 80, A.size)
    m = Model("offset+torque_gain+torque_zero", E=E, phi_deg=100, torque_gain_error=0.03,
              torque_zero_nm=-1.2)
    assert np.allclose(m.forward(kin, c), 1.03 * v_ratio(A, E, PHI) * c - 1.2, atol=1e-12)


def test_angle_zero_with_offset_only_relabels_phi():
    kin = Kinematics.static(A)
    shifted = Model("offset+angle_zero", E=E, phi_deg=100, angle_zero_deg=3.0)
    relabelled = Model("offset", E=E, phi_deg=103.0)
    assert np.allclose(shifted.forward(kin, 50.0), relabelled.forward(kin, 50.0), atol=1e-12)


def test_angle_zero_with_gravity_leaves_the_weight_at_the_wrong_angle():
    kin = Kinematics.static(A)
    d = math.radians(3.0)
    m = Model("offset+gravity+angle_zero", E=E, phi_deg=100, limb_mass_kg=4.0, limb_com_m=0.2,
              gravity_model="perfect", angle_zero_deg=3.0)
    mgl = 4.0 * G * 0.2
    arm = A - d
    expect = v_ratio(arm, E, PHI) * (30.0 - mgl * np.cos(limb_angle(arm, E, PHI))) \
        + mgl * np.cos(A)  # the ergometer subtracts −mgl cos of its own (recorded) angle
    assert np.allclose(m.forward(kin, 30.0), expect, atol=1e-10)


def test_lag_at_constant_speed_is_an_angle_shift():
    t = np.arange(0, 1.0, 0.01)
    w = math.radians(90.0)
    a = math.radians(-90) + w * t
    kin = Kinematics(a, np.full(t.size, w), np.zeros(t.size), t)
    m = Model("offset+channel_lag", E=E, phi_deg=100, channel_lag_s=0.03)
    got = m.forward(kin, 40.0)[5:]
    assert np.allclose(got, v_ratio(a[5:] - w * 0.03, E, PHI) * 40.0, atol=1e-10)
    with pytest.raises(Exception, match="times"):
        m.forward(Kinematics(a, np.full(t.size, w), np.zeros(t.size)), 40.0)


finite = dict(allow_nan=False, allow_infinity=False)


@given(gain=st.floats(-0.2, 0.2, **finite), zero=st.floats(-5, 5, **finite),
       dz=st.floats(-10, 10, **finite), lag=st.floats(-0.05, 0.05, **finite),
       friction=st.floats(0.0, 0.6, **finite), gm=st.sampled_from(["none", "perfect", "weigh"]))
def test_inverse_is_exact(gain, zero, dz, lag, friction, gm):
    t = np.arange(0, 2.0, 0.01)
    a = math.radians(-45) + math.radians(40) * np.sin(2 * t)
    kin = Kinematics(a, math.radians(80) * np.cos(2 * t), -math.radians(160) * np.sin(2 * t), t)
    m = Model("offset+gravity+friction+angle_zero+channel_lag+torque_gain+torque_zero",
              E=0.1, phi_deg=95, limb_mass_kg=3.5, limb_com_m=0.2, gravity_model=gm,
              weigh_angle_deg=-20, friction_coef=friction, angle_zero_deg=dz,
              channel_lag_s=lag, torque_gain_error=gain, torque_zero_nm=zero)
    c = 40 + 20 * np.sin(3 * t)
    r = m.forward(kin, c)
    assert np.allclose(m.inverse(kin, r), c, atol=1e-8)
    parts = m.components(kin, c)
    total = parts["muscle_torque_nm"] + sum(v for k, v in parts.items()
                                            if k.startswith("contribution_"))
    assert np.allclose(total, r, atol=1e-9)


@pytest.mark.parametrize("extra", [dict(torque_gain_error=0.03), dict(torque_zero_nm=1.5),
                                   dict(angle_zero_deg=3.0), dict(channel_lag_s=0.02)])
def test_simulate_and_apply_with_sensor_effects(extra):
    name = {"torque_gain_error": "torque_gain", "torque_zero_nm": "torque_zero",
            "angle_zero_deg": "angle_zero", "channel_lag_s": "channel_lag"}[next(iter(extra))]
    model = Model(f"offset+{name}", E=E, phi_deg=100, arm_length_m=0.4, **extra)
    df = simulate_session(model, SimulationSpec(speeds_dps=[60, 180], torques_nm=[30], reps=2,
                                                noise_nm=0.0))
    plain = simulate_session(Model("offset", E=E, phi_deg=100, arm_length_m=0.4),
                             SimulationSpec(speeds_dps=[60, 180], torques_nm=[30], reps=2,
                                            noise_nm=0.0))
    assert np.max(np.abs(df["torque_nm"] - plain["torque_nm"])) > 0.1  # the effect is there
    s = session_from_frame(df)
    res = correct_session(s, model)
    active = df["reference_torque_nm"].abs().to_numpy() > 0
    err = res.columns["torque_corrected_nm"][active] - df["reference_torque_nm"].to_numpy()[active]
    assert np.max(np.abs(err)) < 1e-6
