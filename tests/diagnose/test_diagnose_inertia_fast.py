"""diagnose on a fast isokinetic run with a heavy limb, acceleration not in the file.

A virtual session at 120 and 300 °/s, 100 Hz, limb inertia 0.6 kg·m², with
acceleration ramps at every movement start; the acceleration column is dropped (an
ergometer's export has none), so α̈ comes from the velocity channel through the
project's differentiator. diagnose must name inertia, reach the noise floor
("explained"), and its 95 % interval of I must hold the truth; with a noisy velocity
channel I is still found and the residual is within the noise the acceleration carries.
"""

from __future__ import annotations

import pytest

import numpy as np

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame

INERTIA = 0.6


def _run(seed: int, velocity_noise_dps: float = 0.0):
    truth = Model("offset+inertia", E=0.09, phi_deg=100.0, arm_length_m=0.4,
                  limb_inertia_kgm2=INERTIA)
    df = simulate_session(truth, SimulationSpec(
        speeds_dps=[120, 300], torques_nm=[20, 50], reps=2, noise_nm=0.4, lowpass_hz=15.0,
        seed=seed, ramp_s=0.1, fs_hz=100.0))
    df = df.drop(columns=["acceleration_deg_s2"])
    if velocity_noise_dps:
        rng = np.random.default_rng(seed + 1)
        df["velocity_deg_s"] += velocity_noise_dps * rng.standard_normal(len(df))
    session = session_from_frame(df)
    assert "acceleration_deg_s2" not in session.extra
    return run_from_session(session)


def _inertia_found(d):
    top = d.candidates[0]
    assert top.effect == "inertia"
    lo, hi = top.params["limb_inertia_kgm2"]["ci95"]
    assert lo <= INERTIA <= hi, (lo, hi)


def test_inertia_at_300_dps_reaches_the_floor():
    d = diagnose_run(_run(21), Model("offset"))
    _inertia_found(d)
    assert d.explained, d.final.rms_nm / d.noise_floor_nm
    assert d.explanation == ["inertia"]
    assert d.final.rms_nm <= 1.1 * d.noise_floor_nm


@pytest.mark.slow
def test_inertia_with_a_noisy_velocity_channel():
    """0.3 °/s of white noise on the velocity: I is still found within its interval, and
    the residual is within the noise α̈ then carries (I·V·SD(α̈), about 0.16 N·m here,
    added in quadrature to the floor of the reading)."""
    run = _run(23, velocity_noise_dps=0.3)
    d = diagnose_run(run, Model("offset"))
    _inertia_found(d)
    sd_acc = float(np.sqrt(np.mean(run.kin.alpha_ddot_sd_rad_s2 ** 2)))
    assert 0.0 < sd_acc < 1.0
    carried = INERTIA * sd_acc
    assert d.final.rms_nm <= 1.1 * float(np.hypot(d.noise_floor_nm, carried))
