"""Forms of one effect whose fits end at the same model (the one-angle gravity weighing
started either side of vertical) are listed once, the better kept, with the starts that
merged named; different fits, or different effects, are never merged. On a diagnosed run
every listed candidate is a distinct fit, and a parameter left undetermined has no
interval in the output."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from test_diagnose_stopping import _run as stopping_run

from isocorrect import Model
from isocorrect.diagnose.diagnose import (SAME_FIT, Candidate, diagnose_run, merge_same,
                                          merged_words)


def _cand(effect, variant, resid, dbic, form):
    fit = SimpleNamespace(residuals_nm=np.asarray(resid, float))
    return Candidate(effect=effect, model=Model("offset"), fit=fit, delta_bic=dbic,
                     cv_rms_nm=0.3, rms_nm=0.3, params={}, plausible=True,
                     reaches_floor=False, variant=variant, form=form)


def test_two_starts_at_the_same_fit_are_listed_once_with_both_starts():
    r = np.random.default_rng(0).normal(0, 0.3, 1000)
    a = _cand("gravity", "weigh", r, -95.0, {"weigh_angle_deg": -45.0})
    b = _cand("gravity", "weigh", r + 1e-6, -95.2, {"weigh_angle_deg": 45.0})
    other = _cand("strap", "", r, -95.1, {})
    out = merge_same([a, other, b], noise_sd_nm=0.2)
    assert [c.effect for c in out] == ["gravity", "strap"]
    kept = out[0]
    assert kept is b and kept.merged_forms == [{"weigh_angle_deg": -45.0}]
    words = merged_words(out)
    assert len(words) == 1
    assert "weigh_angle_deg = 45" in words[0] and "weigh_angle_deg = -45" in words[0]


def test_different_fits_and_different_effects_are_kept_apart():
    rng = np.random.default_rng(1)
    r = rng.normal(0, 0.3, 1000)
    apart = r + 2 * SAME_FIT * 0.2  # residuals apart by twice the threshold
    a = _cand("gravity", "weigh", r, -95.0, {"weigh_angle_deg": -45.0})
    b = _cand("gravity", "weigh", apart, -94.0, {"weigh_angle_deg": 45.0})
    c = _cand("gravity", "perfect", r, -95.0, {})
    d = _cand("torque_zero", "", r, -95.0, {})
    out = merge_same([a, b, c, d], noise_sd_nm=0.2)
    assert len(out) == 4 and not any(x.merged_forms for x in out)
    assert merged_words(out) == []


def test_a_diagnosis_lists_distinct_fits_and_no_zero_width_interval():
    truth = Model("offset+gravity", E=0.08, phi_deg=100, limb_mass_kg=2.5,
                  gravity_model="weigh", weigh_angle_deg=-60.0)
    run = stopping_run(truth, speeds_dps=[60, 180], torques_nm=[10, 40], reps=3, seed=31)
    d = diagnose_run(run, Model("offset"), steps=0)
    floor = d.noise_floor_nm
    fitted = [c for c in d.candidates if c.fit is not None]
    for i, x in enumerate(fitted):
        for y in fitted[i + 1:]:
            if (x.effect, x.variant) == (y.effect, y.variant):
                diff = x.fit.residuals_nm - y.fit.residuals_nm
                assert math.sqrt(float(np.mean(diff ** 2))) >= SAME_FIT * floor
    for c in fitted:
        for name, p in c.params.items():
            lo, hi = p["ci95"]
            if p["determined"]:
                assert hi > lo or p["stderr"] == 0.0 or lo == hi == 0.0, (c.label, name)
            else:
                assert math.isnan(lo) and math.isnan(hi) and math.isnan(p["stderr"])
    doc = d.to_dict()
    assert all("merged_forms" in c for c in doc["candidates"])
