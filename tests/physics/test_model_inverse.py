"""Inverse of forward is the identity, for every combination of effects."""

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect import Kinematics, Model
from isocorrect.physics.effects import CATALOGUE

OPTIONAL = [n for n in CATALOGUE if n != "offset"]
COMBOS = [("offset", *c) for r in range(len(OPTIONAL) + 1)
          for c in itertools.combinations(OPTIONAL, r)]
COMBOS += [c[1:] for c in COMBOS if len(c) > 1]  # models without the offset too

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def cases(draw):
    effects = draw(st.sampled_from(COMBOS))
    params = {"arm_length_m": draw(st.floats(0.15, 0.7, **finite))}
    if "offset" in effects:
        params["E"] = draw(st.floats(0.0, 0.3, **finite))
        params["phi_deg"] = draw(st.floats(-360, 360, **finite))
    if "gravity" in effects:
        params["limb_mass_kg"] = draw(st.floats(0.0, 12.0, **finite))
        params["limb_com_m"] = draw(st.floats(0.05, 0.4, **finite))
        params["gravity_model"] = draw(st.sampled_from(
            ["none", "perfect", "weigh", "table", "table_in_reading"]))
        params["weigh_angle_deg"] = draw(st.floats(-60, 60, **finite))
        ang = np.arange(0.0, 360.0, 1.0)
        params["gravity_table"] = (ang, 20 * np.cos(np.deg2rad(ang)) + 3)
    if "inertia" in effects:
        params["limb_inertia_kgm2"] = draw(st.floats(0.0, 1.0, **finite))
    if "strap" in effects:
        params["strap_k_n_per_m"] = draw(st.floats(0.0, 3000.0, **finite))
        params["strap_c_ns_per_m"] = draw(st.floats(0.0, 300.0, **finite))
        params["strap_angle_deg"] = draw(st.floats(-120, 30, **finite))
    if "friction" in effects:
        params["friction_coef"] = draw(st.floats(0.0, 1.0, **finite))
    seed = draw(st.integers(0, 2**32 - 1))
    return effects, params, seed


@settings(max_examples=400, deadline=None)
@given(cases())
def test_inverse_of_forward_is_identity(case):
    effects, params, seed = case
    rng = np.random.default_rng(seed)
    n = 200
    kin = Kinematics(rng.uniform(-math.pi, math.pi, n), rng.uniform(-6, 6, n),
                     rng.uniform(-40, 40, n))
    cm = rng.uniform(-300, 300, n)
    model = Model(effects, **params)
    back = model.inverse(kin, model.forward(kin, cm))
    scale = np.maximum(np.abs(cm), 1.0)
    assert np.max(np.abs(back - cm) / scale) <= 1e-9


def test_every_combination_is_covered():
    assert len(COMBOS) == 2 * 2 ** len(OPTIONAL) - 1


def test_inverse_and_limb_angle_agree_with_the_separate_calls():
    rng = np.random.default_rng(5)
    kin = Kinematics(rng.uniform(-2, 0.5, 300), rng.uniform(-5, 5, 300), rng.uniform(-30, 30, 300))
    model = Model("offset+gravity+inertia+strap+friction", E=0.12, phi_deg=75, limb_mass_kg=4,
                  limb_inertia_kgm2=0.3, strap_k_n_per_m=600, friction_coef=0.4)
    reading = model.forward(kin, rng.uniform(-150, 150, 300))
    cm, beta = model.inverse_and_limb_angle(kin, reading)
    assert np.array_equal(cm, model.inverse(kin, reading))
    exact = np.arctan2(np.sin(kin.alpha_rad) - 0.12 * np.sin(np.deg2rad(75)),
                       np.cos(kin.alpha_rad) - 0.12 * np.cos(np.deg2rad(75)))
    assert np.allclose(np.angle(np.exp(1j * (beta - exact))), 0, atol=1e-12)
