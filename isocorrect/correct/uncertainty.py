"""Error bounds of a correction: first-order propagation, Monte Carlo when that is not enough.

Method
------
The corrected torque is a closed-form function C(R, θ) of the reading R and the
model parameters θ (E, φ, limb mass, centre of mass, any other numeric
parameter the user gives an uncertainty for). To first order about the stated
values θ̂, with Σ the covariance of θ (a 2×2 block for (E, φ) from a
calibration file, independent SDs for the rest) and σ_n the SD of the sensor
noise in the reading::

    Var C = J Σ Jᵀ + (∂C/∂R)² σ_n²,      J_i = ∂C/∂θ_i

The sensitivities J_i are forward finite differences of the exact inverse,
``(C(θ̂ + h_i e_i) − C(θ̂)) / h_i`` with ``h_i = 10⁻³ × SD_i`` (stepping down
instead of up when a bound is near, e.g. E close to 1), so each uncertain
parameter costs one vectorised evaluation of the model and no per-sample
loop; ∂C/∂R is 1/V for the offset alone (σ_n/V) and is taken the same way in
general. The bounds are C ± z·√Var C with z the normal quantile of the level
(1.96 at 95 %).

The same perturbed evaluations give the sensitivities of every derived
outcome (peak torque, angle of peak, work, power, ratios), so their bounds
follow the same rule; see :mod:`isocorrect.correct.reps`.

When first order is not enough
------------------------------
To first order in E the offset enters every term through the vector
E·(cos φ, sin φ), i.e. through E·cos(α − φ) and E·sin(α − φ). In the polar
pair (E, φ) this is curved: at α = φ the derivative ∂C/∂φ is zero, so a
poorly known direction contributes nothing to first order exactly where its
effect is one-sided (cos(α − φ) ≤ 1), and the product δE·δφ is missed where
E is not large beside its SD. :func:`nonlinearity_index` measures this
before anything is evaluated: for f = E·cos ψ (ψ = α − φ, the worst ψ taken),
the ratio of the second-order SD, √(½ tr((HΣ)²)) with H the Hessian of f in
(E, φ), to the first-order SD √(J Σ Jᵀ) (floored at
:data:`NONLINEAR_FLOOR` = 0.2 % of the torque, below which neither matters);
and for a limb mass and centre of mass both uncertain (gravity ∝ m·l_G), the
relative second-order SD of the product, r_m·r_l/√(r_m² + r_l²). For
σ_φ·E large beside σ_E (the second order grows as E·σ_φ²/√2) or E below
about 3 σ_E (δE·δφ), the index exceeds :data:`NONLINEAR_THRESHOLD` = 0.3
(first-order SD short by 4 % or more somewhere) and the bounds come instead
from a Monte Carlo propagation (JCGM 101:2008, GUM Supplement 1): all
uncertain parameters are drawn jointly from their normal distribution
(:data:`MC_DRAWS` = 256 scrambled Sobol points with a fixed seed, mapped
through the normal quantile and the covariance's square root, so the same
input always gives the same bounds); a draw with E < 0 is the same offset
as (|E|, φ + 180°) and is folded there (the polar normal continued through
the axis); other draws are kept inside the parameters' bounds. Each draw is
corrected exactly (one vectorised inverse per draw); the sensor noise
(for which first order is exact) is one more dimension of the same points:
draw j gives ``y_j = C(R, θ_j) + σ_n·∂C/∂R·ε_j``. The bounds are the
probabilistically symmetric interval of the y_j (the (1 − level)/2 and
(1 + level)/2 quantiles, linear between order statistics), so they may be
asymmetric, and the reported SD is the SD of the y_j. The movement outcomes
follow the same rule, each draw's peak, angle of peak, work and power taken on
that draw's own corrected curve, and its cw/ccw ratio from its own largest
cw and ccw peaks (the movement that is largest at the stated values need not
be in every draw), plus the outcome's noise SD (as in the first-order path)
times ε_j.

Resolution: with N = 256 draws each 2.5 % tail rests on about 6 draws. For
independent draws the probability held between the two sample quantiles is
Beta-distributed (Wilks), 94.3 % ± 1.4 % (one SD) at N = 256, 94.9 % ± 0.7 %
at 1024; scrambled Sobol points do somewhat better, and the coverage tests
find 93–97 %. The summary's ``resolution`` says this for each result. A
bound is therefore good to about a tenth of its distance from the value, not
to the printed digits.

Cost: one evaluation of the model per draw and sample. The session is cut
into blocks of :data:`MC_BLOCK_SAMPLES` samples that never split a movement;
in each block every draw's inverse (β from the same geometry) gives both the
block's per-sample deviations (256 × 32,768 single-precision values, 32 MB,
per block at a time) and the outcomes of its movements. Measured on a
2-core machine: a session of 10⁴ samples about 0.3 s (first order 0.02 s);
10⁶ samples (1,000 s at 1 kHz, offset + gravity) 21 s for the whole
``apply`` (reading and writing included) against 4.4 s with first order;
long sessions run two blocks at a time on threads.
The first-order path is used whenever the index is small (e.g. σ_E ≤ 0.01
with E ≥ 0.04 and σ_φ ≤ 10°).

Sensor noise: given by the user, or estimated from the data by
:func:`estimate_noise_sd`: the robust SD (1.4826 × MAD) of the reading minus a
Savitzky–Golay smooth (cubic, 0.25 s window), divided by √(1 − h₀) (h₀: the
smoother's centre weight), which is exact for white noise. The window is
shortened so that it spans at most :data:`NOISE_ARC_DEG` = 25° of rotation at
the top speed near each sample (at least 5 samples; the full window at rest and
in slow movements): over a fast movement a 0.25 s
cubic cannot follow the torque–angle curve and its residual would pass for
noise (a noise-free 300 °/s session read as 3 N·m). Noise that the ergometer
already low-passed below about 10 Hz is partly taken for signal and so
underestimated, the more so at high speed (the shorter window; at 180 °/s,
noise filtered at 20 Hz and sampled at 100 Hz reads about 5 % low, at 11 Hz
and 256 Hz about 25 % low): give ``noise_nm`` when it is known. A session shorter than
two windows (0.5 s: :func:`noise_min_samples`) gives no estimate: the noise is
then reported as unknown (``None`` in the summary, with a warning), the
bounds cover the parameters only, and with no uncertain parameter no bounds
are given (NaN) rather than bounds of zero width.

Limits: E and φ taken as normal in the polar pair (when the offset is smaller
than its own uncertainty the direction is nearly undefined and a normal φ is
only a convention); the bounds propagate the stated distribution around the
stated values (a Bayesian-style propagation, as in the GUM), which is not a
guarantee of frequentist coverage for every true direction; the index looks
only at the (E, φ) block and the mass × centre-of-mass product (other
parameters enter C nearly linearly in the built-in effects); kinematics
(angle, velocity) taken as exact.

References
----------
JCGM 100:2008 (GUM), Evaluation of measurement data — Guide to the expression
of uncertainty in measurement, §5 (law of propagation of uncertainty) and
§5.1.2 (higher-order terms).
JCGM 101:2008, Evaluation of measurement data — Supplement 1 to the GUM —
Propagation of distributions using a Monte Carlo method, §7.
Owen, A. B. (1998). Scrambling Sobol' and Niederreiter–Xing points.
J. Complexity 14, 466–489.
Savitzky, A., Golay, M. J. E. (1964). Anal. Chem. 36, 1627–1639.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.units import DEG

#: Relative step of the finite differences (fraction of each parameter's SD).
STEP_FRACTION = 1e-3


def z_value(level: float) -> float:
    """Two-sided normal quantile: 1.96 for ``level`` = 0.95.

    Raises
    ------
    ParameterError
        Unless 0 < level < 1.
    """
    if not (0.0 < level < 1.0):
        raise ParameterError(f"confidence level {level!r}: give a value between 0 and 1")
    return NormalDist().inv_cdf(0.5 + level / 2.0)


@dataclass(frozen=True)
class Uncertainty:
    """What is uncertain in a correction, and how much.

    Attributes
    ----------
    names : tuple of str
        Model parameter names with an uncertainty (``E``, ``phi_deg``,
        ``limb_mass_kg``...).
    cov : ndarray, shape (k, k)
        Their covariance, in the parameters' own units (E dimensionless,
        φ in degrees, mass in kg, lengths in m).
    noise_nm : float or None
        SD of the sensor noise in the reading, N·m; ``None``: estimate it from
        the data (:func:`estimate_noise_sd`).
    level : float
        Coverage of the bounds (0.95).
    """

    names: tuple[str, ...] = ()
    cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    noise_nm: float | None = None
    level: float = 0.95

    def __post_init__(self):
        cov = np.atleast_2d(np.asarray(self.cov, dtype=float)) if len(self.names) else np.zeros((0, 0))
        k = len(self.names)
        if len(set(self.names)) != k:
            raise ParameterError(f"uncertainty names repeat: {', '.join(self.names)}")
        if cov.shape != (k, k):
            raise ParameterError(f"covariance must be {k}×{k} for {', '.join(self.names)}")
        if not np.all(np.isfinite(cov)):
            raise ParameterError("covariance holds a non-finite value")
        if k and (not np.allclose(cov, cov.T, rtol=1e-9, atol=1e-15)
                  or np.min(np.linalg.eigvalsh(cov)) < -1e-12 * max(1.0, np.max(np.abs(cov)))):
            raise ParameterError("covariance is not symmetric positive semi-definite")
        if self.noise_nm is not None and not (self.noise_nm >= 0 and math.isfinite(self.noise_nm)):
            raise ParameterError(f"noise SD {self.noise_nm!r} N·m must be zero or positive")
        z_value(self.level)
        object.__setattr__(self, "cov", cov)
        object.__setattr__(self, "names", tuple(self.names))

    @classmethod
    def build(cls, sd: Mapping[str, float] | None = None,
              blocks: Sequence[tuple[Sequence[str], np.ndarray]] = (),
              noise_nm: float | None = None, level: float = 0.95) -> "Uncertainty":
        """Assemble from independent SDs and correlated blocks.

        Parameters
        ----------
        sd : mapping
            Parameter name → SD (zero or missing: known exactly).
        blocks : sequence of (names, cov)
            Correlated groups, e.g. ``(("E", "phi_deg"), cal.cov)``.
        noise_nm, level
            See the class attributes.

        Raises
        ------
        ParameterError
            Negative SD, a name in two places, a bad covariance.
        """
        names: list[str] = []
        diag: list[np.ndarray] = []
        for bnames, bcov in blocks:
            b = np.atleast_2d(np.asarray(bcov, dtype=float))
            names.extend(bnames)
            diag.append(b)
        for name, s in (sd or {}).items():
            if s is None:
                continue
            s = float(s)
            if not (s >= 0 and math.isfinite(s)):
                raise ParameterError(f"SD of {name} = {s!r}: must be zero or positive")
            if name in names:
                raise ParameterError(f"{name} has an uncertainty from two sources")
            if s > 0:
                names.append(name)
                diag.append(np.array([[s * s]]))
        k = len(names)
        cov = np.zeros((k, k))
        i = 0
        for b in diag:
            n = b.shape[0]
            cov[i:i + n, i:i + n] = b
            i += n
        # drop parameters with zero variance (nothing to propagate)
        keep = [j for j in range(k) if cov[j, j] > 0]
        return cls(tuple(names[j] for j in keep), cov[np.ix_(keep, keep)], noise_nm, level)

    @property
    def sd(self) -> dict[str, float]:
        """SD of each uncertain parameter."""
        return {n: float(math.sqrt(self.cov[i, i])) for i, n in enumerate(self.names)}

    @property
    def z(self) -> float:
        """Normal quantile of :attr:`level`."""
        return z_value(self.level)

    def describe(self) -> dict:
        """JSON-friendly record."""
        return {"method": "first-order (delta method), forward finite differences",
                "level": self.level, "sd": self.sd,
                "correlation": _correlation(self.cov).tolist(), "names": list(self.names),
                "noise_nm": self.noise_nm}


def _correlation(cov: np.ndarray) -> np.ndarray:
    if cov.size == 0:
        return cov
    d = np.sqrt(np.diag(cov))
    return cov / np.outer(d, d)


def parameter_steps(model, unc: Uncertainty) -> list[float]:
    """Finite-difference step for each uncertain parameter (signed).

    ``h = STEP_FRACTION × SD``, negated when ``value + h`` would leave the
    parameter's bounds.

    Raises
    ------
    ParameterError
        If a named parameter is not in the model.
    """
    specs = model.parameter_specs()
    steps = []
    for name, s in unc.sd.items():
        if name not in specs:
            raise ParameterError(
                f"an uncertainty is given for {name!r}, which is not a parameter of the model "
                f"{model.spec}")
        h = STEP_FRACTION * s
        v = float(model.params[name])
        lo, hi = specs[name].bounds
        if v + h >= hi or (name == "E" and v + h >= 1.0):
            h = -h
        if v + h < lo:  # pragma: no cover - a bound on both sides within 1e-3 SD
            raise ParameterError(f"{name} = {v:g} is too close to its bounds to propagate its SD")
        steps.append(h)
    return steps


def perturbed_models(model, unc: Uncertainty) -> list[tuple[object, float]]:
    """One model per uncertain parameter, that parameter moved by its step.

    Returns
    -------
    list of (Model, float)
        The perturbed model and the step used.
    """
    out = []
    for name, h in zip(unc.names, parameter_steps(model, unc)):
        out.append((model.with_params(**{name: float(model.params[name]) + h}), h))
    return out


def propagate(derivatives: Sequence[np.ndarray], cov: np.ndarray) -> np.ndarray:
    """Var = Σ_ij D_i D_j Σ_ij for derivative arrays D_i (any common shape).

    Parameters
    ----------
    derivatives : sequence of ndarray
        ∂y/∂θ_i, one array per parameter, all of the same shape.
    cov : ndarray, (k, k)
        Covariance of θ.

    Returns
    -------
    ndarray
        Variance of y (zeros when there are no parameters).
    """
    k = len(derivatives)
    if k == 0:
        return 0.0
    var = np.zeros_like(np.asarray(derivatives[0], dtype=float))
    for i in range(k):
        var = var + cov[i, i] * derivatives[i] ** 2
        for j in range(i + 1, k):
            if cov[i, j] != 0.0:
                var = var + 2.0 * cov[i, j] * derivatives[i] * derivatives[j]
    return np.maximum(var, 0.0)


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


def noise_min_samples(fs_hz: float, window_s: float = 0.25, order: int = 3) -> int | None:
    """Fewest samples :func:`estimate_noise_sd` can work with: two smoothing windows.

    The window is ``window_s · fs_hz`` samples, made odd and at least
    ``order + 3`` (0.25 s: 50 samples at 100 Hz, 502 at 1 kHz). None when the
    sampling rate is not a positive finite number.
    """
    if not (fs_hz > 0 and math.isfinite(fs_hz)):
        return None
    w = int(round(window_s * fs_hz)) | 1
    w = max(w, order + 3 if (order + 3) % 2 else order + 4)
    return 2 * w


#: The noise estimate's smoothing window spans at most this arc at the top speed (°).
NOISE_ARC_DEG = 25.0
#: ... except where the arm turns less than this (°) within the window (rests, holds).
NOISE_STILL_DEG = 2.0


def _window_arc_deg(speed_dps: np.ndarray, fs_hz: float, w: int) -> np.ndarray:
    """Arc (°) the arm covers within each ``w``-sample window (``valid`` alignment)."""
    cum = np.concatenate(([0.0], np.cumsum(np.abs(speed_dps) / fs_hz)))
    return cum[w:] - cum[:-w]


def _fft_convolve_valid(x: np.ndarray, k: np.ndarray, x_fft=None) -> np.ndarray:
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


def _running_max(x: np.ndarray, size: int) -> np.ndarray:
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


def _sg_residual(r: np.ndarray, w: int, order: int, r_fft=None) -> tuple[np.ndarray, float]:
    """``R − SG(R)`` at the samples a full window covers, and the smoother's centre weight.

    ``r_fft``: ``(size, rfft(r, size))`` to reuse (:func:`_fft_convolve_valid`).
    """
    h = savgol_centre_weights(w, order)
    # long windows (fast sampling) by FFT, O(n log n); not with a NaN, which an FFT
    # would spread over every sample
    if w > 48 and r.size > 8 * w and (r_fft is not None or np.isfinite(r).all()):
        smooth = _fft_convolve_valid(r, h[::-1], r_fft)
    else:
        smooth = np.convolve(r, h[::-1], mode="valid")
    return r[w // 2: w // 2 + smooth.size] - smooth, float(h[w // 2])


def _robust_sd_without_jumps(resid: np.ndarray, keep: np.ndarray, w: int) -> tuple[float, np.ndarray]:
    """Robust SD of ``resid[keep]``, twice leaving out the neighbourhood (``w`` samples) of
    values beyond 4 SD (jumps the smooth cannot follow: torque onsets)."""
    sd = _robust_sd(resid[keep])
    for _ in range(2):
        bad = (np.abs(np.nan_to_num(resid)) > 4.0 * sd).astype(float)
        near = _running_max(bad, w | 1) > 0  # within w // 2 samples of a jump
        cand = keep & ~near
        if np.count_nonzero(cand) < max(w, np.count_nonzero(keep) // 4):
            break
        keep = cand
        sd = _robust_sd(resid[keep])
    return sd, keep


def noise_window(fs_hz: float, window_s: float = 0.25, order: int = 3, *, speed_dps=None,
                 arc_deg: float = NOISE_ARC_DEG) -> int | None:
    """Window of the noise estimate's smooth, samples (odd).

    ``window_s · fs`` (at least ``order + 3``), shortened to the longest window that
    spans at most ``arc_deg`` at the session's top speed, the 99th percentile of
    ``speed_dps`` (|α̇|, °/s), but never below ``order + 2`` samples (5 for a cubic).
    None without a sampling rate.
    """
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None:
        return None
    w = need // 2
    if speed_dps is not None:
        v = np.abs(np.asarray(speed_dps, dtype=float))
        v = v[np.isfinite(v)]
        top = float(np.percentile(v, 99)) if v.size else 0.0
        if top > 0:
            w_min = order + 2 if order % 2 else order + 3
            w_arc = int(math.floor(arc_deg / top * fs_hz)) + 1  # (w − 1) samples span the arc
            w_arc = w_arc if w_arc % 2 else w_arc - 1
            w = min(w, max(w_arc, w_min))
    return w


def _window_ladder(w_long: int, w_short: int) -> list[int]:
    """Odd windows from ``w_long`` down to ``w_short``, each about 0.7 of the one before."""
    ws = [w_long]
    while ws[-1] > w_short:
        nxt = max(w_short, int(ws[-1] * 0.7) | 1)
        if nxt >= ws[-1]:
            nxt = ws[-1] - 2
        ws.append(max(nxt, w_short))
    return ws


def noise_residual(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                   speed_dps=None, arc_deg: float = NOISE_ARC_DEG):
    """The normalised Savitzky–Golay residual :func:`estimate_noise_sd` works on.

    Per sample, the residual of the longest window, from the full ``window_s · fs``
    down to the one that spans ``arc_deg`` at the session's top speed
    (:func:`noise_window`) in steps of about 0.7, that spans at most ``arc_deg`` at
    the top speed found within a full window of that sample, or in which the arm
    turns less than :data:`NOISE_STILL_DEG` = 2°: the full window at rest and in
    slow movements, a short one only in and around the fast ones (a
    Cybex export's fast returns do not shorten the window of its 60 °/s test
    movements). Each residual is
    divided by √(1 − h₀) of its window: white noise of SD σ keeps SD σ whatever
    the window. A long window takes the least of a low-passed noise for signal.

    Returns
    -------
    (z, keep, windows) or None
        ``z`` per sample (NaN at the ends no window covers), ``keep`` the samples used
        (covered, away from jumps), ``windows`` the windows used (samples). None when there
        are fewer samples than :func:`noise_min_samples`.
    """
    r = np.asarray(torque_nm, dtype=float)
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None or r.size < need:
        return None
    w0 = need // 2
    w_top = noise_window(fs_hz, window_s, order, speed_dps=speed_dps, arc_deg=arc_deg)
    ws = [w0] if w_top >= w0 else _window_ladder(w0, w_top)
    v = None
    if len(ws) > 1:
        v = np.abs(np.asarray(speed_dps, dtype=float))
        v = np.where(np.isfinite(v), v, 0.0)
        # the top speed near each sample (within a full window either side): the ramps of a
        # fast movement get its short window too
        v_near = _running_max(v, 2 * w0 + 1)
    z = np.full(r.size, np.nan)
    if len(ws) == 1:
        res, h0 = _sg_residual(r, w0, order)
        z[w0 // 2: w0 // 2 + res.size] = res / math.sqrt(max(1.0 - h0, 1e-12))
    else:
        # which window each sample takes (-1: none covers it), then each residual only there
        choice = np.full(r.size, -1, dtype=np.int8)
        for j, w in enumerate(ws[::-1]):  # shortest first, replaced by longer ones where allowed
            half = w // 2
            n_valid = r.size - w + 1
            if j == 0:
                choice[half: half + n_valid] = 0
                continue
            ok = ((v_near[half: half + n_valid] * (w - 1) / fs_hz <= arc_deg)
                  | (_window_arc_deg(v, fs_hz, w) <= NOISE_STILL_DEG))
            choice[half: half + n_valid][ok] = j
        r_fft = None
        if ws[0] > 48 and r.size > 8 * ws[0] and np.isfinite(r).all():  # one transform of R
            size = 1 << (r.size + ws[0] - 2).bit_length()
            r_fft = (size, np.fft.rfft(r, size))
        for j, w in enumerate(ws[::-1]):
            sel = choice[w // 2: r.size - w // 2] == j
            if sel.any():
                res, h0 = _sg_residual(r, w, order, r_fft)
                z[w // 2: r.size - w // 2][sel] = res[sel] / math.sqrt(max(1.0 - h0, 1e-12))
    _, keep = _robust_sd_without_jumps(z, np.isfinite(z), w_top)
    return z, keep, ws


def estimate_noise_sd(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3, *,
                      speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Sensor-noise SD estimated from the reading itself, N·m.

    σ̂ = 1.4826 · MAD(r) / √(1 − h₀), r = R − SG(R), with SG a Savitzky–Golay
    smooth (degree ``order``, ``window_s`` wide) and h₀ its centre weight; for
    white noise E[r²] = σ²(1 − h₀), hence the division. Robust to the few
    samples where the torque changes faster than the smooth can follow; the
    neighbourhoods of jumps (|r| > 4 σ̂) are left out, twice.

    With the arm's speed, the window is shortened, except at rest, so that it
    spans at most ``arc_deg`` (25°) of rotation at the top speed near each sample
    (:func:`noise_window`, :func:`noise_residual`):
    a window fixed in time fills with a torque–angle curve the cubic cannot follow
    at high speed (0.25 s at 300 °/s is 75°), and its residual is taken for noise
    (a noise-free 300 °/s session read as 3 N·m, 0.5 N·m of white noise as 1.3).

    Parameters
    ----------
    torque_nm : ndarray
        Reading, N·m, in time order.
    fs_hz : float
        Sampling rate, Hz.
    window_s : float
        Smoothing window, s.
    order : int
        Polynomial degree.
    speed_dps : ndarray, optional
        |α̇| per sample, °/s.
    arc_deg : float
        Largest arc a window may span, degrees.

    Returns
    -------
    float
        The estimate; NaN when it cannot be made: fewer samples than
        :func:`noise_min_samples` (two windows), or no sampling rate.

    Notes
    -----
    Noise low-passed by the ergometer below about 2/window Hz is partly taken
    as signal and underestimated, the more the shorter the window: for noise
    filtered at 20 Hz and sampled at 100 Hz, by about 2 %, −2 %, 5 % and 21 %
    at 60, 120, 180 and 300 °/s (short simulated sessions, 3 repetitions); at
    11 Hz and 256 Hz by 13 %, 13 %, 25 % and 56 %. White noise reads up to about
    10 % high there (a little of the torque curve taken for noise). Give the
    noise SD when it is known.
    """
    res = noise_residual(torque_nm, fs_hz, window_s, order, speed_dps=speed_dps,
                         arc_deg=arc_deg)
    if res is None:
        return float("nan")
    z, keep, _ = res
    # every sample counts, the fast ones too: a machine's noise while it moves (motor,
    # gears) may exceed its noise at rest, so rests alone could read it low
    return _robust_sd(z[keep])


#: For its autocorrelation, the noise residual's window spans at least this many
#: correlation lengths (a shorter one takes the slow part of a low-passed noise for signal).
NOISE_CORRELATION_WINDOWS = 8.0
#: ... up to this window (s).
NOISE_CORRELATION_MAX_WINDOW_S = 1.0


def noise_correlation_samples(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3,
                              *, speed_dps=None, arc_deg: float = NOISE_ARC_DEG) -> float:
    """Integrated correlation length of the sensor noise, samples.

    τ = 1 + 2 Σ_k ρ_k, the autocorrelation ρ_k of the Savitzky–Golay residual
    R − SG(R) (:func:`noise_window`; samples beyond 4 robust SDs, jumps the smooth
    cannot follow, set to zero) summed while it stays positive (initial positive
    sequence, :func:`isocorrect.fit.leastsq.effective_sample_size`). The smooth
    removes the noise's slowest part with the signal; while τ exceeds 1/8 of the
    window (:data:`NOISE_CORRELATION_WINDOWS`), the window is doubled, up to
    :data:`NOISE_CORRELATION_MAX_WINDOW_S` = 1 s (or a quarter of the session).

    The sum of a noise over m samples with weights a_i has the variance
    σ² Σ_ij a_i a_j ρ_|i−j| ≈ σ² τ Σ a_i² when the a_i change slowly over the
    correlation length: τ = 1 for white noise, about 2.7 for noise low-passed
    (2nd-order Butterworth) at 20 Hz and sampled at 100 Hz, 11 for 11 Hz at
    256 Hz.

    Returns
    -------
    float
        τ ≥ 1; 1 when the session is too short (fewer than
        :func:`noise_min_samples`) or has no sampling rate.

    Notes
    -----
    Noise low-passed near or below the smooth's own cut-off (about 5 Hz for
    0.25 s) still reads short: for noise filtered at 5 Hz about 60 % of τ at
    100 Hz and 65 % at 256 Hz.

    References
    ----------
    Geyer, C. J. (1992). Practical Markov chain Monte Carlo. Statist. Sci. 7, 473–483.
    """
    from isocorrect.fit.leastsq import effective_sample_size

    r = np.asarray(torque_nm, dtype=float)
    need = noise_min_samples(fs_hz, window_s, order)
    if need is None or r.size < need:
        return 1.0
    w = noise_window(fs_hz, window_s, order, speed_dps=speed_dps, arc_deg=arc_deg)
    w_max = max(w, min(int(NOISE_CORRELATION_MAX_WINDOW_S * fs_hz), r.size // 4) | 1)
    while True:
        res, _ = _sg_residual(r, w, order)
        res = res - np.median(res)
        sd = _robust_sd(res)
        res = np.where(np.abs(res) > 4.0 * sd, 0.0, res)
        tau = res.size / effective_sample_size(res) if sd > 0 else 1.0
        if NOISE_CORRELATION_WINDOWS * tau <= w or 2 * w + 1 > w_max:
            return float(max(tau, 1.0))
        w = 2 * w + 1


def _robust_sd(x: np.ndarray) -> float:
    med = np.median(x)
    return 1.4826 * float(np.median(np.abs(x - med)))


#: Non-linearity index above which the bounds come from Monte Carlo (see the module notes).
NONLINEAR_THRESHOLD = 0.3
#: Relative torque below which a first-order SD counts as no spread (0.2 % of the torque).
NONLINEAR_FLOOR = 2e-3
#: Monte Carlo draws (a power of two: scrambled Sobol points).
MC_DRAWS = 256
#: Seed of the scrambling: fixed, so the same input gives the same bounds.
MC_SEED = 20080901
#: Samples per block in the Monte Carlo (memory: MC_DRAWS × this many single-precision
#: values per block; blocks are cut between movements).
MC_BLOCK_SAMPLES = 32_768


def nonlinearity_index(model, unc: Uncertainty) -> float:
    """How far first-order propagation is from the truth, before evaluating anything.

    For the offset, with f = E·cos ψ (ψ = α − φ: every offset term is, to first
    order in E, a combination of E·cos ψ and E·sin ψ), Σ the covariance of
    (E, φ in rad), J = (cos ψ, E sin ψ) and H = [[0, sin ψ], [sin ψ, −E cos ψ]]
    its gradient and Hessian::

        ν_offset = max_ψ √( ½ tr((HΣ)²) / max(J Σ Jᵀ, f₀²) )

    (the SD of the second-order term of a normal vector over the first-order
    SD; f₀ = :data:`NONLINEAR_FLOOR`). For a limb mass and centre of mass both
    uncertain (gravity ∝ m·l_G), with relative SDs r_m, r_l::

        ν_gravity = r_m r_l / √(r_m² + r_l²)

    Parameters
    ----------
    model : Model
    unc : Uncertainty

    Returns
    -------
    float
        max(ν_offset, ν_gravity); 0 when nothing non-linear is uncertain.

    References
    ----------
    JCGM 100:2008 (GUM), §5.1.2 (the second-order term ½ tr((HΣ)²)).
    """
    sd = unc.sd
    names = list(unc.names)
    nu = 0.0
    if "offset" in model.names and "phi_deg" in sd:
        E = abs(float(model.params.get("E", 0.0)))
        ip = names.index("phi_deg")
        cov = np.zeros((2, 2))
        cov[1, 1] = unc.cov[ip, ip] * DEG ** 2
        if "E" in sd:
            ie = names.index("E")
            cov[0, 0] = unc.cov[ie, ie]
            cov[0, 1] = cov[1, 0] = unc.cov[ie, ip] * DEG
        psi = np.linspace(0.0, 2.0 * math.pi, 361)
        cs, sn = np.cos(psi), np.sin(psi)
        jac = np.stack((cs, E * sn), axis=1)
        var1 = np.einsum("mi,ij,mj->m", jac, cov, jac)
        hess = np.zeros((psi.size, 2, 2))
        hess[:, 0, 1] = hess[:, 1, 0] = sn
        hess[:, 1, 1] = -E * cs
        hs = hess @ cov
        var2 = 0.5 * np.einsum("mij,mji->m", hs, hs)
        nu = max(nu, float(np.sqrt(np.max(var2 / np.maximum(var1, NONLINEAR_FLOOR ** 2)))))
    if "gravity" in model.names and "limb_mass_kg" in sd and "limb_com_m" in sd:
        m = float(model.params.get("limb_mass_kg", 0.0) or 0.0)
        lg = float(model.params.get("limb_com_m", 0.0) or 0.0)
        if m > 0 and lg > 0:
            rm, rl = sd["limb_mass_kg"] / m, sd["limb_com_m"] / lg
            nu = max(nu, rm * rl / math.hypot(rm, rl))
    return nu


def use_monte_carlo(model, unc: Uncertainty) -> bool:
    """True when :func:`nonlinearity_index` exceeds :data:`NONLINEAR_THRESHOLD`."""
    return len(unc.names) > 0 and nonlinearity_index(model, unc) > NONLINEAR_THRESHOLD


def _sobol_normal(d: int, n: int, seed: int) -> np.ndarray:
    """``n`` × ``d`` standard-normal points: scrambled Sobol mapped by the normal quantile."""
    from scipy.special import ndtri
    from scipy.stats import qmc

    try:
        eng = qmc.Sobol(d, scramble=True, rng=seed)
    except TypeError:  # scipy < 1.15
        eng = qmc.Sobol(d, scramble=True, seed=seed)
    m = max(1, int(math.ceil(math.log2(max(n, 2)))))
    u = eng.random_base2(m)[:n]
    return ndtri(np.clip(u, 1e-12, 1.0 - 1e-12))


def parameter_draws(model, unc: Uncertainty, n_draws: int = MC_DRAWS,
                    seed: int = MC_SEED) -> list[dict[str, float]]:
    """Parameter values drawn jointly from N(θ̂, Σ), as keyword dicts for ``with_params``.

    θ = θ̂ + L z, z from :func:`_sobol_normal`, L = U √Λ from the eigen-decomposition
    Σ = U Λ Uᵀ (semi-definite covariances allowed). A draw with E < 0 becomes
    (−E, φ + 180°), the same offset; every value is then kept inside its
    parameter's bounds (E below 1).

    Raises
    ------
    ParameterError
        An uncertainty for a parameter not in the model.
    """
    return _draws(model, unc, n_draws, seed)[0]


def _draws(model, unc: Uncertainty, n_draws: int, seed: int):
    """The parameter values of :func:`parameter_draws` and the noise normals ε_j."""
    specs = model.parameter_specs()
    for name in unc.names:
        if name not in specs:
            raise ParameterError(
                f"an uncertainty is given for {name!r}, which is not a parameter of the model "
                f"{model.spec}")
    k = len(unc.names)
    zs = _sobol_normal(k + 1, n_draws, seed)  # the last column: the sensor noise
    if k == 0:
        return [{} for _ in range(n_draws)], zs[:, k]
    w, u = np.linalg.eigh(unc.cov)
    root = u * np.sqrt(np.maximum(w, 0.0))
    centre = np.array([float(model.params[nm]) for nm in unc.names])
    theta = centre + zs[:, :k] @ root.T
    cols = {nm: theta[:, i].copy() for i, nm in enumerate(unc.names)}
    if "E" in cols:
        neg = cols["E"] < 0
        if np.any(neg):
            phi = cols.get("phi_deg", np.full(n_draws, float(model.params["phi_deg"])))
            cols["E"] = np.abs(cols["E"])
            cols["phi_deg"] = np.where(neg, phi + 180.0, phi)
    for nm, v in cols.items():
        lo, hi = specs[nm].bounds
        if nm == "E" or getattr(specs[nm], "upper_open", False):
            hi = (min(hi, 1.0) if nm == "E" else hi) - 1e-6 * max(1.0, abs(hi))
        cols[nm] = np.clip(v, lo, hi)
    keys = list(cols)
    return [{nm: float(cols[nm][j]) for nm in keys} for j in range(n_draws)], zs[:, k]


def drawn_models(model, unc: Uncertainty, n_draws: int = MC_DRAWS, seed: int = MC_SEED) -> list:
    """One model per draw of :func:`parameter_draws`."""
    return [model.with_params(**p) for p in parameter_draws(model, unc, n_draws, seed)]


def _sample_blocks(seg, n: int, block_samples: int, halo: int) -> list[tuple[int, int]]:
    """Contiguous sample ranges [a, b) covering 0..n, none cutting through a movement.

    Each range holds about ``block_samples`` samples (at least half that, more
    where one movement is longer); a single range when ``n`` is not larger.
    """
    size = max(int(block_samples), 4 * halo + 4)
    if n <= size:
        return [(0, n)]
    starts = np.asarray(seg.starts, dtype=np.int64)
    stops = np.asarray(seg.stops, dtype=np.int64)
    out, a = [], 0
    while a < n:
        p = a + size
        if p >= n - size // 2:
            p = n
        else:
            i = int(np.searchsorted(stops, p, side="right"))  # first movement ending after p
            if i < starts.size and starts[i] < p:  # it spans p: cut before or after it
                p = int(starts[i]) if starts[i] - a >= size // 2 else int(stops[i])
                if n - p < size // 2:
                    p = n
        out.append((a, p))
        a = p
    return out


def _sub_segmentation(seg, a: int, b: int, m0: int, m1: int):
    """The segmentation of samples [a, b) keeping movements m0..m1−1 (0-based) only.

    Per-sample arrays are sliced, per-movement arrays cut to the kept
    movements, their sample ranges shifted; samples of other movements (the
    margins of a block) become "outside any movement".
    """
    import dataclasses

    n, k = seg.movement.size, seg.n_movements
    changes = {}
    for f in dataclasses.fields(seg):
        v = getattr(seg, f.name)
        if f.name in ("movement", "starts", "stops") or not isinstance(v, np.ndarray) or v.ndim == 0:
            continue
        if v.shape[0] == n:
            changes[f.name] = v[a:b]
        elif v.shape[0] == k:
            changes[f.name] = v[m0:m1]
    mov = seg.movement[a:b]
    changes["movement"] = np.where((mov > m0) & (mov <= m1), mov - m0, 0)
    changes["starts"] = seg.starts[m0:m1] - a
    changes["stops"] = seg.stops[m0:m1] - a
    return dataclasses.replace(seg, **changes)


def _interval_of_deviations(dev, central, level: float):
    """Bounds from draws given as deviations ``d_j = y_j − central`` (shape (N, m)).

    Quantiles as :func:`numpy.quantile` (linear between order statistics) of
    the deviations, sorted in single precision (their size, not the torque's,
    sets the rounding: 10⁻⁷ of the spread), added back to ``central``; NaN
    where a draw is not finite.
    """
    d = np.asarray(dev)
    central = np.asarray(central, dtype=float)
    nd = d.shape[0]
    sd = np.std(d, axis=0, dtype=np.float64)
    s = np.ascontiguousarray(d.T, dtype=np.float32)
    s.sort(axis=1)
    bounds = []
    for q in ((1.0 - level) / 2.0, (1.0 + level) / 2.0):
        pos = q * (nd - 1)
        i = min(int(math.floor(pos)), nd - 1)
        f = pos - i
        j = min(i + 1, nd - 1)
        bounds.append(s[:, i].astype(np.float64) * (1.0 - f) + s[:, j].astype(np.float64) * f)
    bad = ~np.all(np.isfinite(d), axis=0)
    lo = central + np.minimum(bounds[0], 0.0)
    hi = central + np.maximum(bounds[1], 0.0)
    if np.any(bad):
        lo, hi, sd = (np.where(bad, np.nan, x) for x in (lo, hi, sd))
    return lo, hi, sd


def interval_from_draws(central, draws, level: float, noise_sd=0.0, noise_normals=None):
    """Bounds from Monte Carlo draws: the (1 ∓ level)/2 quantiles of y_j = x_j + σ ε_j.

    Parameters
    ----------
    central : ndarray, shape (m,)
        Value at the stated parameters (kept inside the bounds).
    draws : ndarray, shape (N, m)
        Values x_j at the drawn parameters.
    level : float
    noise_sd : float or ndarray, shape (m,)
        SD σ of a normal noise term added to each draw (σ_n·∂C/∂R for a sample).
    noise_normals : ndarray, shape (N,), optional
        The standard normals ε_j (one per draw); needed when ``noise_sd`` is
        not zero.

    Returns
    -------
    (lo, hi, sd) : ndarray
        Quantiles of the y_j (linear between order statistics, as
        :func:`numpy.quantile`), widened to hold ``central`` if need be, and
        the SD of the y_j; NaN where a draw is not finite.

    References
    ----------
    JCGM 101:2008, §7.7 (probabilistically symmetric coverage interval).
    """
    central = np.asarray(central, dtype=float)
    y = np.asarray(draws, dtype=float)
    w = np.asarray(noise_sd, dtype=float)
    dev = y - central
    if np.any(w != 0):
        if noise_normals is None:
            raise ValueError("noise_normals are needed with a noise SD")
        dev = dev + np.asarray(noise_normals, dtype=float)[:, None] * w
    with np.errstate(invalid="ignore"):
        return _interval_of_deviations(dev, central, level)


#: Movement outcomes bounded by :func:`monte_carlo_bounds`: outcome key → (value, lo, hi) columns.
_OUTCOME_COLUMNS = {"peak_nm": ("peak_torque_smoothed_nm", "peak_torque_lo_nm", "peak_torque_hi_nm"),
                    "work_j": ("work_j", "work_lo_j", "work_hi_j"),
                    "power_w": ("power_w", "power_lo_w", "power_hi_w")}


def monte_carlo_bounds(model, unc: Uncertainty, kin, reading_nm, time_s, seg, central_nm,
                       sample_noise_sd_nm, noise_rep_columns: Mapping[str, np.ndarray],
                       noise_ratio_rows: Sequence[Mapping], *, smooth: Mapping | None = None,
                       n_draws: int = MC_DRAWS, seed: int = MC_SEED,
                       block_samples: int = MC_BLOCK_SAMPLES) -> dict:
    """Monte Carlo bounds of every sample and movement outcome (see the module notes).

    One pass per draw: the session is cut into blocks of about
    ``block_samples`` samples that never split a movement; in each block every
    draw's model is evaluated once (its inverse, and β from the same
    geometry), giving both the per-sample deviations from the central value
    (kept for all draws of the block: ``n_draws`` × ``block_samples`` single
    precision values) and the outcomes of the block's movements (evaluated
    with a margin of samples either side, so that the peak's smooth sees the
    same neighbours as over the whole file). Long sessions run two blocks at a
    time on threads.

    Parameters
    ----------
    model : Model
        At the stated parameters.
    unc : Uncertainty
    kin : Kinematics
    reading_nm, time_s : ndarray
        Reading and sample times.
    seg : Segmentation
        Movements (:func:`isocorrect.correct.reps.segment`), kept fixed across draws.
    central_nm : ndarray
        Corrected torque at the stated parameters.
    sample_noise_sd_nm : ndarray
        σ_n·∂C/∂R per sample.
    noise_rep_columns : mapping
        The per-movement table with bounds from sensor noise alone (the
        columns of ``_OUTCOME_COLUMNS``): their distance from the value is the
        noise half-width of each outcome.
    noise_ratio_rows : sequence of dict
        cw/ccw ratio rows with noise-only ``lo``/``hi`` and the ``ratio``.
    smooth : mapping
        Peak smoothing keywords of :func:`isocorrect.correct.reps.outcomes`.
    n_draws, seed, block_samples
        See :data:`MC_DRAWS`, :data:`MC_SEED`, :data:`MC_BLOCK_SAMPLES`.

    Returns
    -------
    dict
        ``lo``, ``hi``, ``sd`` (per sample); ``rep_columns`` (lo/hi columns of
        the outcomes, ``angle_of_peak_sd_deg``); ``ratio_bounds`` (list of
        (lo, hi), in the order of ``noise_ratio_rows``: each draw's ratio is
        its own largest cw peak over its own largest ccw peak, among the
        movements the ratio compares); ``record`` (the method and its
        resolution, for the summary and provenance).

    References
    ----------
    JCGM 101:2008 (GUM Supplement 1), §7.
    """
    from isocorrect.correct import reps as _reps
    from isocorrect.kinematics import Kinematics

    r = np.asarray(reading_nm, dtype=float)
    t = np.asarray(time_s, dtype=float)
    c = np.asarray(central_nm, dtype=float)
    n = r.size
    smooth = dict(smooth or {})
    halo = max(int(smooth.get("smooth_n") or 1), int(smooth.get("smooth_n_iso") or 1)) // 2 + 1
    params, eps = _draws(model, unc, n_draws, seed)
    models = [model.with_params(**p) for p in params]
    z = unc.z
    nd = len(models)
    k = seg.n_movements
    keys = ("peak_nm", "work_j", "power_w", "peak_angle_deg")
    out = {key: np.empty((nd, k)) for key in keys}
    w = np.broadcast_to(np.asarray(sample_noise_sd_nm, dtype=float), (n,))
    noisy = bool(np.any(w != 0))
    lo, hi, sd = np.empty(n), np.empty(n), np.empty(n)
    blocks = (_sample_blocks(seg, n, block_samples, halo)
              if seg.movement.size == n and k != n else [(0, n)])

    def run(a: int, b: int) -> None:
        if (a, b) == (0, n):
            ea, eb, m0, m1, sub_kin, sub_seg = 0, n, 0, k, kin, seg
        else:
            ea, eb = max(0, a - halo), min(n, b + halo)
            m0, m1 = (int(x) for x in np.searchsorted(seg.starts, [a, b]))
            sub_kin = Kinematics(kin.alpha_rad[ea:eb], kin.alpha_dot_rad_s[ea:eb],
                                 kin.alpha_ddot_rad_s2[ea:eb])
            sub_seg = _sub_segmentation(seg, ea, eb, m0, m1)
        dev = np.empty((nd, b - a), dtype=np.float32)
        for j, m_j in enumerate(models):  # per draw (each draw vectorised over samples)
            c_j, beta_j = m_j.inverse_and_limb_angle(sub_kin, r[ea:eb])
            if m1 > m0:
                o = _reps.outcomes(sub_seg, beta_j, c_j, t[ea:eb], **smooth)
                for key in keys:
                    out[key][j, m0:m1] = o[key]
            d_j = c_j[a - ea:b - ea] - c[a:b]
            if noisy:
                d_j += eps[j] * w[a:b]
            dev[j] = d_j
        with np.errstate(invalid="ignore"):
            lo[a:b], hi[a:b], sd[a:b] = _interval_of_deviations(dev, c[a:b], unc.level)

    if len(blocks) > 1 and n >= 100_000:  # independent array programs: numpy releases the GIL
        import os
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as ex:
            list(ex.map(lambda ab: run(*ab), blocks))
    else:
        for a, b in blocks:
            run(a, b)
    rep_columns: dict[str, np.ndarray] = {}
    for key, (val, lo_col, hi_col) in _OUTCOME_COLUMNS.items():
        v = np.asarray(noise_rep_columns[val], dtype=float)
        w_k = (np.asarray(noise_rep_columns[hi_col], dtype=float) - v) / z
        with np.errstate(invalid="ignore"):
            lo_k, hi_k, _ = interval_from_draws(v, out[key], unc.level,
                                                np.where(np.isfinite(w_k), w_k, 0.0), eps)
        rep_columns[lo_col], rep_columns[hi_col] = lo_k, hi_k
    # the draws' spread (parameters) and the noise part of the first-order path, in quadrature
    noise_angle = np.asarray(noise_rep_columns.get("angle_of_peak_sd_deg", np.zeros(k)),
                             dtype=float)
    rep_columns["angle_of_peak_sd_deg"] = (np.hypot(np.std(out["peak_angle_deg"], axis=0),
                                                    np.nan_to_num(noise_angle))
                                           if k else np.zeros(0))
    ratio_bounds = []
    if noise_ratio_rows:
        # each draw compares its own largest peaks: the movement with the largest peak at
        # the stated parameters need not be the largest in every draw
        per_draw = _draw_ratios(_reps, seg, out["peak_nm"], len(noise_ratio_rows))
        for q, nr in enumerate(noise_ratio_rows):
            ratio = float(nr["ratio_cw_ccw"])
            rd = per_draw[:, q]
            lo_r, hi_r, _ = interval_from_draws(np.array([ratio]), rd[:, None], unc.level,
                                                np.array([(float(nr["hi"]) - ratio) / z]), eps)
            ratio_bounds.append((float(lo_r[0]), float(hi_r[0])))
    tail = (1.0 - unc.level) / 2.0 * nd
    record = {"method": "Monte Carlo (JCGM 101): scrambled Sobol draws of all uncertain "
                        "parameters and the sensor noise, quantile bounds",
              "draws": nd, "seed": seed,
              "draws_per_tail": tail,
              "resolution": (f"{nd} draws: each {100 * (1 - unc.level) / 2:g} % tail rests on "
                             f"about {tail:.0f} draws; the stated level holds to about "
                             f"±{100 * _content_sd(nd, unc.level):.1f} percentage points "
                             "(one SD, for independent draws)"),
              "nonlinearity_index": nonlinearity_index(model, unc),
              "nonlinearity_threshold": NONLINEAR_THRESHOLD}
    return {"lo": lo, "hi": hi, "sd": sd, "rep_columns": rep_columns,
            "ratio_bounds": ratio_bounds, "record": record}


def _draw_ratios(reps_mod, seg, peaks: np.ndarray, n_rows: int) -> np.ndarray:
    """cw/ccw ratios of :func:`isocorrect.correct.reps.ratios` for every draw, (N, rows).

    Which movements each ratio compares does not depend on the peaks, only the
    largest of them does: the movements of each ratio are found once, by
    letting each movement in turn stand out, then every draw's ratio is its
    largest cw peak over its largest ccw peak (NaN when that is not positive).
    With more movements than draws, ``ratios`` is simply called per draw.
    """
    nd, k = peaks.shape
    if k > nd:
        return np.array([[r["ratio"] for r in reps_mod.ratios(seg, peaks[j])]
                         for j in range(nd)]).reshape(nd, n_rows)
    cw = np.zeros((n_rows, k), bool)
    ccw = np.zeros((n_rows, k), bool)
    for m in range(k):  # per movement: is it among those a ratio compares?
        probe = np.ones(k)
        probe[m] = 2.0
        rows = reps_mod.ratios(seg, probe)
        for q, row in enumerate(rows[:n_rows]):
            cw[q, m] |= row["cw_index"] == m
            ccw[q, m] |= row["ccw_index"] == m
    out = np.full((nd, n_rows), np.nan)
    for q in range(n_rows):
        if cw[q].any() and ccw[q].any():
            num = peaks[:, cw[q]].max(axis=1)
            den = peaks[:, ccw[q]].max(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[:, q] = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)
    return out


def _content_sd(n_draws: int, level: float) -> float:
    """SD of the probability held between the two sample quantiles of ``n_draws`` draws.

    For independent draws the content between order statistics r < s is
    Beta(s − r, N − s + r + 1) (Wilks); r, s the (1-based, fractional) ranks
    of the quantiles, 1 + q(N − 1).
    """
    a = (n_draws - 1) * level
    b = n_draws + 1 - a
    return math.sqrt(a * b / ((a + b) ** 2 * (a + b + 1)))


__all__ = ["Uncertainty", "z_value", "parameter_steps", "perturbed_models", "propagate",
           "estimate_noise_sd", "noise_residual", "noise_window", "noise_min_samples",
           "NOISE_ARC_DEG", "NOISE_STILL_DEG", "noise_correlation_samples",
           "NOISE_CORRELATION_WINDOWS", "NOISE_CORRELATION_MAX_WINDOW_S", "savgol_centre_weights", "STEP_FRACTION",
           "nonlinearity_index", "use_monte_carlo", "parameter_draws", "drawn_models",
           "interval_from_draws", "monte_carlo_bounds", "NONLINEAR_THRESHOLD",
           "NONLINEAR_FLOOR", "MC_DRAWS", "MC_SEED", "MC_BLOCK_SAMPLES"]
