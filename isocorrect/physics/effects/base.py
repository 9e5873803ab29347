"""The building blocks every effect is made of: parameters, hooks and self-description.

An effect contributes to one or more places of the pad mechanics (docs/plugins.md)::

    kin = Σ kinematics(recorded kin)               (angle channel → arm: encoder zero, lag)
    Q = C_m − Σ limb_torque                       (torque the limb transmits)
    F_t = Σ axial_force + |F_n| · Σ friction_gain  (force along the limb at the pad)
    M = V·Q − F_t·ds/dα                            (torque on the arm about O_e)
    R₀ = M − Σ ergometer_torque + Σ reading_term   (what the ergometer computes)
    R = sensor(R₀)                                 (torque channel: gain, zero offset)

with |F_n| = |Q| / s. Each hook returns an array (or 0.0) given the
:class:`Context`. An effect also describes itself: which parameters a fit
frees, where a fit starts, which residual signature it leaves, whether it
needs the arm's acceleration. A hook counts as used when the class overrides
it (no flag to set).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from isocorrect.errors import ParameterError
from isocorrect.physics.geometry import Geometry, GeometryPartials
from isocorrect.physics.kinematics import Kinematics
from isocorrect.units import DEG

#: The offset's parameters (public names), on which every geometric quantity depends.
GEOMETRY_NAMES = ("E", "phi_deg", "arm_length_m")
#: Relative step of the finite-difference defaults of :class:`Effect`'s derivatives.
FD_STEP = 1e-6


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
        α, α̇, α̈ of the arm (after the effects' :meth:`Effect.kinematics`).
    geom : Geometry
        β, V, dV/dα, s, ds/dα for the model's offset, at ``kin``.
    params : dict
        All numeric parameters and options of the model, by name.
    muscle_torque_nm : ndarray or None
        C_m, when known (forward evaluations and fits against a reference).
    cache : dict
        Scratch space for effects that share work.
    recorded : Kinematics or None
        The kinematics as the angle channel recorded them (what the ergometer
        itself sees, e.g. for its gravity model); ``kin`` when None.
    to_arm : callable or None
        ``to_arm(kin) -> Kinematics``: the recorded → arm map of the model
        (for a weighing angle, say); identity when None.
    """

    kin: Kinematics
    geom: Geometry
    params: dict[str, Any]
    muscle_torque_nm: np.ndarray | None = None
    cache: dict[str, Any] = field(default_factory=dict)
    recorded: Kinematics | None = None
    to_arm: Any = None

    @property
    def recorded_kin(self) -> Kinematics:
        """The recorded kinematics (``kin`` when the model has no angle-channel effect)."""
        return self.kin if self.recorded is None else self.recorded

    def arm_angle_rad(self, recorded_alpha_rad: float) -> float:
        """The arm angle at a recorded, still angle (e.g. a weighing), rad."""
        if self.to_arm is None:
            return float(recorded_alpha_rad)
        return float(self.to_arm(Kinematics.static([recorded_alpha_rad])).alpha_rad[0])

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

    def geometry_partial(self, name: str) -> GeometryPartials:
        """∂(β, V, dV/dα, s, ds/dα)/∂name at ``kin`` for a geometry parameter.

        Parameters
        ----------
        name : str
            ``E``, ``phi_deg`` (per degree) or ``arm_length_m``.

        Returns
        -------
        GeometryPartials
        """
        key = f"geometry_partial_{name}"
        if key not in self.cache:
            if name == "phi_deg":
                p = self.geom.partials(("phi_rad",))["phi_rad"]
                p = GeometryPartials(*(DEG * x for x in (p.beta_rad, p.V, p.dV_dalpha, p.s_m,
                                                         p.ds_dalpha_m)))
            else:
                p = self.geom.partials((name,))[name]
            self.cache[key] = p
        return self.cache[key]

    def with_param(self, name: str, value: float) -> "Context":
        """A copy with one parameter changed (the geometry recomputed for E, φ, l_e)."""
        params = {**self.params, name: value}
        geom = self.geom
        if name in GEOMETRY_NAMES:
            geom = Geometry.at(self.kin.alpha_rad, params["E"], params["phi_deg"] * DEG,
                               params["arm_length_m"], trig=self.kin.trig)
        return Context(kin=self.kin, geom=geom, params=params,
                       muscle_torque_nm=self.muscle_torque_nm, recorded=self.recorded,
                       to_arm=self.to_arm)


#: Hooks of the pad mechanics; an effect uses the ones its class overrides.
HOOKS = ("kinematics", "limb_torque", "axial_force", "friction_gain", "ergometer_torque",
         "reading_term", "sensor")

#: Residual families an effect can declare as its signature (:mod:`isocorrect.diagnose.signatures`).
SIGNATURE_FAMILIES = ("constant", "torque", "torque_dir", "speed", "speed2", "accel")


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
    free_parameters : tuple of str
        The parameters a fit frees (default: all of ``parameters``).
    signature : tuple of str
        Residual families (:data:`SIGNATURE_FAMILIES`) the effect leaves when
        it is missing from a model.
    needs_acceleration : bool
        Whether the effect uses α̈ (its bounds depend on the differentiator).
    identified_by : str
        The run that identifies the effect (said when it ties with another).
    has_reading_term : bool
        Derived: whether the class overrides :meth:`reading_term`.
    pointwise : bool or None
        Whether the effect's hooks at a sample look at that sample alone (the correction
        may then run block by block). ``None`` (not declared): true for a built-in effect,
        false for a plug-in (:func:`is_pointwise`); a time shift declares ``False``.
    inverse_gain_varies : bool
        Whether ∂C_m/∂R differs from 1/V (the correction must differentiate
        the inverse); derived True for reading and sensor hooks.
    limb_angle_parameters : tuple of str
        The parameters that move the limb angle β (the offset's ``E`` and
        ``phi_deg``): a correction's sensitivity to them moves β too.
    limb_weight : bool
        Whether the effect is the limb's weight: its ``gravity_model`` option
        names the ergometer's own gravity model, and the correction reports the
        weight's share of the corrected torque.
    limb_parameters : tuple of str
        The limb's own parameters (mass, centre of mass...), unused when the
        ergometer's gravity table already holds the limb (``table_in_reading``).
    weight_scaling_models : tuple of str
        The gravity models under which each of the effect's terms is ∝ m·l_G, so
        that its sensitivities to ``limb_mass_kg`` and ``limb_com_m`` are exact
        without an evaluation.
    hooks : tuple of str
        Derived: the hooks (:data:`HOOKS`) the class overrides.
    """

    name: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    parameters: ClassVar[tuple[Parameter, ...]] = ()
    options: ClassVar[tuple[Option, ...]] = ()
    free_parameters: ClassVar[tuple[str, ...]] = ()
    signature: ClassVar[tuple[str, ...]] = ()
    needs_acceleration: ClassVar[bool] = False
    identified_by: ClassVar[str] = ""
    has_reading_term: ClassVar[bool] = False
    pointwise: ClassVar[bool | None] = None
    inverse_gain_varies: ClassVar[bool] = False
    limb_angle_parameters: ClassVar[tuple[str, ...]] = ()
    limb_weight: ClassVar[bool] = False
    limb_parameters: ClassVar[tuple[str, ...]] = ()
    weight_scaling_models: ClassVar[tuple[str, ...]] = ()
    hooks: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("free_parameters") is None:
            cls.free_parameters = tuple(p.name for p in cls.parameters)
        cls.hooks = tuple(h for h in HOOKS if getattr(cls, h) is not getattr(Effect, h))
        cls.has_reading_term = "reading_term" in cls.hooks
        cls.inverse_gain_varies = bool(cls.__dict__.get("inverse_gain_varies", False)
                                       or cls.has_reading_term or "sensor" in cls.hooks)

    # -- hooks -----------------------------------------------------------
    def kinematics(self, kin: Kinematics, params: dict[str, Any]) -> Kinematics:
        """The arm's kinematics from the recorded ones (angle-channel effects)."""
        return kin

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

        For plug-ins. When it depends on C_m the model inverts by fixed-point
        iteration.
        """
        return 0.0

    def sensor(self, reading_nm: np.ndarray, ctx: Context) -> np.ndarray:
        """What the torque channel records for the torque R₀ it measures, N·m.

        An effect overriding it must override :meth:`sensor_inverse` too.
        """
        return reading_nm

    def sensor_inverse(self, recorded_nm: np.ndarray, ctx: Context) -> np.ndarray:
        """R₀ from the recorded torque: the exact inverse of :meth:`sensor`."""
        return recorded_nm

    # -- derivatives (for fits) -------------------------------------------
    def derivatives(self, ctx: Context, name: str) -> dict[str, np.ndarray | float]:
        """∂/∂name of the pad-mechanics hooks this effect uses, at ``ctx``.

        Fits use them for an exact Jacobian (:meth:`isocorrect.physics.model.Model.jacobian`).
        The default takes central finite differences of the hooks (so plug-ins
        work unchanged); built-in effects override it with exact derivatives.

        Parameters
        ----------
        ctx : Context
        name : str
            One of this effect's parameters, or a geometry parameter
            (:data:`GEOMETRY_NAMES`: E, phi_deg, arm_length_m).

        Returns
        -------
        dict
            Keys among ``limb``, ``axial``, ``gain``, ``erg``, ``reading`` (a missing
            key: zero), per unit of the parameter.
        """
        used = [k for k, h in _HOOK_KEYS.items() if h in self.hooks]
        if not used:
            return {}

        def hooks_at(c: Context) -> dict[str, np.ndarray]:
            n = len(c.kin)
            return {k: as_array(getattr(self, _HOOK_KEYS[k])(c), n) for k in used}

        return _central(ctx, name, hooks_at)

    def sensor_slope(self, reading_nm: np.ndarray, ctx: Context) -> np.ndarray:
        """∂sensor(R₀)/∂R₀ (default: central finite differences)."""
        r = np.asarray(reading_nm, float)
        h = FD_STEP * np.maximum(np.abs(r), 1.0)
        return (as_array(self.sensor(r + h, ctx), r.size)
                - as_array(self.sensor(r - h, ctx), r.size)) / (2.0 * h)

    def sensor_derivative(self, reading_nm: np.ndarray, ctx: Context, name: str) -> np.ndarray:
        """∂sensor(R₀)/∂name at fixed R₀ (default: central finite differences)."""
        r = np.asarray(reading_nm, float)
        d = _central(ctx, name, lambda c: {"s": as_array(self.sensor(r, c), r.size)})
        return d.get("s", 0.0)

    # -- self-description ------------------------------------------------
    def start(self, run) -> dict[str, float]:
        """Start values of the free parameters for a fit to ``run``.

        Parameters
        ----------
        run : object
            With ``kin``, ``reading_nm`` and ``reference_nm`` (a
            :class:`~isocorrect.diagnose.run.Run`).

        Returns
        -------
        dict
            Default: each parameter's :attr:`Parameter.start`.
        """
        by_name = {p.name: p for p in self.parameters}
        return {n: by_name[n].start for n in self.free_parameters if n in by_name}

    def alternative_starts(self, first: dict[str, float], start: dict[str, float]
                           ) -> list[dict[str, float]]:
        """More starts for parameters whose cost has several minima (default none).

        Parameters
        ----------
        first : dict
            The first start of the fit (a previous fit's values, else ``start``).
        start : dict
            :meth:`start` of the run.
        """
        return []

    def variants(self, run) -> list[tuple[str, dict[str, Any], tuple[str, ...]]]:
        """The forms of the effect a diagnosis should try on ``run``.

        Returns
        -------
        list of (label, params, extra_free)
            A label ('' for the plain effect), option/parameter values, and
            parameters freed on top of :attr:`free_parameters`.
        """
        return [("", {}, ())]

    def fixed_guesses(self, params: dict[str, Any], run) -> tuple[dict[str, Any], str]:
        """Values for fixed parameters that only the run can suggest, and a note saying so.

        Returns
        -------
        (dict, str)
            Parameter values (empty: nothing to guess) and the note.
        """
        return {}, ""

    def fit_note(self, params: dict[str, Any]) -> str:
        """A note on what a fit of this effect can identify ('' when nothing to say)."""
        return ""

    def check_params(self, params: dict[str, Any]) -> None:
        """Cross-parameter checks (hook); single values are checked by Parameter."""

    def __repr__(self) -> str:
        return f"<effect {self.name}>"


#: Keys of :meth:`Effect.derivatives` and the hooks they differentiate.
_HOOK_KEYS = {"limb": "limb_torque", "axial": "axial_force", "gain": "friction_gain",
              "erg": "ergometer_torque", "reading": "reading_term"}


def _central(ctx: Context, name: str, evaluate) -> dict[str, np.ndarray]:
    """Central differences of ``evaluate(ctx) -> dict of arrays`` in parameter ``name``.

    One-sided next to a hard bound (a step that leaves the parameter's range).
    """
    v = float(ctx.params[name])
    h = FD_STEP * max(abs(v), 1.0)
    points = []
    for x in (v + h, v - h):
        try:
            points.append((x, evaluate(ctx.with_param(name, x))))
        except ParameterError:
            points.append((v, evaluate(ctx)))
    (x1, f1), (x0, f0) = points
    if x1 == x0:
        return {k: np.zeros_like(f1[k]) for k in f1}
    return {k: (f1[k] - f0[k]) / (x1 - x0) for k in f1}


def as_array(x, n: int) -> np.ndarray:
    """Broadcast a hook result (scalar or array) to length ``n``."""
    return np.broadcast_to(np.asarray(x, dtype=float), (n,))





def is_pointwise(effect: Effect) -> bool:
    """Whether an effect's hooks at each sample depend on that sample alone: as it declares
    (:attr:`Effect.pointwise`), else true for a built-in effect (its code in
    :mod:`isocorrect.physics.effects`) and false for a plug-in, which the library cannot
    vouch for."""
    declared = type(effect).pointwise
    if declared is not None:
        return bool(declared)
    return type(effect).__module__.startswith("isocorrect.physics.effects.")


__all__ = ["Parameter", "Implausible", "implausible_values", "Option", "Context", "Effect",
           "is_pointwise",
           "Geometry", "Kinematics", "as_array", "HOOKS", "SIGNATURE_FAMILIES",
           "GEOMETRY_NAMES", "FD_STEP"]
