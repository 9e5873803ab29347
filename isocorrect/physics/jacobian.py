"""The derivatives of a :class:`~isocorrect.physics.model.Model`'s reading with respect to its
parameters, by the chain rule through the forward map (docs/speed.md, "diagnose").

Each effect gives the derivative of its own hooks, the geometry its exact partials and the torque
channel its slope; :meth:`Model.jacobian <isocorrect.physics.model.Model.jacobian>` puts them together
with the functions here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from isocorrect.physics.effects.base import FD_STEP, Context, as_array
from isocorrect.errors import ParameterError
from isocorrect.physics.geometry import GEOMETRY_PARAMS
from isocorrect.physics.kinematics import Kinematics


def chain_state(model, ctx: Context) -> dict[str, Any]:
    """The forward map's intermediate values that the chain rule needs."""
    n = len(ctx.kin)
    g = ctx.geom
    r0 = model.reading_before_sensor(ctx)
    _, axial, gain, _ = model.sensor_parts(ctx)
    q = ctx.cache["q"]
    sensors = [e for e in model.effects if "sensor" in e.hooks]
    inputs, slopes, r = [], [], r0
    for e in sensors:
        inputs.append(r)
        slopes.append(as_array(e.sensor_slope(r, ctx), n))
        r = as_array(e.sensor(r, ctx), n)
    after = [np.prod(slopes[i + 1:], axis=0) if i + 1 < len(slopes) else None
             for i in range(len(slopes))]
    lever_ratio = g.ds_dalpha_m / g.s_m
    has = {h: any(h in e.hooks for e in model.effects) for h in ("axial_force", "friction_gain")}
    return {"q": q, "abs_q": np.abs(q), "lever_ratio": lever_ratio,
            "axial": axial if has["axial_force"] else None,
            "gain": gain if has["friction_gain"] else None,
            "gain_sign_lever": (gain * np.sign(q) * lever_ratio
                                if has["friction_gain"] else None),
            "sensors": sensors, "inputs": inputs, "after": after,
            "slope": np.prod(slopes, axis=0) if slopes else None}

def chain_column(model, ctx: Context, st: dict[str, Any], name: str) -> np.ndarray:
    """∂R/∂name by the chain rule (``name`` not a parameter of an angle-channel effect)."""
    n = len(ctx.kin)
    geometric = name in GEOMETRY_PARAMS
    d: dict[str, Any] = {}
    for e in model.effects:
        if geometric or any(p.name == name for p in e.parameters):
            for k, v in e.derivatives(ctx, name).items():
                d[k] = d[k] + v if k in d else v
    dr0 = chain_r0(ctx, st, d, name if geometric else None)
    col = dr0 if st["slope"] is None else st["slope"] * dr0
    for e, inp, after in zip(st["sensors"], st["inputs"], st["after"]):
        if geometric or any(p.name == name for p in e.parameters):
            ds = as_array(e.sensor_derivative(inp, ctx, name), n)
            col = col + (ds if after is None else after * ds)
    return as_array(col, n)

def chain_r0(ctx: Context, st: dict[str, Any], d: dict[str, Any], geometric: str | None):
    """∂R₀ from the hooks' derivatives ``d`` (and the geometry's, for a geometry name).

    ∂R₀ = V ∂Q − ∂F·ds/dα − (∂g·|Q| + g·sgn Q·∂Q)·(ds/dα)/s − ∂G_erg + ∂reading,
    ∂Q = −∂limb; plus ∂V·Q − F·∂(ds/dα) − g·|Q|·∂((ds/dα)/s) for E, φ, l_e.
    """
    g = ctx.geom
    dr0: Any = 0.0
    if "limb" in d:
        dq = -d["limb"]
        dr0 = g.V * dq
        if st["gain_sign_lever"] is not None:
            dr0 = dr0 - st["gain_sign_lever"] * dq
    if "axial" in d:
        dr0 = dr0 - d["axial"] * g.ds_dalpha_m
    if "gain" in d:
        dr0 = dr0 - d["gain"] * (st["abs_q"] * st["lever_ratio"])
    if "erg" in d:
        dr0 = dr0 - d["erg"]
    if "reading" in d:
        dr0 = dr0 + d["reading"]
    if geometric is not None:
        p = ctx.geometry_partial(geometric)
        dr0 = dr0 + p.V * st["q"]
        if st["axial"] is not None:
            dr0 = dr0 - st["axial"] * p.ds_dalpha_m
        if st["gain"] is not None:
            d_ratio = (p.ds_dalpha_m - st["lever_ratio"] * p.s_m) / g.s_m
            dr0 = dr0 - st["gain"] * st["abs_q"] * d_ratio
    return dr0

def numeric_column(model, kin: Kinematics, cm: np.ndarray, name: str) -> np.ndarray:
    """∂R/∂name by central differences of the whole model (one-sided at a bound)."""
    v = float(model.params[name])
    h = FD_STEP * max(abs(v), 1.0)
    ends = []
    for x in (v + h, v - h):
        try:
            ends.append((x, model.with_params(**{name: x}).forward(kin, cm)))
        except ParameterError:
            ends.append((v, model.forward(kin, cm)))
    (x1, f1), (x0, f0) = ends
    return (f1 - f0) / (x1 - x0) if x1 != x0 else np.zeros(len(kin))
