"""Offset calibration: E and φ from calibration runs, with honest uncertainty.

- :mod:`isocorrect.calibrate.schema`: the versioned calibration file and
  :func:`~isocorrect.calibrate.schema.load_calibration`.
- :mod:`isocorrect.calibrate.problems`: reference, limb-angle and gravity fits
  as residuals of the model, with linear starts (covariance: :mod:`isocorrect.fit.covariance`).
- :mod:`isocorrect.calibrate.identify`: can the runs pin E and φ?
- :mod:`isocorrect.calibrate.estimate`: :func:`estimate_offset`, the whole pipeline.
- :mod:`isocorrect.calibrate.runs`: reading calibration runs.
- :mod:`isocorrect.calibrate.points` and :mod:`isocorrect.calibrate.photo_checks`: the offset
  from points clicked on photos, and its checks.
"""

from isocorrect.calibrate.schema import Calibration, load_calibration


def __getattr__(name):
    if name in ("estimate_offset", "OffsetEstimate"):
        from isocorrect.calibrate import estimate

        return getattr(estimate, name)
    if name == "read_runs":
        from isocorrect.calibrate.runs import read_runs

        return read_runs
    raise AttributeError(name)


__all__ = ["Calibration", "load_calibration", "estimate_offset", "OffsetEstimate", "read_runs"]
