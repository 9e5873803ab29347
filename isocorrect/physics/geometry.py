"""Exact pad geometry when the joint centre is off the ergometer axis.

Model frame (docs/physics.md §1): origin at the ergometer axis O_e, x horizontal, y up,
angles counter-clockwise from +x. The pad sits on the arm at distance ``l_e``:
P = l_e (cos α, sin α). The joint centre is O_m = d (cos φ, sin φ) with the
relative offset E = d / l_e. All functions are pure, vectorised numpy
expressions of α; angles in radians, lengths in metres.

Writing u = α − φ and q = 1 − 2E cos u + E²:

=================  =====================================================
β                  α + atan2(E sin u, 1 − E cos u)   (paper Eq. 9, exact)
V = dβ/dα          (1 − E cos u) / q                 (paper Eq. 17, exact)
dV/dα              E sin u (E² − 1) / q²
s                  l_e √q    (lever from joint centre to pad)
ds/dα              d l_e sin u / s = l_e E sin u / √q
=================  =====================================================

The form of β avoids any unwrapping: for E < 1 the second term lies in
(−π/2, π/2), so β is continuous wherever α is.

References
----------
docs/physics.md §1 and §7; the paper's Eqs. 8–12 and 17 (its Eq. 19 has a sign slip:
the exact lever is ``s`` above).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from isocorrect.errors import ParameterError

#: Geometry parameters every model has (E is forced to 0 without ``offset``).
GEOMETRY_PARAMS = ("E", "phi_deg", "arm_length_m")


def check_offset(E: float, phi_rad: float = 0.0, arm_length_m: float | None = None) -> None:
    """Raise :class:`ParameterError` unless 0 ≤ E < 1, φ finite and l_e > 0.

    Parameters
    ----------
    E
        Relative offset d / l_e (dimensionless).
    phi_rad
        Direction of the joint centre from the ergometer axis, model frame, rad.
    arm_length_m
        Distance from the ergometer axis to the pad, m (optional).

    Raises
    ------
    ParameterError
        With a one-line message naming the bad value.
    """
    if not _finite(E):
        raise ParameterError(f"E = {E!r} is not a finite number")
    if E < 0 or E >= 1:
        raise ParameterError(
            f"E = {E:g} is out of range: the relative offset must satisfy 0 <= E < 1 "
            "(the joint centre must be closer to the axis than the pad is)")
    if not _finite(phi_rad):
        raise ParameterError(f"phi = {phi_rad!r} is not a finite angle")
    if arm_length_m is not None:
        if not _finite(arm_length_m):
            raise ParameterError(f"arm_length_m = {arm_length_m!r} is not a finite number")
        if arm_length_m <= 0:
            raise ParameterError(
                f"arm_length_m = {arm_length_m:g} m: the arm length must be positive")


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _alpha(alpha_rad) -> np.ndarray:
    a = np.asarray(alpha_rad, dtype=float)
    if a.size and not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a.ravel()))[0])
        raise ParameterError(f"arm angle is not finite at sample {bad} (NaN or inf)")
    return a


def limb_angle(alpha_rad, E: float, phi_rad: float) -> np.ndarray:
    """Limb angle β about the joint centre, rad.

    ``β = α + atan2(E sin(α − φ), 1 − E cos(α − φ))``, equal to the paper's
    ``atan2(sin α − E sin φ, cos α − E cos φ)`` but continuous in α.
    """
    check_offset(E, phi_rad)
    a = _alpha(alpha_rad)
    u = a - phi_rad
    return a + np.arctan2(E * np.sin(u), 1.0 - E * np.cos(u))


def velocity_ratio(alpha_rad, E: float, phi_rad: float) -> np.ndarray:
    """V = dβ/dα = (1 − E cos(α − φ)) / (1 − 2E cos(α − φ) + E²), dimensionless.

    The offset-only correction factor: reading = V × muscle torque.
    """
    check_offset(E, phi_rad)
    u = _alpha(alpha_rad) - phi_rad
    c = np.cos(u)
    return (1.0 - E * c) / (1.0 - 2.0 * E * c + E * E)


def velocity_ratio_derivative(alpha_rad, E: float, phi_rad: float) -> np.ndarray:
    """dV/dα = E sin(α − φ) (E² − 1) / q², per rad."""
    check_offset(E, phi_rad)
    u = _alpha(alpha_rad) - phi_rad
    q = 1.0 - 2.0 * E * np.cos(u) + E * E
    return E * np.sin(u) * (E * E - 1.0) / (q * q)


def lever(alpha_rad, E: float, phi_rad: float, arm_length_m: float) -> np.ndarray:
    """s = l_e √(1 − 2E cos(α − φ) + E²): joint centre to pad, m."""
    check_offset(E, phi_rad, arm_length_m)
    u = _alpha(alpha_rad) - phi_rad
    return arm_length_m * np.sqrt(1.0 - 2.0 * E * np.cos(u) + E * E)


def lever_derivative(alpha_rad, E: float, phi_rad: float, arm_length_m: float) -> np.ndarray:
    """ds/dα = l_e E sin(α − φ) / √q, m/rad."""
    check_offset(E, phi_rad, arm_length_m)
    u = _alpha(alpha_rad) - phi_rad
    return arm_length_m * E * np.sin(u) / np.sqrt(1.0 - 2.0 * E * np.cos(u) + E * E)


@dataclass(frozen=True)
class Geometry:
    """All geometric quantities at a set of arm angles, computed once.

    Attributes
    ----------
    alpha_rad : ndarray
        Arm angles, rad.
    V, dV_dalpha : ndarray
        Velocity ratio dβ/dα and its derivative (per rad).
    s_m, ds_dalpha_m : ndarray
        Lever joint centre → pad (m) and its derivative (m/rad).
    E, phi_rad, arm_length_m : float
        The offset that produced them.
    cos_u, sin_u : ndarray
        cos(α − φ), sin(α − φ).
    beta_rad, cos_beta, sin_beta : ndarray
        Limb angle β (rad) and its cosine and sine, computed when first asked for.
    """

    alpha_rad: np.ndarray
    V: np.ndarray
    dV_dalpha: np.ndarray
    s_m: np.ndarray
    ds_dalpha_m: np.ndarray
    E: float
    phi_rad: float
    arm_length_m: float
    cos_u: np.ndarray = field(repr=False, compare=False, default=None)
    sin_u: np.ndarray = field(repr=False, compare=False, default=None)

    @classmethod
    def at(cls, alpha_rad, E: float, phi_rad: float, arm_length_m: float,
           trig: tuple[np.ndarray, np.ndarray] | None = None) -> "Geometry":
        """Evaluate every quantity at ``alpha_rad`` in one pass.

        Parameters
        ----------
        alpha_rad : array_like
            Arm angles, rad.
        E, phi_rad, arm_length_m : float
            The offset.
        trig : (ndarray, ndarray), optional
            (cos α, sin α) when already known (:attr:`Kinematics.trig`): then
            cos(α − φ) and sin(α − φ) follow by the angle-difference identities.

        Raises
        ------
        ParameterError
            For an offset out of range or a non-finite angle.
        """
        check_offset(E, phi_rad, arm_length_m)
        a = _alpha(alpha_rad)
        if trig is None:
            u = a - phi_rad
            c, sn = np.cos(u), np.sin(u)
        else:
            ca, sa = trig
            cp, sp = math.cos(phi_rad), math.sin(phi_rad)
            c, sn = ca * cp + sa * sp, sa * cp - ca * sp
        q = 1.0 - 2.0 * E * c + E * E
        rq = np.sqrt(q)
        return cls(
            alpha_rad=a,
            V=(1.0 - E * c) / q,
            dV_dalpha=E * sn * (E * E - 1.0) / (q * q),
            s_m=arm_length_m * rq,
            ds_dalpha_m=arm_length_m * E * sn / rq,
            E=float(E),
            phi_rad=float(phi_rad),
            arm_length_m=float(arm_length_m),
            cos_u=c, sin_u=sn,
        )

    @cached_property
    def beta_rad(self) -> np.ndarray:
        """Limb angle β = α + atan2(E sin u, 1 − E cos u), rad."""
        return self.alpha_rad + np.arctan2(self.E * self.sin_u, 1.0 - self.E * self.cos_u)

    @cached_property
    def _cos_sin_beta(self) -> tuple[np.ndarray, np.ndarray]:
        # β = α + δ with cos δ = (1 − E cos u)/√q, sin δ = E sin u/√q, and α = u + φ
        E, c, sn = self.E, self.cos_u, self.sin_u
        rq = self.s_m / self.arm_length_m
        cd, sd = (1.0 - E * c) / rq, E * sn / rq
        cp, sp = math.cos(self.phi_rad), math.sin(self.phi_rad)
        ca, sa = c * cp - sn * sp, sn * cp + c * sp
        return ca * cd - sa * sd, sa * cd + ca * sd

    @property
    def cos_beta(self) -> np.ndarray:
        """cos β, without computing β."""
        return self._cos_sin_beta[0]

    @property
    def sin_beta(self) -> np.ndarray:
        """sin β, without computing β."""
        return self._cos_sin_beta[1]

    @property
    def offset_m(self) -> float:
        """Offset distance d = E l_e, m."""
        return self.E * self.arm_length_m

    def partials(self, names=("E", "phi_rad", "arm_length_m")) -> dict[str, "GeometryPartials"]:
        """Exact derivatives in ``names`` among E, φ (per rad) and l_e (:func:`geometry_partials`)."""
        return _partials(self, names)


@dataclass(frozen=True)
class GeometryPartials:
    """Derivatives of the :class:`Geometry` quantities with respect to one offset parameter.

    Attributes
    ----------
    beta_rad, V, dV_dalpha, s_m, ds_dalpha_m : ndarray
        ∂β, ∂V, ∂(dV/dα), ∂s, ∂(ds/dα) per unit of the parameter (per rad for φ).
    """

    beta_rad: np.ndarray
    V: np.ndarray
    dV_dalpha: np.ndarray
    s_m: np.ndarray
    ds_dalpha_m: np.ndarray


def geometry_partials(alpha_rad, E: float, phi_rad: float,
                      arm_length_m: float) -> dict[str, GeometryPartials]:
    """Exact derivatives of β, V, dV/dα, s and ds/dα with respect to E, φ and l_e.

    With u = α − φ, c = cos u, σ = sin u and q = 1 − 2E c + E², ∂q/∂E = 2(E − c)::

        ∂β/∂E = σ / q                      ∂β/∂φ = 1 − V
        ∂V/∂E = (−c q − (1 − E c) ∂q/∂E) / q²
        ∂V/∂φ = −dV/dα,   ∂(dV/dα)/∂φ = −E (E² − 1)(c q − 4E σ²) / q³
        ∂(dV/dα)/∂E = σ (3E² − 1) / q² − 2E σ (E² − 1) ∂q/∂E / q³
        ∂s/∂E = l_e (E − c) / √q           ∂s/∂φ = −ds/dα,   ∂s/∂l_e = √q
        ∂(ds/dα)/∂E = l_e σ (1 − E c) / q^{3/2}
        ∂(ds/dα)/∂φ = −l_e E (c q − E σ²) / q^{3/2},   ∂(ds/dα)/∂l_e = E σ / √q

    Parameters
    ----------
    alpha_rad, E, phi_rad, arm_length_m
        As :meth:`Geometry.at`.

    Returns
    -------
    dict
        ``{"E": ..., "phi_rad": ..., "arm_length_m": ...}`` of :class:`GeometryPartials`.

    Raises
    ------
    ParameterError
        For an offset out of range (:func:`check_offset`).
    """
    return Geometry.at(alpha_rad, E, phi_rad, arm_length_m).partials()


def _partials(g: Geometry, names) -> dict[str, GeometryPartials]:
    """The formulas of :func:`geometry_partials` from a :class:`Geometry`, for ``names``."""
    E, c, sn, le = g.E, g.cos_u, g.sin_u, g.arm_length_m
    rq = g.s_m / le
    q = rq * rq
    e2m1 = E * E - 1.0
    out = {}
    if "E" in names:
        q_e = 2.0 * (E - c)
        out["E"] = GeometryPartials(
            beta_rad=sn / q, V=(-c * q - (1.0 - E * c) * q_e) / (q * q),
            dV_dalpha=sn * (3.0 * E * E - 1.0) / (q * q) - 2.0 * E * sn * e2m1 * q_e / (q * q * q),
            s_m=le * (E - c) / rq, ds_dalpha_m=le * sn * (1.0 - E * c) / (q * rq))
    if "phi_rad" in names:
        out["phi_rad"] = GeometryPartials(
            beta_rad=1.0 - g.V, V=-g.dV_dalpha,
            dV_dalpha=-E * e2m1 * (c * q - 4.0 * E * sn * sn) / (q * q * q),
            s_m=-g.ds_dalpha_m, ds_dalpha_m=-le * E * (c * q - E * sn * sn) / (q * rq))
    if "arm_length_m" in names:
        zero = np.zeros_like(c)
        out["arm_length_m"] = GeometryPartials(
            beta_rad=zero, V=zero, dV_dalpha=zero, s_m=rq, ds_dalpha_m=g.ds_dalpha_m / le)
    return out
