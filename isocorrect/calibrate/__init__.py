"""Offset calibration: E and φ from calibration runs, with honest uncertainty.

- :mod:`isocorrect.calibrate.schema`: the versioned calibration file and
  :func:`~isocorrect.calibrate.schema.load_calibration`.
"""

from isocorrect.calibrate.schema import Calibration, load_calibration

__all__ = ["Calibration", "load_calibration"]
