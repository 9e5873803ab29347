"""What a correction returns: the per-sample and per-movement tables, summary, provenance.

Also the words of the summary that describe the tables: which file (without a personal
name prefix), the angles in the file's own frame, what the error bounds cover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from isocorrect.correct.uncertainty import Uncertainty

#:
#: ``angle_deg``/``limb_angle_deg`` are in the model frame, ``angle_file_deg``/
#: ``limb_angle_file_deg`` the same angles in the file's own frame (``Session.frame``,
#: named in the provenance). ``gravity_residual_nm`` is the gravity part of the
#: correction: the corrected torque minus that of the same model without gravity.
#: With a weighing it is the residual ΔG the ergometer left; with ``none`` it is
#: the whole limb weight m g l_G cos β added back; with the file's table removed
#: (``table_in_reading``) it is −G_table/V.
SAMPLE_COLUMNS = ("time_s", "angle_deg", "angle_file_deg", "velocity_deg_s", "torque_raw_nm",
                  "correction_factor", "gravity_residual_nm", "torque_corrected_nm",
                  "torque_lo_nm", "torque_hi_nm", "torque_sd_nm", "limb_angle_deg",
                  "limb_angle_file_deg", "rep", "movement", "phase", "constant_velocity")

@dataclass
class CorrectionResult:
    """What :func:`isocorrect.correct.pipeline.correct_session` returns.

    Attributes
    ----------
    columns : dict of ndarray
        The per-sample table (:data:`SAMPLE_COLUMNS`); :attr:`samples` as a DataFrame.
    rep_columns : dict of ndarray
        One entry per movement (see :mod:`isocorrect.correct.reptable`);
        :attr:`reps` as a DataFrame.
    summary : dict
        Machine summary: model, noise, ratios, counts, warnings.
    provenance : dict
        Record written with every output.
    model : Model
    """

    columns: dict[str, np.ndarray]
    rep_columns: dict[str, np.ndarray]
    summary: dict[str, Any]
    provenance: dict[str, Any]
    model: Any
    _samples: Any = None
    _reps: Any = None

    @property
    def samples(self):
        """Per-sample table as a pandas DataFrame."""
        if self._samples is None:
            import pandas as pd

            self._samples = pd.DataFrame(self.columns)
        return self._samples

    @property
    def reps(self):
        """Per-movement table as a pandas DataFrame."""
        if self._reps is None:
            import pandas as pd

            self._reps = pd.DataFrame(self.rep_columns)
        return self._reps

    def rep_records(self) -> list[dict[str, Any]]:
        """Per-movement rows as JSON-friendly dicts (NaN → None)."""
        keys = list(self.rep_columns)
        if not keys:
            return []
        columns = [_plain_values(self.rep_columns[k]) for k in keys]
        return [dict(zip(keys, row)) for row in zip(*columns)]


def _plain_item(v):
    """One value as a Python scalar, a non-finite float as None."""
    v = v.item() if hasattr(v, "item") else v
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _plain_values(col) -> list:
    """A column as a list of Python scalars, non-finite floats as None.

    Numeric, bool and text arrays convert in one ``tolist`` (whole-column masks find
    the non-finite floats); any other column, value by value.
    """
    arr = col if isinstance(col, np.ndarray) else None
    if arr is None or arr.ndim != 1 or arr.dtype.kind not in "fiubUS":
        return [_plain_item(v) for v in col]
    values = arr.tolist()
    if arr.dtype.kind == "f":
        for i in np.flatnonzero(~np.isfinite(arr)).tolist():
            values[i] = None
    return values


def file_angle_deg(frame: dict, angle_model_deg):
    """An angle of the model frame in the file's own frame, degrees.

    ``angle_file = sign · α_model + zero_deg`` (the inverse of the reader's
    ``α_model = sign · (angle_file − zero_deg)``, :mod:`isocorrect.io.frames`),
    ``sign`` and ``zero_deg`` from ``Session.frame``. Applied to the limb angle
    β it gives the limb's anatomical angle in the file's convention (e.g. knee
    flexion, positive, for a Cybex export).

    Parameters
    ----------
    frame : dict
        ``Session.frame`` (``sign`` ±1, ``zero_deg``).
    angle_model_deg : array_like
        Angle in the model frame, degrees.

    Returns
    -------
    ndarray
        The same angle in the file's frame, degrees.
    """
    sign = float((frame or {}).get("sign", 1.0))
    zero = float((frame or {}).get("zero_deg", 0.0))
    return sign * np.asarray(angle_model_deg, dtype=float) + zero


def with_file_angles(rep_cols: dict, frame: dict) -> dict:
    """The per-movement columns with the angles of peak also in the file's frame
    (``angle_of_peak_raw_file_deg``, ``angle_of_peak_limb_file_deg``), each after
    its model-frame column."""
    out = {}
    for k, v in rep_cols.items():
        out[k] = v
        if k in ("angle_of_peak_raw_deg", "angle_of_peak_limb_deg"):
            out[k.replace("_deg", "_file_deg")] = file_angle_deg(frame, v)
    return out


def public_input_name(session, include_personal: bool = False) -> str:
    """The input's file name as recorded in summaries and provenance.

    A Cybex/HUMAC export's name starts with the subject's name
    (``"Doe 10_59_09 AM 60 5 Left 1.csv"``); that prefix is personal data and is
    left out unless ``include_personal`` (``"10_59_09 AM 60 5 Left 1.csv"``). The
    input is identified by its SHA-256 in the provenance either way.
    """
    return session.public_name(include_personal)


def bounds_scope(unc: Uncertainty, model, noise_known: bool = True) -> str:
    """One line saying what the error bounds cover (what was taken as exact)."""
    names = set(unc.names)
    exact = [n for n, label in (("E", "E"), ("phi_deg", "φ")) if n not in names]
    labels = {"E": "E", "phi_deg": "φ", "limb_mass_kg": "limb mass", "limb_com_m": "limb COM"}
    covered = ["sensor noise"] * noise_known + [labels.get(n, n) for n in unc.names]
    text = "bounds: " + (" and ".join(covered) if len(covered) < 3
                         else ", ".join(covered[:-1]) + " and " + covered[-1])
    if covered == ["sensor noise"]:
        text = "bounds: sensor noise only"
    if not noise_known:
        text = ("no bounds" if not covered else text) + (
            " (sensor noise unknown: too few samples to estimate it; give `noise_nm`)")
    if exact:
        what = " and ".join("E" if n == "E" else "φ" for n in exact)
        text += (f"; {what} taken as exact (give `offset_sd_cm`/`E_sd` and `phi_sd_deg`, or a "
                 "calibration file, to include them)")
    return text



__all__ = ["SAMPLE_COLUMNS", "CorrectionResult", "file_angle_deg", "with_file_angles",
           "public_input_name", "bounds_scope"]
