"""Fits from several starts on a long run screen the starts on a thinned copy of the run: the
fit they return is the one every start fitted on every sample finds, including when a start
lies in the basin of a worse local minimum."""

import numpy as np
import pytest

from isocorrect import Kinematics, Model
from isocorrect.fit import leastsq


def _run(n=9000, seed=5):
    t = np.arange(n) / 100.0
    a = np.deg2rad(-45.0 + 45.0 * np.sin(1.1 * t))
    ad = np.deg2rad(45.0 * 1.1 * np.cos(1.1 * t))
    kin = Kinematics(a, ad, np.zeros(n), t)
    cm = 40.0 * np.sin(0.37 * t) + 5.0
    truth = Model("offset+friction", E=0.11, phi_deg=75, friction_coef=0.45)
    reading = truth.forward(kin, cm) + np.random.default_rng(seed).normal(0, 0.3, n)
    return kin, cm, reading


@pytest.mark.parametrize("seed", [5, 6])
def test_screened_multistart_finds_what_the_full_multistart_finds(seed, monkeypatch):
    kin, cm, reading = _run(seed=seed)
    assert len(kin) >= leastsq.SCREEN_MIN_SAMPLES
    start = Model("offset+friction")
    free = ["E", "phi_deg", "friction_coef"]
    # the quarter turns and the half turn: one start runs towards E = 0 on the wrong side
    starts = [{"E": 0.05, "phi_deg": p, "friction_coef": 0.3} for p in (75.0, 165.0, -15.0, 255.0)]
    screened = leastsq.fit_model(start, kin, cm, reading, free, starts=starts, n_eff=len(kin))
    monkeypatch.setattr(leastsq, "SCREEN_MIN_SAMPLES", 10 ** 9)
    full = leastsq.fit_model(start, kin, cm, reading, free, starts=starts, n_eff=len(kin))
    assert abs(screened.rms_nm - full.rms_nm) <= 1e-9 * full.rms_nm
    for name in free:
        v, w = screened.values[name], full.values[name]
        if name == "phi_deg":
            v, w = v % 360.0, w % 360.0
        assert abs(v - w) <= 1e-5 * max(abs(w), 1.0), name
    assert abs(screened.values["friction_coef"] - 0.45) < 0.02
    assert len(screened.all_costs) <= leastsq.SCREEN_KEEP


def test_one_start_or_a_short_run_is_not_screened(monkeypatch):
    calls = []
    monkeypatch.setattr(leastsq, "_thinned", lambda *a: calls.append(a) or None)
    kin, cm, reading = _run(n=2000)
    leastsq.fit_model(Model("offset"), kin, cm, reading, ["E", "phi_deg"],
                      starts=[{"E": 0.05, "phi_deg": 0.0}, {"E": 0.05, "phi_deg": 90.0}])
    kin, cm, reading = _run(n=9000)
    leastsq.fit_model(Model("offset"), kin, cm, reading, ["E", "phi_deg"],
                      starts=[{"E": 0.05, "phi_deg": 0.0}])
    assert calls == []
