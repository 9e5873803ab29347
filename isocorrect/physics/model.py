"""A model: a set of effects, its parameters, and the closed-form forward and
inverse maps between muscle torque and ergometer reading (docs/catalogue.md).

Forward (muscle torque C_m → reading R), with every term evaluated at the
arm's α, α̇, α̈ (the recorded ones after the angle-channel effects)::

    Q = C_m − Σ limb_torque                 (inertia I β̈, weight m g l_G cos β)
    M = V·Q − S·ds/dα − g·|Q|·(ds/dα)/s     (S: strap force, g: friction gain)
    R₀ = M − G_erg(α) + Σ reading_term      (ergometer gravity model, plug-ins)
    R = sensor(R₀)                          (torque channel: gain, zero offset)

Inverse (R → C_m), exact: R₀ = sensor⁻¹(R); with M_t = R₀ + G_erg + S·ds/dα
and w = g·(ds/dα)/s,
``Q = M_t / (V − w·sgn(M_t))`` (the sign of Q is that of M_t while
V − |w| > 0), then C_m = Q + Σ limb_torque. Plug-in terms that depend on C_m
and bring no inverse of their own are inverted by fixed-point iteration.

No ODE is solved and there is no per-sample Python loop.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from isocorrect.physics import effects as _fx
from isocorrect.physics.effects.base import (Context, Effect, Option, Parameter, as_array,
                                     implausible_values)
from isocorrect.errors import ParameterError
from isocorrect.physics import jacobian as _jac
from isocorrect.physics.geometry import GEOMETRY_PARAMS, Geometry
from isocorrect.physics.kinematics import Kinematics
from isocorrect.units import DEG


def parse_effects(spec: str | Iterable[str | Effect | type[Effect]]) -> list[Effect]:
    """Turn ``"offset+friction"``, ``"offset,strap"`` or a list into effect instances.

    Raises
    ------
    ParameterError
        For an unknown name or a repeated effect.
    """
    if isinstance(spec, str):
        items: list[Any] = [s for s in spec.replace("+", ",").split(",") if s.strip()]
    else:
        items = list(spec)
    out: list[Effect] = []
    for item in items:
        if isinstance(item, Effect):
            eff = item
        elif isinstance(item, type) and issubclass(item, Effect):
            eff = item()
        else:
            eff = _fx.get(str(item))()
        if any(e.name == eff.name for e in out):
            raise ParameterError(f"effect {eff.name!r} is listed twice")
        out.append(eff)
    # built-ins in catalogue order, plug-ins after them in the order given
    order = {name: i for i, name in enumerate(_fx.CATALOGUE)}
    out.sort(key=lambda e: order.get(e.name, len(order)))
    return out


def _moves_limb(effects) -> bool:
    """True when an effect moves the limb angle (the offset): E means something."""
    return any(e.limb_angle_parameters for e in effects)


@dataclass(frozen=True)
class Model:
    """A set of effects with parameter values.

    Parameters
    ----------
    effects : str or iterable
        ``"offset+strap"``, ``["offset", "gravity"]`` or effect instances
        (plug-ins included).
    **params
        Parameter and option values by their public names (``E=0.1``,
        ``phi_deg=90``, ``gravity_model="perfect"``...). Unset ones take the
        effect's default.

    Raises
    ------
    ParameterError
        Unknown parameter, a value out of range, or a parameter of an effect
        that is not in the model.

    Examples
    --------
    >>> import numpy as np
    >>> from isocorrect import Model, Kinematics
    >>> m = Model("offset", E=0.1, phi_deg=90, arm_length_m=0.4)
    >>> kin = Kinematics.static(np.deg2rad([90.0, -90.0]))
    >>> m.forward(kin, 100.0).round(3)
    array([111.111,  90.909])
    """

    effects: tuple[Effect, ...]
    params: Mapping[str, Any]

    def __init__(self, effects: str | Iterable = ("offset",), **params: Any):
        effs = tuple(parse_effects(effects))
        object.__setattr__(self, "effects", effs)
        object.__setattr__(self, "params", self._resolve(effs, params))

    # -- parameters ------------------------------------------------------
    @staticmethod
    def _specs(effs: Iterable[Effect]) -> dict[str, Parameter | Option]:
        specs: dict[str, Parameter | Option] = {}
        for p in _fx.Offset.parameters:  # geometry is always there
            specs[p.name] = p
        for e in effs:
            for p in (*e.parameters, *e.options):
                specs[p.name] = p
        return specs

    @classmethod
    def _resolve(cls, effs, given: Mapping[str, Any]) -> dict[str, Any]:
        specs = cls._specs(effs)
        has_offset = _moves_limb(effs)
        known_elsewhere = {p.name: name for name, c in _fx.CATALOGUE.items()
                           for p in (*c.parameters, *c.options)}
        out: dict[str, Any] = {}
        for name, value in given.items():
            if name not in specs:
                if name in known_elsewhere:
                    raise ParameterError(
                        f"parameter {name!r} belongs to effect {known_elsewhere[name]!r}, "
                        f"which is not in the model ({'+'.join(e.name for e in effs) or 'empty'})")
                raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(specs)}")
            if name == "E" and not has_offset and float(value) != 0.0:
                raise ParameterError("E is set but the model has no 'offset' effect")
            out[name] = specs[name].check(value)
        for name, spec in specs.items():
            out.setdefault(name, spec.default)
        if not has_offset:
            out["E"] = 0.0
        for e in (_fx.Offset(), *effs):
            e.check_params(out)
        return out

    @property
    def names(self) -> tuple[str, ...]:
        """Effect names, in application order."""
        return tuple(e.name for e in self.effects)

    @property
    def spec(self) -> str:
        """The model as ``offset+strap``."""
        return "+".join(self.names)

    def parameter_specs(self) -> dict[str, Parameter]:
        """Numeric parameters of this model, by name."""
        return {k: v for k, v in self._specs(self.effects).items() if isinstance(v, Parameter)}

    def numeric_params(self) -> dict[str, float]:
        """Current numeric parameter values."""
        return {k: float(self.params[k]) for k in self.parameter_specs()}

    def implausible(self, names: Iterable[str] | None = None) -> list:
        """Parameters of this model whose value lies outside its plausible range.

        Parameters
        ----------
        names : iterable of str, optional
            The parameters to check (e.g. the ones a user gave). Default: every
            numeric parameter whose value differs from its default (a default
            such as ``limb_mass_kg = 0`` means "not modelled" and is not flagged).

        Returns
        -------
        list of :class:`~isocorrect.physics.effects.base.Implausible`
            Empty when every checked value is plausible.

        Examples
        --------
        >>> m = Model("offset", E=0.75, phi_deg=90, arm_length_m=0.4)
        >>> [(x.name, x.value, x.plausible) for x in m.implausible()]
        [('E', 0.75, (0.0, 0.25))]
        """
        specs = self.parameter_specs()
        if names is None:
            names = [k for k, p in specs.items() if float(self.params[k]) != float(p.default)]
        return implausible_values(specs, self.numeric_params(), names)

    def with_params(self, **params: Any) -> "Model":
        """A copy with some parameters changed."""
        merged = {k: v for k, v in self.params.items()}
        merged.update(params)
        if not _moves_limb(self.effects):
            merged.pop("E", None)
        return Model(self.effects, **merged)

    def with_effect(self, effect: str | Effect, **params: Any) -> "Model":
        """A copy with one more effect (parameters kept)."""
        merged = {k: v for k, v in self.params.items()}
        merged.update(params)
        if not _moves_limb(self.effects):
            merged.pop("E", None)
        return Model([*self.effects, effect], **merged)

    # -- what the effects say of themselves (docs/plugins.md) ----------------
    @property
    def needs_acceleration(self) -> bool:
        """True when the inverse needs α̈: an effect uses it, or adds a term of the reading."""
        return any(e.needs_acceleration or e.has_reading_term for e in self.effects)

    @property
    def inverse_gain_varies(self) -> bool:
        """True when ∂C/∂R is not 1/V: an effect's inverse is not (R + terms free of R)/V."""
        return any(e.inverse_gain_varies for e in self.effects)

    @property
    def limb_angle_parameters(self) -> tuple[str, ...]:
        """The parameters that move the limb angle β (the offset's E and φ)."""
        return tuple(dict.fromkeys(p for e in self.effects for p in e.limb_angle_parameters))

    @property
    def has_weight(self) -> bool:
        """True when an effect is the limb's weight (the gravity effect)."""
        return any(e.limb_weight for e in self.effects)

    @property
    def gravity_model(self) -> str | None:
        """The ergometer gravity model of the limb's weight; None without a weight effect."""
        return self.params.get("gravity_model") if self.has_weight else None

    @property
    def limb_parameters(self) -> tuple[str, ...]:
        """The limb's own parameters declared by the model's effects."""
        return tuple(dict.fromkeys(p for e in self.effects for p in e.limb_parameters))

    @property
    def weight_scales_with_mgl(self) -> bool:
        """True when every gravity term is ∝ m·l_G, so ∂C/∂m = ΔG/m and ∂C/∂l_G = ΔG/l_G:
        the weight's gravity model scales (a weighing, or none) and the inverse is linear
        in the reading."""
        weights = [e for e in self.effects if e.limb_weight]
        return (bool(weights) and not self.inverse_gain_varies
                and all(self.params.get("gravity_model") in e.weight_scaling_models
                        for e in weights))

    def without_weight(self) -> "Model":
        """The same model without its weight effect (and without E if it has no offset)."""
        keep = [e for e in self.effects if not e.limb_weight]
        specs = Model._specs(keep)
        params = {k: v for k, v in self.params.items() if k in specs}
        if not _moves_limb(keep):
            params.pop("E", None)
        return Model(keep, **params)

    def describe(self) -> dict[str, Any]:
        """JSON-friendly record of the model: effects and every parameter value."""
        params = {}
        for k, v in self.params.items():
            if isinstance(v, (int, float, str, bool)) or v is None:
                params[k] = v
            else:
                params[k] = "<table>"
        return {"effects": list(self.names), "params": params}

    # -- evaluation ------------------------------------------------------
    def geometry(self, alpha_rad) -> Geometry:
        """β, V, s... at ``alpha_rad`` for this model's offset."""
        p = self.params
        return Geometry.at(alpha_rad, p["E"], p["phi_deg"] * DEG, p["arm_length_m"])

    def arm_geometry(self, kin: Kinematics) -> Geometry:
        """β, V, s... at the arm's angles for the recorded kinematics ``kin``."""
        return self.geometry(self.arm_kinematics(kin).alpha_rad)

    def arm_kinematics(self, kin: Kinematics) -> Kinematics:
        """The arm's kinematics from the recorded ones (encoder zero, channel lag...)."""
        for e in self.effects:
            if "kinematics" in e.hooks:
                kin = e.kinematics(kin, self.params)
        return kin

    def context(self, kin: Kinematics, muscle_torque_nm=None) -> Context:
        """The shared evaluation context for the recorded kinematics ``kin``."""
        c = None if muscle_torque_nm is None else as_array(muscle_torque_nm, len(kin))
        moved = any("kinematics" in e.hooks for e in self.effects)
        arm = self.arm_kinematics(kin) if moved else kin
        p = self.params
        geom = Geometry.at(arm.alpha_rad, p["E"], p["phi_deg"] * DEG, p["arm_length_m"],
                           trig=arm.trig)
        return Context(kin=arm, geom=geom, params=dict(self.params),
                       muscle_torque_nm=c, recorded=kin if moved else None,
                       to_arm=self.arm_kinematics if moved else None)

    def _sensor(self, reading: np.ndarray, ctx: Context, contrib=None) -> np.ndarray:
        """The torque channel's record of R₀ (sensor hooks in order)."""
        for e in self.effects:
            if "sensor" in e.hooks:
                new = as_array(e.sensor(reading, ctx), len(reading))
                if contrib is not None:
                    contrib[e.name] = contrib[e.name] + (new - reading)
                reading = new
        return reading

    def _sensor_inverse(self, recorded: np.ndarray, ctx: Context) -> np.ndarray:
        """R₀ from the recorded torque (exact inverses, in reverse order)."""
        for e in reversed(self.effects):
            if "sensor" in e.hooks:
                recorded = as_array(e.sensor_inverse(recorded, ctx), len(recorded))
        return recorded

    def _hooks(self, ctx: Context) -> dict[str, dict[str, np.ndarray]]:
        """Every effect's hook values at ``ctx``, evaluated once (memoised in ``ctx.cache``)."""
        if "hooks" in ctx.cache:
            return ctx.cache["hooks"]
        n = len(ctx.kin)
        zero = np.zeros(n)
        zero.flags.writeable = False
        out = {}
        for e in self.effects:  # hooks the class does not override contribute the shared zero
            out[e.name] = {
                key: as_array(getattr(e, hook)(ctx), n) if hook in e.hooks else zero
                for key, hook in (("limb", "limb_torque"), ("axial", "axial_force"),
                                  ("gain", "friction_gain"), ("erg", "ergometer_torque"))}
        ctx.cache["hooks"] = out
        return out

    @staticmethod
    def _sum(hooks, key: str, n: int) -> np.ndarray:
        total = np.zeros(n)
        for h in hooks.values():
            if h[key].any():
                total = total + h[key]
        return total

    def sensor_parts(self, ctx: Context):
        """Σ limb, Σ axial, Σ friction gain, Σ ergometer torque (memoised in ``ctx.cache``)."""
        if "parts" not in ctx.cache:
            hooks = self._hooks(ctx)
            n = len(ctx.kin)
            ctx.cache["parts"] = tuple(self._sum(hooks, k, n)
                                       for k in ("limb", "axial", "gain", "erg"))
        return ctx.cache["parts"]

    def _reading_terms(self, ctx: Context) -> np.ndarray:
        total = np.zeros(len(ctx.kin))
        for e in self.effects:
            if e.has_reading_term:
                total = total + e.reading_term(ctx)
        return total

    def forward(self, kin: Kinematics, muscle_torque_nm) -> np.ndarray:
        """Ergometer reading R (N·m) for muscle torque C_m (N·m) over ``kin``.

        Parameters
        ----------
        kin : Kinematics
            α, α̇, α̈ of every sample.
        muscle_torque_nm : float or ndarray
            C_m at the joint, N·m (positive counter-clockwise, model frame).

        Returns
        -------
        ndarray
            The reading, N·m, after the ergometer's own gravity model.
        """
        return self.forward_with_context(kin, muscle_torque_nm)[0]

    def forward_with_context(self, kin: Kinematics, muscle_torque_nm
                             ) -> tuple[np.ndarray, Context]:
        """:meth:`forward` and the evaluation context it used (for :meth:`jacobian`).

        Returns
        -------
        (reading_nm, Context)
        """
        ctx = self.context(kin, muscle_torque_nm)
        return self._sensor(self.reading_before_sensor(ctx), ctx), ctx

    def reading_before_sensor(self, ctx: Context) -> np.ndarray:
        """R₀ = V·Q − F_axial·ds/dα − g·|Q|·(ds/dα)/s − G_erg + Σ reading_term (memoised)."""
        if "r0" not in ctx.cache:
            g = ctx.geom
            limb, axial, gain, erg = self.sensor_parts(ctx)
            q = ctx.muscle_torque_nm - limb
            ctx.cache["q"] = q
            ctx.cache["r0"] = (g.V * q - axial * g.ds_dalpha_m
                               - gain * np.abs(q) * (g.ds_dalpha_m / g.s_m) - erg
                               + self._reading_terms(ctx))
        return ctx.cache["r0"]

    def components(self, kin: Kinematics, muscle_torque_nm) -> dict[str, np.ndarray]:
        """The forward model with every contribution to the reading, N·m.

        ``reading_nm = muscle_torque_nm + Σ contribution_<effect>_nm`` (the
        offset's share is (V − 1)·C_m); also ``V``, ``beta_rad``,
        ``transmitted_nm`` (Q) and ``strap_force_n`` (all axial force, N).
        """
        ctx = self.context(kin, muscle_torque_nm)
        cm = ctx.muscle_torque_nm
        g = ctx.geom
        n = len(kin)
        hooks = self._hooks(ctx)
        q = cm - self._sum(hooks, "limb", n)
        lever_ratio = g.ds_dalpha_m / g.s_m
        contrib: dict[str, np.ndarray] = {}
        for e in self.effects:
            h = hooks[e.name]
            c = (-g.V * h["limb"] - h["axial"] * g.ds_dalpha_m
                 - h["gain"] * np.abs(q) * lever_ratio - h["erg"])
            if e.has_reading_term:
                c = c + as_array(e.reading_term(ctx), n)
            contrib[e.name] = c
        contrib["offset"] = contrib.get("offset", np.zeros(n)) + (g.V - 1.0) * cm
        reading = self._sensor(cm + sum(contrib.values()), ctx, contrib)
        out = {"reading_nm": reading, "muscle_torque_nm": cm, "transmitted_nm": q,
               "V": g.V, "beta_rad": g.beta_rad,
               "strap_force_n": self._sum(hooks, "axial", n)}
        for name, c in contrib.items():
            out[f"contribution_{name}_nm"] = c
        return out

    # -- derivatives -----------------------------------------------------
    def jacobian(self, kin: Kinematics, muscle_torque_nm, names, *,
                 context: Context | None = None) -> np.ndarray:
        """∂R/∂θ of the reading :meth:`forward` gives, for each parameter in ``names``.

        The chain rule through the forward map: each effect gives the derivative
        of its own hooks (:meth:`Effect.derivatives`, exact for the built-ins,
        finite differences by default), the geometry its exact partials
        (:func:`isocorrect.physics.geometry.geometry_partials`) and the torque channel its
        slope. Parameters of angle-channel effects (encoder zero, channel lag),
        which move every term, take central differences of the whole model.

        Parameters
        ----------
        kin : Kinematics
        muscle_torque_nm : float or ndarray
            C_m, N·m.
        names : sequence of str
            Numeric parameters of the model (public names and units: per degree for
            ``phi_deg``).
        context : Context, optional
            The context of a :meth:`forward_with_context` of this model at the same
            ``kin`` and ``muscle_torque_nm`` (its work is reused).

        Returns
        -------
        ndarray
            Shape (len(kin), len(names)), N·m per unit of each parameter.

        Raises
        ------
        ParameterError
            For a name that is not a numeric parameter of the model.
        """
        specs = self.parameter_specs()
        for name in names:
            if name not in specs:
                raise ParameterError(f"unknown parameter {name!r}; known: {', '.join(specs)}")
        ctx = self.context(kin, muscle_torque_nm) if context is None else context
        state = _jac.chain_state(self, ctx)
        moved = {p.name for e in self.effects if "kinematics" in e.hooks for p in e.parameters}
        cols = [_jac.numeric_column(self, kin, ctx.muscle_torque_nm, name) if name in moved
                else _jac.chain_column(self, ctx, state, name) for name in names]
        return np.column_stack(cols) if cols else np.zeros((len(kin), 0))

    def _inverse_core(self, ctx: Context, reading: np.ndarray, parts) -> np.ndarray:
        limb, axial, gain, erg = parts
        g = ctx.geom
        mt = reading + erg + axial * g.ds_dalpha_m
        w = gain * g.ds_dalpha_m / g.s_m
        den = g.V - w * np.sign(mt)
        if np.any(den <= 0):
            raise ParameterError(
                "friction too large for this offset: the reading no longer determines the "
                "muscle torque (V − f·|ds/dα|/s ≤ 0)")
        return mt / den + limb

    def inverse(self, kin: Kinematics, reading_nm, *, max_iter: int = 60,
                tol_nm: float = 1e-12) -> np.ndarray:
        """Muscle torque C_m (N·m) from the ergometer reading R (N·m).

        Exact and closed-form for the built-in effects; plug-in reading terms
        that depend on C_m and have no inverse are removed by fixed-point
        iteration (to ``tol_nm``).

        Raises
        ------
        ParameterError
            If friction is so large that the reading does not determine C_m.
        """
        return self.inverse_and_limb_angle(kin, reading_nm, max_iter=max_iter,
                                           tol_nm=tol_nm)[0]

    def inverse_and_limb_angle(self, kin: Kinematics, reading_nm, *, max_iter: int = 60,
                               tol_nm: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`inverse` and the limb angle β (rad) from the same evaluation.

        Returns
        -------
        (muscle_torque_nm, beta_rad) : ndarray, ndarray
        """
        ctx = self.context(kin)
        r = self._sensor_inverse(as_array(reading_nm, len(kin)).astype(float), ctx)
        parts = self.sensor_parts(ctx)
        cm = self._inverse_core(ctx, r, parts)
        if any(e.has_reading_term for e in self.effects):
            for _ in range(max_iter):
                ctx.muscle_torque_nm = cm
                new = self._inverse_core(ctx, r - self._reading_terms(ctx), parts)
                done = np.max(np.abs(new - cm)) <= tol_nm * max(1.0, float(np.max(np.abs(new))))
                cm = new
                if done:
                    break
        return cm, ctx.geom.beta_rad

    def correction_factor(self, kin: Kinematics) -> np.ndarray:
        """T = reading / muscle torque for the offset geometry alone (= V)."""
        return self.geometry(kin.alpha_rad).V

    def __repr__(self) -> str:
        shown = ", ".join(f"{k}={v:g}" for k, v in self.numeric_params().items())
        return f"Model({self.spec!r}, {shown})"


def max_correction(E: float) -> float:
    """T_max = 1 / (1 − E): the largest offset correction factor (at α = φ)."""
    return 1.0 / (1.0 - E)


__all__ = ["Model", "parse_effects", "max_correction", "GEOMETRY_PARAMS"]
