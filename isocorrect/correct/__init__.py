"""Applying the correction: the pipeline, its error bounds, repetitions and outcomes.

- :mod:`.apply`: :func:`correct_session`, :func:`correct_file`, :class:`ApplySettings`.
- :mod:`.uncertainty`: first-order propagation of parameter and noise uncertainty.
- :mod:`.reps`: repetition/phase segmentation and per-repetition outcomes.
- :mod:`.anthropometry`: published segment tables (Dempster via Winter 2009).
"""

from __future__ import annotations

__all__ = ["correct_session", "correct_file", "ApplySettings", "CorrectionResult", "Uncertainty"]


def __getattr__(name: str):
    if name in ("correct_session", "correct_file", "ApplySettings", "CorrectionResult"):
        from isocorrect.correct import apply

        return getattr(apply, name)
    if name == "Uncertainty":
        from isocorrect.correct.uncertainty import Uncertainty

        return Uncertainty
    raise AttributeError(name)
