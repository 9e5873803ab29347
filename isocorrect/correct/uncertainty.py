"""Error bounds of a correction: first-order propagation (delta method).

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

Sensor noise: given by the user, or estimated from the data by
:func:`estimate_noise_sd`: the robust SD (1.4826 × MAD) of the reading minus a
Savitzky–Golay smooth (cubic, 0.25 s window), divided by √(1 − h₀) (h₀: the
smoother's centre weight), which is exact for white noise. Noise that the
ergometer already low-passed below about 10 Hz is partly taken for signal and
so underestimated: give ``noise_nm`` when it is known.

Limits: first order (the bounds are symmetric; V is smooth in E and φ, so
this is accurate for SDs of E up to a few per cent); E and φ as Gaussian
(poor when the offset is smaller than its own uncertainty: the direction φ is
then undefined); kinematics (angle, velocity) taken as exact.

References
----------
JCGM 100:2008 (GUM), Evaluation of measurement data — Guide to the expression
of uncertainty in measurement, §5 (law of propagation of uncertainty).
Savitzky, A., Golay, M. J. E. (1964). Anal. Chem. 36, 1627–1639.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from statistics import NormalDist

import numpy as np

from isocorrect.errors import ParameterError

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
    half = window // 2
    x = np.arange(-half, half + 1, dtype=float)
    X = np.vander(x, order + 1, increasing=True)
    hat_row = X[half] @ np.linalg.pinv(X)
    return hat_row


def estimate_noise_sd(torque_nm, fs_hz: float, window_s: float = 0.25, order: int = 3) -> float:
    """Sensor-noise SD estimated from the reading itself, N·m.

    σ̂ = 1.4826 · MAD(r) / √(1 − h₀), r = R − SG(R), with SG a Savitzky–Golay
    smooth (degree ``order``, ``window_s`` wide) and h₀ its centre weight; for
    white noise E[r²] = σ²(1 − h₀), hence the division. Robust to the few
    samples where the torque changes faster than the smooth can follow.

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

    Returns
    -------
    float
        The estimate (0 for fewer samples than one window).

    Notes
    -----
    Noise low-passed below about 2/window_s Hz by the ergometer is partly
    taken as signal and underestimated.
    """
    r = np.asarray(torque_nm, dtype=float)
    if not (fs_hz > 0 and math.isfinite(fs_hz)):
        return 0.0
    w = int(round(window_s * fs_hz)) | 1
    w = max(w, order + 3 if (order + 3) % 2 else order + 4)
    if r.size < 2 * w:
        return 0.0
    h = savgol_centre_weights(w, order)
    smooth = np.convolve(r, h[::-1], mode="valid")
    resid = r[w // 2: w // 2 + smooth.size] - smooth
    keep = np.ones(resid.size, bool)
    sd = _robust_sd(resid)
    for _ in range(2):
        # leave out the neighbourhood of jumps the smooth cannot follow (torque onsets)
        bad = (np.abs(resid) > 4.0 * sd).astype(float)
        near = np.convolve(bad, np.ones(w), mode="same") > 0
        if np.count_nonzero(~near) < max(w, resid.size // 4):
            break
        keep = ~near
        sd = _robust_sd(resid[keep])
    return sd / math.sqrt(max(1.0 - h[w // 2], 1e-12))


def _robust_sd(x: np.ndarray) -> float:
    med = np.median(x)
    return 1.4826 * float(np.median(np.abs(x - med)))


__all__ = ["Uncertainty", "z_value", "parameter_steps", "perturbed_models", "propagate",
           "estimate_noise_sd", "savgol_centre_weights", "STEP_FRACTION"]
