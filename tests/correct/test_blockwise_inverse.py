"""A long session's inverse evaluated block by block equals the one evaluation of the whole.

For built-in models whose inverse at a sample depends on that sample alone, the model's
inverse, limb angle and geometry filled block by block (:mod:`isocorrect.correct.blocks`)
are equal value for value to the whole-array evaluation, for random lengths and block sizes;
models whose inverse looks at other samples (the channel lag, a plug-in effect) are never
evaluated by blocks; and a whole correction gives the same per-sample table, per-movement
table and summary with tiny blocks as with one block.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import isocorrect.correct.blocks as B
import isocorrect.correct.pipeline as P
from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.physics.effects.base import Effect, Parameter
from isocorrect.io.session import session_from_frame
from isocorrect.physics.kinematics import Kinematics
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session

GEOM = dict(E=0.08, phi_deg=100.0, arm_length_m=0.4)
MODELS = {
    "offset+gravity": dict(limb_mass_kg=4.0, limb_com_m=0.2),
    "offset+gravity+friction": dict(limb_mass_kg=4.0, limb_com_m=0.2, friction_coef=0.05),
    "offset+gravity+inertia": dict(limb_mass_kg=4.0, limb_com_m=0.2, limb_inertia_kgm2=0.3),
    "offset+torque_gain+torque_zero+angle_zero": dict(torque_gain_error=0.02,
                                                      torque_zero_nm=0.7, angle_zero_deg=1.5),
}


class _Smoothed(Effect):
    """A plug-in effect (its code outside isocorrect.physics.effects)."""

    name = "smoothed_test_term"
    summary = "test only"
    parameters = (Parameter("smoothed_nm", "N·m", "test", default=0.0, plausible=(0.0, 1.0),
                            bounds=(-5.0, 5.0), initial=0.1),)
    signature = ("constant",)

    def ergometer_torque(self, ctx):
        return np.full(len(ctx.kin), ctx.params["smoothed_nm"])


def _kin(n: int, rng) -> Kinematics:
    a = np.cumsum(rng.normal(size=n)) * 0.01 - 0.5
    return Kinematics(a, rng.normal(size=n), rng.normal(size=n) * 10, np.arange(n) / 500.0)


@pytest.mark.slow
@settings(max_examples=20, deadline=None)
@given(spec=st.sampled_from(sorted(MODELS)), n=st.integers(2, 700), block=st.integers(1, 97),
       seed=st.integers(0, 2 ** 16))
def test_blocks_give_the_values_of_the_whole(spec, n, block, seed):
    rng = np.random.default_rng(seed)
    model = Model(spec, **GEOM, **MODELS[spec])
    assert B.pointwise(model)
    kin, r = _kin(n, rng), rng.normal(size=n) * 60
    c_whole, beta_whole = model.inverse_and_limb_angle(kin, r)
    v_whole = model.geometry(kin.alpha_rad).V
    old = B.BLOCK_ROWS
    B.BLOCK_ROWS = block
    try:
        def one(lo, hi):
            kb = B.kinematics_block(kin, lo, hi)
            return [model.inverse_and_limb_angle(kb, r[lo:hi]),
                    (model.geometry(kb.alpha_rad).V,)]
        (c_b, beta_b), (v_b,) = B.map_blocks(one, n, [2, 1], threads=2)[0]
    finally:
        B.BLOCK_ROWS = old
    assert np.array_equal(c_b, c_whole)
    assert np.array_equal(beta_b, beta_whole)
    assert np.array_equal(v_b, v_whole)


def test_models_that_look_at_other_samples_are_evaluated_whole():
    assert not B.pointwise(Model("offset+channel_lag", **GEOM, channel_lag_s=0.01))
    assert not B.pointwise(Model(["offset", _Smoothed()], **GEOM))
    assert B.pointwise(Model("offset", **GEOM))


def test_side_task_runs_and_its_result_comes_back():
    out, side = B.map_blocks(lambda lo, hi: [(np.arange(lo, hi) * 2.0,)], 10, [1],
                             side=lambda: "noise")
    assert side == "noise" and np.array_equal(out[0][0], np.arange(10) * 2.0)


def _run(session, model, unc, block, monkeypatch):
    monkeypatch.setattr(B, "BLOCK_ROWS", block)
    monkeypatch.setattr(P, "BLOCK_ROWS", block)
    return correct_session(session, model, unc)


@pytest.mark.parametrize("spec", ["offset+gravity", "offset+gravity+friction"])
def test_a_correction_by_tiny_blocks_is_the_correction_in_one(spec, monkeypatch):
    truth = Model(spec, **GEOM, **MODELS[spec])
    df = simulate_session(truth, SimulationSpec(speeds_dps=[60.0, 180.0], torques_nm=[100.0],
                                                reps=2, noise_nm=0.3, seed=5))
    unc = Uncertainty(names=("E", "phi_deg", "limb_mass_kg"),
                      cov=np.diag([0.005, 3.0, 0.4]) ** 2, noise_nm=0.3)
    one = _run(session_from_frame(df), truth, unc, 10 ** 9, monkeypatch)
    calls = []
    monkeypatch.setattr(P, "map_blocks", lambda *a, **k: calls.append(1) or B.map_blocks(*a, **k))
    tiny = _run(session_from_frame(df), truth, unc, 257, monkeypatch)
    assert calls  # the blocks were taken
    assert len(df) > 4 * 257
    for k in one.columns:
        assert np.array_equal(tiny.columns[k], one.columns[k], equal_nan=k != "phase"), k
    for k in one.rep_columns:
        a, b = np.asarray(tiny.rep_columns[k]), np.asarray(one.rep_columns[k])
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), k
    assert tiny.summary == one.summary


def test_pointwise_is_a_trait_of_each_effect():
    """Whether the correction may run block by block comes from each effect's own trait: the
    channel lag declares itself not pointwise, a plug-in is not unless it says so, and no
    package outside the physics names an effect for it."""
    import inspect

    from isocorrect.correct import blocks
    from isocorrect.physics.effects import CATALOGUE
    from isocorrect.physics.effects.base import Effect, is_pointwise

    for name, cls in CATALOGUE.items():
        assert is_pointwise(cls()) is (name != "channel_lag"), name

    class Mine(Effect):
        name = "mine_for_the_test"

    class MineDeclared(Effect):
        name = "mine_declared"
        pointwise = True

    assert not is_pointwise(Mine()) and is_pointwise(MineDeclared())
    assert "channel_lag" not in inspect.getsource(blocks)
