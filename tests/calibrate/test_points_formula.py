"""The points closed form: recovers drawn geometries, exact Jacobian, honest 95 % bounds."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from isocorrect.calibrate import points as PT
from isocorrect.calibrate.schema import loads_calibration
from isocorrect.errors import ParameterError

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("make_photo_sample",
                                               ROOT / "tools" / "make_photo_sample.py")
MPS = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(MPS)


def make(E, phi, alpha, *, side="right", roll=0.0, arm_px=300.0, mode="alpha", noise=0.0,
         rng=None, precision=1.0, condition="effort", name="p", joint="knee"):
    """Points drawn by the sample tool's forward map (independent of the closed form)."""
    pts = MPS.image_points(E=E, phi_deg=phi, alpha_deg=alpha, arm_px=arm_px, side=side,
                           roll_deg=roll, joint=joint)
    if noise:
        pts = {k: tuple(np.asarray(v) + rng.normal(0, noise, 2)) for k, v in pts.items()}
    return PT.PhotoPoints(name=name, axis=pts["axis"], pad=pts["pad"], joint=pts["joint"],
                          precision=precision, side=side, condition=condition,
                          level=(pts["level1"], pts["level2"]) if mode == "level" else None,
                          alpha_deg=alpha if mode == "alpha" else None, joint_name=joint)


def wrap(x):
    return (x + 180) % 360 - 180


@settings(max_examples=150, deadline=None)
@given(E=st.floats(0.005, 0.3), phi=st.floats(-179, 179), alpha=st.floats(-120, 60),
       side=st.sampled_from(["right", "left"]), roll=st.floats(-15, 15),
       mode=st.sampled_from(["alpha", "level", "image"]))
def test_recovers_drawn_geometry(E, phi, alpha, side, roll, mode):
    if mode == "image":
        roll = 0.0  # the image's horizontal is the scene's only with a level camera
    res = PT.photo_offset(make(E, phi, alpha, side=side, roll=roll, mode=mode), 0.4)
    assert res.E == pytest.approx(E, rel=1e-9)
    assert wrap(res.phi_deg - phi) == pytest.approx(0, abs=1e-7)
    assert wrap(res.alpha_deg - alpha) == pytest.approx(0, abs=1e-7)
    assert res.d_cm == pytest.approx(100 * E * 0.4, rel=1e-9)


def test_y_down_and_mirror_by_hand():
    # axis at (100, 100); pad 200 px to the right (α = 0); joint 10 px straight up in the scene
    p = PT.PhotoPoints("h", axis=(100, 100), pad=(300, 100), joint=(100, 90), precision=1)
    r = PT.photo_offset(p, 0.4)
    assert r.E == pytest.approx(0.05) and r.phi_deg == pytest.approx(90)
    assert r.alpha_deg == pytest.approx(0)
    # joint 10 px to the image's right, left limb: the subject faces the image's left → posterior
    q = PT.PhotoPoints("h", axis=(100, 100), pad=(100, 300), joint=(110, 100), precision=1,
                       side="left")
    r = PT.photo_offset(q, 0.4)
    assert abs(r.phi_deg) == pytest.approx(180) and r.alpha_deg == pytest.approx(-90)


@pytest.mark.parametrize("mode", ["alpha", "level", "image"])
@pytest.mark.parametrize("scale", [None, 0.001 / 0.4])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_jacobian_matches_finite_differences(mode, scale, sign):
    rng = np.random.default_rng(7)
    for _ in range(20):
        z = rng.uniform(0, 800, 11)
        z[10] = rng.uniform(-3, 3)
        _, jac = PT.offset_vector(z, mode, sign, scale)
        num = np.zeros_like(jac)
        for k in range(11):
            h = 1e-6 * max(1.0, abs(z[k]))
            zp, zm = z.copy(), z.copy()
            zp[k] += h
            zm[k] -= h
            op, om = PT.offset_vector(zp, mode, sign, scale)[0], PT.offset_vector(zm, mode, sign,
                                                                                  scale)[0]
            d = op - om
            d[2] = wrap(np.degrees(d[2])) / 180 * math.pi
            num[:, k] = d / (2 * h)
        np.testing.assert_allclose(jac, num, rtol=1e-5, atol=1e-9)


@pytest.mark.parametrize("mode", ["alpha", "level", "image"])
def test_covariance_matches_monte_carlo(mode):
    rng = np.random.default_rng(3)
    sigma = 2.0
    base = make(0.1, 120.0, -40.0, mode=mode, roll=5.0 if mode != "image" else 0.0,
                precision=sigma)
    base.alpha_sd_deg = 1.0
    res = PT.photo_offset(base, 0.4)
    z0, var = base.vector(), base.variances()
    sign = 1.0
    draws = np.array([PT.offset_vector(z0 + rng.normal(0, 1, 11) * np.sqrt(var), base.mode,
                                       sign, None)[0][:2] for _ in range(6000)])
    mc = np.cov(draws.T)
    np.testing.assert_allclose(res.cov_v, mc, rtol=0.08, atol=0.03 * np.max(np.abs(mc)))
    E = np.hypot(draws[:, 0], draws[:, 1])
    phi = np.degrees(np.arctan2(draws[:, 1], draws[:, 0]))
    assert np.std(E) == pytest.approx(math.sqrt(res.cov[0, 0]), rel=0.06)
    assert np.std(phi) == pytest.approx(math.sqrt(res.cov[1, 1]), rel=0.06)


@pytest.mark.slow
def test_coverage_of_95_percent_bounds():
    """≥ 200 random set-ups per case; left and right, knee and ankle, 3 arm angles pooled."""
    rng = np.random.default_rng(2024)
    hits_E = hits_phi = n = 0
    per_case = {}
    for side in ("right", "left"):
        for joint in ("knee", "ankle"):
            cover = []
            for _ in range(300):
                E = rng.uniform(0.03, 0.15)
                phi = rng.uniform(-180, 180)
                sigma = rng.uniform(0.5, 2.0)
                arm_px = rng.uniform(250, 450)
                alphas = (rng.uniform(-100, -60), rng.uniform(-60, -20), rng.uniform(-20, 20)) \
                    if joint == "knee" else (rng.uniform(-30, -10), rng.uniform(-10, 10),
                                             rng.uniform(10, 30))
                photos = [make(E, phi, a, side=side, arm_px=arm_px, noise=sigma, rng=rng,
                               precision=sigma, name=f"a{k}", joint=joint,
                               mode=("alpha", "level", "alpha")[k],
                               roll=rng.uniform(-5, 5) if k == 1 else 0.0)
                          for k, a in enumerate(alphas)]
                res = PT.calibrate_points(photos, 0.4)
                iv = res.chosen.intervals()
                okE = iv["E"][0] <= E <= iv["E"][1]
                okP = abs(wrap(phi - res.chosen.phi_deg)) <= 0.5 * (iv["phi_deg"][1]
                                                                    - iv["phi_deg"][0])
                cover.append((okE, okP))
            c = np.array(cover)
            per_case[(side, joint)] = c.mean(axis=0)
            hits_E += c[:, 0].sum()
            hits_phi += c[:, 1].sum()
            n += len(c)
    assert 0.93 <= hits_E / n <= 0.97, (hits_E / n, per_case)
    assert 0.93 <= hits_phi / n <= 0.97, (hits_phi / n, per_case)
    for case, (ce, cp) in per_case.items():
        assert 0.90 <= ce <= 0.99 and 0.90 <= cp <= 0.99, (case, ce, cp)


def test_single_photo_coverage_left_right():
    rng = np.random.default_rng(11)
    ok = []
    for k in range(400):
        side = ("right", "left")[k % 2]
        E, phi, a = rng.uniform(0.04, 0.15), rng.uniform(-180, 180), rng.uniform(-100, 20)
        r = PT.calibrate_points([make(E, phi, a, side=side, noise=1.0, rng=rng)], 0.4).chosen
        iv = r.intervals()
        ok.append(iv["E"][0] <= E <= iv["E"][1])
    assert 0.92 <= np.mean(ok) <= 0.98


def test_joint_centre_on_the_axis_is_E_about_zero():
    rng = np.random.default_rng(5)
    for _ in range(50):
        p = make(0.0, 0.0, -45.0, noise=1.0, rng=rng, precision=1.0)
        p.joint = tuple(np.asarray(p.axis) + rng.normal(0, 0.5, 2))
        res = PT.calibrate_points([p], 0.4)
        o = res.chosen
        iv = o.intervals()
        if o.near_zero:
            assert iv["E"][0] == 0.0 and iv["phi_deg"] == [-180.0, 180.0]
            assert any("E ≈ 0" in w for w in res.warnings)
            assert res.identifiable  # aligned is the goal, not a failure
            assert iv["E"][1] >= o.E
    exact = PT.PhotoPoints("z", axis=(10, 10), pad=(310, 10), joint=(10, 10), precision=1)
    o = PT.calibrate_points([exact], 0.4).chosen
    assert o.near_zero and o.E == 0.0 and np.all(np.isfinite(o.cov))
    far = make(0.1, 30.0, -45.0, precision=1.0)
    assert not PT.calibrate_points([far], 0.4).chosen.near_zero


def test_coarse_clicks_are_a_problem():
    res = PT.calibrate_points([make(0.08, 100.0, -45.0, precision=6.0, arm_px=200)], 0.4)
    assert not res.identifiable
    assert any("only known" in p for p in res.problems)


def test_pooling_rest_effort_and_spread():
    rest = [make(0.03, 150.0, a, condition="rest", name=f"r{a}") for a in (-90, -45)]
    eff = [make(0.09, 110.0, a, condition="effort", name=f"e{a}") for a in (-90, -45, 0)]
    res = PT.calibrate_points(rest + eff, 0.4)
    assert res.chosen.condition == "effort" and len(res.chosen.photos) == 3
    assert res.chosen.E == pytest.approx(0.09)
    assert res.groups["rest"].E == pytest.approx(0.03)
    mv = res.movement_cm()
    truth = 40 * (0.09 * np.array([math.cos(math.radians(110)), math.sin(math.radians(110))])
                  - 0.03 * np.array([math.cos(math.radians(150)), math.sin(math.radians(150))]))
    np.testing.assert_allclose(mv, truth, atol=1e-9)
    assert PT.calibrate_points(rest + eff, 0.4, condition="rest").chosen.E == pytest.approx(0.03)
    only_rest = PT.calibrate_points(rest, 0.4)
    assert any("rest only" in w for w in only_rest.warnings)
    # a joint centre that moves with the angle: the photos disagree, the bounds widen
    moving = [make(0.05 + 0.02 * k, 110.0, -90 + 40 * k, name=f"m{k}") for k in range(3)]
    res = PT.calibrate_points(moving, 0.4)
    g = res.chosen
    assert g.widened and g.spread_cm == pytest.approx(40 * 0.04, rel=1e-6)
    assert any("disagree" in w for w in res.warnings)


def test_pooled_mean_is_inverse_covariance_weighted():
    a = make(0.08, 100.0, -45.0, precision=1.0, name="a")
    b = make(0.08, 100.0, -45.0, precision=3.0, name="b")
    b.joint = (b.joint[0] + 2.0, b.joint[1])
    ra, rb = PT.photo_offset(a, 0.4), PT.photo_offset(b, 0.4)
    pooled = PT.pool([ra, rb])
    wa, wb = np.linalg.inv(ra.cov_v), np.linalg.inv(rb.cov_v)
    np.testing.assert_allclose(pooled.v, np.linalg.solve(wa + wb, wa @ ra.v + wb @ rb.v))


@pytest.mark.parametrize("dof", [2, 4, 6, 10])
def test_chi2_closed_form(dof):
    for x in (0.1, 1.0, 5.0, 12.0):
        assert PT.chi2_sf_even(x, dof) == pytest.approx(chi2.sf(x, dof), rel=1e-12)


def test_mirrored_photo_and_export_side_are_checked():
    # a left limb's photo read as a right one: the arm points the mirrored way
    p = make(0.08, 100.0, -30.0, side="left")
    p.side = "right"
    res = PT.calibrate_points([p], 0.4)
    assert any("mirrored" in w for w in res.warnings)
    q = make(0.08, 100.0, -30.0, side="right")
    q.export_side = "left"
    res = PT.calibrate_points([q], 0.4)
    assert not res.identifiable and any("export states the left" in m for m in res.problems)
    # stated α off the level reference by 10°: a warning
    r = make(0.08, 100.0, -30.0, mode="level", roll=3.0)
    r.alpha_deg = -40.0
    res = PT.calibrate_points([r], 0.4)
    assert any("against the level" in w for w in res.warnings)


def test_length_unit_points():
    # motion capture in mm: d from the points themselves, E = d / l_e
    p = PT.PhotoPoints("mocap", axis=(0, 0), pad=(400, 0), joint=(-20, -30), precision=1.0,
                       unit="mm", alpha_deg=0.0)
    r = PT.photo_offset(p, 0.4)
    assert r.d_cm == pytest.approx(math.hypot(2.0, 3.0))
    assert r.phi_deg == pytest.approx(math.degrees(math.atan2(3, -2)))
    assert not r.warnings
    short = PT.PhotoPoints("mocap", axis=(0, 0), pad=(300, 0), joint=(-20, -30), precision=1.0,
                           unit="mm", alpha_deg=0.0)
    assert any("from the axis in the points" in w for w in PT.photo_offset(short, 0.4).warnings)


def test_calibration_file_round_trip():
    res = PT.calibrate_points([make(0.08, 100.0, -45.0, name="x")], 0.38)
    cal = res.to_calibration({"tool": "isocorrect"})
    back = loads_calibration(cal.dumps("toml"), "toml")
    assert back.E == pytest.approx(0.08) and back.phi_deg == pytest.approx(100.0)
    assert back.arm_length_m == 0.38 and back.method == PT.FILE_METHOD
    np.testing.assert_allclose(back.cov, res.chosen.cov)
    assert back.interval["E"][0] < 0.08 < back.interval["E"][1]


def test_bad_points_raise():
    with pytest.raises(ParameterError):
        PT.photo_offset(PT.PhotoPoints("b", axis=(1, 1), pad=(1, 1), joint=(2, 2),
                                       precision=1), 0.4)
    with pytest.raises(ParameterError):
        PT.PhotoPoints("b", axis=(1, 1), pad=(5, 1), joint=(2, 2), precision=0)
    with pytest.raises(ParameterError):
        PT.PhotoPoints("b", axis=(1, 1), pad=(5, 1), joint=(2, 2), precision=1, side="top")
    with pytest.raises(ParameterError):
        PT.calibrate_points([], 0.4)
    assert PT.default_precision_px(4000, 3000) == pytest.approx(8.0)
    assert PT.default_precision_px(100, 80) == 0.5
