"""Strap stiffness and damping along the limb.

Formula
-------
The strap holds the limb at the pad; as the lever s changes the soft tissue
under it stretches. A spring k and a damper c act along the limb::

    F_t = k (s − s0) + c ṡ,    s0 = s(α0),   ṡ = (ds/dα) α̇
    M   = V Q − F_t · ds/dα

(exact form of the paper's Eqs. 24–27; its C_s + C_v). The term is additive and
does not scale with the torque level: at C_m = 5 N·m it raises T_max well above
the offset-only value; at 25 N·m it has nearly gone.

Parameters
----------
strap_k_n_per_m : stiffness, N/m (plausible 0–5000; paper 500 and 1000).
strap_c_ns_per_m : damping, N·s/m (plausible 0–500; paper c = k/10).
strap_angle_deg : arm angle α0 at which the strap was fastened (s = s0), deg.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.physics.effects.base import GEOMETRY_NAMES, Context, Effect, Parameter
from isocorrect.physics.geometry import Geometry, lever
from isocorrect.physics.kinematics import Kinematics
from isocorrect.units import DEG


class Strap(Effect):
    name = "strap"
    summary = "strap stiffness k(s − s0) and damping c·ṡ along the limb (additive)"
    parameters = (
        Parameter("strap_k_n_per_m", "N/m", "stiffness of strap and soft tissue along the limb",
                  default=0.0, plausible=(0.0, 5000.0), bounds=(-1e6, 1e6), initial=300.0),
        Parameter("strap_c_ns_per_m", "N·s/m", "damping of strap and soft tissue along the limb",
                  default=0.0, plausible=(0.0, 500.0), bounds=(-1e5, 1e5), initial=30.0),
        Parameter("strap_angle_deg", "deg", "arm angle at which the strap was fastened",
                  default=-45.0, plausible=(-math.inf, math.inf)),
    )

    free_parameters = ("strap_k_n_per_m", "strap_c_ns_per_m")
    signature = ("constant", "speed")
    identified_by = "sets at two or more torque levels (a strap adds the same torque at each)"

    def fixed_guesses(self, params, run):
        """The fastening angle, when unknown: the run's first angle (a guess)."""
        a0 = float(run.kin.alpha_rad[0] / DEG)
        return ({"strap_angle_deg": a0},
                f"strap fastened at the run's first angle, {a0:.1f}° (a guess: "
                "strap_angle_deg fixed; set the real angle with `strap_angle_deg`=…)")

    def axial_force(self, ctx: Context):
        p = ctx.params
        k, c = p["strap_k_n_per_m"], p["strap_c_ns_per_m"]
        if k == 0.0 and c == 0.0:
            return 0.0
        g = ctx.geom
        s0 = float(lever(np.array([p["strap_angle_deg"] * DEG]), g.E, g.phi_rad,
                         g.arm_length_m)[0])
        return k * (g.s_m - s0) + c * ctx.s_dot_m_s

    def derivatives(self, ctx: Context, name: str):
        """Exact: ∂F/∂k = s − s0, ∂F/∂c = ṡ, ∂F/∂α0 = −k ds/dα(α0),
        ∂F/∂θ = k (∂s − ∂s0) + c ∂(ds/dα) α̇ for a geometry parameter θ."""
        p = ctx.params
        k, c = p["strap_k_n_per_m"], p["strap_c_ns_per_m"]
        g = ctx.geom
        a0 = np.array([p["strap_angle_deg"] * DEG])
        at0 = Geometry.at(a0, g.E, g.phi_rad, g.arm_length_m)
        if name == "strap_k_n_per_m":
            return {"axial": g.s_m - at0.s_m[0]}
        if name == "strap_c_ns_per_m":
            return {"axial": ctx.s_dot_m_s}
        if name == "strap_angle_deg":
            return {"axial": np.full(len(ctx.kin), -k * at0.ds_dalpha_m[0] * DEG)}
        if name in GEOMETRY_NAMES:
            pt = ctx.geometry_partial(name)
            p0 = Context(kin=Kinematics.static(a0), geom=at0, params=p).geometry_partial(name)
            return {"axial": k * (pt.s_m - p0.s_m[0])
                    + c * pt.ds_dalpha_m * ctx.kin.alpha_dot_rad_s}
        return {}
