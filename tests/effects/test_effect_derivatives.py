"""The exact derivatives fits use: every effect's hook derivatives, the geometry's partials in
E, φ and the arm length, the torque channel's slopes and the model's whole Jacobian, each checked
against central finite differences computed here (property-based over parameter values), and a
plug-in without derivatives of its own getting a correct Jacobian from the default."""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from isocorrect import Kinematics, Model
from isocorrect.physics.effects.base import Effect, Parameter
from isocorrect.fit.leastsq import fit_model
from isocorrect.physics.geometry import Geometry, geometry_partials

N = 300
HOOKS = {"limb": "limb_torque", "axial": "axial_force", "gain": "friction_gain",
         "erg": "ergometer_torque", "reading": "reading_term"}


def _kinematics(speed_dps=90.0):
    t = np.arange(N) / 100.0
    a = np.deg2rad(-40.0 + 50.0 * np.sin(speed_dps / 50.0 * t))
    ad = np.deg2rad(50.0 * speed_dps / 50.0 * np.cos(speed_dps / 50.0 * t))
    add = np.deg2rad(-50.0 * (speed_dps / 50.0) ** 2 * np.sin(speed_dps / 50.0 * t))
    return Kinematics(a, ad, add, t)


KIN = _kinematics()
CM = 25.0 * np.sin(np.arange(N) / 17.0) + 8.0


def _central(f, x, rel=1e-6, bounds=(-math.inf, math.inf), rounding=False):
    """Central difference, one-sided where a step would leave ``bounds``; with ``rounding``
    also the error the rounding of ``f``'s values alone puts into it (16 ulp of the largest
    value over the step): a derivative far smaller than the function it comes from is only
    known to that."""
    h = rel * max(abs(x), 1.0)
    lo, hi = max(x - h, bounds[0]), min(x + h, bounds[1])
    f_hi, f_lo = f(hi), f(lo)
    fd = (f_hi - f_lo) / (hi - lo)
    if not rounding:
        return fd
    big = max(float(np.max(np.abs(f_hi))), float(np.max(np.abs(f_lo))))
    return fd, 16 * np.finfo(float).eps * big / (hi - lo)


def _close(a, b, tol=1e-5, floor=0.0):
    """Within ``tol`` of the larger of |b| and 1e-3, plus ``floor`` (the difference's
    rounding error)."""
    a, b = np.broadcast_to(a, (N,)), np.broadcast_to(b, (N,))
    scale = max(float(np.max(np.abs(b))), 1e-3)
    return float(np.max(np.abs(a - b))) <= tol * scale + floor


offsets = st.tuples(st.floats(0.01, 0.4), st.floats(-180.0, 180.0), st.floats(0.2, 0.7))


@settings(max_examples=40, deadline=None)
@given(offsets)
def test_geometry_partials_match_central_differences(offset):
    E, phi_deg, le = offset
    phi = math.radians(phi_deg)
    a = KIN.alpha_rad
    exact = geometry_partials(a, E, phi, le)
    moves = {"E": lambda x: Geometry.at(a, x, phi, le),
             "phi_rad": lambda x: Geometry.at(a, E, x, le),
             "arm_length_m": lambda x: Geometry.at(a, E, phi, x)}
    base = {"E": E, "phi_rad": phi, "arm_length_m": le}
    for name, at in moves.items():
        for field in ("beta_rad", "V", "dV_dalpha", "s_m", "ds_dalpha_m"):
            fd = _central(lambda x: getattr(at(x), field), base[name])
            assert _close(getattr(exact[name], field), fd), (name, field)


def test_cos_and_sin_of_beta_without_beta_match_numpy():
    g = Geometry.at(KIN.alpha_rad, 0.2, math.radians(70), 0.4, trig=KIN.trig)
    assert np.allclose(g.cos_beta, np.cos(g.beta_rad), atol=1e-13)
    assert np.allclose(g.sin_beta, np.sin(g.beta_rad), atol=1e-13)
    plain = Geometry.at(KIN.alpha_rad, 0.2, math.radians(70), 0.4)
    assert np.allclose(plain.V, g.V, rtol=1e-13) and np.allclose(plain.beta_rad, g.beta_rad)


def _models():
    """Each built-in effect in each of its forms, with the offset, as (spec, params)."""
    return st.one_of(
        st.builds(lambda f: ("offset+friction", {"friction_coef": f}), st.floats(-0.5, 1.2)),
        st.builds(lambda k, c, a0: ("offset+strap", {"strap_k_n_per_m": k, "strap_c_ns_per_m": c,
                                                     "strap_angle_deg": a0}),
                  st.floats(0.0, 3000.0), st.floats(0.0, 300.0), st.floats(-90.0, 30.0)),
        st.builds(lambda i: ("offset+inertia", {"limb_inertia_kgm2": i}), st.floats(0.0, 1.0)),
        st.builds(lambda m, gm, w: ("offset+gravity", {"limb_mass_kg": m, "gravity_model": gm,
                                                       "weigh_angle_deg": w}),
                  st.floats(0.5, 10.0), st.sampled_from(["none", "perfect", "weigh"]),
                  st.floats(-70.0, 70.0)),
        st.builds(lambda e, b: ("offset+torque_gain+torque_zero",
                                {"torque_gain_error": e, "torque_zero_nm": b}),
                  st.floats(-0.1, 0.1), st.floats(-3.0, 3.0)),
        st.builds(lambda d, lag, m: ("offset+gravity+angle_zero+channel_lag",
                                     {"angle_zero_deg": d, "channel_lag_s": lag,
                                      "limb_mass_kg": m, "gravity_model": "weigh",
                                      "weigh_angle_deg": 20.0}),
                  st.floats(-5.0, 5.0), st.floats(-0.03, 0.03), st.floats(0.5, 8.0)),
    )


@settings(max_examples=60, deadline=None)
@given(offsets, _models())
@example((0.25, 0.0, 0.5), ("offset+strap", {"strap_k_n_per_m": 513.0, "strap_c_ns_per_m": 0.0,
                                              "strap_angle_deg": 0.03125}))
def test_each_effects_hook_derivatives_match_central_differences(offset, spec_params):
    spec, params = spec_params
    E, phi_deg, le = offset
    m = Model(spec, E=E, phi_deg=phi_deg, arm_length_m=le, **params)
    ctx = m.context(KIN, CM)
    for e in m.effects:
        used = [k for k, h in HOOKS.items() if h in e.hooks]
        for name in (*[p.name for p in e.parameters], "E", "phi_deg", "arm_length_m"):
            exact = e.derivatives(ctx, name)
            for key in used:
                hook = getattr(e, HOOKS[key])
                fd, rounding = _central(lambda x: np.broadcast_to(
                    hook(ctx.with_param(name, x)), (N,)).astype(float), float(ctx.params[name]),
                    rounding=True)
                assert _close(exact.get(key, 0.0), fd, floor=rounding), (e.name, name, key)


@settings(max_examples=60, deadline=None)
@given(offsets, _models())
def test_model_jacobian_matches_central_differences_of_forward(offset, spec_params):
    spec, params = spec_params
    E, phi_deg, le = offset
    m = Model(spec, E=E, phi_deg=phi_deg, arm_length_m=le, **params)
    specs = m.parameter_specs()
    names = list(specs)
    J = m.jacobian(KIN, CM, names)
    assert J.shape == (N, len(names))
    for j, name in enumerate(names):
        fd = _central(lambda x: m.with_params(**{name: x}).forward(KIN, CM), float(m.params[name]),
                      bounds=specs[name].bounds)
        assert _close(J[:, j], fd, tol=1e-4), name


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.2, 0.2), st.floats(-5.0, 5.0))
def test_sensor_slopes_and_derivatives_match_central_differences(eps, b):
    m = Model("offset+torque_gain+torque_zero", E=0.1, torque_gain_error=eps, torque_zero_nm=b)
    ctx = m.context(KIN, CM)
    r0 = CM * 1.1
    for e in m.effects:
        if "sensor" not in e.hooks:
            continue
        slope = np.broadcast_to(e.sensor_slope(r0, ctx), (N,))
        assert _close(slope, Effect.sensor_slope(e, r0, ctx))
        own = e.parameters[0].name
        fd, rounding = _central(lambda x: np.broadcast_to(e.sensor(r0, ctx.with_param(own, x)),
                                                          (N,)), float(ctx.params[own]),
                                rounding=True)
        assert _close(e.sensor_derivative(r0, ctx, own), fd, floor=rounding)


class Sag(Effect):
    """A plug-in with a reading term and a sensor of its own, and no derivatives."""

    name = "sag"
    parameters = (Parameter("sag_nm_per_rad", "N·m/rad", "a reading term ∝ sin β", 0.0,
                            (-10.0, 10.0)),
                  Parameter("sag_gain", "1", "a squashing torque channel", 0.0, (-0.1, 0.1)))

    def reading_term(self, ctx):
        return ctx.params["sag_nm_per_rad"] * np.sin(ctx.geom.beta_rad) * (1 + 0.01 * ctx.muscle_torque_nm)

    def sensor(self, reading_nm, ctx):
        return reading_nm + ctx.params["sag_gain"] * np.tanh(reading_nm / 30.0) * 30.0

    def sensor_inverse(self, recorded_nm, ctx):  # pragma: no cover - not used here
        raise NotImplementedError


def test_a_plugin_without_derivatives_gets_a_correct_jacobian_by_default():
    m = Model(["offset", "friction", "torque_gain", Sag], E=0.12, phi_deg=60, friction_coef=0.3,
              torque_gain_error=0.02, sag_nm_per_rad=2.0, sag_gain=0.05)
    names = ["E", "phi_deg", "friction_coef", "torque_gain_error", "sag_nm_per_rad", "sag_gain"]
    J = m.jacobian(KIN, CM, names)
    for j, name in enumerate(names):
        fd = _central(lambda x: m.with_params(**{name: x}).forward(KIN, CM), float(m.params[name]))
        assert _close(J[:, j], fd, tol=1e-4), name


def test_fit_with_the_exact_jacobian_recovers_the_truth():
    truth = Model("offset+strap+friction", E=0.09, phi_deg=100, strap_k_n_per_m=900,
                  strap_c_ns_per_m=40, friction_coef=0.35, strap_angle_deg=-40)
    rng = np.random.default_rng(3)
    kin = _kinematics(120.0)
    reading = truth.forward(kin, CM) + rng.normal(0, 0.05, N)
    start = truth.with_params(E=0.05, phi_deg=80, strap_k_n_per_m=300, strap_c_ns_per_m=10,
                              friction_coef=0.1)
    free = ["E", "phi_deg", "strap_k_n_per_m", "strap_c_ns_per_m", "friction_coef"]
    fit = fit_model(start, kin, CM, reading, free, n_eff=N)
    assert fit.success
    for name, want, tol in (("E", 0.09, 0.005), ("phi_deg", 100, 2.0),
                            ("strap_k_n_per_m", 900, 60), ("friction_coef", 0.35, 0.03)):
        assert abs(fit.values[name] - want) < tol, (name, fit.values[name])
    # the covariance comes from the exact Jacobian at the solution
    J = fit.model.jacobian(kin, CM, free)
    assert np.allclose(fit.covariance, np.linalg.pinv(J.T @ J) * fit.rms_nm ** 2 * N / (N - 5),
                       rtol=1e-3)


def test_unknown_parameter_is_refused():
    with pytest.raises(Exception, match="unknown parameter"):
        Model("offset").jacobian(KIN, CM, ["strap_k_n_per_m"])
