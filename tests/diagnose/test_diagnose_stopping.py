"""diagnose's stopping rule and its gravity forms, on runs of the project's simulator
with hidden effects the earlier tests do not hide (two at once, sensor errors, a weighing
far from horizontal). The runs carry no provenance: diagnose must find everything from
the samples."""

from __future__ import annotations

import pytest


from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.diagnose import TIE_DELTA_BIC, diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame


def _run(model, **spec):
    kw = dict(reps=4, noise_nm=0.2, lowpass_hz=15.0)
    kw.update(spec)
    df = simulate_session(model, SimulationSpec(**kw))
    s = session_from_frame(df)
    s.provenance = {}  # as a real file: nothing recorded about the truth
    s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    return run_from_session(s)


def _inside(cand_or_params, name, truth):
    lo, hi = cand_or_params[name]["ci95"]
    return lo <= truth <= hi


def _final_params(d):
    from isocorrect.diagnose.compare import fit_params

    return fit_params(d.final.fit)


@pytest.mark.slow
def test_two_effects_at_once_are_both_named():
    truth = Model("offset+strap+friction", E=0.1, phi_deg=95, friction_coef=0.4,
                  strap_k_n_per_m=800, strap_angle_deg=-90)
    d = diagnose_run(_run(truth, speeds_dps=[60, 180], torques_nm=[10, 40], seed=11),
                     Model("offset"))
    assert sorted(d.explanation) == ["friction", "strap"]
    assert d.explained and d.stop["reason"] == "explained" and d.stop["white"]
    p = _final_params(d)
    assert _inside(p, "friction_coef", 0.4) and _inside(p, "strap_k_n_per_m", 800.0)


@pytest.mark.slow
def test_torque_gain_is_named_or_reported_not_separable():
    truth = Model("offset+torque_gain", E=0.08, phi_deg=100, torque_gain_error=0.03)
    d = diagnose_run(_run(truth, speeds_dps=[60, 180], torques_nm=[20, 60], seed=12),
                     Model("offset"))
    if d.stop["reason"] == "tie":
        names = [t["effect"] for t in d.stop["tie"]]
        assert "torque_gain" in names and all(t["identified_by"] for t in d.stop["tie"])
        assert any("not separable" in w for w in d.words)
    else:
        assert d.explained and d.explanation == ["torque_gain"]
        p = _final_params(d)
        assert _inside(p, "torque_gain_error", 0.03) and _inside(p, "E", 0.08)


@pytest.mark.slow
def test_encoder_zero_with_a_limb_is_not_gravity_alone():
    truth = Model("offset+gravity+angle_zero", E=0.08, phi_deg=100, limb_mass_kg=4.0,
                  limb_com_m=0.2, gravity_model="perfect", angle_zero_deg=3.0)
    d = diagnose_run(_run(truth, speeds_dps=[60], torques_nm=[10, 40], seed=13),
                     Model("offset"))
    assert not (d.explained and d.explanation == ["gravity"])
    if d.explained:
        assert "angle_zero" in d.explanation
        p = _final_params(d)
        assert _inside(p, "angle_zero_deg", 3.0) and _inside(p, "limb_mass_kg", 4.0)
    else:
        assert d.stop["reason"] in ("tie", "outside")


@pytest.mark.slow
def test_far_weighing_is_found_as_gravity_with_its_angle():
    truth = Model("offset+gravity", E=0.1, phi_deg=90, limb_mass_kg=4.5, limb_com_m=0.2,
                  gravity_model="weigh", weigh_angle_deg=-70)
    d = diagnose_run(_run(truth, speeds_dps=[60], torques_nm=[10, 40], seed=14),
                     Model("offset"))
    assert d.explained and d.explanation == ["gravity"]
    assert d.steps[-1].variant == "weigh"
    assert d.final.model.params["gravity_model"] == "weigh"
    p = _final_params(d)
    assert _inside(p, "weigh_angle_deg", -70.0)
    # the perfect-weighing form was tried as well, and lost
    forms = {c.variant for c in d.candidates if c.effect == "gravity"}
    assert {"perfect", "weigh"} <= forms


@pytest.mark.slow
def test_the_json_says_why_it_stopped():
    truth = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.5)
    d = diagnose_run(_run(truth, speeds_dps=[60, 180], torques_nm=[20, 60], seed=5),
                     Model("offset"))
    stop = d.to_dict()["stop"]
    assert stop["reason"] == "explained" and stop["tie"] is None
    assert stop["strong_delta_bic"] == -10.0 and stop["tie_delta_bic"] == TIE_DELTA_BIC
    assert stop["whiteness"]["step"] >= 1 and stop["at_noise_floor"]


@pytest.mark.slow
def test_a_residual_at_the_floor_that_is_not_white_is_not_explained():
    """A plug-in-free run with a moving joint centre: near the floor in size, but structured."""
    from pathlib import Path

    from isocorrect.physics.effects.registry import load_effects

    (mc,) = load_effects([Path(__file__).resolve().parents[2] / "docs" / "examples"
                          / "moving_centre.py"])
    truth = Model(["offset", mc], E=0.1, phi_deg=90.0, centre_slope_per_rad=0.06)
    d = diagnose_run(_run(truth, speeds_dps=[60, 180], torques_nm=[20, 60], seed=7),
                     Model("offset"))
    assert not d.explained and d.stop["reason"] in ("outside", "tie")
    if d.stop["reason"] == "outside" and d.stop["at_noise_floor"]:
        assert not d.stop["white"]
        assert any("not white" in w for w in d.words)
