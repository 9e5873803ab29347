"""The three ways to measure E and φ, as residuals of the model with linear starts.

Every formula is the project's one physics: V and β from
:class:`isocorrect.physics.geometry.Geometry`, the limb's weight and the ergometer's
gravity models from :class:`isocorrect.physics.model.Model` with the ``gravity`` effect,
and the multi-start solver of :func:`isocorrect.fit.leastsq.multistart`.

reference
    A run with a known joint torque C_ref: compare the model's reading with R.
    Without the limb ``r = V(α; E, φ)·C_ref − R``; with it the forward model
    offset+gravity, ``R = V·C_ref + m g l_G · u(α)``, u the reading of a unit
    limb weight at C_m = 0 (the gravity terms are linear in m g l_G).
    Linear start: ``R − R₀ ≈ C (a cos α + b sin α)``
    (:func:`isocorrect.physics.effects.offset.linear_offset_start`).
limb-angle
    A channel with the limb angle β: ``r = wrap(β(α; E, φ) + β₀ − β_meas)``.
gravity (a passive sweep, the ergometer's gravity correction off)
    The forward model with C_m = 0 and no gravity model: ``R = m g l_G · u(α)``.
    Linear start on [cos α, cos 2α, sin 2α] (E, φ show in the 2α harmonic).

See docs/calibration-file.md for what a calibration records.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isocorrect.physics.effects.gravity import LIMB_MODELS
from isocorrect.physics.effects.offset import linear_offset_start
from isocorrect.errors import FitError
from isocorrect.fit.leastsq import multistart
from isocorrect.physics.geometry import Geometry
from isocorrect.physics.kinematics import Kinematics
from isocorrect.physics.model import Model
from isocorrect.units import DEG, G

#: Fits ending with E at or above this are refused (the bound E → 1 was hit).
E_FAIL = 0.9
#: The ergometer gravity models the reference fit can carry.
GRAVITY_MODELS = LIMB_MODELS


def wrap_rad(x):
    """Wrap angles to (−π, π]."""
    return -((-np.asarray(x, dtype=float) + np.pi) % (2 * np.pi) - np.pi)


def wrap_deg(x):
    """Wrap angles to (−180, 180] degrees."""
    return -((-np.asarray(x, dtype=float) + 180.0) % 360.0 - 180.0)


@dataclass
class Problem:
    """One calibration fit: residual function, parameters, starts, bounds.

    Attributes
    ----------
    method : str
    names : list of str
        Parameter names; the first two are always ``E`` and ``phi_rad``.
    residual : callable
        ``residual(x, idx=None, obs=None) -> ndarray`` (N·m, or rad for limb-angle).
    model_values : callable
        ``model_values(x) -> ndarray`` the fitted observable, same units.
    observed : ndarray
    linear_start, lower, upper : ndarray
    unit : str
    """

    method: str
    names: list[str]
    residual: object
    model_values: object
    observed: np.ndarray
    linear_start: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    unit: str = "N·m"
    extra: dict = field(default_factory=dict)

    def starts(self, n_phi: int = 8) -> list[np.ndarray]:
        """The linear start, then a ring of ``n_phi`` φ values at the same E."""
        x0 = self.linear_start.copy()
        x0[0] = float(np.clip(x0[0], 0.01, 0.5))
        out = [x0]
        for k in range(n_phi):
            x = x0.copy()
            x[1] = x0[1] + 2 * np.pi * (k + 1) / (n_phi + 1)
            out.append(x)
        return out


@dataclass(frozen=True)
class GravityTerm:
    """The limb's weight in a reference fit.

    Attributes
    ----------
    mgl_nm : float
        m·g·l_G, N·m (the start value when ``fit`` is true).
    model : str
        The ergometer's gravity model (one of :data:`GRAVITY_MODELS`).
    weigh_angle_rad : float
        Arm angle of the one-angle weighing (``weigh``), model frame, rad.
    fit : bool
        Fit m·g·l_G as a third parameter instead of holding it.
    """

    mgl_nm: float
    model: str = "perfect"
    weigh_angle_rad: float = 0.0
    fit: bool = False

    def __post_init__(self):
        if self.model not in GRAVITY_MODELS:
            raise ValueError(f"gravity model {self.model!r}: choose {', '.join(GRAVITY_MODELS)}")


def unit_weight_reading(alpha_rad, E, phi_rad, model="perfect", weigh_angle_rad=0.0):
    """The reading a limb weight of m g l_G = 1 N·m leaves at C_m = 0, per N·m.

    The forward model offset+gravity (static: no inertia) with the ergometer's
    gravity model ``model``; every gravity term is ∝ m g l_G, so the reading of
    a limb is m g l_G times this.
    """
    a = np.asarray(alpha_rad, float)
    m = Model("offset+gravity", E=E, phi_deg=phi_rad / DEG, limb_mass_kg=1.0 / G,
              limb_com_m=1.0, gravity_model=model, weigh_angle_deg=weigh_angle_rad / DEG)
    return m.forward(Kinematics.static(a), 0.0)


def reading_with_gravity(alpha_rad, reference_nm, E, phi_rad, mgl_nm, model="perfect",
                         weigh_angle_rad=0.0):
    """The reading of a known joint torque with the limb's weight, N·m.

    ``R = V·C_ref + m g l_G · u(α)`` (:func:`unit_weight_reading`), i.e.
    ``R = V·(C_ref − m g l_G cos β) − G_erg(α)``: the model offset+gravity.
    """
    a = np.asarray(alpha_rad, float)
    V = Geometry.at(a, E, phi_rad, 1.0).V
    return (V * np.asarray(reference_nm, float)
            + mgl_nm * unit_weight_reading(a, E, phi_rad, model, weigh_angle_rad))


def _sel(arr, idx):
    return arr if idx is None else arr[idx]


def reference_problem(alpha_rad, reference_nm, reading_nm,
                      gravity: GravityTerm | None = None) -> Problem:
    """Compare the model with a reference torque (see module docstring).

    Parameters
    ----------
    alpha_rad, reference_nm, reading_nm : array_like
        Arm angle (rad), known joint torque and reading (N·m).
    gravity : GravityTerm, optional
        The limb's weight and the ergometer's gravity model; with
        ``gravity.fit`` m·g·l_G is a third parameter ``mgl_nm`` (unbounded,
        so that its interval can say whether it differs from 0).

    Returns
    -------
    Problem
    """
    a = np.asarray(alpha_rad, float)
    c = np.asarray(reference_nm, float)
    r = np.asarray(reading_nm, float)
    g = gravity
    if g is None:
        lin = linear_offset_start(a, c, r)
    else:  # at E = 0 the reading is R₀ = C + mgl·u₀; the offset scales C − mgl cos α
        base = c + g.mgl_nm * unit_weight_reading(a, 0.0, 0.0, g.model, g.weigh_angle_rad)
        c_eff = c - g.mgl_nm * np.cos(a)
        lin = linear_offset_start(a, c_eff, r - base + c_eff)
    x0 = [lin["E"], lin["phi_deg"] * DEG]
    names = ["E", "phi_rad"]
    lo, hi = [0.0, -np.inf], [1.0 - 1e-9, np.inf]
    fit_mgl = g is not None and g.fit
    if fit_mgl:
        x0.append(g.mgl_nm)
        names.append("mgl_nm")
        lo.append(-np.inf)
        hi.append(np.inf)

    def model_values(x, idx=None):
        aa, cc = _sel(a, idx), _sel(c, idx)
        if g is None:
            return Geometry.at(aa, x[0], x[1], 1.0).V * cc
        return reading_with_gravity(aa, cc, x[0], x[1], x[2] if fit_mgl else g.mgl_nm,
                                    g.model, g.weigh_angle_rad)

    def residual(x, idx=None, obs=None):
        return model_values(x, idx) - (_sel(r, idx) if obs is None else obs)

    return Problem("reference", names, residual, model_values, r, np.array(x0),
                   np.array(lo), np.array(hi),
                   extra={"reference_nm": c, "alpha_rad": a, "gravity": g})


def limb_angle_problem(alpha_rad, beta_rad, fit_zero: bool = False) -> Problem:
    """Fit β_meas = β(α; E, φ) (+ β₀); linear start β − α ≈ E sin(α − φ)."""
    a = np.asarray(alpha_rad, float)
    b = np.asarray(beta_rad, float)
    d = wrap_rad(b - a)
    cols = [np.sin(a), -np.cos(a)] + ([np.ones_like(a)] if fit_zero else [])
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), d, rcond=None)
    x0 = [math.hypot(coef[0], coef[1]), math.atan2(coef[1], coef[0])]
    names = ["E", "phi_rad"]
    lo, hi = [0.0, -np.inf], [1.0 - 1e-9, np.inf]
    if fit_zero:
        x0.append(coef[2])
        names.append("beta_zero_rad")
        lo.append(-np.pi)
        hi.append(np.pi)

    def model_values(x, idx=None):
        beta = Geometry.at(_sel(a, idx), x[0], x[1], 1.0).beta_rad
        return beta + (x[2] if fit_zero else 0.0)

    def residual(x, idx=None, obs=None):
        return wrap_rad(model_values(x, idx) - (_sel(b, idx) if obs is None else obs))

    return Problem("limb-angle", names, residual, model_values, b, np.array(x0),
                   np.array(lo), np.array(hi), unit="deg")


def gravity_problem(alpha_rad, reading_nm) -> Problem:
    """The forward model with C_m = 0 and no ergometer gravity model (module docstring)."""
    a = np.asarray(alpha_rad, float)
    r = np.asarray(reading_nm, float)
    A = np.column_stack([-np.cos(a), -np.cos(2 * a), -np.sin(2 * a)])
    coef, *_ = np.linalg.lstsq(A, r, rcond=None)
    mgl = float(coef[0])
    if mgl <= 0:
        raise FitError("the passive sweep does not look like a limb's weight (the reading does "
                       "not follow −m·g·l_G·cos α): check that the ergometer's gravity correction "
                       "was off and that the angle frame is right (`angle_frame`)")
    e_cos, e_sin = coef[1] / mgl, coef[2] / mgl
    x0 = np.array([math.hypot(e_cos, e_sin), math.atan2(e_sin, e_cos), mgl])

    def model_values(x, idx=None):
        return x[2] * unit_weight_reading(_sel(a, idx), x[0], x[1], "none")

    def residual(x, idx=None, obs=None):
        return model_values(x, idx) - (_sel(r, idx) if obs is None else obs)

    return Problem("gravity", ["E", "phi_rad", "mgl_nm"], residual, model_values, r, x0,
                   np.array([0.0, -np.inf, 0.0]), np.array([1.0 - 1e-9, np.inf, np.inf]))


@dataclass
class Solution:
    """The best of several starts."""

    x: np.ndarray
    cost: float
    success: bool
    status: int
    message: str
    nfev: int
    all_costs: list[float]
    all_x: list[np.ndarray]


def solve(problem: Problem, starts=None, *, loss: str = "linear", f_scale: float = 1.0,
          max_nfev: int | None = None) -> Solution:
    """Minimise the problem's residuals from each start; keep the lowest cost.

    Raises
    ------
    FitError
        If no start ends at finite values, or the best one did not converge
        (scipy status 0: the evaluation budget ran out).
    """
    x0s = [np.clip(np.asarray(x0, float), problem.lower, problem.upper)
           for x0 in (starts if starts is not None else problem.starts())]
    best, costs, xs = multistart(problem.residual, x0s, problem.lower, problem.upper,
                                 loss=loss, f_scale=f_scale, max_nfev=max_nfev)
    if best is None:
        raise FitError(f"the {problem.method} fit did not converge from any start")
    if best.status == 0:
        raise FitError(f"the {problem.method} fit did not converge (stopped after "
                       f"{best.nfev} evaluations); the run may not follow the offset model")
    return Solution(x=best.x.copy(), cost=float(best.cost), success=bool(best.success),
                    status=int(best.status), message=str(best.message), nfev=int(best.nfev),
                    all_costs=costs, all_x=xs)


__all__ = ["Problem", "GravityTerm", "reference_problem", "limb_angle_problem",
           "gravity_problem", "reading_with_gravity", "unit_weight_reading", "solve",
           "wrap_rad", "wrap_deg", "E_FAIL", "GRAVITY_MODELS"]
