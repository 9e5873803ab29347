"""The generic fit recovers known parameters, including unbounded ones."""

import numpy as np
import pytest

import isocorrect as ic
from isocorrect import Kinematics, Model
from isocorrect.fit.leastsq import effective_sample_size, fit_model


def test_fit_recovers_offset_and_unbounded_phi():
    df = ic.simulate("offset", params={"E": 0.08, "phi_deg": 110}, protocol="isometric",
                     n_angles=9, range_deg=(-100, 20), torques_nm=[30, 90], reps=1,
                     noise_nm=0.2, seed=4, hold_s=0.5)
    kin = Kinematics.static(np.deg2rad(df.angle_deg.to_numpy()))
    res = fit_model(Model("offset", E=0.02, phi_deg=60), kin, df.reference_torque_nm,
                    df.torque_nm, ["E", "phi_deg"])
    assert np.all(np.isfinite(list(res.values.values())))
    lo, hi = res.interval("E")
    assert lo < 0.08 < hi and hi - lo < 0.01
    lo, hi = res.interval("phi_deg")
    assert lo < 110 < hi
    assert "phi_deg" in res.report() and "C(E, phi_deg)" in res.report()


def test_effective_sample_size_of_white_and_correlated_series():
    rng = np.random.default_rng(0)
    white = rng.standard_normal(20000)
    assert effective_sample_size(white) == pytest.approx(20000, rel=0.1)
    # AR(1) with rho = 0.9: n_eff = n (1 - rho) / (1 + rho)
    ar = np.empty(20000)
    ar[0] = 0
    for i in range(1, ar.size):
        ar[i] = 0.9 * ar[i - 1] + white[i]
    assert effective_sample_size(ar) == pytest.approx(20000 * 0.1 / 1.9, rel=0.25)
