"""User effects from Python files: the plug-in loader of :mod:`isocorrect.effects.registry`,
kept here under its former name (docs/plugins.md)."""

from __future__ import annotations

from isocorrect.effects.base import HOOKS
from isocorrect.effects.registry import check_effect_class, load_effect_file, load_effects

__all__ = ["load_effect_file", "load_effects", "check_effect_class", "HOOKS"]
