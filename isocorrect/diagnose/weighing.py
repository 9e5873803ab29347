"""Which weighing angles a one-angle gravity weighing could have had.

A one-angle weighing at α_w scales the limb's weight by
s(α_w) = V(α_w) cos β(α_w) / cos α_w (:func:`isocorrect.physics.effects.gravity.weighing_torque`):
the readings depend on α_w only through s, so every angle with the same scale fits a run
equally well, and no run of the limb can tell them apart; only the ergometer's record of
where it weighed can (docs/tutorial.md).
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.physics.geometry import Geometry
from isocorrect.units import DEG

#: Angles nearer vertical than this (|cos α_w| below it) are not weighing angles.
MIN_COS = 0.05


def weighing_scale(alpha_deg, E: float, phi_deg: float, arm_length_m: float) -> np.ndarray:
    """s(α_w) = V cos β / cos α_w at each angle (deg), the offset's geometry given."""
    a = np.atleast_1d(np.asarray(alpha_deg, float)) * DEG
    g = Geometry.at(a, E, phi_deg * DEG, arm_length_m)
    return g.V * np.cos(g.beta_rad) / np.cos(a)


def equivalent_weigh_angles(params: dict, lo_deg: float, hi_deg: float,
                            step_deg: float = 0.05) -> list[float]:
    """Every weighing angle in [lo_deg, hi_deg] with the same scale as the fitted one.

    Parameters
    ----------
    params : dict
        A fitted model's parameters: ``E``, ``phi_deg``, ``arm_length_m``,
        ``weigh_angle_deg``.
    lo_deg, hi_deg : float
        The angle range searched (the run's), deg.
    step_deg : float
        Search grid, deg.

    Returns
    -------
    list of float
        The angles, deg, ascending (empty when none lies in the range).
    """
    E, phi, arm = float(params["E"]), float(params["phi_deg"]), float(params["arm_length_m"])
    target = float(weighing_scale(float(params["weigh_angle_deg"]), E, phi, arm)[0])
    grid = np.arange(lo_deg, hi_deg + step_deg / 2, step_deg)
    ok = np.abs(np.cos(grid * DEG)) >= MIN_COS
    d = weighing_scale(grid, E, phi, arm) - target
    out = []
    for i in range(grid.size - 1):
        if not (ok[i] and ok[i + 1]) or not (math.isfinite(d[i]) and math.isfinite(d[i + 1])):
            continue
        if d[i] == 0.0 or d[i] * d[i + 1] < 0.0:
            t = 0.0 if d[i] == 0.0 else d[i] / (d[i] - d[i + 1])
            out.append(float(grid[i] + t * step_deg))
    return out


__all__ = ["weighing_scale", "equivalent_weigh_angles"]
