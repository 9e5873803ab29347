"""The building blocks every effect is made of: parameters and hooks.

An effect contributes to one or more places of the pad mechanics (DESIGN §2)::

    Q = C_m − Σ limb_torque                       (torque the limb transmits)
    F_t = Σ axial_force + |F_n| · Σ friction_gain  (force along the limb at the pad)
    M = V·Q − F_t·ds/dα                            (torque on the arm about O_e)
    R = M − Σ ergometer_torque + Σ reading_term    (what the ergometer reports)

with |F_n| = |Q| / s. Each hook returns an array (or 0.0) given the
:class:`Context`; a plug-in effect written by a user implements the same
hooks (usually only :meth:`Effect.reading_term`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.geometry import Geometry
from isocorrect.kinematics import Kinematics


@dataclass(frozen=True)
class Parameter:
    """A numeric effect parameter.

    Attributes
    ----------
    name : str
        The fixed public name, unit in the suffix (``strap_k_n_per_m``).
    unit : str
        Unit, as printed (``N/m``).
    description : str
        What it means physically.
    default : float
        Value used when the user does not set one.
    plausible : (float, float)
        Range seen in people; a fitted value outside it is flagged implausible.
    bounds : (float, float)
        Hard limits; a value outside is an error (fits stay inside).
    initial : float or None
        Starting value for fits (default: ``default``).
    """

    name: str
    unit: str
    description: str
    default: float
    plausible: tuple[float, float]
    bounds: tuple[float, float] = (-math.inf, math.inf)
    initial: float | None = None
    upper_open: bool = False

    def check(self, value: Any) -> float:
        """Return ``value`` as float, or raise :class:`ParameterError`."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{self.name} = {value!r} is not a number") from None
        if not math.isfinite(v):
            raise ParameterError(f"{self.name} = {value!r} is not a finite number")
        lo, hi = self.bounds
        too_high = v >= hi if self.upper_open else v > hi
        if v < lo or too_high:
            rng = f"[{lo:g}, {hi:g}{')' if self.upper_open else ']'}"
            unit = "" if self.unit == "1" else f" {self.unit}"
            raise ParameterError(
                f"{self.name} = {v:g}{unit} is out of range {rng}: {self.description}")
        return v

    def is_plausible(self, value: float) -> bool:
        """True when ``value`` lies in the plausible range."""
        return self.plausible[0] <= value <= self.plausible[1]

    @property
    def start(self) -> float:
        return self.default if self.initial is None else self.initial


@dataclass(frozen=True)
class Implausible:
    """A parameter value outside its plausible range (see :func:`implausible_values`).

    Attributes
    ----------
    name : str
        Public parameter name (``limb_com_m``).
    value : float
        The value, in the parameter's unit.
    unit : str
        The parameter's unit (``m``; ``1`` for a dimensionless one).
    plausible : (float, float)
        The plausible range, same unit.
    description : str
        What the parameter means physically.
    """

    name: str
    value: float
    unit: str
    plausible: tuple[float, float]
    description: str

    @property
    def side(self) -> str:
        """``"high"`` when the value lies above the plausible range, else ``"low"``."""
        return "high" if self.value > self.plausible[1] else "low"


def implausible_values(specs, values, names=None) -> list[Implausible]:
    """Parameters whose value lies outside the plausible range of its :class:`Parameter`.

    A value v of parameter p is implausible when ``v < p.plausible[0]`` or
    ``v > p.plausible[1]`` (the range seen in people, e.g. 0–0.25 for the
    relative offset E, 5–50 cm for the limb's centre of mass). Unlike
    :attr:`Parameter.bounds` this is no error: the value can be computed with,
    but most likely was typed in the wrong unit.

    Parameters
    ----------
    specs : mapping of str to Parameter
        Parameter specifications by name (e.g. :meth:`Model.parameter_specs`);
        options and other entries are ignored.
    values : mapping of str to float
        Parameter values by name.
    names : iterable of str, optional
        The names to check (default: every name in both ``specs`` and ``values``).
        Names without a numeric spec or a value are skipped.

    Returns
    -------
    list of Implausible
        In the order of ``names`` (or of ``specs``), empty when all are plausible.
    """
    order = list(specs) if names is None else list(names)
    out: list[Implausible] = []
    for name in order:
        spec = specs.get(name)
        if not isinstance(spec, Parameter) or name not in values:
            continue
        try:
            v = float(values[name])
        except (TypeError, ValueError):
            continue
        if math.isfinite(v) and not spec.is_plausible(v):
            out.append(Implausible(name, v, spec.unit, tuple(spec.plausible), spec.description))
    return out


@dataclass(frozen=True)
class Option:
    """A non-numeric effect setting (a choice, or a table)."""

    name: str
    description: str
    default: Any
    choices: tuple[str, ...] | None = None

    def check(self, value: Any) -> Any:
        if self.choices is not None:
            v = str(value).strip().lower()
            if v not in self.choices:
                raise ParameterError(
                    f"{self.name} = {value!r}: choose one of {', '.join(self.choices)}")
            return v
        return value


@dataclass
class Context:
    """Everything a hook may need at the samples of one evaluation.

    Attributes
    ----------
    kin : Kinematics
        α, α̇, α̈.
    geom : Geometry
        β, V, dV/dα, s, ds/dα for the model's offset.
    params : dict
        All numeric parameters and options of the model, by name.
    muscle_torque_nm : ndarray or None
        C_m, when known (forward evaluations and fits against a reference).
    cache : dict
        Scratch space for effects that share work.
    """

    kin: Kinematics
    geom: Geometry
    params: dict[str, Any]
    muscle_torque_nm: np.ndarray | None = None
    cache: dict[str, Any] = field(default_factory=dict)

    @property
    def beta_dot_rad_s(self) -> np.ndarray:
        """β̇ = V α̇."""
        return self.geom.V * self.kin.alpha_dot_rad_s

    @property
    def beta_ddot_rad_s2(self) -> np.ndarray:
        """β̈ = (dV/dα) α̇² + V α̈."""
        k = self.kin
        return self.geom.dV_dalpha * k.alpha_dot_rad_s ** 2 + self.geom.V * k.alpha_ddot_rad_s2

    @property
    def s_dot_m_s(self) -> np.ndarray:
        """ṡ = (ds/dα) α̇: the rate the limb slides along the pad, m/s."""
        return self.geom.ds_dalpha_m * self.kin.alpha_dot_rad_s


class Effect:
    """Base class of a physical effect. Subclasses set the class attributes and
    override the hooks they contribute to; the others contribute nothing.

    Attributes
    ----------
    name : str
        Catalogue name (``offset``, ``strap``...).
    summary : str
        One line for listings.
    parameters : tuple of Parameter
    options : tuple of Option
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    options: ClassVar[tuple[Option, ...]] = ()

    # -- hooks -----------------------------------------------------------
    def limb_torque(self, ctx: Context) -> np.ndarray | float:
        """Torque about the joint centre absorbed by the limb itself, N·m."""
        return 0.0

    def axial_force(self, ctx: Context) -> np.ndarray | float:
        """Force along the limb at the pad that does not scale with |F_n|, N."""
        return 0.0

    def friction_gain(self, ctx: Context) -> np.ndarray | float:
        """Signed factor g with F_t = g·|F_n| (Coulomb-like), dimensionless."""
        return 0.0

    def ergometer_torque(self, ctx: Context) -> np.ndarray | float:
        """Torque the ergometer itself subtracts from its reading, N·m."""
        return 0.0

    def reading_term(self, ctx: Context) -> np.ndarray | float:
        """Torque added to the reading, N·m; may use ``ctx.muscle_torque_nm``.

        For plug-ins. When it depends on C_m and the effect does not define
        :meth:`invert_reading_term`, the model inverts by fixed-point iteration.
        """
        return 0.0

    has_reading_term: ClassVar[bool] = False

    def check_params(self, params: dict[str, Any]) -> None:
        """Cross-parameter checks (hook); single values are checked by Parameter."""

    def __repr__(self) -> str:
        return f"<effect {self.name}>"


def as_array(x, n: int) -> np.ndarray:
    """Broadcast a hook result (scalar or array) to length ``n``."""
    return np.broadcast_to(np.asarray(x, dtype=float), (n,))


__all__ = ["Parameter", "Implausible", "implausible_values", "Option", "Context", "Effect", "Geometry", "Kinematics", "as_array"]
