"""Former home of the segmentation and the per-repetition outcomes, kept for old imports.

The segmentation (movements, isometric contractions, repetitions, phases) is
:mod:`isocorrect.segment` (rules in docs/segmentation.md); the outcomes are
:mod:`isocorrect.correct.outcomes`. Their names are re-exported here.
"""

from __future__ import annotations

from isocorrect.correct.outcomes import (PEAK_SMOOTH_ARC_DEG, movement_smooth, outcomes,
                                         peak_angle_noise_sd, peak_at, peak_max_index,
                                         peak_max_values, peak_values, peak_widths, ratios,
                                         work_values)
from isocorrect.segment import PHASES, Segmentation, majority_phases, program_modes, segment
from isocorrect.segment.arrays import as_int_array as _as_int_array
from isocorrect.segment.arrays import label as _label
from isocorrect.segment.arrays import label_median as _label_median
from isocorrect.segment.arrays import mode_positive as _mode_positive
from isocorrect.segment.arrays import runs as _runs
from isocorrect.segment.contractions import contraction_timing
from isocorrect.segment.movements import find_sweeps as _sweeps
from isocorrect.segment.movements import programmed as _programmed
from isocorrect.segment.repetitions import marker_array as _marker_array
from isocorrect.segment.result import (ISO_MIN_S, ISO_PLATEAU_FACTOR, ISO_SEPARATION_S,
                                       ISO_WARN_S, PASSIVE_FRACTION, RETURN_SPEED_FACTOR,
                                       SPEED_GROUP_REL, SPEED_SMOOTH_S, STILL_DPS,
                                       SWEEP_ACTIVE_FRACTION, SWEEP_CORE_S, SWEEP_EDGE_FRACTION,
                                       SWEEP_GAP_S, SWEEP_MIN_RANGE_DEG, SWEEP_MIN_TOP_DPS)
from isocorrect.signal.smooth import moving_average, peak_smooth, segment_max

__all__ = ["Segmentation", "segment", "outcomes", "ratios", "peak_smooth", "moving_average",
           "peak_values", "peak_at", "peak_widths", "peak_max_values", "work_values",
           "peak_angle_noise_sd", "movement_smooth", "segment_max", "PEAK_SMOOTH_ARC_DEG",
           "majority_phases", "program_modes", "PHASES", "peak_max_index", "contraction_timing",
           "_runs", "_as_int_array", "_marker_array", "_programmed", "_sweeps", "_label_median",
           "_label", "_mode_positive", "STILL_DPS", "SWEEP_MIN_TOP_DPS", "SWEEP_EDGE_FRACTION",
           "SWEEP_GAP_S", "ISO_MIN_S", "ISO_SEPARATION_S", "RETURN_SPEED_FACTOR",
           "SPEED_GROUP_REL", "SWEEP_MIN_RANGE_DEG", "SPEED_SMOOTH_S", "SWEEP_ACTIVE_FRACTION",
           "SWEEP_CORE_S", "PASSIVE_FRACTION", "ISO_PLATEAU_FACTOR", "ISO_WARN_S"]
