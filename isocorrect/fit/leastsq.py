"""Generic least-squares fit of a model's parameters.

Given kinematics, the known muscle torque C_m (a reference) and the reading R,
find the free parameters θ minimising Σ ρ(r_i²) with r = forward(θ; C_m) − R,
using :func:`scipy.optimize.least_squares` (trust-region reflective, inside the
parameters' hard bounds), from one or several starts.

Uncertainty: the Gauss–Newton covariance ``σ² (JᵀJ)⁻¹`` with σ² the residual
variance. Residuals of real and filtered data are correlated, which makes
that covariance too narrow; pass ``n_eff`` (the effective number of
independent samples, see :func:`effective_sample_size`) to inflate it by
n / n_eff. AIC and BIC use n_eff too, so that model comparisons are not
dominated by sample count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.special import ndtri

from isocorrect.errors import FitError, ParameterError
from isocorrect.physics.kinematics import Kinematics
from isocorrect.physics.model import Model
from isocorrect.signal.noise import effective_sample_size


@dataclass
class FitResult:
    """Outcome of :func:`fit_model`.

    Attributes
    ----------
    model : Model
        The model with the fitted values set.
    free : list of str
        Names of the fitted parameters.
    values, stderr : dict
        Fitted value and standard error of each free parameter.
    covariance, correlation : ndarray
        In the order of ``free``.
    residuals_nm : ndarray
        forward − reading at the fitted values.
    rms_nm : float
    n, n_eff : int, float
        Samples and effective independent samples.
    aic, bic : float
        Gaussian information criteria using n_eff.
    success : bool
    message : str
    nfev : int
    starts_tried : int
    all_costs : list of float
        Final cost of every start (local minima show up here).
    jacobian : ndarray or None
        ∂residual/∂θ at the fitted values (n × k, order of ``free``).
    undetermined : list of str
        Free parameters the run does not determine to first order (a zero or
        collinear Jacobian column, e.g. at a stationary point): their ``stderr``
        is NaN, not the zero a pseudo-inverse gives.
    """

    model: Model
    free: list[str]
    values: dict[str, float]
    stderr: dict[str, float]
    covariance: np.ndarray
    correlation: np.ndarray
    residuals_nm: np.ndarray
    rms_nm: float
    n: int
    n_eff: float
    aic: float
    bic: float
    success: bool
    message: str
    nfev: int
    starts_tried: int = 1
    all_costs: list[float] = field(default_factory=list)
    jacobian: np.ndarray | None = field(default=None, repr=False)
    undetermined: list[str] = field(default_factory=list)

    def interval(self, name: str, level: float = 0.95) -> tuple[float, float]:
        """Normal-approximation confidence interval of one parameter."""
        z = float(ndtri(0.5 + level / 2))  # the normal quantile
        v, s = self.values[name], self.stderr[name]
        return v - z * s, v + z * s

    def report(self) -> str:
        """A readable, lmfit-style report."""
        lines = [f"[[Model]] {self.model.spec}",
                 "[[Fit statistics]]",
                 f"    samples            = {self.n} (effective {self.n_eff:.0f})",
                 f"    free parameters    = {len(self.free)}",
                 f"    residual RMS       = {self.rms_nm:.4g} N·m",
                 f"    AIC                = {self.aic:.2f}",
                 f"    BIC                = {self.bic:.2f}",
                 f"    converged          = {self.success} ({self.message})",
                 "[[Variables]]"]
        specs = self.model.parameter_specs()
        for name in self.free:
            unit = specs[name].unit
            v, s = self.values[name], self.stderr[name]
            if name in self.undetermined:
                lines.append(f"    {name:<20s} = {v:.6g} {unit}   (undetermined by this run)")
                continue
            lo, hi = self.interval(name)
            lines.append(f"    {name:<20s} = {v:.6g} +/- {s:.3g} {unit}"
                         f"   [95%: {lo:.5g}, {hi:.5g}]")
        if len(self.free) > 1:
            lines.append("[[Correlations]] (|r| > 0.1)")
            pairs = []
            for i in range(len(self.free)):
                for j in range(i + 1, len(self.free)):
                    r = self.correlation[i, j]
                    if abs(r) > 0.1:
                        pairs.append((abs(r), f"    C({self.free[i]}, {self.free[j]}) = {r:+.3f}"))
            lines.extend(t for _, t in sorted(pairs, reverse=True))
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "model": self.model.spec,
            "free": list(self.free),
            "values": dict(self.values),
            "stderr": dict(self.stderr),
            "correlation": self.correlation.tolist(),
            "rms_nm": self.rms_nm, "n": self.n, "n_eff": self.n_eff,
            "aic": self.aic, "bic": self.bic, "success": self.success,
            "undetermined": list(self.undetermined),
        }


def information_criteria(rss: float, n_eff: float, k: int, n: int) -> tuple[float, float]:
    """Gaussian AIC and BIC with the sample count replaced by n_eff.

    The log-likelihood of n samples with correlated errors carries about
    n_eff independent samples' worth of information, so
    ``AIC = n_eff ln(RSS/n) + 2k`` and ``BIC = n_eff ln(RSS/n) + k ln n_eff``.
    """
    mse = max(rss / max(n, 1), 1e-300)
    return n_eff * math.log(mse) + 2 * k, n_eff * math.log(mse) + k * math.log(max(n_eff, 1.0))


def multistart(residual, starts, lower, upper, *, loss: str = "linear", f_scale: float = 1.0,
               max_nfev: int | None = None, jac=None, tol: float = 1e-8):
    """:func:`scipy.optimize.least_squares` (trust-region reflective) from each start.

    Parameters
    ----------
    residual : callable
        ``residual(x) -> ndarray``.
    starts : sequence of ndarray
        Starting points (inside ``[lower, upper]``).
    lower, upper : ndarray
        Bounds.
    loss, f_scale, max_nfev
        As :func:`scipy.optimize.least_squares`.
    jac : callable, optional
        ``jac(x) -> ndarray`` (n × k), the exact Jacobian; finite differences when None.
    tol : float
        ``ftol``, ``xtol`` and ``gtol`` of :func:`scipy.optimize.least_squares`.

    Returns
    -------
    best : OptimizeResult or None
        The lowest final cost among the starts that end at finite values.
    costs : list of float
        Final cost of every start that ended finite.
    xs : list of ndarray
        Its end point, same order.
    """
    from scipy.optimize import least_squares

    best, costs, xs = None, [], []
    for x0 in starts:
        try:
            sol = least_squares(residual, x0, jac=jac if jac is not None else "2-point",
                                bounds=(lower, upper), loss=loss, f_scale=f_scale,
                                x_scale="jac", method="trf", max_nfev=max_nfev,
                                ftol=tol, xtol=tol, gtol=tol)
        except (ValueError, np.linalg.LinAlgError, FloatingPointError):
            continue
        if not np.all(np.isfinite(sol.x)) or not np.isfinite(sol.cost):
            continue
        costs.append(float(sol.cost))
        xs.append(sol.x.copy())
        if best is None or sol.cost < best.cost:
            best = sol
    return best, costs, xs


#: Residual value standing in for a sample the model cannot evaluate (keeps the fit inside).
BAD_RESIDUAL = 1e6


class _Problem:
    """The residual and its exact Jacobian of one fit, as functions of the free values x."""

    def __init__(self, model: Model, kin: Kinematics, cm: np.ndarray, reading,
                 free: Sequence[str], residual_fn=None):
        self.model, self.kin, self.cm, self.reading = model, kin, cm, reading
        self.free, self.residual_fn = list(free), residual_fn
        self.last = None  # (x, model, context) of the latest residual evaluation

    def make(self, x) -> Model:
        return self.model.with_params(**dict(zip(self.free, map(float, x))))

    def residual(self, x) -> np.ndarray:
        self.last = None
        try:
            m = self.make(x)
            if self.residual_fn is not None:
                r = self.residual_fn(m)
            else:
                reading, ctx = m.forward_with_context(self.kin, self.cm)
                r = reading - self.reading
                self.last = (np.array(x, dtype=float), m, ctx)
        except ParameterError:
            return np.full(len(self.kin), BAD_RESIDUAL)
        return np.where(np.isfinite(r), r, BAD_RESIDUAL)

    def jacobian(self, x) -> np.ndarray:
        """∂r/∂x from :meth:`Model.jacobian` (zero where the model cannot be evaluated).

        Reuses the evaluation of :meth:`residual` at the same x (the solver asks for
        the Jacobian where it has just evaluated the residual).
        """
        try:
            last = self.last
            if last is not None and np.array_equal(last[0], x):
                J = last[1].jacobian(self.kin, self.cm, self.free, context=last[2])
            else:
                J = self.make(x).jacobian(self.kin, self.cm, self.free)
        except ParameterError:
            return np.zeros((len(self.kin), len(self.free)))
        return np.where(np.isfinite(J), J, 0.0)

    @property
    def jac(self):
        """The Jacobian callable, or None (finite differences) for a custom residual."""
        return None if self.residual_fn is not None else self.jacobian


#: Fits from several starts on runs of at least this many samples screen the starts first.
SCREEN_MIN_SAMPLES = 8000
#: About this many samples (every k-th) in the screening run.
SCREEN_SAMPLES = 4000
#: End points of the screening refitted on the whole run, best first.
SCREEN_KEEP = 2
#: Tolerance of the screening fits (their end points only start the whole-run refits,
#: which converge to the default tolerance).
SCREEN_TOL = 1e-5
#: A screened end point other than the best is refitted only when its cost on the thinned
#: run is within this factor of the best's (a worse minimum by more stays worse on every
#: sample: the thinned run is every k-th sample of the same run).
SCREEN_MARGIN = 1.25


def _thinned(prob: _Problem, step: int) -> _Problem:
    """The same problem on every ``step``-th sample."""
    k = prob.kin
    kin = Kinematics(k.alpha_rad[::step], k.alpha_dot_rad_s[::step], k.alpha_ddot_rad_s2[::step],
                     None if k.time_s is None else k.time_s[::step])
    return _Problem(prob.model, kin, prob.cm[::step], prob.reading[::step], prob.free)


#: Two screened end points whose costs agree to this (relative) are the same fit: the same
#: minimum, or one the model reaches at several points (φ and φ + 360°, a parameter the
#: run does not determine); only one is refitted.
SCREEN_SAME_COST = 1e-7


def _screened(costs, xs, lo, hi) -> list[np.ndarray]:
    """The best distinct end points of a screening (at most ``SCREEN_KEEP``, best first).

    Distinct: apart in the parameters (1e-4 of the bounds' width) and in cost
    (``SCREEN_SAME_COST``); one worse than the best by more than
    ``SCREEN_MARGIN`` is left out.
    """
    width = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    keep: list[int] = []
    best = min(costs)
    for i in np.argsort(costs):
        if keep and costs[i] > SCREEN_MARGIN * best:
            break
        if all(np.max(np.abs(xs[i] - xs[j]) / width) > 1e-4
               and abs(costs[i] - costs[j]) > SCREEN_SAME_COST * max(costs[j], 1e-300)
               for j in keep):
            keep.append(int(i))
        if len(keep) == SCREEN_KEEP:
            break
    return [xs[i] for i in keep]


def _solve(prob: _Problem, x0s, lo, hi, *, loss: str, f_scale: float, warm_up: bool = False):
    """:func:`multistart` of ``prob``; on a long run with several starts, screened.

    Screening: every start is fitted on the run thinned to about
    ``SCREEN_SAMPLES`` samples, and only the best distinct end points
    (:func:`_screened`) are refitted on the whole run (a start that ends in
    the same minimum as a better one is not fitted twice on every sample).
    ``warm_up`` screens a single start too: most of its iterations are then
    taken on the thinned run. Returns as :func:`multistart`; the costs are
    those of the whole-run refits.
    """
    n = len(prob.kin)
    if (len(x0s) < (1 if warm_up else 2) or n < SCREEN_MIN_SAMPLES
            or prob.residual_fn is not None):
        return multistart(prob.residual, x0s, lo, hi, loss=loss, f_scale=f_scale, jac=prob.jac)
    sub = _thinned(prob, n // SCREEN_SAMPLES)
    _, costs, xs = multistart(sub.residual, x0s, lo, hi, loss=loss, f_scale=f_scale,
                              jac=sub.jac, tol=SCREEN_TOL)
    if not xs:
        return multistart(prob.residual, x0s, lo, hi, loss=loss, f_scale=f_scale, jac=prob.jac)
    return multistart(prob.residual, _screened(costs, xs, lo, hi), lo, hi, loss=loss,
                      f_scale=f_scale, jac=prob.jac)


def fit_bounds(specs, free, bounds) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper fit bounds (``bounds`` overriding the hard ones; open ends kept open).

    Parameters
    ----------
    specs : dict
        ``Model.parameter_specs()``.
    free : sequence of str
    bounds : dict or None
        ``name -> (lo, hi)`` overrides.

    Returns
    -------
    lower, upper : ndarray
    """
    lo = np.array([(bounds or {}).get(n, specs[n].bounds)[0] for n in free], dtype=float)
    hi = np.array([(bounds or {}).get(n, specs[n].bounds)[1] for n in free], dtype=float)
    hi = np.where([specs[n].upper_open for n in free], np.nextafter(hi, -np.inf) - 1e-9, hi)
    return lo, hi


def _start_points(model: Model, free, starts, lo, hi) -> list[np.ndarray]:
    """The starts as vectors, strictly inside finite bounds."""
    start_list = list(starts) if starts else [{}]
    x0s = [np.array([float(st.get(n, model.params[n])) for n in free]) for st in start_list]
    with np.errstate(invalid="ignore"):
        inner_lo = np.where(np.isfinite(lo), lo + 1e-12 * (np.abs(lo) + 1), -np.inf)
        inner_hi = np.where(np.isfinite(hi), hi - 1e-12 * (np.abs(hi) + 1), np.inf)
    return [np.clip(x, inner_lo, inner_hi) for x in x0s]


#: A free parameter is undetermined when it weighs more than this in a direction whose
#: eigenvalue is below ``NULL_EIGEN`` × the largest in the column-scaled JᵀJ, or below
#: ``PINV_RCOND`` × the largest in JᵀJ itself (the pseudo-inverse then drops it and would
#: report a zero-width interval).
NULL_WEIGHT = 1e-3
NULL_EIGEN = 1e-12
PINV_RCOND = 1e-15


def _null_weight(A: np.ndarray, tol: float) -> np.ndarray:
    """Whether each variable weighs more than ``NULL_WEIGHT`` in a null direction of A."""
    w, v = np.linalg.eigh(A)
    null = w < tol * max(float(w[-1]), 1e-300)
    return np.any(np.abs(v[:, null]) > NULL_WEIGHT, axis=1)


def undetermined_columns(J: np.ndarray) -> np.ndarray:
    """Which columns of J the fit does not determine to first order (bool per column).

    Parameters
    ----------
    J : ndarray
        The Jacobian at the fit (n × k).

    Returns
    -------
    ndarray of bool
        True for a zero or non-finite column, one (nearly) in the span of the
        others (a null direction of the column-scaled JᵀJ), or one the
        Gauss–Newton pseudo-inverse drops (a null direction of JᵀJ at its cutoff).
    """
    k = J.shape[1]
    norms = np.sqrt(np.einsum("ij,ij->j", J, J)) if J.size else np.zeros(k)
    out = ~(np.isfinite(norms) & (norms > 0))
    live = np.flatnonzero(~out)
    if live.size:
        Jl = J[:, live]
        A = Jl.T @ Jl
        out[live] = (_null_weight(A / np.outer(norms[live], norms[live]), NULL_EIGEN)
                     | _null_weight(A, PINV_RCOND))
    return out


def _covariance(J: np.ndarray, rss: float, n: int, neff: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Newton covariance σ² (JᵀJ)⁻¹ · n / n_eff and the correlation matrix."""
    k = J.shape[1]
    sigma2 = rss / max(n - k, 1)
    try:
        # the pseudo-inverse drops directions below numpy's cutoff, PINV_RCOND
        cov = np.linalg.pinv(J.T @ J) * sigma2 * (n / max(neff, 1.0))
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.nan)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    np.fill_diagonal(corr, 1.0)
    return cov, corr


def fit_model(model: Model, kin: Kinematics, muscle_torque_nm, reading_nm,
              free: Sequence[str], *, starts: Sequence[dict[str, float]] | None = None,
              loss: str = "linear", f_scale: float = 1.0, n_eff: float | None = None,
              bounds: dict[str, tuple[float, float]] | None = None,
              residual_fn=None, warm_up: bool = False, thorough: bool = False) -> FitResult:
    """Fit the ``free`` parameters of ``model`` to the readings.

    The Jacobian is exact (:meth:`Model.jacobian`); with ``residual_fn`` it is
    taken by finite differences. Several starts on a long run are screened on a
    thinned copy of the run first (:func:`_solve`).

    Parameters
    ----------
    model : Model
        Fixed parameters are taken from it; free ones start from its values
        (or from each dict of ``starts``).
    kin : Kinematics
    muscle_torque_nm, reading_nm : array_like
        Known muscle torque and measured reading, N·m.
    free : sequence of str
        Parameter names to fit.
    starts : sequence of dict, optional
        Several starting points; the lowest final cost wins.
    loss : str
        ``linear`` (least squares) or a robust loss of
        :func:`scipy.optimize.least_squares` (``soft_l1``, ``huber``, ``cauchy``).
    f_scale : float
        Residual scale of the robust loss, N·m.
    n_eff : float, optional
        Effective independent samples; estimated from the residuals when None.
    bounds : dict, optional
        Override the parameters' hard bounds.
    residual_fn : callable, optional
        ``residual_fn(model) -> residual array`` replacing forward − reading
        (used for fits of other observables, e.g. a limb-angle channel).
    warm_up : bool
        On a long run, fit a single start on the thinned run first too (a start
        far from the minimum then costs few iterations on every sample).
    thorough : bool
        Fit every start on every sample (no screening): the reference the
        screened fits are checked against.

    Returns
    -------
    FitResult

    Raises
    ------
    FitError
        If no start converges to finite values.
    ParameterError
        For an unknown free parameter.
    """
    specs = model.parameter_specs()
    for name in free:
        if name not in specs:
            raise ParameterError(f"cannot fit {name!r}: not a parameter of {model.spec}")
    cm = np.broadcast_to(np.asarray(muscle_torque_nm, dtype=float), (len(kin),))
    r_meas = np.asarray(reading_nm, dtype=float) if reading_nm is not None else None
    lo, hi = fit_bounds(specs, free, bounds)
    prob = _Problem(model, kin, cm, r_meas, free, residual_fn)
    x0s = _start_points(model, free, starts, lo, hi)
    if thorough:
        best, costs, _ = multistart(prob.residual, x0s, lo, hi, loss=loss, f_scale=f_scale,
                                    jac=prob.jac)
    else:
        best, costs, _ = _solve(prob, x0s, lo, hi, loss=loss, f_scale=f_scale, warm_up=warm_up)
    if best is None:
        raise FitError(f"fit of {', '.join(free)} did not converge from any start")
    return _result(prob, best, costs, n_eff, loss, max(len(list(starts or [])), 1))


def _result(prob: _Problem, best, costs: list[float], n_eff: float | None, loss: str,
            starts_tried: int) -> FitResult:
    """The :class:`FitResult` of the solver's best end point ``best`` of ``prob``."""
    free = prob.free
    res = prob.residual(best.x)
    n, k = res.size, len(free)
    rss = float(np.dot(res, res))
    neff = effective_sample_size(res) if n_eff is None else float(n_eff)
    J = np.asarray(best.jac, dtype=float)
    cov, corr = _covariance(J, rss, n, neff)
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    loose = undetermined_columns(J)
    sd = np.where(loose, np.nan, sd)
    aic, bic = information_criteria(rss, neff, k, n)
    return FitResult(
        model=prob.make(best.x), free=list(free),
        values={nm: float(v) for nm, v in zip(free, best.x)},
        stderr={nm: float(s) for nm, s in zip(free, sd)},
        covariance=cov, correlation=corr, residuals_nm=res,
        rms_nm=float(math.sqrt(rss / max(n, 1))), n=n, n_eff=neff, aic=aic, bic=bic,
        success=bool(best.success), message=str(best.message), nfev=int(best.nfev),
        starts_tried=starts_tried, all_costs=costs,
        jacobian=J if loss == "linear" else None,
        undetermined=[nm for nm, u in zip(free, loose) if u],
    )
