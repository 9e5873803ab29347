"""Uncertainty of calibration fits that stays honest with correlated residuals.

Two estimates of the covariance of the fitted parameters θ:

effective sample size (default)
    Gauss–Newton ``σ² (JᵀJ)⁻¹`` with σ² = RSS / (n − k), inflated by
    n / n_eff, where n_eff = Σ_runs n_eff(run) and each run's n_eff comes from
    the autocorrelation of its residuals in time order
    (:func:`isocorrect.fit.leastsq.effective_sample_size`, Geyer's initial
    positive sequence). This is the sandwich variance for noise whose
    correlation time is short against the time over which the regressors
    change (holds of seconds, noise filtered at ≥ 5 Hz).
moving-block bootstrap
    Residuals of each run are resampled in moving blocks of length
    L = max(⌈2τ⌉, ⌈n^(1/3)⌉) samples, τ = n / n_eff the integrated
    autocorrelation time of that run's residuals (so a block spans several
    correlation times), added back to the fitted values, and the fit repeated
    from the estimate. The covariance is that of the refits; φ differences
    are wrapped to (−π, π].

Intervals are normal, ``θ̂ ± z₀.₉₇₅ · se``. Robust losses: the covariance
uses only samples whose residual is within 3 robust SDs (1.4826 · MAD).

References
----------
Künsch, H. R. (1989). The jackknife and the bootstrap for general stationary
observations. Ann. Statist. 17, 1217–1241.
Geyer, C. J. (1992). Practical Markov chain Monte Carlo. Statist. Sci. 7, 473–483.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.calibrate.methods import Problem, numeric_jacobian, solve, wrap_rad
from isocorrect.fit.leastsq import effective_sample_size
from isocorrect.signal.noise import robust_sd

Z95 = 1.959963984540054


def runs_n_eff(residuals: np.ndarray, run: np.ndarray) -> tuple[float, list[float]]:
    """Σ over runs of the effective sample size of each run's residuals (time order)."""
    per = []
    for k in np.unique(run):
        per.append(effective_sample_size(residuals[run == k]))
    return float(sum(per)), per


def inlier_mask(residuals: np.ndarray, loss: str) -> np.ndarray:
    """All samples for least squares; |r − med| ≤ 3 · 1.4826 · MAD for robust losses."""
    if loss == "linear":
        return np.ones(residuals.size, bool)
    med = np.median(residuals)
    mad = robust_sd(residuals)
    if mad == 0:
        return np.ones(residuals.size, bool)
    return np.abs(residuals - med) <= 3 * mad


def ess_covariance(problem: Problem, x: np.ndarray, run: np.ndarray, loss: str = "linear"):
    """Covariance of θ̂ from the Jacobian, inflated by n / n_eff.

    Returns
    -------
    cov : ndarray (k, k)
    n_eff : float
    """
    res = problem.residual(x)
    keep = inlier_mask(res, loss)
    J = numeric_jacobian(problem, x)[keep]
    r = res[keep]
    n, k = r.size, x.size
    n_eff, _ = runs_n_eff(r, run[keep])
    sigma2 = float(r @ r) / max(n - k, 1)
    cov = np.linalg.pinv(J.T @ J) * sigma2 * (n / max(n_eff, 1.0))
    return cov, n_eff


def block_length(n: int, n_eff: float) -> int:
    """Moving-block length: ⌈2τ⌉ with τ = n / n_eff, at least ⌈n^(1/3)⌉, at most n."""
    tau = n / max(n_eff, 1.0)
    return int(min(n, max(math.ceil(2 * tau), math.ceil(n ** (1 / 3)), 1)))


def block_bootstrap_covariance(problem: Problem, x: np.ndarray, run: np.ndarray, *,
                               n_boot: int = 200, seed: int = 0, loss: str = "linear",
                               f_scale: float = 1.0):
    """Covariance of θ̂ by a moving-block residual bootstrap (see module docstring).

    Returns
    -------
    cov : ndarray (k, k)
    draws : ndarray (n_ok, k)
        The refitted parameters (φ unwrapped around the estimate).
    block_lengths : list of int
    """
    rng = np.random.default_rng(seed)
    fitted = problem.model_values(x)
    res = -problem.residual(x)  # observed − model: observed* = fitted + resampled res
    runs = [np.flatnonzero(run == k) for k in np.unique(run)]
    lengths = []
    for idx in runs:
        lengths.append(block_length(idx.size, effective_sample_size(res[idx])))
    draws = []
    for _ in range(n_boot):
        new = np.empty_like(res)
        for idx, L in zip(runs, lengths):
            n = idx.size
            nb = math.ceil(n / L)
            starts = rng.integers(0, n - L + 1, nb)
            pick = (starts[:, None] + np.arange(L)[None, :]).ravel()[:n]
            new[idx] = res[idx][pick]
        obs = fitted + new

        def resid(xx, obs=obs):
            return problem.residual(xx, obs=obs)

        boot = Problem(problem.method, problem.names, resid, problem.model_values, obs,
                       x, problem.lower, problem.upper, problem.unit)
        try:
            sol = solve(boot, [x], loss=loss, f_scale=f_scale)
        except Exception:  # a failed refit is dropped, and counted
            continue
        d = sol.x.copy()
        d[1] = x[1] + wrap_rad(d[1] - x[1])
        draws.append(d)
    draws = np.array(draws)
    cov = np.cov(draws.T) if len(draws) > 2 else np.full((x.size, x.size), np.nan)
    return np.atleast_2d(cov), draws, lengths
