"""The effect registry: the built-in catalogue and plug-in effects loaded from files.

Every command finds effects here: by name in the catalogue, or as classes a
user's Python file defines (the plug-in API, docs/plugins.md). A plug-in is a
subclass of :class:`~isocorrect.physics.effects.base.Effect` with a new name, its own
parameters and the hooks it overrides; :func:`load_effect_file` runs the file,
collects the classes and checks them on a short test motion, so mistakes show
up as one line naming the file.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import traceback
from pathlib import Path
from typing import Iterable

import numpy as np

from isocorrect.physics.effects.base import HOOKS, Context, Effect, Option, Parameter, as_array
from isocorrect.physics.effects.angle_zero import AngleZero
from isocorrect.physics.effects.channel_lag import ChannelLag
from isocorrect.physics.effects.friction import Friction
from isocorrect.physics.effects.gravity import Gravity
from isocorrect.physics.effects.inertia import Inertia
from isocorrect.physics.effects.offset import Offset
from isocorrect.physics.effects.strap import Strap
from isocorrect.physics.effects.torque_gain import TorqueGain
from isocorrect.physics.effects.torque_zero import TorqueZero
from isocorrect.errors import InputError, ParameterError
from isocorrect.physics.geometry import Geometry
from isocorrect.physics.kinematics import Kinematics

#: Built-in effects by name, in the order a model applies them (the sensor's gain
#: before its zero offset: R = (1 + ε)·R₀ + b).
CATALOGUE: dict[str, type[Effect]] = {
    cls.name: cls for cls in (Offset, Gravity, Inertia, Strap, Friction, AngleZero, ChannelLag,
                              TorqueGain, TorqueZero)
}


def catalogue() -> dict[str, type[Effect]]:
    """The built-in effects, by name."""
    return dict(CATALOGUE)


def get(name: str, plugins: Iterable[Effect | type[Effect]] = ()) -> type[Effect]:
    """Look up an effect by name: the catalogue, then the given plug-ins.

    Raises
    ------
    ParameterError
        For an unknown name, naming the choices.
    """
    key = name.strip()
    for p in plugins:
        if p.name == key:
            return p if isinstance(p, type) else type(p)
    if key.lower() in CATALOGUE:
        return CATALOGUE[key.lower()]
    choices = [*CATALOGUE, *(p.name for p in plugins)]
    raise ParameterError(f"unknown effect {name!r}: choose from {', '.join(choices)}",
                         param="effect", value=name)


def parameter_owners(plugins: Iterable[Effect | type[Effect]] = ()) -> dict[str, str]:
    """Every parameter and option name of the catalogue (and plug-ins), with its effect."""
    out: dict[str, str] = {}
    for cls in [*CATALOGUE.values(), *plugins]:
        for p in (*cls.parameters, *cls.options):
            out.setdefault(p.name, cls.name)
    return out


def effects_with_signature(family: str, effects: Iterable = ()) -> list[str]:
    """Names of the catalogue effects (then ``effects``) whose signature holds ``family``."""
    out: list[str] = []
    for e in [*CATALOGUE.values(), *effects]:
        if family in e.signature and e.name not in out:
            out.append(e.name)
    return out


def load_effect_file(path: str | Path) -> list[type[Effect]]:
    """Load the Effect subclasses a Python file defines.

    Parameters
    ----------
    path : str or Path
        A ``.py`` file.

    Returns
    -------
    list of type
        The effect classes, in the order they are defined (checked).

    Raises
    ------
    InputError
        File missing, not importable (with the line of the error), defining
        no effect, or an effect that breaks the API (named in the message).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("effect file not found", path=path)
    modname = f"isocorrect_plugin_{abs(hash(str(path.resolve()))):x}"
    spec = importlib.util.spec_from_file_location(modname, path)
    if spec is None or spec.loader is None:
        raise InputError("not a Python file", path=path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    try:
        spec.loader.exec_module(module)
    except SyntaxError as exc:
        sys.modules.pop(modname, None)
        raise InputError(f"syntax error: {exc.msg}", path=path, line=exc.lineno) from None
    except Exception as exc:  # noqa: BLE001 - any failure of user code
        sys.modules.pop(modname, None)
        line = None
        for fr in traceback.extract_tb(exc.__traceback__):
            if Path(fr.filename).resolve() == path.resolve():
                line = fr.lineno
        raise InputError(f"error while loading: {type(exc).__name__}: {exc}", path=path,
                         line=line) from None
    found = [obj for obj in vars(module).values()
             if isinstance(obj, type) and issubclass(obj, Effect) and obj is not Effect
             and obj.__module__ == modname]
    if not found:
        raise InputError("defines no subclass of isocorrect.physics.effects.base.Effect", path=path)
    for cls in found:
        check_effect_class(cls, path)
    return found


def check_effect_class(cls, path=None) -> None:
    """Check a plug-in effect class against the API (see the module docstring).

    Raises
    ------
    InputError
        Naming the class and what is wrong.
    """
    where = f"effect class {cls.__name__}"
    name = getattr(cls, "name", "")
    if not isinstance(name, str) or not name.strip() or not name.replace("_", "").isalnum():
        raise InputError(f"{where}: set name = '<word>' (letters, digits, _)", path=path)
    if name in CATALOGUE:
        raise InputError(f"{where}: name {name!r} is a catalogue effect; choose another",
                         path=path)
    taken = parameter_owners()
    for p in cls.parameters:
        if not isinstance(p, Parameter):
            raise InputError(f"{where}: parameters must be Parameter(...) objects", path=path)
        if p.name in taken:
            raise InputError(f"{where}: parameter {p.name!r} is already a parameter of "
                             f"{taken[p.name]!r}; choose another name", path=path)
    for o in cls.options:
        if not isinstance(o, Option):
            raise InputError(f"{where}: options must be Option(...) objects", path=path)
    if not cls.hooks:
        raise InputError(f"{where}: overrides no hook ({', '.join(HOOKS)})",
                         path=path)
    if "sensor" in cls.hooks and "sensor_inverse" not in vars_of(cls):
        raise InputError(f"{where}: defines sensor but not its exact inverse sensor_inverse",
                         path=path)
    names = {p.name for p in cls.parameters}
    for f in cls.free_parameters:
        if f not in names:
            raise InputError(f"{where}: free_parameters lists {f!r}, not one of its parameters",
                             path=path)
    try:
        out = trial_evaluation(cls())
    except Exception as exc:  # noqa: BLE001 - report any failure of user code
        raise InputError(f"{where}: fails on a test motion: {type(exc).__name__}: {exc}",
                         path=path) from None
    if not all(np.all(np.isfinite(v)) for v in out):
        raise InputError(f"{where}: its hooks must return finite arrays (or scalars), one "
                         "value per sample", path=path)


def vars_of(cls) -> set[str]:
    """Attribute names defined by ``cls`` or its bases below :class:`Effect`."""
    out: set[str] = set()
    for k in cls.__mro__:
        if k is Effect:
            break
        out |= set(vars(k))
    return out


def trial_evaluation(effect: Effect) -> list[np.ndarray]:
    """Every overridden hook of ``effect`` on a short motion, parameters at their start.

    Returns
    -------
    list of ndarray
        One array per hook, broadcast to the motion's length.

    Raises
    ------
    Exception
        Whatever the effect's code raises; ValueError for a wrong shape.
    """
    a = np.linspace(-np.pi / 2, 0.0, 9)
    kin = Kinematics(a, np.full(a.size, 1.0), np.zeros(a.size), np.arange(a.size) * 0.01)
    params = {p.name: p.default for p in (*Offset.parameters, *effect.options)}
    params.update({p.name: p.start for p in effect.parameters})
    params["E"] = 0.05
    arm = effect.kinematics(kin, params)
    geom = Geometry.at(arm.alpha_rad, 0.05, math.pi / 2, params["arm_length_m"])
    ctx = Context(kin=arm, geom=geom, params=params, muscle_torque_nm=np.full(a.size, 20.0),
                  recorded=kin)
    out = [arm.alpha_rad, arm.alpha_dot_rad_s, arm.alpha_ddot_rad_s2]
    for hook in ("limb_torque", "axial_force", "friction_gain", "ergometer_torque",
                 "reading_term"):
        out.append(as_array(getattr(effect, hook)(ctx), a.size))
    reading = np.full(a.size, 20.0)
    recorded = as_array(effect.sensor(reading, ctx), a.size)
    out += [recorded, as_array(effect.sensor_inverse(recorded, ctx), a.size)]
    return out


def load_effects(paths) -> list[Effect]:
    """Instances of every effect in the given files (names must be unique)."""
    out: list[Effect] = []
    for p in paths or ():
        for cls in load_effect_file(p):
            if any(e.name == cls.name for e in out):
                raise InputError(f"effect {cls.name!r} is defined twice", path=p)
            out.append(cls())
    return out


__all__ = ["CATALOGUE", "catalogue", "get", "parameter_owners", "effects_with_signature",
           "load_effect_file", "load_effects", "check_effect_class", "trial_evaluation"]
