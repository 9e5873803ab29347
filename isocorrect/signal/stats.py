"""Robust statistics of a series: its median, robust SD, autocorrelation and effective size.

The one copy in isocorrect of the robust SD (1.4826 × MAD), the autocorrelation of a
series and the effective number of independent samples it implies. See
``docs/uncertainty.md`` (sensor noise).
"""

from __future__ import annotations

import math

import numpy as np


def median(x) -> float:
    """The median of all values of ``x``: :func:`numpy.median` to the last bit, with less
    overhead (the order statistics by one partition).

    Parameters
    ----------
    x : array_like

    Returns
    -------
    float
        NaN when ``x`` is empty or holds a NaN.
    """
    v = np.asarray(x).ravel()
    if v.dtype.kind != "f":
        v = v.astype(float)
    n = v.size
    if n == 0:
        return float("nan")
    k = n // 2
    part = np.partition(v, [k - 1, k, n - 1] if n % 2 == 0 else [k, n - 1])
    if math.isnan(part[-1]):
        return float("nan")
    # numpy.median's mean of the middle one or two: a sum from 0.0 (so -0.0 becomes 0.0)
    return float(np.add.reduce(part[k - 1 + n % 2: k + 1]) / (2 - n % 2))


def piece_medians(values: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """:func:`median` of each consecutive piece of ``values``, all at once, to the last bit.

    Parameters
    ----------
    values : ndarray
        The pieces one after the other (finite values).
    lengths : ndarray of int
        Each piece's length (at least 1).

    Returns
    -------
    ndarray
        One median per piece.
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    z = np.empty(values.size, dtype=complex)  # (piece, value), ordered lexicographically
    z.real = np.repeat(np.arange(lengths.size), lengths)
    z.imag = values
    v = np.sort(z).imag
    first = np.concatenate(([0], np.cumsum(lengths)[:-1]))
    k = lengths // 2
    hi = v[first + k]
    lo = v[first + np.maximum(k - 1, 0)]
    # numpy.median's mean of the middle one or two: a sum from 0.0 (so -0.0 becomes 0.0)
    return np.where(lengths % 2 == 1, hi + 0.0, (lo + 0.0 + hi) / 2.0)


def centred_pieces(pieces) -> tuple[list[np.ndarray], np.ndarray]:
    """Each piece less its median, and its :func:`robust_sd`, all pieces at once.

    Parameters
    ----------
    pieces : list of ndarray
        Finite values, at least one per piece.

    Returns
    -------
    (centred, sd) : list of ndarray, ndarray
        ``p - median(p)`` and ``robust_sd(p)`` of every piece ``p``, to the last bit.
    """
    if len(pieces) <= 4 or sum(p.size for p in pieces) > 256 * len(pieces):  # a few long ones
        res = [p - median(p) for p in pieces]
        return res, np.array([robust_sd(x) for x in res])
    lengths = np.array([p.size for p in pieces], dtype=np.int64)
    values = np.concatenate(pieces)
    res = values - np.repeat(piece_medians(values, lengths), lengths)
    dev = np.abs(res - np.repeat(piece_medians(res, lengths), lengths))
    sd = 1.4826 * piece_medians(dev, lengths)
    ends = np.cumsum(lengths).tolist()
    return [res[a:b] for a, b in zip([0] + ends[:-1], ends)], sd


def robust_sd(x: np.ndarray) -> float:
    """Robust SD: 1.4826 × the median absolute deviation from the median.

    Parameters
    ----------
    x : array_like
        Any values (all of them, flattened).

    Returns
    -------
    float
        The SD of a normal sample, robust to a minority of outliers; NaN for no values or
        a NaN among them.
    """
    v = np.asarray(x)
    return 1.4826 * median(np.abs(v - median(v)))


def autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """Autocorrelation ρ_0..ρ_max_lag of a series (FFT, biased estimator).

    Parameters
    ----------
    x : ndarray
        The series (finite values).
    max_lag : int

    Returns
    -------
    ndarray
        ρ_k, ρ_0 = 1; ``[1.0]`` alone for a constant series or fewer than 4 samples.
    """
    n = x.size
    x = x - np.add.reduce(x) / n  # = x.mean(), without its overhead
    var = float(np.dot(x, x)) / n
    if var == 0 or n < 4:
        return np.ones(1)
    nfft = 1 << int(math.ceil(math.log2(2 * n)))
    f = np.fft.rfft(x, nfft)
    return np.fft.irfft(f * np.conj(f), nfft)[: max_lag + 1] / (n * var)


def effective_sample_size(residuals: np.ndarray, max_lag: int | None = None) -> float:
    """Effective number of independent samples of a correlated series.

    n_eff = n / (1 + 2 Σ_k ρ_k), summing the autocorrelation ρ_k until it first
    drops below zero (initial positive sequence), capped to [1, n].

    Parameters
    ----------
    residuals : ndarray
        A series, e.g. fit residuals in time order (non-finite values left out).
    max_lag : int, optional
        Largest lag considered (default n // 4).

    Returns
    -------
    float

    References
    ----------
    Geyer, C. J. (1992). Practical Markov chain Monte Carlo. Statist. Sci. 7, 473–483.
    """
    r = np.asarray(residuals, dtype=float)
    r = r[np.isfinite(r)]
    n = r.size
    if n < 4:
        return float(max(n, 1))
    c = r - r.mean()
    if float(np.dot(c, c)) / n == 0:
        return float(n)
    max_lag = max_lag or n // 4
    acf = autocorrelation(r, max_lag)
    tau = 1.0
    for k in range(1, max_lag + 1):
        if acf[k] <= 0:
            break
        tau += 2.0 * acf[k]
    return float(min(max(n / tau, 1.0), n))


__all__ = ["median", "piece_medians", "centred_pieces", "robust_sd", "autocorrelation",
           "effective_sample_size"]
