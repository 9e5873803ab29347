"""What the correction needs to know about a model's effects, in one table.

The pipeline asks a few questions of the effects it inverts (does one need the arm's
acceleration? is the inverse linear in the reading? which parameters move the limb
angle?). Until every effect answers them itself, they are answered here, by effect
name, and nowhere else in :mod:`isocorrect.correct`. See ``docs/plugins.md`` for the
hooks an effect has.
"""

from __future__ import annotations

from isocorrect.model import Model

#: Effect name → the roles it plays in a correction. Each role is to become an attribute
#: of :class:`isocorrect.effects.base.Effect`, named in the comment, and this table to go:
#:
#: - ``acceleration``: the effect's torque depends on α̈ (``Effect.needs_acceleration``);
#: - ``nonlinear_reading``: C is not R/V plus terms free of R, so ∂C/∂R is taken
#:   numerically (``Effect.has_reading_term`` covers plug-ins; friction's gain on the
#:   axial force is the built-in case, to become ``Effect.linear_in_reading = False``);
#: - ``weight``: the limb's weight, with its gravity models and limb parameters
#:   (``Effect.free_parameters`` and the gravity effect's own ``gravity_model`` option);
#: - ``limb_angle``: its parameters move the limb angle β (the offset's E and φ:
#:   ``Effect.free_parameters`` of the geometry).
EFFECT_ROLES: dict[str, frozenset[str]] = {
    "inertia": frozenset({"acceleration"}),
    "friction": frozenset({"nonlinear_reading"}),
    "gravity": frozenset({"weight"}),
    "offset": frozenset({"limb_angle"}),
}

#: The parameters that move the limb angle β (those of the ``limb_angle`` effect).
LIMB_ANGLE_PARAMS = ("E", "phi_deg")

#: The limb's gravity parameters (unused when the file's own table is removed).
LIMB_PARAMS = ("limb_mass_kg", "limb_com_m", "weigh_angle_deg")


def has_role(model: Model, role: str) -> bool:
    """True when an effect of ``model`` plays ``role`` (:data:`EFFECT_ROLES`)."""
    return any(role in EFFECT_ROLES.get(e.name, ()) for e in model.effects)


def named_role(names, role: str) -> bool:
    """True when one of the effects named in ``names`` plays ``role``."""
    return any(role in EFFECT_ROLES.get(str(n), ()) for n in names)


def reads_reading(model: Model) -> bool:
    """True when an effect adds a term that depends on the reading itself (a plug-in)."""
    return any(e.has_reading_term for e in model.effects)


def needs_acceleration(model: Model) -> bool:
    """True when the inverse needs α̈ (limb inertia, or a term of the reading)."""
    return has_role(model, "acceleration") or reads_reading(model)


def gain_is_inverse_v(model: Model) -> bool:
    """True when ∂C/∂R = 1/V exactly: C = (R + terms free of R) / V + limb terms."""
    return not (has_role(model, "nonlinear_reading") or reads_reading(model))


def has_weight(model: Model) -> bool:
    """True when the model holds the limb's weight (a gravity effect)."""
    return has_role(model, "weight")


def gravity_model_of(model: Model) -> str | None:
    """The ergometer gravity model of ``model``; None without a gravity effect."""
    return model.params.get("gravity_model") if has_weight(model) else None


def weight_scales_with_mgl(model: Model) -> bool:
    """True when every gravity term is ∝ m·l_G, so ∂C/∂m = ΔG/m and ∂C/∂l_G = ΔG/l_G.

    With a weighing (or none) and an inverse linear in the reading.
    """
    return (has_weight(model) and gain_is_inverse_v(model)
            and model.params.get("gravity_model") in ("none", "perfect", "weigh"))


def without_weight(model: Model) -> Model:
    """The same model without its gravity effect (and without E if it has no offset)."""
    keep = [e for e in model.effects if "weight" not in EFFECT_ROLES.get(e.name, ())]
    specs = Model._specs(keep)
    params = {k: v for k, v in model.params.items() if k in specs}
    if not any("limb_angle" in EFFECT_ROLES.get(e.name, ()) for e in keep):
        params.pop("E", None)
    return Model(keep, **params)


__all__ = ["EFFECT_ROLES", "LIMB_ANGLE_PARAMS", "LIMB_PARAMS", "has_role", "named_role",
           "needs_acceleration",
           "gain_is_inverse_v", "has_weight", "gravity_model_of", "weight_scales_with_mgl",
           "without_weight"]
