"""The noise at rest: where the arm is still and the torque at its resting level."""

from __future__ import annotations

import numpy as np

from isocorrect.physics.model import Model
from isocorrect.signal.noise import estimate_noise
from isocorrect.signal.rest import rest_mask, rest_noise, session_noise
from isocorrect.physics.simulation import SimulationSpec, simulate_session


def _session(seed, noise=1.0, lowpass_hz=None, speed=300.0, lead_s=3.0, rest_s=3.0):
    spec = SimulationSpec(protocol="isokinetic", profile="physiological",
                          contraction="concentric", reps=4, speeds_dps=[speed],
                          torques_nm=[120.0], noise_nm=noise, lowpass_hz=lowpass_hz, seed=seed,
                          lead_s=lead_s, rest_s=rest_s)
    df = simulate_session(Model("offset", E=0.05, phi_deg=95.0), spec)
    return (df["torque_nm"].to_numpy(), df["velocity_deg_s"].abs().to_numpy(),
            df["phase"].to_numpy())


def test_the_rest_found_is_the_simulated_rest():
    r, v, phase = _session(1)
    m = rest_mask(r, 100.0, v)
    assert m.sum() >= 300
    assert (phase[m] == "rest").all()  # never a sample with muscle torque or a moving arm
    assert (phase[m] == "rest").sum() >= 0.6 * (phase == "rest").sum()


def test_a_clamped_rest_is_no_rest():
    """A reading held at exactly 0 at rest (as a Cybex export shows) carries no noise."""
    r, v, phase = _session(2)
    r = np.where(phase == "rest", 0.0, r)
    assert not rest_mask(r, 100.0, v).any()
    assert rest_noise(r, 100.0, v) is None


def test_the_noise_at_rest_is_the_true_noise():
    """White and 5-Hz noise at rest, 3 s before and after the set: the median of the
    estimates over sessions is the true SD within 10 %, each within 35 %."""
    for lowpass in (None, 5.0):
        ratios = []
        for seed in range(12):
            r, v, _ = _session(seed + 10, noise=0.8, lowpass_hz=lowpass)
            model, n_eff = rest_noise(r, 100.0, v)
            assert model.method == "rest" and n_eff >= 10
            ratios.append(model.sd_nm / 0.8)
        assert 0.9 <= np.median(ratios) <= 1.1, (lowpass, ratios)
        assert 0.65 <= min(ratios) and max(ratios) <= 1.35, (lowpass, ratios)


def test_fast_movements_take_the_noise_at_rest_and_without_rest_say_lower_bound():
    r, v, _ = _session(30, noise=1.0, lowpass_hz=5.0)
    smooth = estimate_noise(r, 100.0, speed_dps=v)
    assert smooth.lower_bound  # the 300 °/s smooth cannot see a 5-Hz noise
    got = session_noise(r, 100.0, v)
    assert got.method == "rest" and not got.lower_bound and 0.7 <= got.sd_nm <= 1.3
    r, v, _ = _session(31, noise=1.0, lowpass_hz=5.0, lead_s=0.0, rest_s=0.0)
    got = session_noise(r, 100.0, v)
    assert got.lower_bound and got.method == "smooth-residual"
    assert "no stretch at rest" in got.note and "lower bound" in got.note


def test_a_white_reading_keeps_its_high_frequency_residual():
    r, v, _ = _session(40, noise=0.5, speed=60.0)
    assert session_noise(r, 100.0, v) == estimate_noise(r, 100.0, speed_dps=v)
