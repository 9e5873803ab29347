"""Bounds when the offset direction φ is poorly known (non-linear propagation).

With E = 0.05 ± 0.02 and φ ± 60°, first-order propagation misses the
curvature of C in φ (∂C/∂φ = 0 at α = φ, where the effect is one-sided), and
its 95 % bounds cover too little. The Monte Carlo path (JCGM 101) must bring
the coverage back to 93–97 %, per sample and per peak.

Coverage is checked the way a stated uncertainty is meant: among sessions
where the user states E = 0.05 ± 0.02, φ = φ_s ± 60°, the true offset is one
drawn from that statement (and the sessions are simulated with it); the bounds
computed from the statement must contain the true muscle torque 95 % of the
time. The stated φ_s lies inside the range of motion, where the curvature
matters; the sensor noise is small beside the offset's effect, so the
parameter part of the bounds is what is tested.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import isocorrect.correct.reptable as apply_mod  # where the per-movement bounds are made
from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.montecarlo import interval_from_draws, parameter_draws
from isocorrect.correct.uncertainty import Uncertainty, nonlinearity_index, use_monte_carlo
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

SD_E, SD_PHI = 0.02, 60.0
N_SESSIONS = 600
SEED0 = 9000


def _session(i: int):
    """One simulated session: stated values, the truth drawn from the statement, the data."""
    rng = np.random.default_rng(SEED0 + i)
    stated = dict(E=0.05, phi_deg=float(rng.uniform(-75.0, -15.0)), arm_length_m=0.4)
    e = stated["E"] + SD_E * rng.standard_normal()
    p = stated["phi_deg"] + SD_PHI * rng.standard_normal()
    if e < 0:  # the same offset, written with a positive E
        e, p = -e, p + 180.0
    truth = dict(stated, E=float(e), phi_deg=float(p))
    noise = float(rng.uniform(0.2, 0.5))
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[float(rng.choice([60, 120, 180]))],
                          torques_nm=[float(rng.uniform(150, 250))], profile="physiological",
                          contraction="concentric", reps=1, noise_nm=noise, lowpass_hz=20.0,
                          seed=SEED0 + i)
    df = simulate_session(Model("offset", **truth), spec)
    unc = Uncertainty.build({"E": SD_E, "phi_deg": SD_PHI}, noise_nm=noise)
    return df, Model("offset", **stated), unc


def _coverage(sessions):
    inside, peaks = [], []
    for df, model, unc in sessions:
        res = correct_session(session_from_frame(df), model, unc)
        truth = df["reference_torque_nm"].to_numpy()
        cols, rc = res.columns, res.rep_columns
        active = np.abs(truth) > 20.0  # contractions (the rest phase holds no information)
        inside.append(((cols["torque_lo_nm"] <= truth) & (truth <= cols["torque_hi_nm"]))[active])
        for k in range(len(rc["movement"])):
            sel = cols["movement"] == rc["movement"][k]
            sign = 1.0 if rc["torque_direction"][k] == "ccw" else -1.0
            true_peak = float(np.max(sign * truth[sel]))
            peaks.append(rc["peak_torque_lo_nm"][k] <= true_peak <= rc["peak_torque_hi_nm"][k])
    return float(np.mean(np.concatenate(inside))), float(np.mean(peaks)), len(peaks)


@pytest.fixture(scope="module")
def sessions():
    return [_session(i) for i in range(N_SESSIONS)]


@pytest.mark.slow
def test_poorly_known_phi_bounds_cover_95_percent(sessions, monkeypatch):
    assert all(use_monte_carlo(m, u) for _, m, u in sessions)
    per_sample, per_peak, n_peaks = _coverage(sessions)
    assert n_peaks >= N_SESSIONS
    assert 0.93 <= per_sample <= 0.97, per_sample
    assert 0.93 <= per_peak <= 0.97, per_peak
    # the same data with first-order bounds only: short of nominal
    monkeypatch.setattr(apply_mod, "use_monte_carlo", lambda model, unc: False)
    fo_sample, fo_peak, _ = _coverage(sessions)
    assert fo_sample < 0.90, fo_sample
    assert fo_peak < 0.92, fo_peak


def test_index_separates_poor_from_well_known_offsets():
    m = Model("offset", E=0.05, phi_deg=-55.0)
    poor = Uncertainty.build({"E": 0.02, "phi_deg": 60.0})
    assert nonlinearity_index(m, poor) > 1.0
    # the benchmark's and the coverage test's well-known offsets stay first order
    bench = Uncertainty.build({"E": 0.01, "phi_deg": 5.0})
    assert not use_monte_carlo(Model("offset", E=0.075, phi_deg=100.0), bench)
    assert not use_monte_carlo(Model("offset", E=0.1, phi_deg=90.0),
                               Uncertainty.build({"E": 0.01, "phi_deg": 6.0}))
    # E alone enters linearly: never non-linear
    assert nonlinearity_index(m, Uncertainty.build({"E": 0.04})) == 0.0
    # E not large beside its SD: the δE·δφ product term, ratio σ_E/E at ψ = 90°
    small = Uncertainty.build({"E": 0.01, "phi_deg": 6.0})
    assert nonlinearity_index(Model("offset", E=0.02, phi_deg=0.0), small) == pytest.approx(
        0.5, rel=0.02)
    # φ alone, E·σ_φ²/√2 against the 0.2 % floor at α = φ
    nu = nonlinearity_index(m, Uncertainty.build({"phi_deg": 10.0}))
    assert nu == pytest.approx(0.05 * math.radians(10.0) ** 2 / math.sqrt(2) / 2e-3, rel=0.02)


def test_draws_have_the_stated_mean_and_covariance():
    m = Model("offset+gravity", E=0.1, phi_deg=30.0, limb_mass_kg=5.0, limb_com_m=0.2)
    cov = np.array([[0.01 ** 2, 0.5 * 0.01 * 8.0], [0.5 * 0.01 * 8.0, 8.0 ** 2]])
    unc = Uncertainty.build({"limb_mass_kg": 0.5}, [(("E", "phi_deg"), cov)])
    d = parameter_draws(m, unc)
    x = np.array([[p["E"], p["phi_deg"], p["limb_mass_kg"]] for p in d])
    assert len(d) == 256
    for mean, target, tol in zip(x.mean(axis=0), (0.1, 30.0, 5.0), (2e-4, 0.15, 0.01)):
        assert mean == pytest.approx(target, abs=tol)
    c = np.cov(x.T)
    np.testing.assert_allclose(c[:2, :2], cov, rtol=0.05, atol=1e-7)
    assert c[2, 2] == pytest.approx(0.25, rel=0.05)
    assert abs(c[0, 2]) < 0.05 * 0.01 * 0.5 * 3
    assert parameter_draws(m, unc) == d  # fixed seed: reproducible


def test_negative_E_draws_are_folded_to_the_opposite_direction():
    m = Model("offset", E=0.01, phi_deg=20.0)
    d = parameter_draws(m, Uncertainty.build({"E": 0.02}))
    e = np.array([p["E"] for p in d])
    phi = np.array([p["phi_deg"] for p in d])
    assert np.all(e >= 0)
    flipped = phi != 20.0
    # about P(N(0.01, 0.02) < 0) = 31 % of the draws, each turned by 180°
    assert 0.25 < flipped.mean() < 0.37
    np.testing.assert_allclose(phi[flipped], 200.0)


def test_interval_from_draws_takes_quantiles_of_draws_plus_noise():
    rng = np.random.default_rng(3)
    draws = rng.exponential(1.0, size=(200_000, 1))  # skewed: quantiles −ln(0.975), −ln(0.025)
    lo, hi, sd = interval_from_draws(np.array([math.log(2.0)]), draws, 0.95)
    assert lo[0] == pytest.approx(-math.log(0.975), abs=0.003)
    assert hi[0] == pytest.approx(-math.log(0.025), rel=0.01)
    assert sd[0] == pytest.approx(1.0, rel=0.01)
    # exponential + N(0, 1): quantiles of the sum from its CDF
    # F(y) = Φ(y) − exp(½ − y) Φ(y − 1)
    from scipy.optimize import brentq
    from scipy.stats import norm

    def cdf(y):
        return norm.cdf(y) - math.exp(0.5 - y) * norm.cdf(y - 1.0)

    eps = rng.standard_normal(200_000)
    lo2, hi2, sd2 = interval_from_draws(np.array([1.0]), draws, 0.95, np.array([1.0]), eps)
    assert lo2[0] == pytest.approx(brentq(lambda y: cdf(y) - 0.025, -5, 10), abs=0.01)
    assert hi2[0] == pytest.approx(brentq(lambda y: cdf(y) - 0.975, -5, 10), abs=0.02)
    assert sd2[0] == pytest.approx(math.sqrt(2.0), rel=0.01)
    with pytest.raises(ValueError):
        interval_from_draws(np.array([1.0]), draws, 0.95, np.array([1.0]))


def test_real_cybex_file_bounds_hold_the_propagated_distribution(real_data):
    """The review case: Tim file, E = 0.05 ± 0.02, φ = −55 ± 60°, no sensor noise.

    Independent Monte Carlo (plain pseudo-random draws, not the code's Sobol
    points) of the correction over the stated distribution: the bounds must
    hold 93–97 % of it over the contraction samples; the first-order bounds
    held 85.6 %.
    """
    from isocorrect.correct.pipeline import load_session
    from isocorrect.correct.settings import ApplySettings

    path = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    if not path.exists():
        pytest.skip(f"{path.name} not in the real-data folder")
    s = load_session(path)
    st = ApplySettings(params=dict(E=0.05, phi_deg=-55.0, arm_length_m=0.4),
                       sd={"E": 0.02, "phi_deg": 60.0}, noise_nm=0.0)
    res = correct_session(s, st.model_for(s), st.uncertainty())
    lo, hi = res.columns["torque_lo_nm"], res.columns["torque_hi_nm"]
    assert res.summary["uncertainty"]["method"].startswith("Monte Carlo")
    rng = np.random.default_rng(11)
    kin = s.kinematics()
    sel = np.abs(s.torque_nm) > 50
    hits = []
    for _ in range(1000):
        e, p = 0.05 + 0.02 * rng.standard_normal(), -55.0 + 60.0 * rng.standard_normal()
        if e < 0:
            e, p = -e, p + 180.0
        c = Model("offset", E=e, phi_deg=p, arm_length_m=0.4).inverse(kin, s.torque_nm)[sel]
        hits.append((c >= lo[sel]) & (c <= hi[sel]))
    assert 0.93 <= float(np.mean(hits)) <= 0.97
    # bounds are asymmetric where φ's effect is one-sided
    i = np.flatnonzero(sel)[np.argmin(np.abs(np.degrees(s.alpha_rad[sel]) + 55.0))]
    c0 = res.columns["torque_corrected_nm"][i]
    assert hi[i] - c0 > 2.0 * (c0 - lo[i])
