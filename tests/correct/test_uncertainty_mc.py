"""Monte Carlo bounds: one evaluation per sample and draw, blocks that change nothing,
cw/ccw ratios from each draw's own largest peaks, the stated resolution; and sessions
too short to estimate the sensor noise."""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd
import pytest

import isocorrect.correct.reptable as apply_mod  # where the per-movement bounds are made
from isocorrect.correct import montecarlo as U
from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.montecarlo import MC_DRAWS, parameter_draws
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.signal.noise import estimate_noise_sd, noise_min_samples
from isocorrect.physics.geometry import Geometry
from isocorrect.io.session import Session, session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

POOR = dict(E=0.02, phi_deg=60.0)  # a poorly known direction: the Monte Carlo path


def _isokinetic(seed=1, reps=3):
    spec = SimulationSpec(protocol="isokinetic", speeds_dps=[60.0, 180.0], torques_nm=[150.0],
                          profile="physiological", contraction="con-ecc", reps=reps,
                          noise_nm=0.5, lowpass_hz=20.0, seed=seed)
    m = Model("offset+gravity", E=0.05, phi_deg=-50.0, limb_mass_kg=4.0, limb_com_m=0.2)
    return simulate_session(m, spec), m


def _isometric(seed=2):
    spec = SimulationSpec(protocol="isometric", range_deg=(-80, -10), n_angles=5,
                          torques_nm=[120.0], reps=2, noise_nm=0.5, lowpass_hz=20.0, seed=seed)
    m = Model("offset+gravity", E=0.05, phi_deg=-50.0, limb_mass_kg=4.0, limb_com_m=0.2)
    return simulate_session(m, spec), m


def _with_blocks(monkeypatch, size):
    monkeypatch.setattr(apply_mod, "monte_carlo_bounds",
                        functools.partial(U.monte_carlo_bounds, block_samples=size))


def test_each_sample_is_evaluated_once_per_draw(monkeypatch):
    # the geometry (β, V...) of every draw: once per sample, for the corrected torque and
    # the outcomes together, however the session is cut into blocks
    df, m = _isokinetic()
    n = len(df)
    state = {"on": False, "samples": 0}
    orig = Geometry.at.__func__

    def counting(cls, alpha_rad, *a, **k):
        if state["on"]:
            state["samples"] += np.size(alpha_rad)
        return orig(cls, alpha_rad, *a, **k)

    def mc(*a, **k):
        state["on"] = True
        try:
            return U.monte_carlo_bounds(*a, block_samples=n // 5, **k)
        finally:
            state["on"] = False

    monkeypatch.setattr(Geometry, "at", classmethod(counting))
    monkeypatch.setattr(apply_mod, "monte_carlo_bounds", mc)
    res = correct_session(session_from_frame(df), m, Uncertainty.build(POOR, noise_nm=0.5))
    assert res.summary["uncertainty"]["method"].startswith("Monte Carlo")
    per_draw = state["samples"] / MC_DRAWS
    assert n <= per_draw <= 1.1 * n, (per_draw, n)


@pytest.mark.parametrize("make", [_isokinetic, _isometric], ids=["isokinetic", "isometric"])
def test_blocks_give_the_bounds_of_the_whole_session(monkeypatch, make):
    df, m = make()
    s = session_from_frame(df)
    unc = Uncertainty.build(POOR, noise_nm=0.5)
    _with_blocks(monkeypatch, 10 ** 9)
    whole = correct_session(s, m, unc)
    _with_blocks(monkeypatch, 700)  # many blocks, each cut between movements
    cut = correct_session(s, m, unc)
    assert whole.reps.shape[0] >= 4
    for k in ("torque_lo_nm", "torque_hi_nm", "torque_sd_nm"):
        np.testing.assert_allclose(cut.columns[k], whole.columns[k], rtol=0, atol=1e-5)
    for k in ("peak_torque_lo_nm", "peak_torque_hi_nm", "work_lo_j", "work_hi_j",
              "power_lo_w", "power_hi_w", "angle_of_peak_sd_deg"):
        np.testing.assert_allclose(cut.rep_columns[k], whole.rep_columns[k], rtol=0,
                                   atol=1e-5, err_msg=k)
    for a, b in zip(cut.summary["ratios"], whole.summary["ratios"]):
        assert a["lo"] == pytest.approx(b["lo"], abs=1e-7)
        assert a["hi"] == pytest.approx(b["hi"], abs=1e-7)


@pytest.mark.slow
def test_cw_ccw_ratio_bounds_take_each_draws_largest_peaks():
    # one ccw movement and two cw movements of equal height at the stated offset, peaking
    # at different angles: in a draw the other cw movement can be the larger, so the
    # ratio max(cw)/max(ccw) is not the ratio of the two movements chosen at the
    # stated values (which is 1 in every draw, both peaking at the same angle)
    truth = dict(E=0.08, phi_deg=-45.0, arm_length_m=0.4)
    parts = []
    for i, peak_deg in enumerate([-80.0, -10.0]):
        spec = SimulationSpec(protocol="isokinetic", speeds_dps=[60.0], torques_nm=[100.0],
                              profile="physiological", contraction="concentric", reps=1,
                              noise_nm=0.0, peak_angle_deg=peak_deg, seed=i)
        d = simulate_session(Model("offset", **truth), spec)
        if i == 1:  # keep the cw movement only
            ccw = np.flatnonzero((d["phase"] == "con") & (d["reference_torque_nm"] > 0))
            d = d.iloc[ccw[-1] + 1:].reset_index(drop=True)
            d["time_s"] += parts[-1]["time_s"].iloc[-1] + 0.01 - d["time_s"].iloc[0]
            d["rep"] += parts[-1]["rep"].max()
        parts.append(d)
    s = session_from_frame(pd.concat(parts, ignore_index=True))
    m = Model("offset", **truth)
    unc = Uncertainty.build({"E": 0.03, "phi_deg": 60.0}, noise_nm=0.0)
    res = correct_session(s, m, unc)
    assert res.summary["uncertainty"]["method"].startswith("Monte Carlo")
    reps = res.reps
    assert list(reps["torque_direction"]) == ["ccw", "cw", "cw"]
    (row,) = res.summary["ratios"]
    # independent: correct the session at every drawn offset, take the largest peaks
    ratios = []
    for p in parameter_draws(m, unc):
        r = correct_session(s, m.with_params(**p), Uncertainty(noise_nm=0.0)).reps
        pk = r["peak_torque_smoothed_nm"].to_numpy()  # the ratios compare the smoothed peaks
        cw = r["torque_direction"].to_numpy() == "cw"
        ratios.append(pk[cw].max() / pk[~cw].max())
    lo, hi = np.quantile(ratios, [0.025, 0.975])
    assert hi > 1.05  # the other cw movement often wins
    assert row["lo"] == pytest.approx(min(lo, row["ratio_cw_ccw"]), abs=1e-6)
    assert row["hi"] == pytest.approx(hi, abs=1e-6)


def test_resolution_is_stated_and_matches_order_statistics():
    df, m = _isokinetic(reps=1)
    res = correct_session(session_from_frame(df), m, Uncertainty.build(POOR, noise_nm=0.5))
    rec = res.summary["uncertainty"]
    assert rec["draws"] == MC_DRAWS
    assert rec["draws_per_tail"] == pytest.approx(0.025 * MC_DRAWS)
    assert f"{MC_DRAWS} draws" in rec["resolution"]
    # the probability held between the two sample quantiles of N independent draws,
    # by simulation of uniform order statistics
    rng = np.random.default_rng(4)
    u = rng.random((20_000, MC_DRAWS))
    lo, hi = np.quantile(u, [0.025, 0.975], axis=1)
    assert U._content_sd(MC_DRAWS, 0.95) == pytest.approx(np.std(hi - lo), rel=0.05)
    assert "±1.4 percentage points" in rec["resolution"]


# -- sessions too short to estimate the noise ----------------------------------

def _short_session(n=12, fs=100.0):
    t = np.arange(n) / fs
    a = np.deg2rad(np.linspace(-90.0, -80.0, n))
    tq = 50.0 * np.sin(np.linspace(0.2, 3.0, n)) + 2.0
    return Session(time_s=t, alpha_rad=a, alpha_dot_rad_s=np.full(n, np.deg2rad(60.0)),
                   torque_nm=tq)


def test_noise_estimate_needs_two_windows():
    assert noise_min_samples(100.0) == 50
    assert noise_min_samples(1000.0) == 502
    assert noise_min_samples(float("nan")) is None
    rng = np.random.default_rng(0)
    assert math.isnan(estimate_noise_sd(rng.standard_normal(49), 100.0))
    assert math.isnan(estimate_noise_sd(rng.standard_normal(500), float("nan")))
    assert estimate_noise_sd(rng.standard_normal(50), 100.0) > 0


def test_short_session_noise_is_unknown_and_bounds_cover_the_parameters_only():
    s = _short_session()
    m = Model("offset", E=0.05, phi_deg=90.0)
    res = correct_session(s, m, Uncertainty.build({"E": 0.02}))
    u = res.summary["uncertainty"]
    assert u["noise_nm"] is None
    assert "too few" in u["noise_source"] and "give `noise_nm`" in u["noise_source"]
    assert "--" not in u["noise_source"]  # the keyword, not the option
    assert any("sensor noise not estimated" in w for w in res.summary["warnings"])
    assert "sensor noise" not in res.summary["bounds_scope"].split("(")[0]
    # the parameter part, analytic (offset alone: C = R/V, ∂C/∂E = −R V⁻² ∂V/∂E)
    E, c = 0.05, np.cos(s.alpha_rad - math.radians(90.0))
    q = 1 - 2 * E * c + E * E
    V = (1 - E * c) / q
    dV = (-c * q - (1 - E * c) * (2 * E - 2 * c)) / q ** 2
    np.testing.assert_allclose(res.columns["torque_sd_nm"],
                               np.abs(s.torque_nm / V ** 2 * dV) * 0.02, rtol=1e-3)


def test_short_session_without_uncertain_parameters_claims_no_bounds():
    res = correct_session(_short_session(), Model("offset", E=0.05, phi_deg=90.0))
    assert res.summary["uncertainty"]["noise_nm"] is None
    for k in ("torque_lo_nm", "torque_hi_nm", "torque_sd_nm"):
        assert np.all(np.isnan(res.columns[k]))
    assert res.rep_columns["peak_torque_nm"].size >= 1
    for k in ("peak_torque_lo_nm", "peak_torque_hi_nm", "work_lo_j", "work_hi_j"):
        assert np.all(np.isnan(res.rep_columns[k])), k
    assert res.summary["median_bound_halfwidth_nm"] is None
    assert res.summary["bounds_scope"].startswith("no bounds")
    # a given noise SD is used as given
    given = correct_session(_short_session(), Model("offset", E=0.05, phi_deg=90.0),
                            Uncertainty(noise_nm=1.0))
    assert given.summary["uncertainty"]["noise_nm"] == 1.0
    assert np.all(given.columns["torque_hi_nm"] > given.columns["torque_corrected_nm"])
