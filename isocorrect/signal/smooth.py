"""Smoothing: Savitzky–Golay weights and their slope, moving averages, running maxima.

The one copy of these filters in isocorrect: the noise estimate (:mod:`.noise`), the
peak smooth of the movement outcomes and the segmentation all use them.
See ``docs/physics.md`` (outcomes) for how the peak smooth is chosen.
"""

from __future__ import annotations

import functools

import numpy as np

def savgol_centre_weights(window: int, order: int) -> np.ndarray:
    """Savitzky–Golay smoothing weights (centre point of a least-squares polynomial).

    The row of the hat matrix X (XᵀX)⁻¹ Xᵀ for the centre sample of a window of
    ``window`` (odd) samples and a polynomial of degree ``order``.
    """
    return _savgol_centre_weights(int(window), int(order)).copy()

@functools.lru_cache(maxsize=64)
def _savgol_centre_weights(window: int, order: int) -> np.ndarray:
    half = window // 2
    x = np.arange(-half, half + 1, dtype=float)
    X = np.vander(x, order + 1, increasing=True)
    return X[half] @ np.linalg.pinv(X)

def savgol_slope_weights(window: int, order: int = 3) -> np.ndarray:
    """Weights of the central difference (S[i+1] − S[i−1]) / 2 of a Savitzky–Golay smooth S.

    Parameters
    ----------
    window : int
        Samples of the smooth (made odd); 4 or fewer: no smoothing (S is the signal).
    order : int
        Polynomial degree.

    Returns
    -------
    ndarray
        ``window + 2`` weights on the samples around the centre.
    """
    window = int(window) | 1
    h = savgol_centre_weights(window, order) if window > order + 1 else np.ones(1)
    hp = np.concatenate(([0.0, 0.0], h, [0.0, 0.0]))
    return 0.5 * (hp[2:] - hp[:-2])

def fft_convolve_valid(x: np.ndarray, k: np.ndarray, x_fft=None) -> np.ndarray:
    """``np.convolve(x, k, mode="valid")`` through the FFT (same numbers to rounding).

    ``x_fft``: ``(size, rfft(x, size))`` from an earlier call with a kernel at least as
    long, to transform ``x`` once for several kernels.
    """
    n = x.size + k.size - 1
    if x_fft is None or x_fft[0] < n:
        size = 1 << (n - 1).bit_length()
        x_fft = (size, np.fft.rfft(x, size))
    size, xf = x_fft
    full = np.fft.irfft(xf * np.fft.rfft(k, size), size)[:n]
    return full[k.size - 1: x.size]

def running_max(x: np.ndarray, size: int) -> np.ndarray:
    """Maximum of ``x`` over a centred window of ``size`` (odd) samples, edges repeated.

    Van Herk / Gil–Werman: block-wise running maxima from both sides, O(n).
    """
    half = size // 2
    xp = np.pad(x, (half, half), mode="edge")
    m = -(-xp.size // size) * size
    xp = np.pad(xp, (0, m - xp.size), mode="edge").reshape(-1, size)
    prefix = np.maximum.accumulate(xp, axis=1).ravel()
    suffix = np.maximum.accumulate(xp[:, ::-1], axis=1)[:, ::-1].ravel()
    return np.maximum(suffix[:x.size], prefix[size - 1: size - 1 + x.size])

def savgol_residual(r: np.ndarray, w: int, order: int, r_fft=None) -> tuple[np.ndarray, float]:
    """``R − SG(R)`` at the samples a full window covers, and the smoother's centre weight.

    ``r_fft``: ``(size, rfft(r, size))`` to reuse (:func:`fft_convolve_valid`).
    """
    h = savgol_centre_weights(w, order)
    # long windows (fast sampling) by FFT, O(n log n); not with a NaN, which an FFT
    # would spread over every sample
    if w > 48 and r.size > 8 * w and (r_fft is not None or np.isfinite(r).all()):
        smooth = fft_convolve_valid(r, h[::-1], r_fft)
    else:
        smooth = np.convolve(r, h[::-1], mode="valid")
    return r[w // 2: w // 2 + smooth.size] - smooth, float(h[w // 2])

def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over ``width`` samples (edges average what exists).

    Never exceeds the signal's own maximum, so it cannot overshoot a plateau.
    """
    x = np.asarray(x, float)
    if width <= 1 or x.size == 0:
        return x
    half = width // 2
    cs = np.concatenate(([0.0], np.cumsum(x)))
    idx = np.arange(x.size)
    lo = np.maximum(idx - half, 0)
    hi = np.minimum(idx + half + 1, x.size)
    return (cs[hi] - cs[lo]) / (hi - lo)

def peak_smooth(x: np.ndarray, width: int, order: int = 3) -> np.ndarray:
    """Savitzky–Golay smooth (cubic, ``width`` samples, odd) with reflected ends.

    A local cubic keeps the height of a smooth peak (no curvature bias, unlike a
    moving average) while averaging out part of the sensor noise.
    """
    x = np.asarray(x, float)
    width = int(width) | 1
    if width <= order + 1 or x.size < width:
        return x
    h = savgol_centre_weights(width, order)
    half = width // 2
    padded = np.concatenate((x[half:0:-1], x, x[-2:-half - 2:-1]))
    return np.convolve(padded, h[::-1], mode="valid")

def segment_max(x: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Maximum of ``x`` over each [start, stop) (non-empty, increasing, non-overlapping)."""
    if starts.size == 0:
        return np.zeros(0)
    xs = np.concatenate((x, [x[-1]]))
    idx = np.empty(2 * starts.size, int)
    idx[0::2] = starts
    idx[1::2] = stops
    return np.maximum.reduceat(xs, idx)[0::2]

__all__ = ["savgol_centre_weights", "savgol_slope_weights", "savgol_residual",
           "fft_convolve_valid", "running_max", "moving_average", "peak_smooth",
           "segment_max"]
