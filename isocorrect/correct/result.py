"""What a correction returns: the per-sample and per-movement tables, summary, provenance.

Also the words of the summary that describe the tables: which file (without a personal
name prefix), the angles in the file's own frame, what the error bounds cover.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.frames import direction_words, joint_angle_deg, joint_angle_label
from isocorrect.io.identity import session_identity
from isocorrect.io.write import provenance
from isocorrect.messages import note
from isocorrect.units import DEG

#:
#: ``angle_deg``/``limb_angle_deg`` are in the model frame, ``angle_file_deg``/
#: ``limb_angle_file_deg`` the same angles in the file's own frame (``Session.frame``,
#: named in the provenance). ``gravity_residual_nm`` is the gravity part of the
#: correction: the corrected torque minus that of the same model without gravity.
#: With a weighing it is the residual ΔG the ergometer left; with ``none`` it is
#: the whole limb weight m g l_G cos β added back; with the file's table removed
#: (``table_in_reading``) it is −G_table/V. ``joint_angle_deg`` is the limb angle in the
#: joint's one clinical convention across vendors (knee: 0 = full extension, flexion
#: positive; :data:`isocorrect.io.frames.JOINT_ANGLES`), empty where the joint is not known.
SAMPLE_COLUMNS = ("time_s", "angle_deg", "angle_file_deg", "velocity_deg_s", "torque_raw_nm",
                  "correction_factor", "gravity_residual_nm", "torque_corrected_nm",
                  "torque_lo_nm", "torque_hi_nm", "torque_sd_nm", "limb_angle_deg",
                  "limb_angle_file_deg", "joint_angle_deg", "rep", "movement", "phase",
                  "constant_velocity")


class SampleTable(Mapping):
    """The per-sample table (:data:`SAMPLE_COLUMNS`), built from the arrays it derives from.

    A column is made when it is first asked for (``table["torque_lo_nm"]``, then kept);
    :meth:`block` makes every column of a range of rows only, so that a writer can go
    through a long session block by block without the whole table ever being in memory.

    Parameters
    ----------
    parts : dict of ndarray
        ``time_s``, ``alpha_rad``, ``alpha_dot_rad_s``, ``torque_raw_nm``,
        ``correction_factor``, ``gravity_residual_nm``, ``torque_corrected_nm``,
        ``torque_sd_nm``, ``beta_rad``, ``rep``, ``movement``, ``phase``,
        ``constant_velocity``; and ``torque_lo_nm``/``torque_hi_nm`` when the bounds
        are not ``C ∓ z·SD`` (Monte Carlo).
    z : float
        The bounds' multiple of the SD.
    frame : dict
        ``Session.frame`` (the file's own angles, :func:`file_angle_deg`).
    """

    def __init__(self, parts: dict[str, np.ndarray], z: float, frame: dict):
        self._parts = dict(parts)
        self._z = float(z)
        self._frame = frame
        self._made: dict[str, np.ndarray] = {}
        self.n_rows = int(np.asarray(self._parts["time_s"]).size)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._made:
            if name not in SAMPLE_COLUMNS:
                raise KeyError(name)
            self._made[name] = self._column(name, 0, self.n_rows)
        return self._made[name]

    def __iter__(self):
        return iter(SAMPLE_COLUMNS)

    def __len__(self) -> int:
        return len(SAMPLE_COLUMNS)

    def block(self, lo: int, hi: int | None = None) -> dict[str, np.ndarray]:
        """Every column for rows ``lo:hi`` (the same values as the whole columns')."""
        return {k: self.column(k, lo, hi) for k in SAMPLE_COLUMNS}

    def column(self, name: str, lo: int = 0, hi: int | None = None) -> np.ndarray:
        """Rows ``lo:hi`` of one column, made for them alone unless already made whole.

        Raises
        ------
        KeyError
            Not a column of the table.
        """
        if name not in SAMPLE_COLUMNS:
            raise KeyError(name)
        hi = self.n_rows if hi is None else min(hi, self.n_rows)
        if name in self._made:
            return self._made[name][lo:hi]
        return self._column(name, lo, hi)

    def _column(self, name: str, lo: int, hi: int) -> np.ndarray:
        def p(key):
            return np.asarray(self._parts[key])[lo:hi]

        if name in _DIRECT or name in self._parts and name in ("torque_lo_nm", "torque_hi_nm"):
            return p(name)
        if name in ("torque_lo_nm", "torque_hi_nm"):
            half = self._z * p("torque_sd_nm")
            c = p("torque_corrected_nm")
            return c - half if name == "torque_lo_nm" else c + half
        if name in ("rep", "movement"):
            return p(name).astype(np.int64)
        if name == "constant_velocity":
            return p(name).astype(np.int8)
        deg = p(_ANGLE_SOURCES[name]) / DEG
        if name == "joint_angle_deg":
            return joint_angle_deg(_joint_of(self._frame), deg)
        return file_angle_deg(self._frame, deg) if name.endswith("_file_deg") else deg


#: The part each angle column of :class:`SampleTable` is made from (rad → degrees).
_ANGLE_SOURCES = {"angle_deg": "alpha_rad", "angle_file_deg": "alpha_rad",
                  "velocity_deg_s": "alpha_dot_rad_s", "limb_angle_deg": "beta_rad",
                  "limb_angle_file_deg": "beta_rad", "joint_angle_deg": "beta_rad"}

#: Columns of :class:`SampleTable` that are one of its parts as they are.
_DIRECT = ("time_s", "torque_raw_nm", "correction_factor", "gravity_residual_nm",
           "torque_corrected_nm", "torque_sd_nm", "phase")


@dataclass
class CorrectionResult:
    """What :func:`isocorrect.correct.pipeline.correct_session` returns.

    Attributes
    ----------
    columns : SampleTable or dict of ndarray
        The per-sample table (:data:`SAMPLE_COLUMNS`), each column made when first
        asked for; :attr:`samples` as a DataFrame.
    rep_columns : dict of ndarray
        One entry per movement (see :mod:`isocorrect.correct.reptable`);
        :attr:`reps` as a DataFrame.
    summary : dict
        Machine summary: model, noise, ratios, counts, warnings.
    provenance : dict
        Record written with every output.
    model : Model
    """

    columns: Mapping[str, np.ndarray]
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

            self._samples = pd.DataFrame({k: self.columns[k] for k in self.columns})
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


def _joint_of(frame: dict | None) -> str | None:
    """The joint whose clinical angle a frame's model angles give: the frame's own (a preset
    that names the joint), else the session's joint (``joint`` in :func:`joint_frame`)."""
    frame = frame or {}
    name = frame.get("name")
    return name if joint_angle_label(name) is not None else frame.get("joint")


def joint_frame(session) -> dict:
    """``Session.frame`` with the session's joint beside it (``joint``, from its identity),
    so that a session in the model frame whose file names the joint gets its joint angle."""
    joint = session_identity(getattr(session, "metadata", None) or {}).get("joint")
    return {**(session.frame or {}), "joint": joint}


def with_file_angles(rep_cols: dict, frame: dict) -> dict:
    """The per-movement columns with the angles of peak also in the file's frame
    (``angle_of_peak_raw_file_deg``, ``angle_of_peak_limb_file_deg``), each after
    its model-frame column; the limb's angle of peak in the joint's clinical convention
    (``angle_of_peak_joint_deg``, :func:`isocorrect.io.frames.joint_angle_deg`); and the
    directions of torque and motion in anatomical words (``torque_action``,
    ``motion_action``: extension/flexion for a knee...; empty where the joint is not
    known), each after its ccw/cw column."""
    name = _joint_of(frame)
    words = direction_words(name)
    known = joint_angle_label(name) is not None
    out = {}
    for k, v in rep_cols.items():
        out[k] = v
        if k in ("angle_of_peak_raw_deg", "angle_of_peak_limb_deg"):
            out[k.replace("_deg", "_file_deg")] = file_angle_deg(frame, v)
        if k == "angle_of_peak_limb_deg":
            out["angle_of_peak_joint_deg"] = joint_angle_deg(name, v)
        if k in ("torque_direction", "motion_direction"):
            turn = np.asarray(v).astype(str)
            action = np.where(turn == "ccw", words[0], np.where(turn == "cw", words[1], "still"))
            out[k.replace("_direction", "_action")] = np.where(known, action, "")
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


def sample_table(session, kin, t, r, ev, sd, z, seg, mc) -> SampleTable:
    """The per-sample table of a correction (:data:`SAMPLE_COLUMNS`), each column made
    only when asked for, or block by block as it is written.

    Parameters
    ----------
    session : Session
    kin : Kinematics
    t, r : ndarray
        Times (s) and reading (N·m).
    ev
        The stated model's inverse: ``c``, ``grav`` and ``geom`` (``V``, ``beta_rad``).
    sd : ndarray
        Per-sample SD of the corrected torque, N·m.
    z : float
        The bounds' multiple of the SD.
    seg : Segmentation
    mc : dict or None
        Monte Carlo bounds (``lo``, ``hi``), which then replace ``C ∓ z·SD``.

    Returns
    -------
    SampleTable
    """
    parts = {"time_s": t, "alpha_rad": kin.alpha_rad, "alpha_dot_rad_s": kin.alpha_dot_rad_s,
             "torque_raw_nm": r, "correction_factor": ev.geom.V,
             "gravity_residual_nm": ev.grav, "torque_corrected_nm": ev.c,
             "torque_sd_nm": sd, "beta_rad": ev.geom.beta_rad, "rep": seg.rep,
             "movement": seg.movement, "phase": seg.phase,
             "constant_velocity": seg.constant_velocity}
    if mc is not None:
        parts |= {"torque_lo_nm": mc["lo"], "torque_hi_nm": mc["hi"]}
    return SampleTable(parts, z, joint_frame(session))


def summary_record(session, model, unc: Uncertainty, name, ev, sd, seg, noise, table, notes,
                   warnings) -> dict:
    """The machine summary of one correction."""
    n, z = len(ev.c), unc.z
    estimated = noise.source != "given" and ev.noise_model is not None
    uncertainty = unc.describe() | {"noise_nm": noise.sd_nm if noise.known else None,
                                    "noise_source": noise.source,
                                    "noise_correlation_samples": noise.tau,
                                    # smooth-residual | rest | given; a lower bound or not
                                    "noise_method": (ev.noise_model.method if estimated
                                                     else "given"),
                                    "noise_lower_bound": bool(estimated and noise.known
                                                              and ev.noise_model.lower_bound)}
    summary = {
        "input": name,
        "dialect": session.dialect,
        "frame": joint_frame(session),
        "n_samples": n,
        "sampling_rate_hz": session.sampling_rate_hz,
        "model": model.describe(),
        "uncertainty": uncertainty,
        # a model without gravity takes the reading as free of the limb's weight: perfect
        "gravity_model": model.gravity_model if model.has_weight else "perfect",
        "segmentation": seg.method,
        "n_movements": seg.n_movements,
        "n_repetitions": int(np.unique(seg.movement_rep[seg.movement_rep > 0]).size),
        "correction_factor_range": [float(np.min(ev.geom.V)), float(np.max(ev.geom.V))],
        "max_gravity_residual_nm": float(np.max(np.abs(ev.grav))) if n else 0.0,
        "median_bound_halfwidth_nm": (float(np.median(z * sd)) if np.all(np.isfinite(sd))
                                      else None),
        "bounds_scope": bounds_scope(unc, model, noise.known),
        "ratios": table.ratios,
        "notes": list(notes or []) + seg.notes,
        "warnings": warnings,
        "parameter_sd": unc.sd,
    }
    summary["uncertainty"] = summary["uncertainty"] | {"nonlinearity_index": table.nonlinearity}
    mc = table.mc
    if mc is not None:
        summary["uncertainty"] = summary["uncertainty"] | mc["record"]
        summary["median_bound_halfwidth_nm"] = float(np.median(0.5 * (mc["hi"] - mc["lo"])))
        summary["notes"].append(note("correct.monte_carlo_bounds",
                                     "Monte Carlo bounds: " + mc["record"]["resolution"],
                                     value=mc["record"].get("draws")))
    return summary


def provenance_record(session, model, name, summary) -> dict:
    """The record written with every output of one correction (``session``: which test
    session the input records, :func:`isocorrect.io.identity.session_identity`)."""
    # a table isocorrect wrote, read back, keeps the session its provenance records
    ses = session_identity(session.metadata, recorded=(session.provenance or {}).get("session"))
    return provenance(command="apply", inputs={name: session.sha256}, model=model.describe(),
                      uncertainty=summary["uncertainty"], dialect=session.dialect,
                      frame=session.frame, gravity_model=summary["gravity_model"],
                      segmentation=summary["segmentation"],
                      bounds_scope=summary["bounds_scope"], notes=summary["notes"],
                      warnings=summary["warnings"], session=ses,
                      sets=summary.get("sets", []), variation=summary.get("variation", []))


__all__ = ["SAMPLE_COLUMNS", "SampleTable", "CorrectionResult", "file_angle_deg", "with_file_angles",
           "public_input_name", "bounds_scope", "sample_table", "summary_record",
           "provenance_record"]
