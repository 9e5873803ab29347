"""A joint centre that moves with the joint angle: an isocorrect plug-in effect.

Use it with ``--effect-file docs/examples/moving_centre.py`` on ``isocorrect
compare`` or ``isocorrect diagnose``, or in Python::

    from isocorrect import Model
    from isocorrect import load_effect_file
    (MovingCentre,) = load_effect_file("docs/examples/moving_centre.py")
    model = Model(["offset", MovingCentre], E=0.1, centre_slope_per_rad=0.05)

Physics
-------
The knee's instantaneous centre of rotation rolls and slides: the offset of
the joint centre from the ergometer axis is not constant but varies over the
range (docs/physics.md §3, last row). With the offset direction φ fixed and its size
varying linearly with the arm angle,

    E(α) = E + k·(α − α_mid)

the limb angle is β(α) = α + atan2(E(α) sin u, 1 − E(α) cos u), u = α − φ,
and the reading is C_m·V_m with V_m = dβ/dα of the moving centre, exactly:

    x = 1 − E(α) cos u,   y = E(α) sin u
    x' = −k cos u + E(α) sin u,   y' = k sin u + E(α) cos u
    V_m = 1 + (x y' − y x') / (x² + y²)

(with k = 0 this is the fixed-centre V = (1 − E cos u)/(1 − 2E cos u + E²)).
The model's offset already contributes V·C_m, so this effect adds the
difference to the reading:

    reading_term = C_m · (V_m − V)

It grows with the torque level, does not depend on direction or speed, and
its angle shape is not 1 + E cos(α − φ): that is how a diagnosis tells it
from the plain offset.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect import Context, Effect, Parameter
from isocorrect.units import DEG


def moving_centre_velocity_ratio(alpha_rad, E, slope_per_rad, mid_rad, phi_rad):
    """V_m = dβ/dα for E(α) = E + slope·(α − mid), exact (see the module docstring)."""
    a = np.asarray(alpha_rad, dtype=float)
    u = a - phi_rad
    e_a = E + slope_per_rad * (a - mid_rad)
    cu, su = np.cos(u), np.sin(u)
    x = 1.0 - e_a * cu
    y = e_a * su
    dx = -slope_per_rad * cu + e_a * su
    dy = slope_per_rad * su + e_a * cu
    return 1.0 + (x * dy - y * dx) / (x * x + y * y)


class MovingCentre(Effect):
    """Joint centre whose offset E varies linearly with the arm angle."""

    name = "moving_centre"
    summary = "joint centre that moves with angle: E(α) = E + k·(α − α_mid)"
    parameters = (
        Parameter("centre_slope_per_rad", "1/rad",
                  "change of the relative offset E per radian of arm angle",
                  default=0.0, plausible=(-0.15, 0.15), bounds=(-1.0, 1.0), initial=0.01),
        Parameter("centre_mid_deg", "deg", "arm angle at which E(α) equals E",
                  default=-45.0, plausible=(-math.inf, math.inf)),
    )
    #: Fitted by compare/diagnose (the mid angle only re-labels E, so it stays fixed).
    free_parameters = ("centre_slope_per_rad",)
    #: Its residual grows with the torque level, the same in both directions.
    signature = ("torque",)

    def reading_term(self, ctx: Context):
        cm = ctx.muscle_torque_nm
        p = ctx.params
        if cm is None or p["centre_slope_per_rad"] == 0.0:
            return 0.0
        g = ctx.geom
        vm = moving_centre_velocity_ratio(ctx.kin.alpha_rad, g.E, p["centre_slope_per_rad"],
                                          p["centre_mid_deg"] * DEG, g.phi_rad)
        return cm * (vm - g.V)
