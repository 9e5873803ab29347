"""Cross-validated error of a fitted model on held-out repetitions.

Folds are whole repetitions (:meth:`Run.folds`). Two estimates:

- :func:`cross_validated_rms` refits the model on each fold's training
  repetitions and evaluates it on the held-out one (what a decision rests on);
- :func:`linearised_cv_rms` takes, for each fold, one Gauss–Newton step from
  the whole-run fit on the training samples, ``δ = −(J_Tᵀ J_T)⁻¹ J_Tᵀ r_T``
  (bounds active at the fit stay active), and the held-out residual
  ``r_H + J_H δ``: no model evaluation, for a candidate the error does not decide.

docs/commands/diagnose.md says which one each row shows.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from isocorrect.diagnose.compare import finite_bounds, fit_run
from isocorrect.diagnose.run import Run
from isocorrect.errors import FitError
from isocorrect.fit.leastsq import fit_bounds
from isocorrect.physics.model import Model


def cross_validated_rms(run: Run, model: Model, free: Sequence[str], start: dict[str, float],
                        folds: np.ndarray, *, thorough: bool = False) -> float:
    """RMS of held-out residuals, each fold fitted on the others (blocked by repetition).

    Parameters
    ----------
    run : Run
    model : Model
    free : sequence of str
    start : dict
        The whole-run fit's values, the start of every fold's fit.
    folds : ndarray
        Fold of each sample (−1: in no fold, always trained on).
    thorough : bool
        As :func:`isocorrect.fit.leastsq.fit_model`.

    Returns
    -------
    float
        NaN when the run has fewer than two folds or a fold's fit fails.
    """
    ids = np.unique(folds[folds >= 0])
    if ids.size < 2:
        return float("nan")
    sq = 0.0
    count = 0
    for f in ids:
        test = folds == f
        train = ~test
        sub = run.subset(train)
        try:
            fit = fit_run(sub, model, free, n_eff=float(np.count_nonzero(train)),
                          starts=[start], thorough=thorough) if free else None
        except FitError:
            return float("nan")
        m = fit.model if fit is not None else model
        held = run.subset(test)
        e = m.forward(held.kin, held.reference_nm) - held.reading_nm
        sq += float(np.dot(e, e))
        count += e.size
    return math.sqrt(sq / max(count, 1))


def _bounded_step(G: np.ndarray, g: np.ndarray, x: np.ndarray, lo: np.ndarray,
                  hi: np.ndarray) -> np.ndarray:
    """δ minimising ‖r + J δ‖² (normal equations G δ = −g) with x + δ inside [lo, hi].

    A parameter the unconstrained step would carry past a bound is held at that
    bound and the others solved again (at most once per parameter).
    """
    k = x.size
    held = np.zeros(k, bool)
    d = np.zeros(k)
    for _ in range(k + 1):
        live = ~held
        rhs = -(g[live] + G[np.ix_(live, ~live)] @ d[~live])
        scale = np.sqrt(np.where(np.diag(G)[live] > 0, np.diag(G)[live], 1.0))
        A = G[np.ix_(live, live)] / np.outer(scale, scale)
        d[live] = np.linalg.lstsq(A, rhs / scale, rcond=1e-12)[0] / scale
        out = live & ((x + d < lo) | (x + d > hi))
        if not np.any(out):
            break
        d[out] = np.clip(x + d, lo, hi)[out] - x[out]
        held |= out
    return d


def linearised_cv_rms(fit, folds: np.ndarray) -> float:
    """Cross-validated RMS by one Gauss–Newton step per fold from the whole-run fit.

    Parameters
    ----------
    fit : FitResult
        A least-squares fit carrying its Jacobian (``fit.jacobian``).
    folds : ndarray
        As :func:`cross_validated_rms`.

    Returns
    -------
    float
        NaN when the run has fewer than two folds or the fit has no Jacobian.
    """
    ids = np.unique(folds[folds >= 0])
    r = np.asarray(fit.residuals_nm, float)
    if ids.size < 2:
        return float("nan")
    if not fit.free:
        held = folds >= 0
        return math.sqrt(float(np.dot(r[held], r[held])) / max(np.count_nonzero(held), 1))
    J = fit.jacobian
    if J is None:
        return float("nan")
    x = np.array([fit.values[n] for n in fit.free], float)
    lo, hi = fit_bounds(fit.model.parameter_specs(), fit.free,
                        finite_bounds(fit.model, fit.free))
    G_all, g_all = J.T @ J, J.T @ r
    sq, count = 0.0, 0
    for f in ids:
        test = folds == f
        Jh, rh = J[test], r[test]
        d = _bounded_step(G_all - Jh.T @ Jh, g_all - Jh.T @ rh, x, lo, hi)
        e = rh + Jh @ d
        sq += float(np.dot(e, e))
        count += e.size
    return math.sqrt(sq / max(count, 1))


__all__ = ["cross_validated_rms", "linearised_cv_rms"]
