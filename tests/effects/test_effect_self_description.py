"""An effect describes itself to the correction: a plug-in file that declares
``needs_acceleration``, ``inverse_gain_varies`` or ``limb_weight`` is treated as the
built-in effects that declare them (α̈ computed, ∂C/∂R differentiated, its share reported
as the limb weight), with no table of effect names anywhere."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.correct import Uncertainty, correct_session
from isocorrect.physics.effects import CATALOGUE
from isocorrect.physics.effects.registry import load_effect_file
from isocorrect.io.session import session_from_frame

#: A pad of inertia J on the arm (the torque J·α̈ absorbed by the limb), with and without
#: the flag; a constant pad weight declared as the limb's weight or not; a torque channel
#: of gain 2 (its sensor hook makes ∂C/∂R = 1/(2V)).
PLUGINS = '''
from isocorrect.physics.effects.base import Effect, Parameter


class PadInertia(Effect):
    name = "pad_inertia"
    summary = "a pad of inertia J"
    parameters = (Parameter("pad_inertia_kgm2", "kg·m²", "the pad's inertia", default=0.0,
                            plausible=(0.0, 1.0), bounds=(0.0, 5.0)),)
    needs_acceleration = True

    def limb_torque(self, ctx):
        return ctx.params["pad_inertia_kgm2"] * ctx.kin.alpha_ddot_rad_s2


class PadInertiaUnflagged(PadInertia):
    name = "pad_inertia_unflagged"
    needs_acceleration = False


class PadWeight(Effect):
    name = "pad_weight"
    summary = "a constant pad weight, declared as the limb's weight"
    parameters = (Parameter("pad_weight_nm", "N·m", "the pad's weight about the joint",
                            default=0.0, plausible=(0.0, 10.0), bounds=(-50.0, 50.0)),)
    limb_weight = True
    limb_parameters = ("pad_weight_nm",)

    def limb_torque(self, ctx):
        return ctx.params["pad_weight_nm"] + 0.0 * ctx.kin.alpha_rad


class PadLoad(PadWeight):
    name = "pad_load"
    limb_weight = False
    limb_parameters = ()


class DoubleGain(Effect):
    name = "double_gain"
    summary = "a torque channel reading twice the torque"

    def sensor(self, reading_nm, ctx):
        return 2.0 * reading_nm

    def sensor_inverse(self, recorded_nm, ctx):
        return recorded_nm / 2.0
'''

OFFSET = dict(E=0.06, phi_deg=95.0, arm_length_m=0.4)
SPEC = dict(speeds_dps=[120, 240], torques_nm=[40], reps=2, noise_nm=0.0, seed=1)


@pytest.fixture(scope="module")
def fx(tmp_path_factory):
    path = tmp_path_factory.mktemp("fx") / "pads.py"
    path.write_text(PLUGINS)
    return {c.name: c for c in load_effect_file(path)}


def _correct(model, df, **kw):
    return correct_session(session_from_frame(df), model, **kw)


def test_the_attributes_reach_the_model(fx):
    assert Model(["offset", fx["pad_inertia"]()], **OFFSET).needs_acceleration
    assert not Model(["offset", fx["pad_inertia_unflagged"]()], **OFFSET).needs_acceleration
    weight = Model(["offset", fx["pad_weight"]()], pad_weight_nm=3.0, **OFFSET)
    assert weight.has_weight and weight.limb_parameters == ("pad_weight_nm",)
    assert weight.without_weight().names == ("offset",)
    assert not Model(["offset", fx["pad_load"]()], **OFFSET).has_weight
    assert Model(["offset", fx["double_gain"]()], **OFFSET).inverse_gain_varies
    assert not Model("offset", **OFFSET).inverse_gain_varies
    # the built-ins say the same of themselves: nothing is known of them by name
    assert CATALOGUE["inertia"].needs_acceleration and CATALOGUE["gravity"].limb_weight
    assert CATALOGUE["friction"].inverse_gain_varies
    assert CATALOGUE["offset"].limb_angle_parameters == ("E", "phi_deg")


def test_an_effect_needing_acceleration_gets_it(fx):
    truth = Model(["offset", fx["pad_inertia"]()], pad_inertia_kgm2=0.5, **OFFSET)
    df = simulate_session(truth, SimulationSpec(**SPEC))
    ref = df["reference_torque_nm"].to_numpy()
    flagged = _correct(truth, df).columns["torque_corrected_nm"]
    unflagged = _correct(Model(["offset", fx["pad_inertia_unflagged"]()],
                               pad_inertia_kgm2=0.5, **OFFSET), df).columns["torque_corrected_nm"]
    # the J·α̈ of the ramps (0.5 kg·m² × up to tens of rad/s²) is removed only with α̈
    err_flagged = np.sqrt(np.mean((flagged - ref) ** 2))
    err_unflagged = np.sqrt(np.mean((unflagged - ref) ** 2))
    assert err_flagged < 0.25 * err_unflagged


def test_a_limb_weight_is_reported_as_the_gravity_part(fx):
    truth = Model(["offset", fx["pad_weight"]()], pad_weight_nm=3.0, **OFFSET)
    df = simulate_session(truth, SimulationSpec(**SPEC))
    res = _correct(truth, df).columns
    bare = _correct(Model("offset", **OFFSET), df).columns["torque_corrected_nm"]
    # the weight's share: the corrected torque minus that of the model without it
    assert np.allclose(res["gravity_residual_nm"], res["torque_corrected_nm"] - bare,
                       atol=1e-9)
    assert np.abs(res["gravity_residual_nm"]).max() > 1.0
    load = Model(["offset", fx["pad_load"]()], pad_weight_nm=3.0, **OFFSET)
    assert not np.any(_correct(load, df).columns["gravity_residual_nm"])


def test_a_varying_reading_gain_is_differentiated(fx):
    df = simulate_session(Model("offset", **OFFSET), SimulationSpec(**SPEC))
    unc = Uncertainty.build({}, (), 1.0, 0.95)
    plain = _correct(Model("offset", **OFFSET), df, uncertainty=unc).columns["torque_sd_nm"]
    doubled = _correct(Model(["offset", fx["double_gain"]()], **OFFSET), df,
                       uncertainty=unc).columns["torque_sd_nm"]
    # the same 1 N·m of recorded noise is half as much torque through a gain of 2
    assert np.allclose(doubled, plain / 2.0, rtol=1e-4)
