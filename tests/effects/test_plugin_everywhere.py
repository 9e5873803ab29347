"""A plug-in effect written in a file works through the whole library: simulate,
apply (isocorrect.correct), compare and diagnose; its reading hook is used
without any flag."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.correct import correct_session
from isocorrect.diagnose.compare import compare_model
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.physics.effects.registry import load_effect_file
from isocorrect.io.session import session_from_frame

#: A pad that slips by a fixed torque against the motion: no has_reading_term flag.
SLIP = '''
import numpy as np
from isocorrect.physics.effects.base import Effect, Parameter


class PadSlip(Effect):
    name = "pad_slip"
    summary = "a fixed torque against the motion"
    parameters = (Parameter("slip_nm", "N·m", "torque lost to the slipping pad",
                            default=0.0, plausible=(0.0, 5.0), bounds=(-20.0, 20.0),
                            initial=0.5),)
    signature = ("speed",)

    def reading_term(self, ctx):
        return -ctx.params["slip_nm"] * np.tanh(ctx.kin.alpha_dot_rad_s / 0.05)
'''

TRUTH = dict(E=0.08, phi_deg=100.0, arm_length_m=0.4, slip_nm=1.5)


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    path = tmp_path_factory.mktemp("fx") / "slip.py"
    path.write_text(SLIP)
    (cls,) = load_effect_file(path)
    return cls


@pytest.fixture(scope="module")
def simulated(plugin):
    model = Model(["offset", plugin()], **TRUTH)
    spec = SimulationSpec(speeds_dps=[60, 180], torques_nm=[20, 60], reps=4, noise_nm=0.2,
                          seed=3)
    return model, simulate_session(model, spec)


def test_reading_hook_without_flag_is_used(plugin):
    assert plugin.has_reading_term and plugin.hooks == ("reading_term",)
    assert plugin.free_parameters == ("slip_nm",)


def test_simulate_carries_the_plugin_term(simulated):
    model, df = simulated
    offset_only = simulate_session(Model("offset", E=0.08, phi_deg=100.0, arm_length_m=0.4),
                                   SimulationSpec(speeds_dps=[60, 180], torques_nm=[20, 60],
                                                  reps=4, noise_nm=0.2, seed=3))
    diff = (df["torque_nm"] - offset_only["torque_nm"]).to_numpy()
    fast = np.abs(df["velocity_deg_s"].to_numpy()) > 30.0
    # −1.5 N·m · sgn(α̇), independently of the offset's own term
    assert np.allclose(diff[fast], -1.5 * np.sign(df["velocity_deg_s"].to_numpy()[fast]),
                       atol=1e-6)


def test_apply_inverts_the_plugin(simulated):
    model, df = simulated
    s = session_from_frame(df)
    res = correct_session(s, model)
    err = res.columns["torque_corrected_nm"] - df["reference_torque_nm"].to_numpy()
    assert np.sqrt(np.mean(err ** 2)) < 0.3  # the noise (0.2 N·m) over V, nothing more


@pytest.mark.slow
def test_compare_fits_the_plugin_and_diagnose_names_it(simulated, plugin):
    _, df = simulated
    s = session_from_frame(df)
    s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    run = run_from_session(s)
    c = compare_model(run, Model(["offset", plugin()], arm_length_m=0.4))
    lo, hi = c.fit.interval("slip_nm")
    assert lo <= 1.5 <= hi and c.reaches_floor
    d = diagnose_run(run, Model("offset"), plugins=[plugin()])
    assert d.explanation == ["pad_slip"] and d.explained
