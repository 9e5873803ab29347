"""The Savitzky–Golay derivative against independent derivations.

Polynomials up to the fit's degree are differentiated exactly (inside and at the ends,
any sampling rate and time origin); a sinusoid comes out in phase (zero lag) with the
attenuation of a least-squares polynomial fitted by numpy's own ``polyfit``; the noise
gain matches a Monte Carlo of white noise sample by sample; a ramp from rest has no
spike at its start; the noise SD of a velocity is recovered; the window follows the
sampling rate.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect.signal.derivative import (DERIVATIVE_ORDER, constant_stretches, derivative,
                                          derivative_noise_sd, derivative_weights,
                                          derivative_window, derivative_with_gain)


@settings(max_examples=40, deadline=None)
@given(coef=st.lists(st.floats(-5, 5), min_size=DERIVATIVE_ORDER + 1,
                     max_size=DERIVATIVE_ORDER + 1),
       fs=st.sampled_from([50.0, 100.0, 240.0, 1000.0]), t0=st.floats(-3, 3),
       n=st.integers(8, 300))
def test_polynomials_up_to_the_order_are_exact(coef, fs, t0, n):
    t = t0 + np.arange(n) / fs
    x = np.polynomial.polynomial.polyval(t - t0, coef)
    dx = np.polynomial.polynomial.polyval(t - t0, np.polynomial.polynomial.polyder(coef))
    scale = 1.0 + np.max(np.abs(dx))
    assert np.allclose(derivative(x, t), dx, atol=1e-6 * scale * fs)


@pytest.mark.parametrize("n, degree", [(2, 1), (3, 1), (4, 2), (5, 3), (6, 4)])
def test_short_segments_are_exact_to_the_degree_they_can_hold(n, degree):
    t = 0.01 * np.arange(n)
    coef = np.arange(1.0, degree + 2)
    x = np.polynomial.polynomial.polyval(t, coef)
    dx = np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(coef))
    assert np.allclose(derivative(x, t), dx, rtol=1e-6, atol=1e-6)


def test_one_sample_has_a_zero_derivative():
    d, g = derivative_with_gain([3.0], [0.0])
    assert d.tolist() == [0.0] and g.tolist() == [0.0]


@pytest.mark.parametrize("fs, f", [(100.0, 2.0), (100.0, 5.0), (100.0, 10.0), (1000.0, 5.0)])
def test_sinusoid_in_phase_with_the_polyfit_attenuation(fs, f):
    n = int(3 * fs)
    t = np.arange(n) / fs
    w = 2 * np.pi * f
    x = np.sin(w * t + 0.3)
    d = derivative(x, t)
    # independent: the slope at the centre of numpy's least-squares polynomial through one
    # window of sin and of cos gives the gain on each quadrature
    win = derivative_window(fs)
    k = (np.arange(win) - win // 2) / fs
    slope_sin = np.polyfit(k, np.sin(w * k), DERIVATIVE_ORDER)[-2]
    slope_cos = np.polyfit(k, np.cos(w * k), DERIVATIVE_ORDER)[-2]
    assert abs(slope_cos) < 1e-9 * w  # an even signal has no slope at the centre: no lag
    attenuation = slope_sin / w
    inner = slice(win, n - win)
    expected = attenuation * w * np.cos(w * t + 0.3)
    assert np.allclose(d[inner], expected[inner], atol=1e-8 * w)
    # zero lag: the least-squares phase of the output is the input's exactly
    c, s = np.cos(w * t[inner] + 0.3), np.sin(w * t[inner] + 0.3)
    a_c, a_s = np.linalg.lstsq(np.column_stack([c, s]), d[inner], rcond=None)[0]
    assert abs(np.arctan2(-a_s, a_c)) < 1e-9
    if f <= 5.0:
        assert attenuation == pytest.approx(1.0, abs=0.01)


def test_weights_are_antisymmetric():
    w = derivative_weights(derivative_window(100.0))
    assert np.allclose(w, -w[::-1])
    assert np.sum(w * (np.arange(w.size) - w.size // 2)) == pytest.approx(1.0)


def test_noise_gain_matches_a_monte_carlo_of_white_noise():
    rng = np.random.default_rng(11)
    fs, n, runs, sigma = 100.0, 40, 5000, 0.7
    t = np.arange(n) / fs
    ramp = 3.0 * t ** 2  # any smooth signal: only the noise matters
    noise = sigma * rng.standard_normal((runs, n))
    d = np.array([derivative(ramp + e, t) for e in noise])
    _, gain = derivative_with_gain(ramp, t)
    # the end samples (one-sided fits) have a larger gain than the centre
    assert gain[0] > 2 * gain[n // 2]
    var = d.var(axis=0)
    assert np.allclose(var, gain * sigma ** 2, rtol=0.12)  # 5 SE of a variance of 5000


def test_a_ramp_from_rest_has_no_spike_at_its_start():
    fs = 100.0
    t = np.arange(60) / fs
    t_start, jerk = 0.2, 400.0
    s = np.clip(t - t_start, 0.0, None)
    v = 0.5 * jerk * s ** 2  # at rest, then a constant jerk: α̈ = jerk·s
    d, gain = derivative_with_gain(v, t)
    assert np.allclose(d, jerk * s, atol=1e-8)
    assert np.all(gain[t < t_start - 1e-9] == 0)  # rest: exactly constant, no noise
    # np.gradient, for comparison, puts a spike of jerk·Δt/4 at the start
    assert np.max(np.abs(np.gradient(v, t) - jerk * s)) > 0.2 * jerk / fs


def test_still_samples_stop_the_window_whatever_the_noise():
    rng = np.random.default_rng(3)
    fs = 100.0
    t = np.arange(80) / fs
    s = np.clip(t - 0.3, 0.0, None)
    v = 0.5 * 500.0 * s ** 2
    still = t < 0.3 + 1e-9
    d = derivative(v + 1e-3 * rng.standard_normal(t.size), t, still=still)
    assert np.all(d[still & np.r_[still[1:], False]] == 0)  # all but the last still sample
    assert np.max(np.abs(d - 500.0 * s)[~still]) < 1.0


def test_constant_stretches_need_a_full_window():
    t = np.arange(30) / 100.0
    x = np.r_[np.zeros(10), np.arange(1, 6.0), np.full(4, 5.0), np.arange(6, 17.0)]
    flat = constant_stretches(x, t)
    assert flat[:10].all() and not flat[10:].any()


def test_noise_sd_of_a_velocity_is_recovered():
    rng = np.random.default_rng(5)
    fs = 100.0
    t = np.arange(3000) / fs
    v = 5.0 * np.sin(2 * np.pi * 0.7 * t)
    sd = derivative_noise_sd(v + 0.02 * rng.standard_normal(t.size), t)
    assert sd == pytest.approx(0.02, rel=0.06)
    assert derivative_noise_sd(np.zeros(t.size), t) == 0.0


def test_a_gap_in_time_cuts_the_signal():
    t = np.r_[np.arange(20), 100 + np.arange(20)] / 100.0
    x = np.where(t < 0.5, 2.0 * t, -3.0 * t)
    assert np.allclose(derivative(x, t), np.where(t < 0.5, 2.0, -3.0))


@pytest.mark.parametrize("fs, window", [(100.0, 7), (50.0, 7), (500.0, 15), (1000.0, 31),
                                        (2000.0, 61)])
def test_window_follows_the_sampling_rate(fs, window):
    assert derivative_window(fs) == window


def test_mismatched_lengths_are_refused():
    with pytest.raises(ValueError):
        derivative([1.0, 2.0], [0.0])


def test_long_windows_of_fast_sampling_are_exact_too():
    fs = 2000.0  # a 61-sample window over 4000 samples: the FFT path
    t = np.arange(4000) / fs
    x = 2.0 - t + 3.0 * t ** 2 - 0.5 * t ** 4
    assert np.allclose(derivative(x, t), -1.0 + 6.0 * t - 2.0 * t ** 3, atol=1e-6)
