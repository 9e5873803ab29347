"""First-order error bounds of a correction, and when they are not enough.

The corrected torque is a closed-form function C(R, θ) of the reading R and the model
parameters θ. To first order, Var C = J Σ Jᵀ + (∂C/∂R)² σ_n², J the forward finite
differences of the exact inverse (:func:`perturbed_models`, :func:`propagate`); the
same perturbed evaluations give the bounds of every movement outcome.
:func:`nonlinearity_index` says, before anything is evaluated, when the curvature in
(E, φ) or in mass × centre of mass makes first order too short; the bounds then come
from :mod:`isocorrect.correct.montecarlo`. The sensor noise is estimated by
:mod:`isocorrect.signal.noise`; the noise of the arm's acceleration, which every term in
α̈ (limb inertia) carries, by :mod:`isocorrect.signal.derivative`
(:func:`acceleration_variance`). See ``docs/physics.md`` (error bounds, acceleration).

References
----------
JCGM 100:2008 (GUM), §5 (law of propagation of uncertainty) and §5.1.2 (higher-order terms).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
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
        the data (:func:`isocorrect.signal.noise.estimate_noise_sd`).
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

#: Step in α̈ of the sensitivity ∂C/∂α̈, rad/s² (every catalogue term is linear in α̈).
ACCEL_STEP_RAD_S2 = 1.0


def acceleration_variance(model, kin, reading_nm, corrected_nm):
    """Var C per sample from the noise of the arm's acceleration α̈.

    α̈ is differentiated from a noisy velocity (:mod:`isocorrect.signal.derivative`),
    with SD s_α̈ per sample (``kin.alpha_ddot_sd_rad_s2``); to first order::

        Var_α̈ C = (∂C/∂α̈)² s_α̈²,   ∂C/∂α̈ = (C(α̈ + h) − C(α̈)) / h

    (for limb inertia ∂C/∂α̈ = ±I V: the term I β̈ with β̈ = V′ α̇² + V α̈).

    Parameters
    ----------
    model : Model
    kin : Kinematics
        With ``alpha_ddot_sd_rad_s2`` (None: α̈ exact, no contribution).
    reading_nm, corrected_nm : ndarray
        The reading R and the corrected torque C = ``model.inverse(kin, R)``.

    Returns
    -------
    ndarray or float
        Variance, N·m², per sample; 0.0 when no effect uses α̈ or α̈ is exact.
    """
    sd = getattr(kin, "alpha_ddot_sd_rad_s2", None)
    uses = model.needs_acceleration
    if sd is None or not uses or not np.any(sd > 0):
        return 0.0
    h = ACCEL_STEP_RAD_S2
    bumped = replace(kin, alpha_ddot_rad_s2=kin.alpha_ddot_rad_s2 + h, alpha_ddot_sd_rad_s2=None)
    dc = (model.inverse(bumped, reading_nm) - corrected_nm) / h
    return (dc * sd) ** 2

def input_acceleration_variance(model, kin, reference_nm):
    """Var of a model's predicted reading per sample from the noise of its input α̈.

    The forward counterpart of :func:`acceleration_variance`: a fit's residual holds,
    besides the reading's noise, the noise α̈ injects through the model's own terms,
    (∂F/∂α̈)² s_α̈² with F = ``model.forward(kin, reference_nm)``.

    Parameters
    ----------
    model : Model
    kin : Kinematics
        With ``alpha_ddot_sd_rad_s2`` (None: α̈ exact, no contribution).
    reference_nm : ndarray
        The muscle torque the forward model takes.

    Returns
    -------
    ndarray or float
        Variance, N·m², per sample; 0.0 when no effect uses α̈ or α̈ is exact.
    """
    sd = getattr(kin, "alpha_ddot_sd_rad_s2", None)
    if sd is None or not model.needs_acceleration or not np.any(sd > 0):
        return 0.0
    h = ACCEL_STEP_RAD_S2
    bumped = replace(kin, alpha_ddot_rad_s2=kin.alpha_ddot_rad_s2 + h, alpha_ddot_sd_rad_s2=None)
    df = (model.forward(bumped, reference_nm) - model.forward(kin, reference_nm)) / h
    return (df * sd) ** 2

#: Non-linearity index above which the bounds come from Monte Carlo (see the module notes).
NONLINEAR_THRESHOLD = 0.3
#: Relative torque below which a first-order SD counts as no spread (0.2 % of the torque).
NONLINEAR_FLOOR = 2e-3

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
    if "phi_deg" in model.limb_angle_parameters and "phi_deg" in sd:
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
    if model.has_weight and "limb_mass_kg" in sd and "limb_com_m" in sd:
        m = float(model.params.get("limb_mass_kg", 0.0) or 0.0)
        lg = float(model.params.get("limb_com_m", 0.0) or 0.0)
        if m > 0 and lg > 0:
            rm, rl = sd["limb_mass_kg"] / m, sd["limb_com_m"] / lg
            nu = max(nu, rm * rl / math.hypot(rm, rl))
    return nu


def use_monte_carlo(model, unc: Uncertainty) -> bool:
    """True when :func:`nonlinearity_index` exceeds :data:`NONLINEAR_THRESHOLD`."""
    return len(unc.names) > 0 and nonlinearity_index(model, unc) > NONLINEAR_THRESHOLD


__all__ = ["Uncertainty", "z_value", "parameter_steps", "perturbed_models", "propagate",
           "STEP_FRACTION", "nonlinearity_index", "use_monte_carlo", "NONLINEAR_THRESHOLD",
           "NONLINEAR_FLOOR", "acceleration_variance", "input_acceleration_variance",
           "ACCEL_STEP_RAD_S2"]
