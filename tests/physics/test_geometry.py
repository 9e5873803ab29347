"""Geometry against independent derivations: the paper's atan2 form, vector
lengths and finite differences."""

import math

import numpy as np
import pytest

from isocorrect.physics import geometry as g
from isocorrect.errors import ParameterError

ALPHA = np.linspace(-math.pi, 3 * math.pi, 2001)
CASES = [(0.0, 0.3), (0.025, 1.2), (0.1, math.pi / 2), (0.3, -2.0), (0.75, 4.0), (0.99, 0.1)]


@pytest.mark.parametrize("E,phi", CASES)
def test_beta_matches_paper_eq9_modulo_turns(E, phi):
    beta = g.limb_angle(ALPHA, E, phi)
    paper = np.arctan2(np.sin(ALPHA) - E * np.sin(phi), np.cos(ALPHA) - E * np.cos(phi))
    diff = np.angle(np.exp(1j * (beta - paper)))
    assert np.max(np.abs(diff)) < 1e-12
    # continuous in alpha for E < 1: no step larger than V_max = 1/(1 - E) allows
    step = ALPHA[1] - ALPHA[0]
    assert np.max(np.abs(np.diff(beta))) <= step / (1 - E) * 1.001


@pytest.mark.parametrize("E,phi", CASES)
def test_lever_is_distance_from_joint_centre_to_pad(E, phi):
    le = 0.37
    pad = le * np.stack([np.cos(ALPHA), np.sin(ALPHA)])
    centre = E * le * np.array([[math.cos(phi)], [math.sin(phi)]])
    dist = np.linalg.norm(pad - centre, axis=0)
    assert np.allclose(g.lever(ALPHA, E, phi, le), dist, rtol=0, atol=1e-14)


@pytest.mark.parametrize("E,phi", CASES[:-1])
def test_derivatives_match_central_finite_differences(E, phi):
    h = 1e-6
    a = ALPHA[5:-5]
    fd_beta = (g.limb_angle(a + h, E, phi) - g.limb_angle(a - h, E, phi)) / (2 * h)
    assert np.allclose(g.velocity_ratio(a, E, phi), fd_beta, rtol=1e-7, atol=1e-7)
    fd_v = (g.velocity_ratio(a + h, E, phi) - g.velocity_ratio(a - h, E, phi)) / (2 * h)
    assert np.allclose(g.velocity_ratio_derivative(a, E, phi), fd_v, rtol=1e-6, atol=1e-6)
    fd_s = (g.lever(a + h, E, phi, 0.4) - g.lever(a - h, E, phi, 0.4)) / (2 * h)
    assert np.allclose(g.lever_derivative(a, E, phi, 0.4), fd_s, rtol=1e-7, atol=1e-9)


def test_velocity_ratio_extremes_and_paper_form():
    E, phi = 0.1, math.pi / 2
    v = g.velocity_ratio(ALPHA, E, phi)
    assert v.max() == pytest.approx(1 / (1 - E), rel=1e-6)
    assert v.min() == pytest.approx(1 / (1 + E), rel=1e-6)
    # paper Eq. 17 written with its own signs
    c = np.cos(ALPHA - phi)
    paper = (E * c - 1) / (2 * E * c - 1 - E**2)
    assert np.allclose(v, paper, rtol=1e-13)


def test_geometry_bundle_equals_single_functions():
    geo = g.Geometry.at(ALPHA, 0.08, 1.9, 0.42)
    assert np.allclose(geo.beta_rad, g.limb_angle(ALPHA, 0.08, 1.9))
    assert np.allclose(geo.ds_dalpha_m, g.lever_derivative(ALPHA, 0.08, 1.9, 0.42))
    assert geo.offset_m == pytest.approx(0.08 * 0.42)


@pytest.mark.parametrize("E", [1.0, 1.5, -0.01, float("nan"), float("inf")])
def test_bad_offset_raises_clear_error(E):
    with pytest.raises(ParameterError, match="E ="):
        g.velocity_ratio(ALPHA, E, 0.0)


@pytest.mark.parametrize("le", [0.0, -0.4, float("nan")])
def test_bad_arm_length_raises(le):
    with pytest.raises(ParameterError, match="arm_length_m"):
        g.lever(ALPHA, 0.1, 0.0, le)


def test_nan_angle_raises_naming_the_sample():
    a = ALPHA.copy()
    a[7] = np.nan
    with pytest.raises(ParameterError, match="sample 7"):
        g.velocity_ratio(a, 0.1, 0.0)
