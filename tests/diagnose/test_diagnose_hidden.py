"""diagnose on simulated runs with one hidden effect (truth known).

Each run varies torque level, direction (fixed-sign torque: up is concentric,
down eccentric) and speed, so the docs/physics.md §3 signatures separate. Starting
from ``offset``, diagnose must rank the hidden effect first, its fitted
parameter's 95 % interval must contain the truth, and with it added the RMS
must be within 10 % of the noise floor. An effect outside the catalogue (a
moving joint centre) must give explained = False and no catalogue effect
claimed as the explanation.
"""

from pathlib import Path

import pytest

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.physics.effects.registry import load_effects
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame

ROOT = Path(__file__).resolve().parents[2]
PLUGIN = ROOT / "docs" / "examples" / "moving_centre.py"


def _run(model, **spec):
    kw = dict(reps=4, noise_nm=0.2, lowpass_hz=15.0, seed=5)
    kw.update(spec)
    df = simulate_session(model, SimulationSpec(**kw))
    s = session_from_frame(df)
    s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    return run_from_session(s)


CASES = {
    "friction": ("offset+friction", {"friction_coef": 0.5},
                 dict(speeds_dps=[60, 180], torques_nm=[20, 60]), ["friction_coef"]),
    "strap": ("offset+strap", {"strap_k_n_per_m": 800.0, "strap_c_ns_per_m": 80.0,
                               "strap_angle_deg": -90.0},
              dict(speeds_dps=[60, 240], torques_nm=[5, 25]),
              ["strap_k_n_per_m", "strap_c_ns_per_m"]),
    "gravity": ("offset+gravity", {"limb_mass_kg": 4.5, "limb_com_m": 0.2,
                                   "gravity_model": "perfect"},
                dict(speeds_dps=[60], torques_nm=[10, 40]), ["limb_mass_kg"]),
    "inertia": ("offset+inertia", {"limb_inertia_kgm2": 0.3},
                dict(speeds_dps=[60, 300], torques_nm=[20, 50], ramp_s=0.15),
                ["limb_inertia_kgm2"]),
}


@pytest.mark.slow
@pytest.mark.parametrize("hidden", list(CASES))
def test_hidden_effect_found(hidden):
    effects, params, spec, names = CASES[hidden]
    truth = Model(effects, E=0.1, phi_deg=90.0, arm_length_m=0.4, **params)
    run = _run(truth, **spec)
    d = diagnose_run(run, Model("offset"))
    assert not d.base.reaches_floor, "the hidden effect must be visible above the noise"
    top = d.candidates[0]
    assert top.effect == hidden
    assert top.plausible and top.delta_bic < -10
    # the other candidates do worse on held-out repetitions
    assert all(top.cv_rms_nm < c.cv_rms_nm for c in d.candidates[1:] if c.fit is not None)
    for name in names:
        lo, hi = top.params[name]["ci95"]
        assert lo <= truth.params[name] <= hi, (name, lo, hi)
    e = top.params["E"]
    assert abs(e["value"] - 0.1) < 4 * e["stderr"]  # not a 95 % check: E is not the target
    assert d.explained
    assert d.explanation == [hidden]
    assert d.final.rms_nm <= 1.1 * d.noise_floor_nm
    # the noise floor itself is right (0.2 N·m simulated)
    assert d.noise_floor_nm == pytest.approx(0.2, rel=0.08)


@pytest.mark.slow
def test_no_hidden_effect_nothing_added():
    run = _run(Model("offset", E=0.08, phi_deg=80.0), speeds_dps=[60, 180], torques_nm=[20, 60])
    d = diagnose_run(run, Model("offset"))
    assert d.base.reaches_floor and d.explained
    assert d.explanation == [] and len(d.steps) == 1


@pytest.fixture(scope="module")
def moving_centre_run():
    (mc,) = load_effects([PLUGIN])
    truth = Model(["offset", mc], E=0.1, phi_deg=90.0, centre_slope_per_rad=0.06)
    return mc, _run(truth, speeds_dps=[60, 180], torques_nm=[20, 60], seed=7)


@pytest.mark.slow
def test_effect_outside_catalogue_is_not_explained(moving_centre_run):
    _, run = moving_centre_run
    d = diagnose_run(run, Model("offset"))
    assert not d.explained
    assert d.explanation == []
    assert any("outside the catalogue" in w for w in d.words)
    assert d.final.rms_nm > 1.1 * d.noise_floor_nm
    sig = d.final.signature
    assert sig.grows_with_torque is True  # a moving centre scales with C_m
    doc = d.to_dict()
    assert doc["explained"] is False


@pytest.mark.slow
def test_moving_centre_plugin_reaches_noise_floor(moving_centre_run):
    mc, run = moving_centre_run
    d = diagnose_run(run, Model("offset"), plugins=[mc])
    top = d.candidates[0]
    assert top.effect == "moving_centre"
    lo, hi = top.params["centre_slope_per_rad"]["ci95"]
    assert lo <= 0.06 <= hi
    assert d.explained and d.explanation == ["moving_centre"]
    assert d.final.rms_nm <= 1.1 * d.noise_floor_nm
    assert d.final.rms_nm == pytest.approx(0.2, rel=0.1)


def test_implausible_fit_is_not_the_explanation():
    # friction hidden; on a run where strap also fits but only with implausible damping,
    # the implausible candidate must rank below every plausible one
    truth = Model("offset+friction", E=0.1, phi_deg=90.0, friction_coef=0.4)
    run = _run(truth, speeds_dps=[60, 180], torques_nm=[20, 60])
    d = diagnose_run(run, Model("offset"))
    seen_implausible = False
    for c in d.candidates:
        if not c.plausible:
            seen_implausible = True
        else:
            assert not seen_implausible, "a plausible candidate ranked below an implausible one"
    assert "strap" not in d.explanation
