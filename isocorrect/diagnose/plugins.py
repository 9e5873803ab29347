"""User effects from Python files (the plug-in API; see docs/plugins.md).

A plug-in file defines one or more subclasses of
:class:`isocorrect.effects.base.Effect` with

- ``name``: a new effect name (not a catalogue name);
- ``parameters``: a tuple of :class:`~isocorrect.effects.base.Parameter`
  (name with its unit in the suffix, unit, description, default, plausible
  range, hard bounds, fit start ``initial``); names must not clash with the
  catalogue's parameters;
- the forward term: ``reading_term(ctx)`` with ``has_reading_term = True``
  (added to the reading; may use ``ctx.muscle_torque_nm``), or any of the
  other hooks (``limb_torque``, ``axial_force``, ``friction_gain``,
  ``ergometer_torque``);
- optionally ``free_parameters``: the names a fit frees (default: all).

The inverse needs nothing: :meth:`isocorrect.model.Model.inverse` removes
plug-in reading terms by fixed-point iteration.

:func:`load_effect_file` runs the file, collects the classes and checks them
on a small test motion, so mistakes show up as one line naming the file.
"""

from __future__ import annotations

import importlib.util
import sys
import traceback
from pathlib import Path

import numpy as np

from isocorrect.errors import InputError

HOOKS = ("limb_torque", "axial_force", "friction_gain", "ergometer_torque", "reading_term")


def load_effect_file(path: str | Path) -> list[type]:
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
    from isocorrect.effects.base import Effect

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
        raise InputError("defines no subclass of isocorrect.effects.base.Effect", path=path)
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
    from isocorrect import effects as fx
    from isocorrect.effects.base import Effect, Option, Parameter
    from isocorrect.kinematics import Kinematics
    from isocorrect.model import Model

    where = f"effect class {cls.__name__}"
    name = getattr(cls, "name", "")
    if not isinstance(name, str) or not name.strip() or not name.replace("_", "").isalnum():
        raise InputError(f"{where}: set name = '<word>' (letters, digits, _)", path=path)
    if name in fx.CATALOGUE:
        raise InputError(f"{where}: name {name!r} is a catalogue effect; choose another",
                         path=path)
    taken = {p.name: n for n, c in fx.CATALOGUE.items() for p in (*c.parameters, *c.options)}
    for p in cls.parameters:
        if not isinstance(p, Parameter):
            raise InputError(f"{where}: parameters must be Parameter(...) objects", path=path)
        if p.name in taken:
            raise InputError(f"{where}: parameter {p.name!r} is already a parameter of "
                             f"{taken[p.name]!r}; choose another name", path=path)
    for o in cls.options:
        if not isinstance(o, Option):
            raise InputError(f"{where}: options must be Option(...) objects", path=path)
    own = [h for h in HOOKS if getattr(cls, h) is not getattr(Effect, h)]
    if not own:
        raise InputError(f"{where}: overrides no hook ({', '.join(HOOKS)})", path=path)
    if "reading_term" in own and not cls.has_reading_term:
        raise InputError(f"{where}: defines reading_term but not has_reading_term = True",
                         path=path)
    names = {p.name for p in cls.parameters}
    for f in getattr(cls, "free_parameters", None) or ():
        if f not in names:
            raise InputError(f"{where}: free_parameters lists {f!r}, not one of its parameters",
                             path=path)
    # a trial evaluation on a short motion, with every parameter at its start value
    a = np.linspace(-np.pi / 2, 0.0, 9)
    kin = Kinematics(a, np.full(a.size, 1.0), np.zeros(a.size))
    try:
        inst = cls()
        starts = {p.name: p.start for p in cls.parameters}
        m = Model(["offset", inst], E=0.05, **starts)
        r = m.forward(kin, np.full(a.size, 20.0))
    except Exception as exc:  # noqa: BLE001 - report any failure of user code
        raise InputError(f"{where}: fails on a test motion: {type(exc).__name__}: {exc}",
                         path=path) from None
    if r.shape != a.shape or not np.all(np.isfinite(r)):
        raise InputError(f"{where}: its hooks must return finite arrays (or scalars), one "
                         "value per sample", path=path)


def load_effects(paths) -> list:
    """Instances of every effect in the given files (names must be unique)."""
    out = []
    for p in paths or ():
        for cls in load_effect_file(p):
            if any(e.name == cls.name for e in out):
                raise InputError(f"effect {cls.name!r} is defined twice", path=p)
            out.append(cls())
    return out


__all__ = ["load_effect_file", "load_effects", "check_effect_class"]
