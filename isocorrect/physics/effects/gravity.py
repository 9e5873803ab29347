"""Limb weight, and what the ergometer's own gravity correction leaves behind.

Formula
-------
The limb (mass m, centre of mass at l_G from the joint centre) weighs on the
joint with ``m g l_G cos β``; the ergometer reports R = M − G_erg(α), with
G_erg its own gravity model (docs/physics.md §2), built while the offset is present:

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

from isocorrect.physics.effects.base import GEOMETRY_NAMES, Context, Effect, Option, Parameter
from isocorrect.errors import ParameterError
from isocorrect.physics.geometry import Geometry
from isocorrect.physics.kinematics import Kinematics
from isocorrect.messages import note
from isocorrect.units import DEG, G


#: The ergometer gravity models, in words (the one list; ``table*`` need the file's table).
GRAVITY_MODELS: dict[str, str] = {
    "none": "no gravity correction by the ergometer",
    "perfect": "perfect weighing by the ergometer",
    "weigh": "one-angle weighing by the ergometer",
    "table": "the ergometer's per-degree gravity table, subtracted",
    "table_in_reading": "the ergometer's per-degree gravity table, still in the reading",
}
#: Models that need ``gravity_table``.
TABLE_MODELS = ("table", "table_in_reading")
#: Models defined by the limb alone (no table): what a calibration fit can carry.
LIMB_MODELS = tuple(m for m in GRAVITY_MODELS if m not in TABLE_MODELS)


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
               tuple(GRAVITY_MODELS)),
        Option("gravity_table", "(angles_deg, torque_nm) of the ergometer's table", None),
    )

    def check_params(self, params):
        model = params["gravity_model"]
        if model == "weigh" and abs(math.cos(params["weigh_angle_deg"] * DEG)) < 0.05:
            raise ParameterError(
                f"weigh_angle_deg = {params['weigh_angle_deg']:g}: a weighing with the limb "
                "nearly vertical cannot be scaled by cos α; weigh nearer horizontal")
        if model in TABLE_MODELS and params.get("gravity_table") is None:
            raise ParameterError(f"gravity_model = {model} needs a gravity_table")

    free_parameters = ("limb_mass_kg",)  # only m·l_G is identifiable: l_G stays fixed
    limb_weight = True
    limb_parameters = ("limb_mass_kg", "limb_com_m", "weigh_angle_deg")
    weight_scaling_models = ("none", "perfect", "weigh")  # a table is not ∝ m·l_G
    signature = ("constant",)
    identified_by = "a passive sweep with the limb on the pad (no muscle torque) over a wide range"

    def variants(self, run):
        """As the ergometers weigh: perfectly, at one angle (the angle free), or by the
        file's own table when it has one."""
        # the weighing angle from a start either side of horizontal: two angles, one either
        # side of vertical, can give the same scale, and the fit keeps the side it starts on
        out = [("perfect", {"gravity_model": "perfect"}, ())]
        out += [("weigh", {"gravity_model": "weigh", "weigh_angle_deg": a}, ("weigh_angle_deg",))
                for a in (-45.0, 45.0)]
        table = getattr(getattr(run, "session", None), "gravity_table", None)
        if table is not None:
            out.append(("table", {"gravity_model": "table", "gravity_table": table}, ()))
        return out

    def fit_note(self, params):
        com = params["limb_com_m"]
        return note("diagnose.gravity_identifiable",
                    f"gravity: only m·l_G is identifiable; limb_com_m held at {com:g} m, so "
                    f"limb_mass_kg means m·l_G / {com:g} m (ergometer gravity model: "
                    f"{params['gravity_model']})", value=com)

    @staticmethod
    def weight_moment(ctx: Context) -> np.ndarray:
        """m g l_G cos β, N·m."""
        p = ctx.params
        return p["limb_mass_kg"] * G * p["limb_com_m"] * ctx.geom.cos_beta

    def limb_torque(self, ctx: Context):
        p = ctx.params
        if p["limb_mass_kg"] == 0.0 or p["gravity_model"] == "table_in_reading":
            return 0.0  # table_in_reading: the weight is in the reading as the table
        return self.weight_moment(ctx)

    def ergometer_torque(self, ctx: Context):
        p = ctx.params
        model = p["gravity_model"]
        mgl = p["limb_mass_kg"] * G * p["limb_com_m"]
        alpha = ctx.recorded_kin.alpha_rad  # the ergometer's own angle
        if model == "none":
            return 0.0
        if model == "perfect":
            return -mgl * ctx.recorded_kin.trig[0]
        if model == "weigh":
            aw = p["weigh_angle_deg"] * DEG
            return weighing_torque(alpha, aw, ctx.arm_angle_rad(aw), ctx.geom, mgl,
                                   cos_alpha=ctx.recorded_kin.trig[0])
        if model == "table":
            return table_torque(p["gravity_table"], alpha)
        if model == "table_in_reading":  # R = M₀ + G_table, i.e. G_erg = −G_table
            return -table_torque(p["gravity_table"], alpha)
        raise ParameterError(f"unknown gravity_model {model!r}")  # pragma: no cover

    def derivatives(self, ctx: Context, name: str):
        """Exact derivatives of the limb's weight moment and the ergometer's gravity model.

        Both are linear in m·g·l_G; the weight moment moves with the geometry through
        ∂β, a one-angle weighing through ∂V and ∂β at the weighing angle
        (:func:`weighing_partial`); a table has no parameter.
        """
        p = ctx.params
        model = p["gravity_model"]
        mass, com = p["limb_mass_kg"], p["limb_com_m"]
        per_mgl = {"limb_mass_kg": G * com, "limb_com_m": G * mass}.get(name)
        out = {}
        if model != "table_in_reading":
            g = ctx.geom
            if per_mgl is not None:
                out["limb"] = per_mgl * g.cos_beta
            elif name in GEOMETRY_NAMES:
                out["limb"] = -mass * G * com * g.sin_beta * ctx.geometry_partial(name).beta_rad
        alpha = ctx.recorded_kin.alpha_rad
        cos_alpha = ctx.recorded_kin.trig[0]
        if model == "perfect" and per_mgl is not None:
            out["erg"] = -per_mgl * cos_alpha
        elif model == "weigh":
            d = weighing_partial(ctx, name, mass * G * com)
            if per_mgl is not None:
                aw = p["weigh_angle_deg"] * DEG
                out["erg"] = per_mgl * weighing_torque(alpha, aw, ctx.arm_angle_rad(aw),
                                                       ctx.geom, 1.0, cos_alpha=cos_alpha)
            elif d is not None:
                out["erg"] = d
        return out


def weighing_partial(ctx: Context, name: str, mgl_nm: float) -> np.ndarray | None:
    """∂G_erg/∂name of a one-angle weighing for a geometry parameter or the weighing angle.

    With a the arm's angle at the weighing and M_w = −V(a) m g l_G cos β(a):
    ∂M_w/∂θ = −m g l_G (∂V cos β − V sin β ∂β) at a, and for the weighing angle
    α_w, ∂G_erg/∂α_w = (∂M_w/∂a · da/dα_w) cos α / cos α_w + M_w cos α sin α_w / cos² α_w
    (dβ/da = V; da/dα_w from the model's recorded → arm map). None for other names.
    """
    p, g = ctx.params, ctx.geom
    aw = p["weigh_angle_deg"] * DEG
    a = ctx.arm_angle_rad(aw)
    at = Geometry.at(np.array([a]), g.E, g.phi_rad, g.arm_length_m)
    v, beta = float(at.V[0]), float(at.beta_rad[0])
    scale = ctx.recorded_kin.trig[0] / math.cos(aw)
    if name in GEOMETRY_NAMES:
        pt = Context(kin=Kinematics.static([a]), geom=at, params=p).geometry_partial(name)
        return -mgl_nm * (pt.V[0] * math.cos(beta) - v * math.sin(beta) * pt.beta_rad[0]) * scale
    if name != "weigh_angle_deg":
        return None
    h = 1e-6
    da = (ctx.arm_angle_rad(aw + h) - ctx.arm_angle_rad(aw - h)) / (2 * h)
    dm_da = -mgl_nm * (float(at.dV_dalpha[0]) * math.cos(beta) - v * v * math.sin(beta))
    m_w = -v * mgl_nm * math.cos(beta)
    return (dm_da * da * scale + m_w * scale * math.tan(aw)) * DEG


def weighing_torque(alpha_rad, weigh_angle_rad, weigh_arm_angle_rad, geom: Geometry,
                    mgl_nm: float, cos_alpha=None) -> np.ndarray:
    """G_erg of a one-angle weighing: M_w cos α / cos α_w, M_w = −V(α_w) m g l_G cos β(α_w).

    Parameters
    ----------
    alpha_rad : ndarray
        The ergometer's (recorded) arm angle, rad.
    weigh_angle_rad : float
        Recorded angle of the weighing α_w, rad.
    weigh_arm_angle_rad : float
        The arm's true angle at the weighing (α_w unless the angle channel is off), rad.
    geom : Geometry
        The offset (E, φ, l_e) the weighing was made with.
    mgl_nm : float
        m·g·l_G, N·m.
    cos_alpha : ndarray, optional
        cos α when already known.

    Returns
    -------
    ndarray
        G_erg(α), N·m.
    """
    gw = Geometry.at(np.array([weigh_arm_angle_rad]), geom.E, geom.phi_rad, geom.arm_length_m)
    m_w = -gw.V[0] * mgl_nm * math.cos(gw.beta_rad[0])
    ca = np.cos(alpha_rad) if cos_alpha is None else cos_alpha
    return m_w * ca / math.cos(weigh_angle_rad)


def table_torque(table, alpha_rad) -> np.ndarray:
    """Interpolate a (angles_deg, torque_nm) table at ``alpha_rad``, periodic in 360°."""
    ang, trq = (np.asarray(x, dtype=float) for x in table)
    order = np.argsort(ang)
    return np.interp(np.asarray(alpha_rad) / DEG, ang[order], trq[order], period=360.0)


def residual_gravity(alpha_rad, E, phi_rad, limb_mass_kg, limb_com_m):
    """The paper's ΔG = m g l_G (cos β − cos α / V), N·m, for a perfect weighing."""
    g = Geometry.at(alpha_rad, E, phi_rad, 1.0)
    return limb_mass_kg * G * limb_com_m * (np.cos(g.beta_rad) - np.cos(g.alpha_rad) / g.V)
