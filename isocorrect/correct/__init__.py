"""Applying the correction: the pipeline, its error bounds, repetitions and outcomes.

- :mod:`.pipeline`: :func:`correct_session`, :func:`correct_file` (the stages in order).
- :mod:`.settings`: :class:`ApplySettings` and :func:`~.settings.settings_from_values`.
- :mod:`.gravity`: which ergometer gravity model a file implies, and why.
- :mod:`.uncertainty`: first-order propagation; :mod:`.montecarlo` when it is not enough.
- :mod:`.outcomes` and :mod:`.reptable`: the per-movement outcomes and their table (the
  movements themselves: :mod:`isocorrect.segment`).
- :mod:`.result`: :class:`CorrectionResult` (its files: :mod:`isocorrect.io.write`).
- :mod:`.anthropometry`: published segment tables (Dempster via Winter 2009).
"""

from __future__ import annotations

import importlib

__all__ = ["correct_session", "correct_file", "ApplySettings", "CorrectionResult", "Uncertainty"]

_HOMES = {"correct_session": "pipeline", "correct_file": "pipeline",
          "ApplySettings": "settings", "CorrectionResult": "result",
          "Uncertainty": "uncertainty"}


def __getattr__(name: str):
    if name in _HOMES:
        return getattr(importlib.import_module(f"isocorrect.correct.{_HOMES[name]}"), name)
    raise AttributeError(name)
