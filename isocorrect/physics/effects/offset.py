"""Offset of the joint centre from the ergometer axis.

Formula
-------
With u = α − φ and E = d / l_e, the reading is the muscle torque times the
velocity ratio (paper Eqs. 17–18, isometric and isokinetic alike)::

    M = V · C_m,   V = (1 − E cos u) / (1 − 2E cos u + E²) ≈ 1 + E cos(α − φ)

V is largest, 1 / (1 − E), at α = φ and smallest, 1 / (1 + E), at α = φ + π.
For E = 10 % that is an 11 % over-reading (4 cm off on a 40 cm arm).

The offset defines the model's geometry (see :mod:`isocorrect.physics.geometry`); it
adds no term of its own. Without it in a model, E = 0.

Parameters
----------
E : relative offset d / l_e, dimensionless, 0 ≤ E < 1 (plausible 0–0.25).
phi_deg : direction of the joint centre seen from the axis, model frame, deg.
arm_length_m : axis-to-pad distance l_e, m (plausible 0.1–0.8).
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.physics.effects.base import Effect, Parameter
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

    free_parameters = ("E", "phi_deg")  # arm_length_m: the lever the user gave
    limb_angle_parameters = ("E", "phi_deg")
    signature = ("torque",)
    identified_by = "reference-torque holds at angles spread over the range"

    def start(self, run) -> dict[str, float]:
        """E, φ from the linear first-order model (:func:`linear_offset_start`)."""
        return linear_offset_start(run.kin.alpha_rad, run.reference_nm, run.reading_nm)

    def alternative_starts(self, first, start):
        """φ a quarter turn either side of the first start, and half a turn from the linear φ.

        The (E, φ) cost has real local minima (another effect can absorb part of
        the offset; a start pointing the joint centre the wrong way runs to E = 0).
        """
        if "E" not in start or "phi_deg" not in start:
            return []
        phi0 = first["phi_deg"]
        return [{"E": start["E"], "phi_deg": phi0 + 90.0},
                {"E": start["E"], "phi_deg": phi0 - 90.0},
                {"E": 0.02, "phi_deg": start["phi_deg"] + 180.0}]

    def check_params(self, params):
        if params["arm_length_m"] <= 0:
            raise ParameterError(
                f"arm_length_m = {params['arm_length_m']:g} m: the arm length must be positive")


def linear_offset_start(alpha_rad, reference_nm, reading_nm, base_nm=None) -> dict[str, float]:
    """E, φ from the first-order model R − R₀ ≈ C (a cos α + b sin α).

    V ≈ 1 + E cos(α − φ), so a = E cos φ and b = E sin φ solve a linear least
    squares problem: E = √(a² + b²), φ = atan2(b, a).

    Parameters
    ----------
    alpha_rad, reference_nm, reading_nm : array_like
        Arm angle (rad), known torque C and reading R (N·m).
    base_nm : array_like, optional
        R₀, the reading at E = 0 (default C).

    Returns
    -------
    dict
        ``E`` (clipped to [0.005, 0.5]) and ``phi_deg``; E = 0.05, φ = 90° when
        fewer than three samples carry torque.
    """
    c = np.asarray(reference_nm, float)
    a = np.asarray(alpha_rad, float)
    r = np.asarray(reading_nm, float)
    r0 = c if base_nm is None else np.asarray(base_nm, float)
    use = np.abs(c) > 0.05 * max(float(np.max(np.abs(c))) if c.size else 0.0, 1e-12)
    if np.count_nonzero(use) < 3:
        return {"E": 0.05, "phi_deg": 90.0}
    X = np.column_stack([c[use] * np.cos(a[use]), c[use] * np.sin(a[use])])
    coef, *_ = np.linalg.lstsq(X, r[use] - r0[use], rcond=None)
    E0 = float(np.clip(math.hypot(*coef), 0.005, 0.5))
    return {"E": E0, "phi_deg": float(math.degrees(math.atan2(coef[1], coef[0])))}
