"""The effect catalogue: one module per physical or sensor effect (docs/catalogue.md).

============  =====================================================  ==========================
name          what it is                                             module
============  =====================================================  ==========================
offset        joint centre off the ergometer axis                    :mod:`.offset`
gravity       limb weight and the ergometer's gravity model          :mod:`.gravity`
inertia       limb inertia about the joint centre                    :mod:`.inertia`
strap         strap stiffness and damping along the limb             :mod:`.strap`
friction      Coulomb friction limb/pad                              :mod:`.friction`
============  =====================================================  ==========================

The catalogue and plug-in loading live in :mod:`.registry`.
"""

from __future__ import annotations

from isocorrect.physics.effects.base import Context, Effect, Option, Parameter
from isocorrect.physics.effects.friction import Friction
from isocorrect.physics.effects.gravity import Gravity
from isocorrect.physics.effects.inertia import Inertia
from isocorrect.physics.effects.offset import Offset
from isocorrect.physics.effects.registry import (CATALOGUE, catalogue, get, load_effect_file,
                                         load_effects)
from isocorrect.physics.effects.strap import Strap

__all__ = ["CATALOGUE", "catalogue", "get", "load_effect_file", "load_effects", "Context",
           "Effect", "Option", "Parameter", "Offset", "Gravity", "Inertia", "Strap", "Friction"]
