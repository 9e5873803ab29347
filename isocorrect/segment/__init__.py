"""Movements, holds, isometric contractions and repetitions: the one segmentation every
command uses (``inspect``, ``apply``, ``compare``, ``diagnose``, ``estimate-offset``).

:func:`segment` labels every sample; the rules and the cross-checks it warns about are
described in docs/segmentation.md.
"""

from isocorrect.segment.arrays import majority_phases, moving_average, segment_max
from isocorrect.segment.checks import stated_counts
from isocorrect.segment.contractions import contraction_timing
from isocorrect.segment.core import segment
from isocorrect.segment.movements import find_sweeps, motion_direction, program_modes, programmed
from isocorrect.segment.repetitions import marker_array
from isocorrect.segment.result import PHASES, Segmentation

__all__ = ["segment", "Segmentation", "PHASES", "majority_phases", "program_modes",
           "programmed", "find_sweeps", "motion_direction", "marker_array", "moving_average", "segment_max",
           "contraction_timing", "stated_counts"]
