"""Offset of the joint centre from the ergometer axis.

Formula
-------
With u = α − φ and E = d / l_e, the reading is the muscle torque times the
velocity ratio (paper Eqs. 17–18, isometric and isokinetic alike)::

    M = V · C_m,   V = (1 − E cos u) / (1 − 2E cos u + E²) ≈ 1 + E cos(α − φ)

V is largest, 1 / (1 − E), at α = φ and smallest, 1 / (1 + E), at α = φ + π.
For E = 10 % that is an 11 % over-reading (4 cm off on a 40 cm arm).

The offset defines the model's geometry (see :mod:`isocorrect.geometry`); it
adds no term of its own. Without it in a model, E = 0.

Parameters
----------
E : relative offset d / l_e, dimensionless, 0 ≤ E < 1 (plausible 0–0.25).
phi_deg : direction of the joint centre seen from the axis, model frame, deg.
arm_length_m : axis-to-pad distance l_e, m (plausible 0.1–0.8).
"""

from __future__ import annotations

import math

from isocorrect.effects.base import Effect, Parameter
from isocorrect.errors import ParameterError


class Offset(Effect):
    name = "offset"
    summary = "joint centre off the ergometer axis: reading = V(α)·C_m"
    parameters = (
        Parameter("E", "1", "relative offset d/l_e of the joint centre from the axis",
                  default=0.0, plausible=(0.0, 0.25), bounds=(0.0, 1.0), upper_open=True,
                  initial=0.05),
        Parameter("phi_deg", "deg", "direction of the joint centre from the axis (model frame)",
                  default=90.0, plausible=(-math.inf, math.inf)),
        Parameter("arm_length_m", "m", "distance from the ergometer axis to the pad",
                  default=0.40, plausible=(0.10, 0.80), bounds=(0.0, math.inf)),
    )

    def check_params(self, params):
        if params["arm_length_m"] <= 0:
            raise ParameterError(
                f"arm_length_m = {params['arm_length_m']:g} m: the arm length must be positive")
