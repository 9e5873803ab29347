"""Intervals that hold: coverage on simulated runs, white and low-pass noise; identifiability."""

from __future__ import annotations

import math

import pytest

from isocorrect.calibrate.estimate import estimate_offset
from isocorrect.fit.covariance import block_length
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

from _helpers_calib import TRUE, iso_run, session

N_RUNS = 200


def _coverage(lowpass_hz):
    model = Model("offset", **TRUE)
    hit_e = hit_p = naive_e = 0
    for seed in range(N_RUNS):
        spec = SimulationSpec(protocol="isometric", range_deg=(-90, 0), n_angles=6,
                              torques_nm=[30.0], reps=1, fs_hz=100.0, noise_nm=1.0,
                              lowpass_hz=lowpass_hz, hold_s=1.0, rise_s=0.3, rest_s=0.2,
                              seed=1000 + seed)
        est = estimate_offset([session(simulate_session(model, spec))], method="reference",
                              arm_length_m=0.4, n_phi_starts=2)
        hit_e += est.E_interval[0] <= TRUE["E"] <= est.E_interval[1]
        hit_p += est.phi_interval_deg[0] <= TRUE["phi_deg"] <= est.phi_interval_deg[1]
        # the same interval without the effective-sample-size inflation
        half = 1.96 * est.E_stderr * math.sqrt(est.n_eff / est.n_samples)
        naive_e += abs(est.E - TRUE["E"]) <= half
    return hit_e / N_RUNS, hit_p / N_RUNS, naive_e / N_RUNS


@pytest.mark.slow
@pytest.mark.parametrize("lowpass_hz", [None, 11.0])
def test_coverage_of_95_percent_intervals(lowpass_hz):
    cov_e, cov_p, naive = _coverage(lowpass_hz)
    assert 0.90 <= cov_e <= 0.98
    assert 0.90 <= cov_p <= 0.98
    if lowpass_hz:
        # the plain Gauss–Newton interval is far too narrow with filtered noise
        assert naive < 0.75


def test_bootstrap_agrees_with_ess_on_filtered_noise():
    df = iso_run(noise_nm=1.0, lowpass_hz=11.0, seed=5)
    a = estimate_offset([session(df)], method="reference", arm_length_m=0.4)
    b = estimate_offset([session(df)], method="reference", arm_length_m=0.4,
                        uncertainty="bootstrap", n_boot=100, seed=1)
    assert b.uncertainty == "moving-block-bootstrap"
    assert 0.6 < b.E_stderr / a.E_stderr < 1.6
    assert 0.6 < b.phi_stderr_deg / a.phi_stderr_deg < 1.6
    # blocks span several correlation times of 11 Hz noise at 100 Hz
    assert b.block_lengths[0] >= 2 * a.n_samples / a.n_eff - 1


def test_block_length_rule():
    assert block_length(1000, 1000) == 10  # white: n^(1/3)
    assert block_length(1000, 50) == 40  # 2τ, τ = 20
    assert block_length(5, 1) == 5


# -- identifiability -----------------------------------------------------------

def _est(**kw):
    return estimate_offset([session(iso_run(**kw))], method="reference", arm_length_m=0.4)


def test_range_too_small():
    est = _est(range_deg=(-90.0, -78.0), n_angles=4)
    assert any(p.startswith("range of motion too small") for p in est.problems)
    assert any("≥ 5 angles spread over ≥ 60°" in p for p in est.problems)


def test_torque_small_against_noise():
    est = _est(torques_nm=[2.0], noise_nm=3.0)
    assert any(p.startswith("torque small against noise") for p in est.problems)


def test_too_few_angles():
    est = _est(n_angles=2)
    assert any("only 2 hold angles" in p for p in est.problems)


def test_entangled_E_and_phi():
    # a 26° range centred 45° from φ − 180°: the run fixes E·cos(α − φ) only
    est = _est(range_deg=(-38.0, -12.0), n_angles=5, noise_nm=0.3)
    assert abs(est.correlation) > 0.95
    assert any("entangled" in p for p in est.problems)
    assert not any("too small" in p for p in est.problems)


def test_good_run_has_no_problems_and_zero_offset_is_a_warning():
    assert _est().problems == []
    est = estimate_offset([session(iso_run(model=Model("offset", E=0.0, arm_length_m=0.4)))],
                          method="reference", arm_length_m=0.4)
    assert est.problems == []
    assert any("indistinguishable from zero" in w for w in est.warnings)


def test_misfit_against_noise_floor_is_warned():
    model = Model("offset+strap", **TRUE, strap_k_n_per_m=3000.0, strap_angle_deg=-45.0)
    est = estimate_offset([session(iso_run(model=model, torques_nm=[10.0], noise_nm=0.1))],
                          method="reference", arm_length_m=0.4)
    assert any("noise floor" in w and "does not explain" in w for w in est.warnings)
