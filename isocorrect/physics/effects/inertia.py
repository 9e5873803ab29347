"""Limb inertia about the joint centre.

Formula
-------
The limb turns at β̇ = V α̇, so it accelerates even at constant arm speed::

    β̈ = (dV/dα) α̇² + V α̈,    limb torque = I_m β̈

dV/dα ≈ −E sin(α − φ): in the isokinetic phase the term is ∝ E α̇² (0.006 N·m
at 30 °/s, 0.6 N·m at 300 °/s for I_m = 0.2 kg·m², E = 10 %; paper Eq. 12);
in the acceleration ramps V α̈ dominates.

Parameters
----------
limb_inertia_kgm2 : moment of inertia of the limb about the joint centre,
kg·m² (plausible 0.02–1.5; a shank and foot is about 0.2–0.4).
"""

from __future__ import annotations

from isocorrect.physics.effects.base import GEOMETRY_NAMES, Context, Effect, Parameter


class Inertia(Effect):
    name = "inertia"
    summary = "limb inertia I_m·β̈ (∝ α̇² at constant speed, large in ramps)"
    parameters = (
        Parameter("limb_inertia_kgm2", "kg·m²", "limb moment of inertia about the joint centre",
                  default=0.0, plausible=(0.02, 1.5), bounds=(0.0, 50.0), initial=0.2),
    )

    signature = ("speed2", "accel")
    identified_by = "sets at two or more speeds, with acceleration ramps"
    needs_acceleration = True

    def limb_torque(self, ctx: Context):
        inertia = ctx.params["limb_inertia_kgm2"]
        if inertia == 0.0:
            return 0.0
        return inertia * ctx.beta_ddot_rad_s2

    def derivatives(self, ctx: Context, name: str):
        """Exact: ∂/∂I = β̈; ∂/∂θ = I (∂(dV/dα) α̇² + ∂V α̈) for a geometry parameter θ."""
        if name == "limb_inertia_kgm2":
            return {"limb": ctx.beta_ddot_rad_s2}
        if name in GEOMETRY_NAMES:
            p = ctx.geometry_partial(name)
            k = ctx.kin
            return {"limb": ctx.params["limb_inertia_kgm2"]
                    * (p.dV_dalpha * k.alpha_dot_rad_s ** 2 + p.V * k.alpha_ddot_rad_s2)}
        return {}
