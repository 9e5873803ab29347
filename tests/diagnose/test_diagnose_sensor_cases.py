"""diagnose on sensor errors and a far weighing, with values and seeds of their own (not
those of test_diagnose_stopping.py): a torque-gain error and an angle-encoder zero error
are named, or reported as not separable together with the run that would separate them;
a limb weighed far from horizontal is found as gravity with its weighing angle. The runs
carry no provenance: everything comes from the samples."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect import Model, SimulationSpec, effects as fx, simulate_session
from isocorrect.diagnose.compare import fit_params
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame


def _run(model, **spec):
    kw = dict(reps=4, noise_nm=0.2, lowpass_hz=15.0)
    kw.update(spec)
    df = simulate_session(model, SimulationSpec(**kw))
    s = session_from_frame(df)
    s.provenance = {}
    s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    return run_from_session(s)


def _holds(params, name, truth, turn: float = 0.0):
    """The 95 % interval holds the truth (for an angle, ``turn`` = 360: up to whole turns)."""
    lo, hi = params[name]["ci95"]
    if turn:
        k = round((params[name]["value"] - truth) / turn)
        lo, hi = lo - k * turn, hi - k * turn
    return lo <= truth <= hi


def _named_or_not_separable(d, effect, truths):
    """The effect is named with the truth inside its 95 % intervals, or the diagnosis says
    the run cannot separate it and names the run that would."""
    if d.explained:
        assert effect in d.explanation
        p = fit_params(d.final.fit)
        for name, value in truths.items():
            assert _holds(p, name, value), (name, p[name], value)
        return
    assert d.stop["reason"] in ("tie", "outside")
    runs = {fx.CATALOGUE[effect].identified_by}
    if d.stop["tie"]:
        assert effect in [t["effect"] for t in d.stop["tie"]]
        runs |= {t["identified_by"] for t in d.stop["tie"]}
        assert all(t["identified_by"] for t in d.stop["tie"])
    text = " ".join(d.words)
    assert "separa" in text and any(r in text for r in runs), d.words


def test_a_torque_gain_error_below_one_is_named_or_not_separable():
    truth = Model("offset+torque_gain", E=0.09, phi_deg=80, torque_gain_error=-0.025)
    d = diagnose_run(_run(truth, speeds_dps=[60, 240], torques_nm=[15, 50], seed=42),
                     Model("offset"))
    _named_or_not_separable(d, "torque_gain", {"torque_gain_error": -0.025, "E": 0.09})
    assert d.explanation != ["gravity"]


@pytest.mark.slow
def test_a_negative_encoder_zero_with_a_limb_is_named_or_not_separable():
    truth = Model("offset+gravity+angle_zero", E=0.07, phi_deg=110, limb_mass_kg=3.5,
                  limb_com_m=0.2, gravity_model="perfect", angle_zero_deg=-2.5)
    d = diagnose_run(_run(truth, speeds_dps=[90], torques_nm=[15, 45], seed=41),
                     Model("offset"))
    assert not (d.explained and d.explanation == ["gravity"])
    _named_or_not_separable(d, "angle_zero", {"angle_zero_deg": -2.5, "limb_mass_kg": 3.5})


@pytest.mark.parametrize("weigh_deg, seed", [(-60.0, 43)])
def test_a_far_weighing_is_gravity_with_its_angle(weigh_deg, seed):
    """The run fixes only the weighing's scale: the diagnosis names gravity weighed at one
    angle and lists the angles in the run's range with that scale, the truth among them."""
    truth = Model("offset+gravity", E=0.06, phi_deg=120, limb_mass_kg=3.8, limb_com_m=0.2,
                  gravity_model="weigh", weigh_angle_deg=weigh_deg)
    d = diagnose_run(_run(truth, speeds_dps=[90], torques_nm=[15, 45], seed=seed),
                     Model("offset"))
    assert d.explained and d.explanation == ["gravity"], d.words
    assert d.steps[-1].variant == "weigh"
    p = fit_params(d.final.fit)
    assert _holds(p, "limb_mass_kg", 3.8)
    angles = d.weigh_angles_deg
    assert angles and all(-90.0 <= a <= 0.0 for a in angles)
    near = min(angles, key=lambda a: abs(a - weigh_deg))
    assert abs(near - weigh_deg) < 3.0, angles
    assert f"{near:.1f}°" in " ".join(d.words)
    assert d.to_dict()["weigh_angles_deg"] == angles


def test_equivalent_weighing_angles_share_one_scale():
    """Each angle returned has the fitted angle's scale V cos β / cos α_w (computed here with
    the geometry module, one angle at a time), and no other angle in the range has it."""
    import math

    from isocorrect.diagnose.weighing import equivalent_weigh_angles

    E, phi, arm = 0.06, 120.0, 0.4
    params = {"E": E, "phi_deg": phi, "arm_length_m": arm, "weigh_angle_deg": -60.0}
    angles = equivalent_weigh_angles(params, -90.0, 0.0)
    assert len(angles) == 2 and any(abs(a + 60.0) < 0.01 for a in angles)

    def scale(a_deg):
        from isocorrect.physics.geometry import Geometry

        g = Geometry.at(np.array([math.radians(a_deg)]), E, math.radians(phi), arm)
        return g.V[0] * math.cos(g.beta_rad[0]) / math.cos(math.radians(a_deg))

    for a in angles:
        assert scale(a) == pytest.approx(scale(-60.0), abs=1e-6)
    # and nowhere else in the range: the scale minus the target changes sign only there
    grid = np.linspace(-89.0, -0.5, 400)
    d = np.array([scale(a) - scale(-60.0) for a in grid])
    assert np.count_nonzero(np.diff(np.sign(d))) == 2
