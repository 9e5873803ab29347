"""Coulomb friction between the limb and the pad (limb resting, not strapped).

Formula
-------
The pad presses on the limb with F_n = −Q / s; as the limb slides along the
pad at ṡ = (ds/dα) α̇ friction acts along the limb with F_t = f |F_n| sgn(ṡ),
so (docs/physics.md §2)::

    M = Q · (V − f · sgn(Q α̇) · |ds/dα| / s)

Multiplicative and direction-dependent: it lowers the reading in concentric
work (sgn(Q α̇) > 0) and raises it in eccentric work. Near ṡ = 0 the sign is
regularised as tanh(ṡ / v_s) (stick below the stick speed v_s), so the model
stays smooth for fitting and isometric holds see no friction.

Parameters
----------
friction_coef : Coulomb coefficient f, dimensionless (plausible 0–1.5;
tissue on pad about 0.3–0.7).
friction_stick_m_s : stick speed v_s of the regularisation, m/s (default 1 mm/s).
"""

from __future__ import annotations

import numpy as np

from isocorrect.physics.effects.base import GEOMETRY_NAMES, Context, Effect, Parameter


class Friction(Effect):
    name = "friction"
    summary = "Coulomb friction f·|F_n| of the limb sliding on the pad (∝ torque, by direction)"
    parameters = (
        Parameter("friction_coef", "1", "Coulomb friction coefficient limb/pad",
                  default=0.0, plausible=(0.0, 1.5), bounds=(-5.0, 5.0), initial=0.3),
        Parameter("friction_stick_m_s", "m/s", "sliding speed below which the limb sticks",
                  default=1e-3, plausible=(1e-6, 0.05), bounds=(1e-9, 1.0)),
    )

    free_parameters = ("friction_coef",)  # the stick speed only regularises the sign
    signature = ("torque_dir",)
    identified_by = "concentric and eccentric work at the same torque level"
    inverse_gain_varies = True  # ∂C/∂R = 1/(V − f·sgn·|ds/dα|/s)

    def friction_gain(self, ctx: Context):
        p = ctx.params
        f = p["friction_coef"]
        if f == 0.0:
            return 0.0
        return f * _tanh(ctx.s_dot_m_s / p["friction_stick_m_s"])

    def derivatives(self, ctx: Context, name: str):
        """Exact: ∂g/∂f = tanh x, ∂g/∂v_s = −f sech²x · x / v_s, ∂g/∂θ = f sech²x · ∂ṡ/∂θ / v_s
        (x = ṡ / v_s, θ a geometry parameter)."""
        p = ctx.params
        f, vs = p["friction_coef"], p["friction_stick_m_s"]
        x = ctx.s_dot_m_s / vs
        th = _tanh(x)
        if name == "friction_coef":
            return {"gain": th}
        sech2 = 1.0 - th * th
        if name == "friction_stick_m_s":
            return {"gain": -f * sech2 * x / vs}
        if name in GEOMETRY_NAMES:
            ds = ctx.geometry_partial(name).ds_dalpha_m
            return {"gain": f * sech2 * ds * ctx.kin.alpha_dot_rad_s / vs}
        return {}


#: Beyond this |x|, tanh x is ±1 to double precision.
_TANH_SATURATED = 20.0


def _tanh(x: np.ndarray) -> np.ndarray:
    """tanh x, evaluated only where it is not ±1 to double precision (most sliding samples)."""
    x = np.asarray(x, dtype=float)
    out = np.sign(x)
    near = np.abs(x) < _TANH_SATURATED
    out[near] = np.tanh(x[near])
    return out
