"""The derivative's truncation error at short ramps, and apply's bounds there.

A raised-cosine velocity ramp shorter than the derivative's window (10–30 ms at 1 kHz,
where the window is 31 samples; a few samples at 200 Hz) leaves an error in α̈ no noise
gain holds. :func:`derivative_truncation` must bound it against the exact α̈ of the
profile, be zero where the polynomial follows the signal, and apply's 95 % bounds of the
corrected torque (limb inertia 0.6 kg·m², 300 °/s) must hold the true muscle torque about
95 % of the samples overall and at least 90 % of the ramp samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.signal.derivative import derivative, derivative_truncation

SPEED = math.radians(300.0)


def _ramp(fs, tau, rest=40, cruise_s=0.2):
    """Velocity and its exact derivative: rest, raised-cosine ramp up, cruise, down, rest."""
    dt = 1.0 / fs
    n = int(round(tau / dt))
    x = np.arange(n) * dt
    up = SPEED * (1 - np.cos(np.pi * x / tau)) / 2
    acc = SPEED * np.pi / (2 * tau) * np.sin(np.pi * x / tau)
    flat = np.full(int(round(cruise_s / dt)), SPEED)
    v = np.concatenate([np.zeros(rest), up, flat, up[::-1], np.zeros(rest)])
    a = np.concatenate([np.zeros(rest), acc, np.zeros(flat.size), -acc[::-1], np.zeros(rest)])
    return np.arange(v.size) * dt, v, a


@pytest.mark.parametrize("fs, tau", [(1000, 0.01), (1000, 0.02), (1000, 0.03), (500, 0.02),
                                     (200, 0.03)])
def test_the_truncation_bound_holds_the_error(fs, tau):
    t, v, a = _ramp(fs, tau)
    err = np.abs(derivative(v, t) - a)
    u = derivative_truncation(v, t)
    assert err.max() > 0.02 * a.max()  # the error is real: 2 % of the peak and more
    assert np.all(err <= 1.96 * u + 1e-6 * a.max()), np.max(err - 1.96 * u)
    # a bound, not a blanket: on average within a few times the error
    ramp = a != 0
    assert np.mean(u[ramp]) <= 4.0 * np.mean(err[ramp]) + 1e-9


def test_no_truncation_where_the_polynomial_follows():
    t = np.arange(2000) / 1000.0
    v = 0.3 * t ** 3 - t  # a cubic: the degree-4 fit is exact
    assert np.max(derivative_truncation(v, t)) < 1e-6
    t, v, a = _ramp(1000, 0.2)  # a ramp six windows long
    assert np.max(derivative_truncation(v, t)) < 0.01 * a.max()


def test_the_truncation_is_not_the_noise():
    """White noise on a straight line: what the two fits differ by is noise, left out at
    all but a few samples (the noise is in the bounds by its own gain)."""
    rng = np.random.default_rng(3)
    t = np.arange(5000) / 1000.0
    v = 2.0 * t + 0.01 * rng.standard_normal(t.size)
    u = derivative_truncation(v, t, noise_sd=0.01)
    assert np.mean(u > 0) < 0.01


def _coverage(fs, tau, seed):
    truth = Model("offset+inertia", E=0.08, phi_deg=95.0, arm_length_m=0.4,
                  limb_inertia_kgm2=0.6)
    df = simulate_session(truth, SimulationSpec(
        speeds_dps=[300], torques_nm=[60], reps=2, noise_nm=0.8, seed=seed, ramp_s=tau,
        fs_hz=fs, profile="physiological", contraction="concentric", peak_angle_deg=-82.0,
        pause_s=0.2))
    ramp = df["acceleration_deg_s2"].to_numpy() != 0
    df = df.drop(columns=["acceleration_deg_s2"])
    res = correct_session(session_from_frame(df), truth, Uncertainty(noise_nm=0.8))
    c = res.columns
    y = df["reference_torque_nm"].to_numpy()
    inside = (c["torque_lo_nm"] <= y) & (y <= c["torque_hi_nm"])
    return inside, inside[ramp]


def test_apply_bounds_hold_the_truth_at_short_ramps():
    inside, at_ramps = [], []
    for k, (fs, tau) in enumerate([(1000, 0.01), (1000, 0.02), (1000, 0.03), (500, 0.015),
                                   (200, 0.03), (100, 0.02)]):
        i, r = _coverage(fs, tau, 60 + k)
        inside.append(i)
        at_ramps.append(r)
    inside, at_ramps = np.concatenate(inside), np.concatenate(at_ramps)
    assert 0.93 <= inside.mean() <= 0.97, inside.mean()
    assert at_ramps.mean() >= 0.9, at_ramps.mean()
