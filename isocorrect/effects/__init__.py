"""The effect catalogue: one module per physical effect.

============  =====================================================  ==========================
name          what it is                                             module
============  =====================================================  ==========================
offset        joint centre off the ergometer axis                    :mod:`.offset`
gravity       limb weight and the ergometer's gravity model          :mod:`.gravity`
inertia       limb inertia about the joint centre                    :mod:`.inertia`
strap         strap stiffness and damping along the limb             :mod:`.strap`
friction      Coulomb friction limb/pad                              :mod:`.friction`
============  =====================================================  ==========================
"""

from __future__ import annotations

from isocorrect.effects.base import Context, Effect, Option, Parameter
from isocorrect.effects.friction import Friction
from isocorrect.effects.gravity import Gravity
from isocorrect.effects.inertia import Inertia
from isocorrect.effects.offset import Offset
from isocorrect.effects.strap import Strap
from isocorrect.errors import ParameterError

#: Built-in effects by name, in the order a model applies them.
CATALOGUE: dict[str, type[Effect]] = {
    cls.name: cls for cls in (Offset, Gravity, Inertia, Strap, Friction)
}


def catalogue() -> dict[str, type[Effect]]:
    """The built-in effects, by name."""
    return dict(CATALOGUE)


def get(name: str) -> type[Effect]:
    """Look up a built-in effect, or raise :class:`ParameterError` naming the choices."""
    key = name.strip().lower()
    if key not in CATALOGUE:
        raise ParameterError(
            f"unknown effect {name!r}: choose from {', '.join(CATALOGUE)}")
    return CATALOGUE[key]


__all__ = ["CATALOGUE", "catalogue", "get", "Context", "Effect", "Option", "Parameter",
           "Offset", "Gravity", "Inertia", "Strap", "Friction"]
