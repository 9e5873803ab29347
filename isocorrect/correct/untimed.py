"""A table read sample by sample: an isometric table with neither time nor sampling rate.

Its corrected torque, peaks and gravity need no time; what is in seconds (durations,
power, time to peak, rates of torque development, the times themselves) is left empty
(:func:`without_time`), and the isometric peak's moving average spans a fixed number of
samples. See ``docs/uncertainty.md`` (tables without time).
"""

from __future__ import annotations

import numpy as np

from isocorrect.messages import note

#: Samples of the isometric peak's moving average without time (0.3 s at 100 Hz).
ISO_PEAK_SMOOTH_SAMPLES = 31
#: The peak smooths of :func:`isocorrect.correct.outcomes.outcomes` without time.
UNTIMED_SMOOTHING = {"smooth_n": 1, "smooth_n_iso": ISO_PEAK_SMOOTH_SAMPLES}
#: Per-movement outcomes in seconds, left empty (and every ``time_to_peak*``, ``rfd_*``).
TIMED_OUTCOMES = ("start_s", "end_s", "duration_s", "power_w", "power_lo_w", "power_hi_w",
                  "time_of_peak_raw_s", "acceleration_time_s")


def without_time(rep_columns: dict, sample_columns: dict) -> list[str]:
    """Leave empty (NaN) what is in seconds, in place.

    Parameters
    ----------
    rep_columns : dict
        The per-movement table.
    sample_columns : dict
        The per-sample table (its ``time_s``), where already made as a dict.

    Returns
    -------
    list of str
        The note for the summary (how the peaks were smoothed).
    """
    for key in list(rep_columns):
        if key in TIMED_OUTCOMES or key.startswith(("time_to_peak", "rfd_")):
            rep_columns[key] = np.full(np.shape(rep_columns[key]), np.nan)
    if "time_s" in sample_columns:
        sample_columns["time_s"] = np.full(np.shape(sample_columns["time_s"]), np.nan)
    return [note("correct.untimed_peaks",
                 f"no time: isometric peaks are the moving average of "
                 f"{ISO_PEAK_SMOOTH_SAMPLES} samples (0.3 s at 100 Hz)",
                 value=ISO_PEAK_SMOOTH_SAMPLES)]


__all__ = ["without_time", "UNTIMED_SMOOTHING", "ISO_PEAK_SMOOTH_SAMPLES", "TIMED_OUTCOMES"]
