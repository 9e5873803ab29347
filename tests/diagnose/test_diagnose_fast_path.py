"""diagnose's fast path (screened starts, one-step cross-validation of candidates it cannot
accept) reaches the conclusions of the careful path (every start on every sample, every
candidate refitted per fold): the same ranking, stopping reason and effects, and the same
values to the precision diagnose prints, on seeded simulated sessions (the screening's
thresholds lowered so that short runs are screened as a 20,000-sample run is)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_diagnose_stopping import _run as stopping_run

from isocorrect import Model
from isocorrect.diagnose.crossval import cross_validated_rms, linearised_cv_rms
from isocorrect.diagnose.compare import fit_run
from isocorrect.diagnose.diagnose import accepted, diagnose_run
from isocorrect.diagnose.weighing import weighing_scale
from isocorrect.fit import leastsq


def _run(model, seed, reps=10):
    return stopping_run(model, speeds_dps=[60, 180], torques_nm=[15, 45], reps=reps, seed=seed)


def _key(c):
    """The candidate and every start of its form that ended at its fit (merged forms: which
    of two equal fits is kept is a matter of the last digits)."""
    starts = sorted(tuple(sorted(f.items())) for f in [c.form, *c.merged_forms])
    return (c.label, tuple(starts))


def _close(a: float, b: float, se: float) -> bool:
    """Equal to 4 significant digits (what the ranking prints), or within 1 % of an SE."""
    return abs(a - b) <= max(5e-4 * abs(b), 0.01 * se if math.isfinite(se) else 0.0, 1e-12)


CASES = [
    (Model("offset+strap+friction", E=0.09, phi_deg=95, friction_coef=0.35,
           strap_k_n_per_m=700, strap_angle_deg=-90), 21),
    (Model("offset+gravity", E=0.07, phi_deg=105, limb_mass_kg=3.0,
           gravity_model="weigh", weigh_angle_deg=-30.0), 22),
]


@pytest.mark.slow
@pytest.mark.parametrize("truth,seed", CASES)
def test_fast_path_concludes_as_the_careful_path(truth, seed, monkeypatch):
    monkeypatch.setattr(leastsq, "SCREEN_MIN_SAMPLES", 2000)
    monkeypatch.setattr(leastsq, "SCREEN_SAMPLES", 1000)
    run = _run(truth, seed, reps=3)
    assert len(run) >= leastsq.SCREEN_MIN_SAMPLES  # the screened fits are what is checked
    fast = diagnose_run(run, Model("offset"))
    slow = diagnose_run(run, Model("offset"), thorough=True)
    assert fast.stop["reason"] == slow.stop["reason"]
    assert fast.explanation == slow.explanation
    assert [s.added for s in fast.steps] == [s.added for s in slow.steps]
    assert [_key(c) for c in fast.candidates] == [_key(c) for c in slow.candidates]
    for a, b in zip(fast.candidates, slow.candidates):
        if b.fit is None:
            assert a.fit is None
            continue
        assert abs(a.delta_bic - b.delta_bic) < 0.05, a.label  # printed to 0.1
        assert a.plausible == b.plausible and a.reaches_floor == b.reaches_floor
        for name, p in b.params.items():
            if not p["determined"] or not a.params[name]["determined"]:
                continue  # a parameter the run leaves free may sit anywhere on its line
            if b.merged_forms and name in b.form:
                continue  # two starts, one fit: the weighing angle may be either equivalent one
            assert _close(a.params[name]["value"], p["value"], p["stderr"]), (a.label, name)
        # the cross-validated error: refitted where it decides, one step elsewhere
        assert abs(a.cv_rms_nm - b.cv_rms_nm) <= 0.01 * b.cv_rms_nm, a.label
    for a, b in zip(fast.steps, slow.steps):
        pa, pb = a.row()["params"], b.row()["params"]
        assert pa.keys() == pb.keys()
        for name in pb:
            se = b.comparison.fit.stderr[name]
            if name == "weigh_angle_deg":  # either of the angles with the same weighing scale
                sa, sb = (weighing_scale(p[name], p["E"], p["phi_deg"],
                                         b.model.params["arm_length_m"])[0] for p in (pa, pb))
                assert abs(sa - sb) <= 1e-3 * abs(sb)
            elif math.isfinite(se):
                assert _close(pa[name], pb[name], se), name


def test_one_step_cross_validation_matches_the_refits():
    """Each fold's one Gauss–Newton step from the whole-run fit lands where the fold's own
    fit does, for a candidate far from its minimum's curvature changes (the strap alone
    against a friction run) and for one at its bound (inertia at zero)."""
    truth = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.4)
    run = _run(truth, 23, reps=4)
    folds = run.folds(5)
    for spec, free in (("offset+strap", ["E", "phi_deg", "strap_k_n_per_m",
                                          "strap_c_ns_per_m"]),
                       ("offset+inertia", ["E", "phi_deg", "limb_inertia_kgm2"]),
                       ("offset+friction", ["E", "phi_deg", "friction_coef"])):
        m = Model(spec, strap_angle_deg=-90) if "strap" in spec else Model(spec)
        fit = fit_run(run, m, free, n_eff=len(run))
        exact = cross_validated_rms(run, fit.model, free, dict(fit.values), folds)
        step = linearised_cv_rms(fit, folds)
        assert abs(step - exact) <= 2e-3 * exact, spec
        assert step >= fit.rms_nm * 0.999  # held out: never below the in-sample error


def test_the_cross_validation_that_decides_is_the_refit(monkeypatch):
    """A candidate that can be accepted (plausible, strong, not entangled) is cross-validated
    by refitting every fold, never by the one-step estimate."""
    import isocorrect.diagnose.diagnose as D

    calls = []
    real = D.linearised_cv_rms
    monkeypatch.setattr(D, "linearised_cv_rms",
                        lambda fit, folds: calls.append(fit.model.spec) or real(fit, folds))
    truth = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.4)
    d = diagnose_run(_run(truth, 24, reps=4), Model("offset"))
    assert d.explanation == ["friction"]
    for c in d.candidates:
        if accepted(c, d.base_cv_rms_nm) or (c.plausible and c.delta_bic < -10
                                             and c.entangled is None):
            assert c.model.spec not in calls
    assert calls  # the others were estimated in one step
    assert all(np.isfinite(c.cv_rms_nm) for c in d.candidates if c.fit is not None)
