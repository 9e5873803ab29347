"""The numbers the paper reports (docs/physics.md §5), through the public API."""

import math

import numpy as np
import pytest

import isocorrect as ic
from isocorrect import Kinematics, Model

FULL_TURN = np.deg2rad(np.linspace(0.0, 360.0, 7201))


@pytest.mark.parametrize("E_pct,paper_pct", [(2.5, 3), (5, 5), (7.5, 8), (10, 11)])
def test_maximum_correction_factor(E_pct, paper_pct):
    E = E_pct / 100
    model = Model("offset", E=E, phi_deg=90, arm_length_m=0.40)
    T = model.forward(Kinematics.static(FULL_TURN), 1.0)
    assert T.max() - 1 == pytest.approx(1 / (1 - E) - 1, rel=1e-6)
    assert round(100 * (T.max() - 1)) == paper_pct
    # second-order form of the paper's Eqs. 28-29
    assert T.max() == pytest.approx(1 + E + E**2, abs=E**3 * 1.2)
    assert T.min() == pytest.approx(1 - E + E**2, abs=E**3 * 1.2)


@pytest.mark.parametrize("speed_dps,paper_torque", [(30, 0.006), (300, 0.6)])
def test_limb_acceleration_and_inertial_torque(speed_dps, paper_torque):
    kin = Kinematics.constant_velocity(FULL_TURN, math.radians(speed_dps))
    model = Model("offset+inertia", E=0.10, phi_deg=90, limb_inertia_kgm2=0.2)
    parts = model.components(kin, 0.0)
    inertial = -parts["contribution_inertia_nm"] / parts["V"]  # I_m β̈
    beta_ddot = inertial / 0.2
    if speed_dps == 30:
        assert 0.025 < np.max(np.abs(beta_ddot)) < 0.035  # "near 0.03 rad/s²"
    # "0.006 N m" and "0.6 N m": the first-order value I E α̇²
    assert np.max(np.abs(inertial)) == pytest.approx(paper_torque, rel=0.12)
    assert np.max(np.abs(inertial)) == pytest.approx(
        0.2 * 0.1 * math.radians(speed_dps) ** 2, rel=0.08)  # exact is ~5 % above


def test_residual_gravity_maximum():
    kin = Kinematics.static(FULL_TURN)
    model = Model("offset+gravity", E=0.10, phi_deg=90, limb_mass_kg=4.5, limb_com_m=0.2,
                  gravity_model="perfect")
    reading = model.forward(kin, 0.0)  # passive: all that is read is residual gravity
    residual = -reading / model.geometry(FULL_TURN).V  # C_m = R/V + ΔG = 0
    assert np.max(np.abs(residual)) == pytest.approx(0.9, abs=0.03)  # paper: 0.9 N m
    exact = ic.effects.gravity.residual_gravity(FULL_TURN, 0.1, math.pi / 2, 4.5, 0.2)
    assert np.allclose(residual, exact, atol=1e-12)
    first_order = 4.5 * 9.80665 * 0.2 * 0.1 * np.cos(math.pi / 2 - 2 * FULL_TURN)
    assert np.max(np.abs(residual - first_order)) < 0.15 * 0.9


def strap_T(k, torque, speed_dps=30.0):
    kin = Kinematics.constant_velocity(FULL_TURN, math.radians(speed_dps))
    model = Model("offset+strap", E=0.10, phi_deg=90, strap_k_n_per_m=k,
                  strap_c_ns_per_m=k / 10, strap_angle_deg=0.0)
    return model.forward(kin, torque) / torque


def test_strap_matters_at_5_nm_and_has_nearly_gone_at_25_nm():
    offset_only = 1 / 0.9
    t5_500, t5_1000 = strap_T(500, 5).max(), strap_T(1000, 5).max()
    t25_1000 = strap_T(1000, 25).max()
    assert t5_1000 == pytest.approx(1.25, abs=0.02)      # paper: 1.1 -> 1.25 at 5 N m, k = 1000
    assert offset_only + 0.04 < t5_500 < t5_1000
    assert offset_only < t25_1000 < offset_only + 0.02   # "slightly larger than 1.11"
    # the strap's share falls as 1 / C_m: additive, independent of the torque level
    extra5 = strap_T(1000, 5) - strap_T(0, 5)
    extra25 = strap_T(1000, 25) - strap_T(0, 25)
    assert np.allclose(extra5, 5 * extra25, atol=1e-12)


def test_strap_damping_grows_with_speed():
    slow = strap_T(1000, 5, 30) - strap_T(1000, 5, 30.0001)
    d30 = np.ptp(strap_T(1000, 5, 30) - Model("offset", E=0.1, phi_deg=90).forward(
        Kinematics.static(FULL_TURN), 1.0))
    d300 = np.ptp(strap_T(1000, 5, 300) - Model("offset", E=0.1, phi_deg=90).forward(
        Kinematics.static(FULL_TURN), 1.0))
    assert np.max(np.abs(slow)) < 1e-4
    assert d300 > d30


def test_friction_keeps_T_max_and_lowers_T_min():
    kin = Kinematics.constant_velocity(FULL_TURN, math.radians(30))
    tmax, tmin = [], []
    for f in (0.0, 0.3, 0.5, 0.7):
        T = Model("offset+friction", E=0.10, phi_deg=90, friction_coef=f).forward(kin, 50.0) / 50
        tmax.append(T.max())
        tmin.append(T.min())
    assert np.allclose(tmax, 1 / 0.9, rtol=1e-6)       # T_max reached for every f
    assert tmin[0] > tmin[1] > tmin[2] > tmin[3]       # the higher f, the lower T_min
    # friction is multiplicative: T does not depend on the torque level
    T100 = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.5).forward(kin, 100) / 100
    T5 = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.5).forward(kin, 5) / 5
    assert np.allclose(T100, T5)
