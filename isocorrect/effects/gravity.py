"""Limb weight, and what the ergometer's own gravity correction leaves behind.

Formula
-------
The limb (mass m, centre of mass at l_G from the joint centre) weighs on the
joint with ``m g l_G cos β``; the ergometer reports R = M − G_erg(α), with
G_erg its own gravity model (DESIGN §2), built while the offset is present:

``none``
    G_erg = 0: the limb's weight stays in the reading.
``perfect``
    G_erg = −m g l_G cos α: the true limb weight, but taken about the
    ergometer axis. The residual is the paper's Eq. 15,
    ΔG = m g l_G (cos β − cos α / V) ≈ m g l_G E cos(φ − 2α), so C_m = R/V + ΔG
    (ΔG_max ≈ m g l_G E: 0.9 N·m for 4.5 kg at 0.2 m, E = 10 %).
``weigh``
    A passive weighing at α_w (``weigh_angle_deg``) measures
    M_w = −V(α_w) m g l_G cos β(α_w) and scales it: G_erg = M_w cos α / cos α_w
    (Biodex/HUMAC style).
``table``
    A per-degree table of G_erg recorded by the machine (CON-TREX), given as
    ``gravity_table`` = (angles_deg, torque_nm) in the model frame and
    interpolated linearly (periodically over 360°). The machine subtracted
    it: R = M − G_table; the limb weight m g l_G cos β is modelled on the
    limb side (``limb_mass_kg``).
``table_in_reading``
    The reading is NOT gravity-corrected, and the file holds the machine's
    per-degree table: its passive weighing at every angle, recorded with the
    offset present, so G_table(α) = −V m g l_G cos β exactly (plus the arm
    and pad). The limb's weight is then in the reading as the table itself:
    R = M₀ + G_table(α), M₀ the torque without limb weight, so
    C_m = (R − G_table(α))/V for the offset alone. No limb mass is used (the
    limb torque is zero in this mode; ``limb_mass_kg`` is ignored).

Parameters
----------
limb_mass_kg : limb (segment + foot) mass, kg (plausible 0.5–15).
limb_com_m : joint centre to limb centre of mass, m (plausible 0.05–0.5).
gravity_model : none | perfect | weigh | table | table_in_reading (default perfect).
weigh_angle_deg : arm angle of the one-angle weighing, model frame, deg.
gravity_table : (angles_deg, torque_nm) for ``table`` and ``table_in_reading``.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.effects.base import Context, Effect, Option, Parameter
from isocorrect.errors import ParameterError
from isocorrect.geometry import Geometry
from isocorrect.units import DEG, G


class Gravity(Effect):
    name = "gravity"
    summary = "limb weight m·g·l_G·cos β and the ergometer's own gravity model"
    parameters = (
        Parameter("limb_mass_kg", "kg", "mass of the limb segment on the pad",
                  default=0.0, plausible=(0.5, 15.0), bounds=(0.0, 200.0), initial=4.0),
        Parameter("limb_com_m", "m", "distance joint centre → limb centre of mass",
                  default=0.20, plausible=(0.05, 0.50), bounds=(0.0, 2.0)),
        Parameter("weigh_angle_deg", "deg", "arm angle of the ergometer's one-angle weighing",
                  default=0.0, plausible=(-math.inf, math.inf)),
    )
    options = (
        Option("gravity_model", "the ergometer's gravity correction", "perfect",
               ("none", "perfect", "weigh", "table", "table_in_reading")),
        Option("gravity_table", "(angles_deg, torque_nm) of the ergometer's table", None),
    )

    def check_params(self, params):
        model = params["gravity_model"]
        if model == "weigh" and abs(math.cos(params["weigh_angle_deg"] * DEG)) < 0.05:
            raise ParameterError(
                f"weigh_angle_deg = {params['weigh_angle_deg']:g}: a weighing with the limb "
                "nearly vertical cannot be scaled by cos α; weigh nearer horizontal")
        if model in ("table", "table_in_reading") and params.get("gravity_table") is None:
            raise ParameterError(f"gravity_model = {model} needs a gravity_table")

    @staticmethod
    def weight_moment(ctx: Context) -> np.ndarray:
        """m g l_G cos β, N·m."""
        p = ctx.params
        return p["limb_mass_kg"] * G * p["limb_com_m"] * np.cos(ctx.geom.beta_rad)

    def limb_torque(self, ctx: Context):
        p = ctx.params
        if p["limb_mass_kg"] == 0.0 or p["gravity_model"] == "table_in_reading":
            return 0.0  # table_in_reading: the weight is in the reading as the table
        return self.weight_moment(ctx)

    def ergometer_torque(self, ctx: Context):
        p = ctx.params
        model = p["gravity_model"]
        mgl = p["limb_mass_kg"] * G * p["limb_com_m"]
        alpha = ctx.kin.alpha_rad
        if model == "none":
            return 0.0
        if model == "perfect":
            return -mgl * np.cos(alpha)
        if model == "weigh":
            aw = p["weigh_angle_deg"] * DEG
            gw = Geometry.at(np.array([aw]), ctx.geom.E, ctx.geom.phi_rad, ctx.geom.arm_length_m)
            m_w = -gw.V[0] * mgl * math.cos(gw.beta_rad[0])
            return m_w * np.cos(alpha) / math.cos(aw)
        if model == "table":
            return table_torque(p["gravity_table"], alpha)
        if model == "table_in_reading":  # R = M₀ + G_table, i.e. G_erg = −G_table
            return -table_torque(p["gravity_table"], alpha)
        raise ParameterError(f"unknown gravity_model {model!r}")  # pragma: no cover


def table_torque(table, alpha_rad) -> np.ndarray:
    """Interpolate a (angles_deg, torque_nm) table at ``alpha_rad``, periodic in 360°."""
    ang, trq = (np.asarray(x, dtype=float) for x in table)
    order = np.argsort(ang)
    return np.interp(np.asarray(alpha_rad) / DEG, ang[order], trq[order], period=360.0)


def residual_gravity(alpha_rad, E, phi_rad, limb_mass_kg, limb_com_m):
    """The paper's ΔG = m g l_G (cos β − cos α / V), N·m, for a perfect weighing."""
    g = Geometry.at(alpha_rad, E, phi_rad, 1.0)
    return limb_mass_kg * G * limb_com_m * (np.cos(g.beta_rad) - np.cos(g.alpha_rad) / g.V)
