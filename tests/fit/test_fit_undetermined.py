"""A parameter the data do not determine to first order is reported as undetermined (NaN
standard error), never as exact: a zero Jacobian column, one that is a combination of the
others (and the others it trades with), and one so small against the others that the
pseudo-inverse drops it (which used to give a zero-width interval). Independent parameters
whose scales differ within double precision's reach are not flagged."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from isocorrect import Kinematics, Model
from isocorrect.fit.leastsq import _covariance, fit_model, undetermined_columns


def _J(seed, n=500, k=3):
    return np.random.default_rng(seed).normal(size=(n, k))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), scales=st.lists(st.floats(1e-3, 1e3), min_size=3,
                                                   max_size=3))
def test_independent_columns_of_any_scale_are_determined(seed, scales):
    """Up to a ratio of 1e6 between column norms (1e12 in JᵀJ, inside its precision)."""
    J = _J(seed) * np.array(scales)
    assert not undetermined_columns(J).any()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), a=st.floats(-3, 3).filter(lambda v: abs(v) > 0.1),
       b=st.floats(-3, 3).filter(lambda v: abs(v) > 0.1))
def test_a_column_in_the_span_of_the_others_is_undetermined(seed, a, b):
    J = _J(seed)
    J = np.column_stack([J, a * J[:, 0] + b * J[:, 1]])
    flags = undetermined_columns(J)
    assert flags[3] and flags[0] and flags[1] and not flags[2]


def test_a_zero_column_is_undetermined():
    J = _J(1)
    J[:, 1] = 0.0
    assert undetermined_columns(J).tolist() == [False, True, False]


def test_a_column_the_pseudo_inverse_drops_is_undetermined_not_exact():
    J = _J(2)
    J[:, 0] *= 1e4
    J[:, 2] *= 1e-5  # (1e-5)² / (1e4)² = 1e-18 of the largest eigenvalue: below the cutoff
    cov, _ = _covariance(J, rss=500.0, n=500, neff=500.0)
    assert cov[2, 2] < 1e-6  # what a pseudo-inverse gives: "exact"
    # the truth: an independent column of norm ~ 1e-5 · √500 has variance ~ 1 / (500 · 1e-10)
    assert undetermined_columns(J).tolist() == [False, False, True]


def test_fit_reports_an_exactly_traded_parameter_as_undetermined():
    """An angle-encoder zero and φ: the offset's geometry depends only on α − φ, so in a
    model without gravity the two trade exactly and neither has an interval."""
    n = 2000
    t = np.arange(n) / 100.0
    a = np.deg2rad(-45.0 + 45.0 * np.sin(1.1 * t))
    kin = Kinematics(a, np.deg2rad(49.5 * np.cos(1.1 * t)), np.zeros(n), t)
    cm = 30.0 * np.sin(0.37 * t) + 10.0
    truth = Model("offset", E=0.1, phi_deg=80)
    reading = truth.forward(kin, cm) + np.random.default_rng(3).normal(0, 0.2, n)
    fit = fit_model(Model("offset+angle_zero", E=0.05, phi_deg=60), kin, cm, reading,
                    ["E", "phi_deg", "angle_zero_deg"], n_eff=n)
    assert set(fit.undetermined) == {"phi_deg", "angle_zero_deg"}
    assert np.isnan(fit.stderr["angle_zero_deg"]) and np.isfinite(fit.stderr["E"])
    assert "undetermined" in fit.report()
    assert fit.to_dict()["undetermined"] == fit.undetermined
