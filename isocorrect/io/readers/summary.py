"""What a session holds, in numbers a person can check (used by ``isocorrect inspect``)."""

from __future__ import annotations

import numpy as np

from isocorrect.io.frames import AngleFrame
from isocorrect.io.gravity_table import session_table_evidence
from isocorrect.segment import segment
from isocorrect.units import DEG


def segmentation(session):
    """The session's movements, contractions and repetitions (:func:`isocorrect.segment.segment`
    on the reading, as ``apply`` finds them on the corrected torque)."""
    return segment(session.time_s, session.alpha_dot_rad_s, session.torque_nm, session.extra,
                   metadata=session.metadata)


def count_repetitions(session, seg=None) -> tuple[int | None, str]:
    """Repetitions and where the count came from (the segmentation's method).

    Parameters
    ----------
    session : Session
    seg : Segmentation, optional
        Already computed (:func:`segmentation`).

    Returns
    -------
    (count, source) : int or None, str
    """
    seg = segmentation(session) if seg is None else seg
    if seg.n_movements == 0:
        return 0, f"{seg.method}: none found"
    if np.all(seg.kind == "iso"):
        return seg.n_repetitions, f"{seg.method}: isometric contractions"
    return seg.n_repetitions, seg.method


def phase_counts(session, seg=None) -> dict[str, int]:
    """Samples per phase: the file's phase column if any, else the segmentation's phases."""
    ex = session.extra
    if "phase" in ex:
        vals, counts = np.unique(np.asarray(ex["phase"]).astype(str), return_counts=True)
        return {str(v): int(c) for v, c in zip(vals, counts)}
    seg = segmentation(session) if seg is None else seg
    vals, counts = np.unique(seg.phase, return_counts=True)
    return {str(v): int(c) for v, c in zip(vals, counts)}


def summarize(session, include_personal: bool = False) -> dict:
    """A plain dict describing ``session`` (no personal data unless asked).

    Keys: source, dialect, verified, sha256, columns, units, samples,
    sampling_rate_hz, duration_s, repetitions, repetitions_from, repetitions_stated, phases,
    angle_file_deg (min, max), angle_model_deg (min, max), velocity_deg_s,
    torque_nm (min, max), frame, gravity_corrected, gravity_table (with ``check``: the table
    against the file's passive movement, :mod:`isocorrect.io.gravity_table`), metadata,
    warnings, provenance_command.
    """
    fr = session.frame
    frame = AngleFrame(fr.get("name", "model"), fr.get("sign", 1.0), fr.get("zero_deg", 0.0))
    a_model = session.alpha_rad / DEG
    a_file = frame.from_model_deg(session.alpha_rad)
    seg = segmentation(session)
    n_reps, src = count_repetitions(session, seg)
    md = {k: v for k, v in session.metadata.items()
          if k != "personal" or include_personal}
    verified = not any(getattr(w, "code", None) == "read.not_verified" for w in session.warnings)
    t = session.time_s
    gt = None
    if session.gravity_table is not None:
        ang, trq = session.gravity_table
        nz = np.asarray(trq) != 0
        gt = {"points": int(len(ang)), "nonzero_from_deg": float(np.min(ang[nz])) if nz.any()
              else None, "nonzero_to_deg": float(np.max(ang[nz])) if nz.any() else None,
              "torque_min_nm": float(np.min(trq)), "torque_max_nm": float(np.max(trq))}
    evidence = session_table_evidence(session, seg)
    if gt is not None and evidence is not None:
        gt["check"] = evidence.to_dict()
    return {
        "source": None if session.source is None else str(session.source),
        "dialect": session.dialect,
        "verified": verified,
        "sha256": session.sha256,
        "columns": dict(session.columns),
        "units": dict(session.units),
        "samples": len(session),
        "sampling_rate_hz": session.sampling_rate_hz if session.time_known else None,
        "duration_s": (float(t[-1] - t[0]) if t.size else 0.0) if session.time_known else None,
        "repetitions": n_reps,
        "repetitions_from": src,
        "repetitions_stated": dict(seg.checks.get("stated", {})),
        "phases": phase_counts(session, seg),
        "angle_file_deg": [float(np.min(a_file)), float(np.max(a_file))],
        "angle_model_deg": [float(np.min(a_model)), float(np.max(a_model))],
        "velocity_deg_s": [float(np.min(session.alpha_dot_rad_s / DEG)),
                           float(np.max(session.alpha_dot_rad_s / DEG))],
        "torque_nm": [float(np.min(session.torque_nm)), float(np.max(session.torque_nm))],
        "frame": dict(fr),
        "gravity_corrected": session.gravity_corrected,
        "gravity_table": gt,
        "reference_torque": session.reference_torque_nm is not None,
        "limb_angle": session.limb_angle_rad is not None,
        "extra_channels": sorted(session.extra),
        "metadata": md,
        "warnings": list(session.warnings) + list(seg.warnings)
        + (evidence.warnings() if evidence is not None else []),
        "provenance_command": session.provenance.get("command"),
    }
