"""The one differentiator of isocorrect: a Savitzky–Golay derivative with zero lag.

Velocity → acceleration (and angle → velocity where a file has no velocity) everywhere
in isocorrect comes from :func:`derivative`: a local least-squares polynomial of degree
:data:`DERIVATIVE_ORDER` over a window of :data:`DERIVATIVE_WINDOW_S` seconds (the
number of samples follows the sampling rate), centred, so it has no lag. Stretches where
the signal is exactly constant (a rest, the commanded speed of an isokinetic phase) have
a zero derivative and no window reaches across their edges, so a ramp that starts from
rest gives no spike; so have the samples a caller knows to be still (the arm's angle not
changing, :func:`constant_stretches`), whatever the noise of the velocity there.
:func:`derivative_with_gain` also returns the noise gain of every sample, so the noise of
the result can be propagated, and :func:`derivative_truncation` the error its polynomial
leaves where the signal bends faster than the window (short ramps). See
``docs/physics.md`` (acceleration) and ``docs/uncertainty.md``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from isocorrect.signal.noise import robust_sd
from isocorrect.signal.smooth import fft_convolve_valid, savgol_centre_weights

#: Span of the derivative's window, s (31 samples at 1 kHz; never fewer than 7).
DERIVATIVE_WINDOW_S = 0.03
#: Degree of the local polynomial (exact for polynomials up to this degree).
DERIVATIVE_ORDER = 4
#: Fewest samples in the window whatever the sampling rate.
MIN_WINDOW = 5


def derivative_window(fs_hz: float, window_s: float | None = None,
                      order: int = DERIVATIVE_ORDER) -> int:
    """Samples of the derivative's window at ``fs_hz``: odd, at least ``order + 2``.

    Parameters
    ----------
    fs_hz : float
        Sampling rate, Hz.
    window_s : float, optional
        Span of the window, s (default :data:`DERIVATIVE_WINDOW_S`).
    order : int
        Degree of the local polynomial.

    Returns
    -------
    int
        ``round(window_s · fs_hz)`` made odd, at least :data:`MIN_WINDOW` and ``order + 2``
        (made odd); :data:`MIN_WINDOW` when the rate is not a positive number.
    """
    span = DERIVATIVE_WINDOW_S if window_s is None else float(window_s)
    smallest = max(MIN_WINDOW, order + 2) | 1
    if not (fs_hz > 0 and math.isfinite(fs_hz)) or not (span > 0 and math.isfinite(span)):
        return smallest
    return max(int(round(span * fs_hz)) | 1, smallest)


@functools.lru_cache(maxsize=128)
def _fit_weights(size: int, order: int) -> np.ndarray:
    """Row j: the weights of dp/dx at sample j of the least-squares polynomial of degree
    ``order`` through ``size`` samples at x = 0..size−1 (unit spacing)."""
    x = np.arange(size, dtype=float) - (size - 1) / 2.0
    X = np.vander(x, order + 1, increasing=True)
    dX = np.zeros_like(X)
    dX[:, 1:] = X[:, :-1] * np.arange(1, order + 1)
    return dX @ np.linalg.pinv(X)


def derivative_weights(window: int, order: int = DERIVATIVE_ORDER) -> np.ndarray:
    """Centre weights of the Savitzky–Golay derivative (unit sample spacing).

    ``Σ_k w_k x[i + k − window//2]`` is dx/di at the centre; divide by the sample
    spacing for dx/dt. The weights are antisymmetric, so the lag is zero.

    Parameters
    ----------
    window : int
        Samples (odd, more than ``order``).
    order : int
        Degree of the polynomial.

    Returns
    -------
    ndarray
        ``window`` weights.
    """
    window = int(window)
    if window % 2 == 0 or window <= order:
        raise ValueError(f"window {window} must be odd and more than the order {order}")
    return _fit_weights(window, int(order))[window // 2].copy()


def _constant_stretches(x: np.ndarray, min_run: int) -> np.ndarray:
    """True for samples of a run of at least ``min_run`` exactly equal values."""
    n = x.size
    out = np.zeros(n, bool)
    if n < 2:
        return out
    tol = 1e-9 * max(1.0, float(np.max(np.abs(x))))
    same = np.abs(np.diff(x)) <= tol
    edges = np.diff(np.concatenate(([0], same.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    long = ends - starts + 1 >= min_run  # e − s equal steps: e − s + 1 samples
    mark = np.zeros(n + 1, np.int64)
    np.add.at(mark, starts[long], 1)
    np.add.at(mark, ends[long] + 1, -1)
    return np.cumsum(mark[:n]) > 0


def constant_stretches(x, t, *, window_s: float | None = None,
                       order: int = DERIVATIVE_ORDER) -> np.ndarray:
    """Samples in a run of at least one derivative window of exactly equal values.

    Parameters
    ----------
    x, t : array_like
        Samples and their times, s (as :func:`derivative_with_gain`).
    window_s, order
        The derivative's window (:func:`derivative_window`).

    Returns
    -------
    ndarray of bool
        True where ``x`` is constant: e.g. for the arm's angle, where the arm is still.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return np.zeros(x.size, bool)
    step, _ = _spacing(np.asarray(t, dtype=float))
    return _constant_stretches(x, derivative_window(1.0 / step, window_s, order))


#: A velocity within this many noise SDs of the commanded speed is taken as that speed.
COMMANDED_TOLERANCE_SD = 3.0


def commanded_stretches(v, t, commanded, noise_sd: float, *, window_s: float | None = None,
                        order: int = DERIVATIVE_ORDER) -> np.ndarray:
    """Samples where a velocity holds its commanded (isokinetic) speed: α̈ = 0 there.

    Parameters
    ----------
    v : array_like
        Velocity (any unit).
    t : array_like
        Times, s.
    commanded : array_like
        The commanded speed per sample, same unit as ``v`` (its magnitude; 0 or NaN where
        none is commanded).
    noise_sd : float
        SD of the velocity's noise (:func:`derivative_noise_sd`).
    window_s, order
        The derivative's window (:func:`derivative_window`): shorter runs are left out.

    Returns
    -------
    ndarray of bool
        True in each run of at least a window of samples whose speed is within
        :data:`COMMANDED_TOLERANCE_SD` noise SDs of the commanded speed.
    """
    v = np.abs(np.asarray(v, dtype=float))
    c = np.abs(np.nan_to_num(np.asarray(commanded, dtype=float)))
    if v.size < 2:
        return np.zeros(v.size, bool)
    tol = COMMANDED_TOLERANCE_SD * noise_sd + 1e-9 * max(1.0, float(np.max(c)))
    near = (c > 0) & (np.abs(v - c) <= tol)
    step, _ = _spacing(np.asarray(t, dtype=float))
    # runs of True in `near`, at least a window long
    return _constant_stretches(np.where(near, 0.0, np.arange(v.size) + 1.0),
                               derivative_window(1.0 / step, window_s, order)) & near


def _pieces(n: int, flat: np.ndarray, gaps: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every stretch to differentiate on its own: the runs between
    constant stretches, each with the edge sample of its constant neighbours (a ramp
    starts where the rest ends), split at gaps in the time axis."""
    out = []
    edges = np.diff(np.concatenate(([0], (~flat).astype(np.int8), [0])))
    gap_at = np.flatnonzero(gaps) + 1  # a gap between samples c − 1 and c
    for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
        s, e = max(s - 1, 0), min(e + 1, n)
        cuts = gap_at[np.searchsorted(gap_at, s, side="right"):np.searchsorted(gap_at, e)]
        bounds = [s, *cuts.tolist(), e]
        out.extend((a, b) for a, b in zip(bounds[:-1], bounds[1:]))
    return out


def _piece(x: np.ndarray, window: int, order: int,
           deg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Derivative per unit sample of one stretch and each sample's Σ w²: centre weights
    inside, the one-sided fits of the first and last window at the ends (degree ``deg``
    when given, else ``order`` as far as the window allows)."""
    n = x.size
    if n < 2:
        return np.zeros(n), np.zeros(n)
    size = min(window, n)
    if deg is None:
        deg = min(order, size - 2) if size >= 4 else 1
    fit = _fit_weights(size, deg)
    d = np.empty(n)
    g = np.empty(n)
    half = size // 2
    if n > size:
        w = fit[half]
        # long windows (fast sampling) by FFT, as the smoother does
        d[half:n - (size - 1 - half)] = (fft_convolve_valid(x, w[::-1])
                                         if size > 48 and n > 8 * size
                                         and np.isfinite(x).all()
                                         else np.convolve(x, w[::-1], mode="valid"))
        g[half:n - (size - 1 - half)] = float(w @ w)
    d[:half] = fit[:half] @ x[:size]
    g[:half] = np.sum(fit[:half] ** 2, axis=1)
    tail = size - half if n > size else size - half
    start = n - tail
    d[start:] = fit[half:] @ x[n - size:]
    g[start:] = np.sum(fit[half:] ** 2, axis=1)
    return d, g


def _spacing(t: np.ndarray) -> tuple[float, np.ndarray]:
    """The median sample spacing, s (1 when it is not positive), and where the time axis
    has a gap (> 1.5 spacings)."""
    dt = np.diff(t)
    step = float(np.median(dt)) if dt.size else 1.0
    if not (step > 0 and math.isfinite(step)):  # no time axis to speak of: per sample
        step = 1.0
    return step, dt > 1.5 * step


def derivative_with_gain(x, t, *, window_s: float | None = None, order: int = DERIVATIVE_ORDER,
                         still=None) -> tuple[np.ndarray, np.ndarray]:
    """dx/dt and its noise gain per sample, so that Var(dx/dt) = gain · Var(noise of x).

    Parameters
    ----------
    x : array_like
        Samples (finite).
    t : array_like
        Strictly increasing times, s; the spacing is taken as regular (its median)
        between gaps of more than 1.5 spacings, where the signal is cut.
    window_s : float, optional
        Window span, s (default :data:`DERIVATIVE_WINDOW_S`; samples:
        :func:`derivative_window`).
    order : int
        Degree of the local polynomial (exact for polynomials up to it).
    still : array_like of bool, optional
        Samples known to have a zero derivative (the arm still: its angle constant,
        :func:`constant_stretches`); treated as a constant stretch.

    Returns
    -------
    (ndarray, ndarray)
        The derivative (units of x per s, zero lag) and the gain Σ w²/Δt², s⁻², for white
        noise in x; zero in a stretch of constant x (at least a window of equal
        samples: its derivative is zero exactly).

    Raises
    ------
    ValueError
        If ``x`` and ``t`` differ in length.
    """
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    if x.shape != t.shape:
        raise ValueError(f"{x.size} samples but {t.size} times")
    n = x.size
    d, g = np.zeros(n), np.zeros(n)
    if n < 2:
        return d, g
    step, gaps = _spacing(t)
    window = derivative_window(1.0 / step, window_s, order)
    flat = _flat(x, window, still)
    for a, b in _pieces(n, flat, gaps):
        da, ga = _piece(x[a:b], window, order)
        d[a:b] = da / step
        g[a:b] = ga / step ** 2
    return d, g


def _flat(x: np.ndarray, window: int, still) -> np.ndarray:
    """Constant stretches of ``x``, and the samples the caller knows to be still."""
    flat = _constant_stretches(x, window)
    if still is not None:
        flat |= np.asarray(still, dtype=bool)
    return flat


def derivative(x, t, *, window_s: float | None = None, order: int = DERIVATIVE_ORDER,
               still=None) -> np.ndarray:
    """dx/dt by the Savitzky–Golay derivative (:func:`derivative_with_gain`, value only)."""
    return derivative_with_gain(x, t, window_s=window_s, order=order, still=still)[0]


#: A difference between the two fits counts as truncation beyond this many of its noise
#: SDs (below it, the noise the bounds already hold may explain it).
TRUNCATION_SIGNIFICANCE_SD = 3.0


def _piece_truncation(x: np.ndarray, window: int, order: int, noise_sd: float) -> np.ndarray:
    """|d − d'| per sample of one stretch (per unit sample), d' the fit two degrees higher
    over the same window (two lower where the window is too short for it), where the
    difference exceeds :data:`TRUNCATION_SIGNIFICANCE_SD` of the noise it carries (the
    noise's part then taken out of its square), else 0. A stretch shorter than the
    shortest window of ``order`` (a ramp of a few samples) cannot be followed by any fit:
    its derivative is uncertain by at least its own size."""
    n = x.size
    if n < 2:
        return np.zeros(n)
    size = min(window, n)
    deg = min(order, size - 2) if size >= 4 else 1
    d, g = _piece(x, size, order)
    if size > deg + 2:  # the fit two degrees higher: a fraction of the truncation left
        d_alt, g_alt = _piece(x, size, order, deg + 2)
    else:
        d_alt, g_alt = _piece(x, size, order, max(deg - 2, 1))
    diff = d - d_alt
    var = noise_sd ** 2 * np.abs(g_alt - g)  # nested least squares: Var of the difference
    big = diff ** 2 > TRUNCATION_SIGNIFICANCE_SD ** 2 * var
    u = np.where(big, np.sqrt(np.maximum(diff ** 2 - var, 0.0)), 0.0)
    if n < ((order + 2) | 1):
        u = np.maximum(u, np.abs(d))
    return u


def derivative_truncation(x, t, *, window_s: float | None = None,
                          order: int = DERIVATIVE_ORDER, still=None,
                          noise_sd: float = 0.0) -> np.ndarray:
    """Truncation error of :func:`derivative` per sample: what its polynomial cannot follow.

    A stretch shorter than the window (a short acceleration ramp) or a signal that bends
    faster than the window's polynomial leaves an error no noise gain holds. The fit two
    degrees higher over the same samples keeps only a small part of that error (the
    degree-4 fit's error comes from the 6th-derivative term the degree-6 fit follows), so
    their difference estimates it. A difference within :data:`TRUNCATION_SIGNIFICANCE_SD`
    of the noise it carries (from ``noise_sd``; nested least squares: the variance of the
    difference is the difference of the variances) is left out, and the noise's share is
    taken out of a larger one: the noise is in the bounds already. A stretch shorter than
    the shortest window (a ramp of a few samples) is uncertain by its derivative's own size.

    Parameters
    ----------
    x, t, window_s, order, still
        As :func:`derivative_with_gain`.
    noise_sd : float
        SD of the white noise in ``x`` (:func:`derivative_noise_sd`).

    Returns
    -------
    ndarray
        The error's size, units of x per s: zero in constant stretches and wherever the
        polynomial follows the signal within its noise.
    """
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    n = x.size
    u = np.zeros(n)
    if n < 2 or x.shape != t.shape:
        return u
    step, gaps = _spacing(t)
    window = derivative_window(1.0 / step, window_s, order)
    for a, b in _pieces(n, _flat(x, window, still), gaps):
        u[a:b] = _piece_truncation(x[a:b], window, order, float(noise_sd)) / step
    return u


def derivative_noise_sd(x, t, *, window_s: float | None = None, order: int = DERIVATIVE_ORDER,
                        still=None) -> float:
    """SD of the white noise in ``x``, from its residual about the same local polynomial.

    The residual x − S(x) of the Savitzky–Golay smooth S over the derivative's window has
    variance σ² (1 − h₀) (h₀ the smoother's centre weight); its robust SD over the samples
    that are not in a constant stretch (nor ``still``), divided by √(1 − h₀), is σ.

    Returns
    -------
    float
        σ, units of x; 0 when every sample is in a constant stretch or too few remain.
    """
    x = np.asarray(x, dtype=float)
    t = np.asarray(t, dtype=float)
    if x.size < 2:
        return 0.0
    step, gaps = _spacing(t)
    window = derivative_window(1.0 / step, window_s, order)
    if window <= order + 1:
        return 0.0
    h = savgol_centre_weights(window, order)
    flat = _flat(x, window, still)
    resid = []
    for a, b in _pieces(x.size, flat, gaps):
        if b - a >= window:
            resid.append(x[a + window // 2: b - window // 2]
                         - np.convolve(x[a:b], h[::-1], mode="valid"))
    r = np.concatenate(resid) if resid else np.zeros(0)
    if r.size < 10:
        return 0.0
    return robust_sd(r) / math.sqrt(1.0 - float(h[window // 2]))


__all__ = ["derivative", "derivative_with_gain", "derivative_noise_sd", "derivative_weights",
           "derivative_truncation", "TRUNCATION_SIGNIFICANCE_SD",
           "constant_stretches", "commanded_stretches", "COMMANDED_TOLERANCE_SD",
           "derivative_window", "DERIVATIVE_WINDOW_S", "DERIVATIVE_ORDER", "MIN_WINDOW"]
