"""diagnose's noise floor counts the noise a model's own inputs inject.

Virtual sessions at 120 and 300 °/s, 100 Hz, limb inertia 0.5 kg·m², the acceleration
column dropped and white noise added to the velocity channel: α̈ is differentiated from a
noisy velocity, so the fit of offset+inertia carries I·∂F/∂α̈·(α̈ noise) in its residual,
noise the reading's own floor (differences between repetitions) does not hold. diagnose
must find I within its interval and say "explained"; with a torque the catalogue cannot
make (a ripple of three cycles over the range, 0.5 N·m) on top, it must not.
"""

from __future__ import annotations

import pytest

import numpy as np

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.compare import compare_model
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.diagnose.floor import with_input_noise
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame

INERTIA = 0.5
OFFSET = dict(E=0.07, phi_deg=80.0, arm_length_m=0.42)


def _run(seed: int, velocity_noise_dps: float, ripple_nm: float = 0.0):
    spec = SimulationSpec(speeds_dps=[120, 300], torques_nm=[30, 60], reps=2, noise_nm=0.35,
                          lowpass_hz=20.0, seed=seed, ramp_s=0.1, fs_hz=100.0)
    df = simulate_session(Model("offset+inertia", **OFFSET, limb_inertia_kgm2=INERTIA), spec)
    rng = np.random.default_rng(seed + 100)
    noisy = df["velocity_deg_s"] + velocity_noise_dps * rng.standard_normal(len(df))
    # a gear ripple of three cycles over 90°: torque no catalogue effect makes
    ripple = ripple_nm * np.sin(np.radians(12.0 * df["angle_deg"].to_numpy()))
    df = df.assign(velocity_deg_s=noisy, torque_nm=df["torque_nm"] + ripple)
    return run_from_session(session_from_frame(df.drop(columns=["acceleration_deg_s2"])))


@pytest.mark.slow
def test_inertia_with_a_noisy_velocity_is_explained():
    """Over three sessions: explained every time, with the floor holding the reading's noise
    and the acceleration's and no more; the truth within the 95 % interval of I in two of
    three at least (one draw in twenty falls outside), and never beyond 3.5 SE."""
    inside = 0
    for seed in (31, 47, 61):
        d = diagnose_run(_run(seed, velocity_noise_dps=0.3), Model("offset"))
        top = d.candidates[0]
        assert top.effect == "inertia"
        p = top.params["limb_inertia_kgm2"]
        inside += p["ci95"][0] <= INERTIA <= p["ci95"][1]
        assert abs(p["value"] - INERTIA) <= 3.5 * p["stderr"], p
        assert d.explained, (d.stop, d.words)
        assert d.explanation == ["inertia"]
        assert d.final.noise.sd_nm > d.noise_floor_nm
        assert 0.8 <= d.final.rms_nm / d.final.noise.sd_nm <= 1.1
        assert d.stop["noise_floor_nm"] == d.final.noise.sd_nm
        assert any("acceleration it takes carries" in w for w in d.words)
    assert inside >= 2


@pytest.mark.slow
def test_a_missing_torque_is_not_hidden_by_the_input_noise():
    run = _run(31, velocity_noise_dps=0.3, ripple_nm=0.5)
    d = diagnose_run(run, Model("offset"))
    assert d.candidates[0].effect == "inertia"
    assert not d.explained, d.words
    assert d.stop["reason"] != "explained"


def test_an_exact_acceleration_leaves_the_floor_as_it_is():
    """With the file's own α̈ (no derivative) nothing is added to the reading's floor; with
    α̈ differentiated from the simulator's exact velocity only the derivative's small
    truncation at the ramps is; a model without α̈ keeps its floor."""
    truth = Model("offset+inertia", **OFFSET, limb_inertia_kgm2=INERTIA)
    df = simulate_session(truth, SimulationSpec(speeds_dps=[300], torques_nm=[40], reps=2,
                                                noise_nm=0.35, seed=5, ramp_s=0.1))
    session = session_from_frame(df)
    run = run_from_session(session)
    comp = compare_model(run, truth)
    derived, words = with_input_noise(run, comp)
    assert comp.noise.sd_nm < derived.noise.sd_nm <= 1.05 * comp.noise.sd_nm and words
    plain = compare_model(run, Model("offset", **OFFSET))
    kept, words = with_input_noise(run, plain)
    assert kept is plain and words == []
    session.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    exact = run_from_session(session)
    same, words = with_input_noise(exact, compare_model(exact, truth))
    assert same.noise.sd_nm == compare_model(exact, truth).noise.sd_nm and words == []
