"""The three ways to measure E and φ, as residual functions with linear starts.

All three fit the exact geometry of :mod:`isocorrect.geometry` (u = α − φ,
q = 1 − 2E cos u + E²):

reference (paper Eq. 18)
    A run with a known joint torque C_ref. Residual ``r = V(α; E, φ)·C_ref − R``.
    Linear start: ``R − C_ref ≈ C_ref (a cos α + b sin α)`` with a = E cos φ,
    b = E sin φ, solved by linear least squares; E₀ = √(a² + b²), φ₀ = atan2(b, a).
limb-angle
    A channel with the limb angle β (motion capture, goniometer, IMU).
    Residual ``r = wrap(β(α; E, φ) + β₀ − β_meas)`` (rad; β₀ an optional zero
    offset of the β channel). Linear start: β − α ≈ E sin(α − φ) =
    a sin α − b cos α.
gravity (a passive sweep, the ergometer's gravity correction off)
    Residual ``r = −V·mgl·cos β − R``, with mgl = m g l_G. To first order
    −V mgl cos β ≈ −mgl cos α − mgl E cos(2α − φ): E, φ show in the 2α
    harmonic, mgl in the 1α one. Linear start on [cos α, cos 2α, sin 2α].

reference with the limb's weight (``gravity=`` a :class:`GravityTerm`)
    The forward model offset+gravity with the limb fixed (m g l_G known, or
    fitted as a third parameter), the ergometer's gravity model G_erg built
    with the offset present (DESIGN §2)::

        R = V·(C_ref − m g l_G cos β) − G_erg(α)

    so the residual gravity (ΔG ≈ m g l_G E cos(φ − 2α) for a perfect
    weighing) follows E and φ exactly (:func:`reading_with_gravity`).

Each problem is solved by :func:`scipy.optimize.least_squares` from several
starts (the linear start and a ring of φ values): the (E, φ) surface has real
local minima, e.g. at the bound E = 0 when a start points the joint centre the
wrong way. The lowest final cost wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from isocorrect.effects.gravity import LIMB_MODELS
from isocorrect.errors import FitError

#: Fits ending with E at or above this are refused (the bound E → 1 was hit).
E_FAIL = 0.9


def _geom(alpha, E, phi):
    u = alpha - phi
    c, s = np.cos(u), np.sin(u)
    q = 1.0 - 2.0 * E * c + E * E
    V = (1.0 - E * c) / q
    beta = alpha + np.arctan2(E * s, 1.0 - E * c)
    return V, beta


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
        ``residual(x, idx=None) -> ndarray`` (N·m, or rad for limb-angle);
        ``idx`` selects samples (used by the bootstrap).
    model_values : callable
        ``model_values(x) -> ndarray`` the fitted observable, same units.
    observed : ndarray
        The measured observable (reading N·m or β rad).
    linear_start : ndarray
    lower, upper : ndarray
    unit : str
        Unit of the residual (``N·m`` or ``deg`` for display; residual in rad).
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


#: The ergometer gravity models the reference fit can carry.
GRAVITY_MODELS = LIMB_MODELS


@dataclass(frozen=True)
class GravityTerm:
    """The limb's weight in a reference fit.

    Attributes
    ----------
    mgl_nm : float
        m·g·l_G, N·m (the start value when ``fit`` is true).
    model : {"none", "perfect", "weigh"}
        The ergometer's gravity model G_erg (:mod:`isocorrect.effects.gravity`).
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


def ergometer_gravity_nm(alpha_rad, E, phi_rad, mgl_nm, model="perfect", weigh_angle_rad=0.0):
    """The ergometer's own gravity model G_erg(α), N·m, built with the offset present.

    ``none``: G_erg = 0. ``perfect``: G_erg = −m g l_G cos α. ``weigh``: a passive
    weighing at α_w, M_w = −V(α_w) m g l_G cos β(α_w), scaled as
    G_erg = M_w cos α / cos α_w (Biodex/HUMAC style).

    Parameters
    ----------
    alpha_rad : array_like
        Arm angle, model frame, rad.
    E, phi_rad : float
        Offset and its direction.
    mgl_nm : float
        m·g·l_G, N·m.
    model : {"none", "perfect", "weigh"}
    weigh_angle_rad : float
        α_w for ``weigh``.

    Returns
    -------
    ndarray
        G_erg(α), N·m.

    References
    ----------
    DESIGN §2; :mod:`isocorrect.effects.gravity` (the same three models).
    """
    a = np.asarray(alpha_rad, float)
    if model == "none":
        return np.zeros_like(a)
    if model == "perfect":
        return -mgl_nm * np.cos(a)
    if model == "weigh":
        Vw, bw = _geom(np.array([weigh_angle_rad]), E, phi_rad)
        m_w = -Vw[0] * mgl_nm * math.cos(bw[0])
        return m_w * np.cos(a) / math.cos(weigh_angle_rad)
    raise ValueError(f"gravity model {model!r}: choose {', '.join(GRAVITY_MODELS)}")


def reading_with_gravity(alpha_rad, reference_nm, E, phi_rad, mgl_nm, model="perfect",
                         weigh_angle_rad=0.0):
    """The reading of a known joint torque with the limb's weight, N·m.

    ``R = V·(C_ref − m g l_G cos β) − G_erg(α)`` (DESIGN §2, offset+gravity,
    static or isokinetic: no inertia). With a perfect weighing this is
    ``R = V·(C_ref − ΔG)``, ΔG = m g l_G (cos β − cos α / V) ≈ m g l_G E cos(φ − 2α).

    Parameters
    ----------
    alpha_rad, reference_nm : array_like
        Arm angle (rad) and the known joint torque C_ref (N·m).
    E, phi_rad : float
    mgl_nm : float
        m·g·l_G, N·m.
    model : {"none", "perfect", "weigh"}
        The ergometer's gravity model (:func:`ergometer_gravity_nm`).
    weigh_angle_rad : float

    Returns
    -------
    ndarray
        Reading R, N·m.

    References
    ----------
    Paper Eq. 15 (ΔG) and DESIGN §2.
    """
    a = np.asarray(alpha_rad, float)
    V, beta = _geom(a, E, phi_rad)
    return (V * (np.asarray(reference_nm, float) - mgl_nm * np.cos(beta))
            - ergometer_gravity_nm(a, E, phi_rad, mgl_nm, model, weigh_angle_rad))


def reference_problem(alpha_rad, reference_nm, reading_nm,
                      gravity: GravityTerm | None = None) -> Problem:
    """Fit R = V(α; E, φ)·C_ref, or with the limb's weight (see module docstring).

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
    # at E = 0 (V = 1, β = α) every gravity model leaves R₀ = C − mgl cos α − G_erg(α);
    # linear start on R − R₀ ≈ (C − mgl cos α)(a cos α + b sin α)
    if g is None:
        c_eff, r0 = c, c
    else:
        c_eff = c - g.mgl_nm * np.cos(a)
        r0 = reading_with_gravity(a, c, 0.0, 0.0, g.mgl_nm, g.model, g.weigh_angle_rad)
    A = np.column_stack([c_eff * np.cos(a), c_eff * np.sin(a)])
    coef, *_ = np.linalg.lstsq(A, r - r0, rcond=None)
    x0 = [math.hypot(*coef), math.atan2(coef[1], coef[0])]
    names = ["E", "phi_rad"]
    lo, hi = [0.0, -np.inf], [1.0 - 1e-9, np.inf]
    fit_mgl = g is not None and g.fit
    if fit_mgl:
        x0.append(g.mgl_nm)
        names.append("mgl_nm")
        lo.append(-np.inf)
        hi.append(np.inf)

    def model_values(x, idx=None):
        aa, cc = (a, c) if idx is None else (a[idx], c[idx])
        if g is None:
            V, _ = _geom(aa, x[0], x[1])
            return V * cc
        return reading_with_gravity(aa, cc, x[0], x[1], x[2] if fit_mgl else g.mgl_nm,
                                    g.model, g.weigh_angle_rad)

    def residual(x, idx=None, obs=None):
        o = (r if idx is None else r[idx]) if obs is None else obs
        return model_values(x, idx) - o

    return Problem("reference", names, residual, model_values, r, np.array(x0),
                   np.array(lo), np.array(hi),
                   extra={"reference_nm": c, "alpha_rad": a, "gravity": g})


def limb_angle_problem(alpha_rad, beta_rad, fit_zero: bool = False) -> Problem:
    """Fit β_meas = β(α; E, φ) (+ β₀) (see module docstring)."""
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
        aa = a if idx is None else a[idx]
        _, beta = _geom(aa, x[0], x[1])
        return beta + (x[2] if fit_zero else 0.0)

    def residual(x, idx=None, obs=None):
        o = (b if idx is None else b[idx]) if obs is None else obs
        return wrap_rad(model_values(x, idx) - o)

    return Problem("limb-angle", names, residual, model_values, b, np.array(x0),
                   np.array(lo), np.array(hi), unit="deg")


def gravity_problem(alpha_rad, reading_nm) -> Problem:
    """Fit R = −V·mgl·cos β (see module docstring)."""
    a = np.asarray(alpha_rad, float)
    r = np.asarray(reading_nm, float)
    A = np.column_stack([-np.cos(a), -np.cos(2 * a), -np.sin(2 * a)])
    coef, *_ = np.linalg.lstsq(A, r, rcond=None)
    mgl = float(coef[0])
    if mgl <= 0:
        raise FitError("the passive sweep does not look like a limb's weight (the reading does "
                       "not follow −m·g·l_G·cos α): check that the ergometer's gravity correction "
                       "was off and that the angle frame is right (--angle-frame)")
    e_cos, e_sin = coef[1] / mgl, coef[2] / mgl
    x0 = np.array([math.hypot(e_cos, e_sin), math.atan2(e_sin, e_cos), mgl])

    def model_values(x, idx=None):
        aa = a if idx is None else a[idx]
        V, beta = _geom(aa, x[0], x[1])
        return -V * x[2] * np.cos(beta)

    def residual(x, idx=None, obs=None):
        o = (r if idx is None else r[idx]) if obs is None else obs
        return model_values(x, idx) - o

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
    from scipy.optimize import least_squares

    best = None
    costs, xs = [], []
    for x0 in (starts if starts is not None else problem.starts()):
        x0 = np.clip(np.asarray(x0, float), problem.lower, problem.upper)
        try:
            sol = least_squares(problem.residual, x0, bounds=(problem.lower, problem.upper),
                                loss=loss, f_scale=f_scale, x_scale="jac", method="trf",
                                max_nfev=max_nfev)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
        if not np.all(np.isfinite(sol.x)) or not np.isfinite(sol.cost):
            continue
        costs.append(float(sol.cost))
        xs.append(sol.x.copy())
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise FitError(f"the {problem.method} fit did not converge from any start")
    if best.status == 0:
        raise FitError(f"the {problem.method} fit did not converge (stopped after "
                       f"{best.nfev} evaluations); the run may not follow the offset model")
    return Solution(x=best.x.copy(), cost=float(best.cost), success=bool(best.success),
                    status=int(best.status), message=str(best.message), nfev=int(best.nfev),
                    all_costs=costs, all_x=xs)


def numeric_jacobian(problem: Problem, x: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of the raw residuals at ``x`` (n × k)."""
    x = np.asarray(x, float)
    cols = []
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        if problem.lower[j] > xm[j]:  # one-sided at a bound (E = 0)
            xm[j] = x[j]
            cols.append((problem.residual(xp) - problem.residual(xm)) / h)
        else:
            cols.append((problem.residual(xp) - problem.residual(xm)) / (2 * h))
    return np.column_stack(cols)
