"""Error propagation against analytic derivatives and Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty, propagate, z_value
from isocorrect.signal.noise import estimate_noise_sd
from isocorrect.errors import ParameterError
from isocorrect.io.session import Session, session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session


def _static_session(alpha_deg, reading):
    a = np.deg2rad(np.asarray(alpha_deg, float))
    return Session(time_s=np.arange(a.size) * 0.01, alpha_rad=a, alpha_dot_rad_s=np.zeros(a.size),
                   torque_nm=np.asarray(reading, float))


def test_sd_of_E_matches_the_analytic_derivative():
    # offset alone: C = R / V, so ∂C/∂E = −R V⁻² ∂V/∂E with
    # ∂V/∂E = (−c q − (1 − E c)(2E − 2c)) / q²,  c = cos(α − φ), q = 1 − 2Ec + E²
    E, phi, sd_E = 0.08, 100.0, 0.01
    alpha = np.linspace(-90, 0, 50)
    R = np.full(alpha.size, 100.0)
    res = correct_session(_static_session(alpha, R), Model("offset", E=E, phi_deg=phi),
                          Uncertainty.build({"E": sd_E}, noise_nm=0.0))
    c = np.cos(np.deg2rad(alpha - phi))
    q = 1 - 2 * E * c + E * E
    V = (1 - E * c) / q
    dV = (-c * q - (1 - E * c) * (2 * E - 2 * c)) / q ** 2
    expected = np.abs(R / V ** 2 * dV) * sd_E
    np.testing.assert_allclose(res.columns["torque_sd_nm"], expected, rtol=1e-3)


def test_noise_alone_gives_sigma_over_V():
    E, phi = 0.1, 90.0
    alpha = np.linspace(-90, 0, 30)
    res = correct_session(_static_session(alpha, np.full(30, 50.0)),
                          Model("offset", E=E, phi_deg=phi), Uncertainty(noise_nm=2.0))
    u = np.deg2rad(alpha - phi)
    V = (1 - E * np.cos(u)) / (1 - 2 * E * np.cos(u) + E * E)
    np.testing.assert_allclose(res.columns["torque_sd_nm"], 2.0 / V, rtol=1e-6)
    np.testing.assert_allclose(res.columns["torque_hi_nm"] - res.columns["torque_corrected_nm"],
                               1.959964 * 2.0 / V, rtol=1e-5)


def test_correlated_E_phi_against_monte_carlo():
    E, phi = 0.08, 110.0
    cov = np.array([[0.012 ** 2, -0.7 * 0.012 * 4.0], [-0.7 * 0.012 * 4.0, 4.0 ** 2]])
    alpha = np.array([-80.0, -45.0, -10.0])
    R = np.array([60.0, 120.0, 80.0])
    res = correct_session(_static_session(alpha, R), Model("offset", E=E, phi_deg=phi),
                          Uncertainty.build(blocks=[(("E", "phi_deg"), cov)], noise_nm=0.0))
    rng = np.random.default_rng(3)
    draws = rng.multivariate_normal([E, phi], cov, size=20000)
    a = np.deg2rad(alpha)[None, :]
    u = a - np.deg2rad(draws[:, 1:2])
    e = draws[:, :1]
    V = (1 - e * np.cos(u)) / (1 - 2 * e * np.cos(u) + e * e)
    mc_sd = np.std(R / V, axis=0)
    np.testing.assert_allclose(res.columns["torque_sd_nm"], mc_sd, rtol=0.03)


def test_mass_and_com_uncertainty_of_the_gravity_residual():
    # ΔG = m g l (cos β − cos α / V): linear in m and in l, so sd = |ΔG| √((sm/m)² + (sl/l)²)
    p = dict(E=0.1, phi_deg=90.0, limb_mass_kg=5.0, limb_com_m=0.2)
    alpha = np.linspace(-90, 0, 20)
    res = correct_session(_static_session(alpha, np.zeros(20)), Model("offset+gravity", **p),
                          Uncertainty.build({"limb_mass_kg": 0.5, "limb_com_m": 0.01},
                                            noise_nm=0.0))
    dg = res.columns["gravity_residual_nm"]
    expected = np.abs(dg) * math.hypot(0.5 / 5.0, 0.01 / 0.2)
    np.testing.assert_allclose(res.columns["torque_sd_nm"], expected, rtol=1e-3, atol=1e-9)


def test_propagate_is_the_quadratic_form():
    d = [np.array([1.0, 2.0]), np.array([3.0, -1.0])]
    cov = np.array([[4.0, 1.0], [1.0, 9.0]])
    expected = [np.array([a, b]) @ cov @ np.array([a, b]) for a, b in zip(*d)]
    np.testing.assert_allclose(propagate(d, cov), expected)


@pytest.mark.parametrize("sigma", [0.3, 2.0])
def test_noise_estimate_on_white_noise_over_a_smooth_signal(sigma):
    rng = np.random.default_rng(11)
    df = simulate_session(Model("offset", E=0.05, phi_deg=90),
                          SimulationSpec(speeds_dps=[60.0], torques_nm=[150.0],
                                         profile="physiological", reps=3))
    r = df["torque_nm"].to_numpy() + sigma * rng.standard_normal(len(df))
    est = estimate_noise_sd(r, 100.0)
    assert est == pytest.approx(sigma, rel=0.08)


def test_noise_estimate_of_low_passed_noise_is_not_far_off():
    # documented limit: noise low-passed at 20 Hz (100 Hz sampling) is estimated within 15 %
    df = simulate_session(Model("offset", E=0.05, phi_deg=90),
                          SimulationSpec(speeds_dps=[60.0], torques_nm=[150.0], reps=3,
                                         profile="physiological", noise_nm=1.0,
                                         lowpass_hz=20.0, seed=5))
    est = estimate_noise_sd(df["torque_nm"].to_numpy(), 100.0)
    assert 0.85 <= est <= 1.1


def test_estimated_noise_is_used_when_none_is_given():
    df = simulate_session(Model("offset", E=0.05, phi_deg=90),
                          SimulationSpec(speeds_dps=[60.0], torques_nm=[100.0], reps=2,
                                         noise_nm=1.0, seed=2))
    res = correct_session(session_from_frame(df), Model("offset", E=0.05, phi_deg=90))
    assert res.summary["uncertainty"]["noise_nm"] == pytest.approx(1.0, rel=0.1)
    assert "estimated" in res.summary["uncertainty"]["noise_source"]


def test_bad_uncertainties_are_refused():
    with pytest.raises(ParameterError):
        Uncertainty.build({"E": -0.1})
    with pytest.raises(ParameterError):
        Uncertainty.build(blocks=[(("E", "phi_deg"), [[1.0, 2.0], [2.0, 1.0]])])  # not PSD
    with pytest.raises(ParameterError):
        Uncertainty.build({"E": 0.01}, blocks=[(("E", "phi_deg"), np.eye(2))])
    with pytest.raises(ParameterError):
        Uncertainty(noise_nm=-1.0)
    with pytest.raises(ParameterError):
        z_value(1.5)
    assert z_value(0.95) == pytest.approx(1.959964, abs=1e-6)


def test_E_near_one_steps_downward():
    res = correct_session(_static_session([-45.0, 0.0], [10.0, 10.0]),
                          Model("offset", E=0.9999995, phi_deg=90),
                          Uncertainty.build({"E": 0.01}, noise_nm=0.0))
    assert np.all(np.isfinite(res.columns["torque_sd_nm"]))
