"""Covariance of fitted parameters that stays honest with correlated residuals.

Two estimates (docs/calibration-file.md describes what a calibration records):

effective sample size
    Gauss–Newton ``σ² (JᵀJ)⁻¹`` with σ² = RSS / (n − k), inflated by
    n / n_eff, n_eff = Σ_runs n_eff(run), each run's n_eff from the
    autocorrelation of its residuals in time order
    (:func:`isocorrect.signal.noise.effective_sample_size`).
moving-block bootstrap
    Residuals of each run are resampled in moving blocks of
    L = max(⌈2τ⌉, ⌈n^(1/3)⌉) samples (τ = n / n_eff), added back to the fitted
    values and refitted; the covariance is that of the refits.

Robust losses: the covariance uses only samples whose residual is within
3 robust SDs (1.4826 · MAD).

References
----------
Künsch, H. R. (1989). The jackknife and the bootstrap for general stationary
observations. Ann. Statist. 17, 1217–1241.
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.signal.noise import effective_sample_size, robust_sd

#: z of a two-sided 95 % normal interval.
Z95 = 1.959963984540054


def runs_n_eff(residuals: np.ndarray, run: np.ndarray) -> tuple[float, list[float]]:
    """Σ over runs of the effective sample size of each run's residuals (time order)."""
    per = [effective_sample_size(residuals[run == k]) for k in np.unique(run)]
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


def numeric_jacobian(residual, x: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of ``residual(x)`` (n × k); one-sided at a lower bound."""
    x = np.asarray(x, float)
    cols = []
    for j in range(x.size):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        if lower[j] > xm[j]:  # one-sided at a bound (E = 0)
            xm[j] = x[j]
            cols.append((residual(xp) - residual(xm)) / h)
        else:
            cols.append((residual(xp) - residual(xm)) / (2 * h))
    return np.column_stack(cols)


def ess_covariance(residual, x: np.ndarray, run: np.ndarray, lower: np.ndarray,
                   loss: str = "linear") -> tuple[np.ndarray, float]:
    """Covariance of θ̂ from the Jacobian of ``residual`` at ``x``, inflated by n / n_eff.

    Returns
    -------
    cov : ndarray (k, k)
    n_eff : float
    """
    res = residual(x)
    keep = inlier_mask(res, loss)
    J = numeric_jacobian(residual, x, lower)[keep]
    r = res[keep]
    n, k = r.size, x.size
    n_eff, _ = runs_n_eff(r, run[keep])
    sigma2 = float(r @ r) / max(n - k, 1)
    return np.linalg.pinv(J.T @ J) * sigma2 * (n / max(n_eff, 1.0)), n_eff


def block_length(n: int, n_eff: float) -> int:
    """Moving-block length: ⌈2τ⌉ with τ = n / n_eff, at least ⌈n^(1/3)⌉, at most n."""
    tau = n / max(n_eff, 1.0)
    return int(min(n, max(math.ceil(2 * tau), math.ceil(n ** (1 / 3)), 1)))


def block_bootstrap_covariance(fitted: np.ndarray, residual_obs: np.ndarray, run: np.ndarray,
                               refit, x: np.ndarray, *, n_boot: int = 200, seed: int = 0,
                               unwrap=None):
    """Covariance of θ̂ by a moving-block residual bootstrap (see module docstring).

    Parameters
    ----------
    fitted : ndarray
        The fitted observable at θ̂.
    residual_obs : ndarray
        observed − fitted.
    run : ndarray
        Run index of each sample (blocks never cross runs).
    refit : callable
        ``refit(observed) -> θ`` (raises on a failed refit, which is dropped).
    x : ndarray
        θ̂.
    unwrap : callable, optional
        ``unwrap(draw, x) -> draw`` (e.g. φ brought next to the estimate).

    Returns
    -------
    cov : ndarray (k, k)
    draws : ndarray (n_ok, k)
    block_lengths : list of int
    """
    rng = np.random.default_rng(seed)
    runs = [np.flatnonzero(run == k) for k in np.unique(run)]
    lengths = [block_length(idx.size, effective_sample_size(residual_obs[idx])) for idx in runs]
    draws = []
    for _ in range(n_boot):
        new = np.empty_like(residual_obs)
        for idx, L in zip(runs, lengths):
            n = idx.size
            starts = rng.integers(0, n - L + 1, math.ceil(n / L))
            pick = (starts[:, None] + np.arange(L)[None, :]).ravel()[:n]
            new[idx] = residual_obs[idx][pick]
        try:
            d = np.asarray(refit(fitted + new), float).copy()
        except Exception:  # noqa: BLE001 - a failed refit is dropped, and counted
            continue
        draws.append(d if unwrap is None else unwrap(d, x))
    draws = np.array(draws)
    cov = np.cov(draws.T) if len(draws) > 2 else np.full((x.size, x.size), np.nan)
    return np.atleast_2d(cov), draws, lengths


__all__ = ["Z95", "runs_n_eff", "inlier_mask", "numeric_jacobian", "ess_covariance",
           "block_length", "block_bootstrap_covariance"]
