"""The peaks of one corrected file, per speed, muscle group and contraction.

A corrected file's per-repetition table (from :func:`isocorrect.correct.correct_file`
or the ``<name>_corrected_reps.csv`` that ``apply`` writes) gives one peak per
movement. :func:`file_peaks` keeps, per speed × direction × contraction, the
largest, with its standard uncertainty, and names the direction after the muscle
group for a knee (model frame: counter-clockwise torque is extension). What the
file says about side and joint comes from :func:`session_facts`. See
docs/summarize.md.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from isocorrect.io.identity import SESSION
from isocorrect.io.privacy import EXPORT_NAME

#: Knee, model frame: torque direction → muscle group.
KNEE_MUSCLES = {"ccw": "extensor", "cw": "flexor"}

_SIDE_WORDS = {"left": "left", "right": "right", "vasen": "left", "oikea": "right",
               "links": "left", "rechts": "right", "gauche": "left", "droite": "right"}
_JOINT_WORDS = {"knee": "knee", "polven": "knee", "polvi": "knee", "knie": "knee",
                "elbow": "elbow", "kyynär": "elbow", "ankle": "ankle", "nilkka": "ankle",
                "shoulder": "shoulder", "hip": "hip", "lonkka": "hip"}


@dataclass(frozen=True)
class Peak:
    """The largest peak of one speed × direction × contraction in one file.

    Attributes
    ----------
    speed_dps : float
        Target speed (°/s), rounded as the repetition table groups speeds.
    direction : str
        ``cw`` or ``ccw`` (torque direction, model frame).
    muscle : str
        ``extensor``/``flexor`` for a knee, else the direction.
    contraction : str
        ``con``, ``ecc`` or ``iso``.
    raw_nm, raw_sd_nm : float
        Largest raw peak and its standard uncertainty (sensor noise).
    corrected_nm, corrected_sd_nm : float
        Largest corrected peak and its standard uncertainty (from its bounds).
    rep : int
        The repetition the corrected peak is in.
    cv_pct : float
        Coefficient of variation of the corrected peak torque between the set's
        repetitions, % (the patient's own variation: ``peak_torque_cv_pct`` of the
        repetition table; NaN where not known, e.g. one repetition).
    """

    speed_dps: float
    direction: str
    muscle: str
    contraction: str
    raw_nm: float
    raw_sd_nm: float
    corrected_nm: float
    corrected_sd_nm: float
    rep: int = 0
    cv_pct: float = math.nan


@dataclass
class FilePeaks:
    """Everything the ratios need from one corrected file.

    Attributes
    ----------
    source : str
        The input's public name (never a subject's name).
    side, joint : str or None
        ``left``/``right``; ``knee``, ``elbow``...
    subject : str or None
        A subject tag (:func:`subject_tag`), never a name.
    calibration_id : str
        Which set-up calibration corrected the file (:func:`calibration_id`).
    level : float
        Coverage of the corrected bounds.
    peaks : list of Peak
    within : list of dict
        The file's own cw/ccw ratios with bounds that include the correlation of
        the two peaks (same calibration): ``speed_dps``, ``cw_phase``,
        ``ccw_phase``, ``ratio_cw_ccw``, ``lo``, ``hi``, ``ratio_cw_ccw_raw``.
    session : dict
        Which test session the file records (:func:`isocorrect.io.identity.identity`:
        ``test_date``, ``test_time``, ``protocol``, ``key``...): the ratios pair
        peaks by it.
    """

    source: str
    side: str | None
    joint: str | None
    subject: str | None
    calibration_id: str
    level: float
    peaks: list[Peak] = field(default_factory=list)
    within: list[dict] = field(default_factory=list)
    session: dict = field(default_factory=dict)


def z_of(level: float) -> float:
    """Two-sided normal quantile for a coverage ``level`` (0.95 → 1.96)."""
    from statistics import NormalDist

    return NormalDist().inv_cdf(0.5 + level / 2.0)


def speed_label(speed_dps: float) -> float:
    """A target speed as the tables show it: to 5 °/s above 20 °/s, else to 1 °/s."""
    s = abs(float(speed_dps))
    return float(round(s / 5.0) * 5.0 if s > 20 else round(s))


def _words(text: str, table: Mapping[str, str]) -> str | None:
    low = text.lower()
    for word, value in table.items():
        if re.search(rf"(?<![a-zäö]){re.escape(word)}", low):
            return value
    return None


def facts_from_name(name: str) -> dict[str, Any]:
    """Side (and speed) from a file name: a Cybex/HUMAC export name, or words in it.

    Parameters
    ----------
    name : str

    Returns
    -------
    dict
        ``side`` and ``joint`` where the name says them (``None`` otherwise).
    """
    stem = Path(name).stem
    m = EXPORT_NAME.match(stem)
    side = m["side"].lower() if m else _words(stem, _SIDE_WORDS)
    return {"side": side, "joint": _words(stem, _JOINT_WORDS)}


def session_facts(metadata: Mapping[str, Any], dialect: str, name: str) -> dict[str, Any]:
    """Side and joint of a session from its reader's metadata, else its file name.

    Parameters
    ----------
    metadata : mapping
        ``Session.metadata`` (its ``session`` identity first; CON-TREX: ``side``,
        ``pattern``; Cybex: ``side``).
    dialect : str
        The reader's dialect (Cybex/HUMAC exports and simulated sessions are
        read as knee tests, as their readers do).
    name : str
        The input's file name (public form).

    Returns
    -------
    dict
        ``side`` and ``joint`` (either may be None).
    """
    from_name = facts_from_name(name)
    own = metadata.get(SESSION) or {}
    side = own.get("side") or metadata.get("side") or from_name["side"]
    text = " ".join(str(metadata.get(k, "")) for k in ("pattern", "protocol_name", "joint"))
    joint = (own.get("joint") or metadata.get("joint") or _words(text, _JOINT_WORDS)
             or from_name["joint"])
    if joint is None and (str(dialect).startswith("cybex") or dialect == "simulated"):
        joint = "knee"  # Cybex/HUMAC exports read as knee tests; the virtual ergometer's knee
    return {"side": str(side).lower() if side else None, "joint": joint}


def subject_tag(key: str, salt: str = "") -> str:
    """A stable, non-reversible tag for a subject key (a name or a folder).

    Parameters
    ----------
    key : str
    salt : str
        A study's secret, so that a tag cannot be matched to a list of names.

    Returns
    -------
    str
        ``"s-"`` and 12 hex digits of SHA-256.
    """
    return "s-" + hashlib.sha256((salt + "\x00" + key).encode()).hexdigest()[:12]


def calibration_id(provenance: Mapping[str, Any]) -> str:
    """Which set-up calibration corrected a file, from its provenance.

    The calibration file's SHA-256 (first 16 digits) where one was used, else
    ``given-`` and a hash of the offset parameters and SDs given on the command
    line (two files corrected with the same values share the id).
    """
    if provenance.get("calibration_sha256"):
        return str(provenance["calibration_sha256"])[:16]
    st = provenance.get("settings") or {}
    params = st.get("params") or (provenance.get("model") or {}).get("params") or {}
    key = {k: params.get(k) for k in ("E", "phi_deg", "arm_length_m")}
    key["sd"] = st.get("sd") or {}
    key["blocks"] = st.get("blocks") or []
    text = json.dumps(key, sort_keys=True, default=str)
    return "given-" + hashlib.sha256(text.encode()).hexdigest()[:12]


def comparable_movements(reps) -> np.ndarray:
    """Movements that enter ratios: con/ecc dynamic ones agreeing with their mode,
    or isometric ones in a file without dynamic contractions; never an effort after the
    set (``after_set``)."""
    phase = reps["phase"].astype(str).to_numpy()
    kind = reps["kind"].astype(str).to_numpy()
    mode = (reps["mode"].astype(object).where(reps["mode"].notna(), "").astype(str).to_numpy()
            if "mode" in reps else np.full(len(reps), ""))
    dyn = (kind == "dynamic") & np.isin(phase, ("con", "ecc")) & ((mode == "") | (mode == phase))
    in_set = (~reps["after_set"].astype(str).str.lower().isin(("true", "1")).to_numpy()
              if "after_set" in reps else np.ones(len(reps), bool))
    if dyn.any():
        return dyn & in_set
    return (kind == "iso") & (phase == "iso") & in_set


def _number(x) -> float:
    """A table value as a float (NaN for missing or blank)."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def peaks_from_reps(reps, noise_nm: float | None, level: float, joint: str | None) -> list[Peak]:
    """The largest peak per speed × direction × contraction of a repetition table.

    Parameters
    ----------
    reps : pandas.DataFrame
        Columns ``kind, phase, mode, speed_dps, torque_direction, rep,
        peak_torque_raw_nm, peak_torque_nm, peak_torque_lo_nm, peak_torque_hi_nm``.
    noise_nm : float or None
        The file's sensor-noise SD: the raw peak's standard uncertainty (that of
        one sample, an upper bound for a smoothed peak). None: raw bounds unknown.
    level : float
        Coverage of the corrected bounds (their half-width / z is the SD).
    joint : str or None
        ``knee`` names directions after muscles.

    Returns
    -------
    list of Peak
    """
    if len(reps) == 0:
        return []
    z = z_of(level)
    sel = reps[comparable_movements(reps)]
    out = []
    speeds = np.array([speed_label(v) for v in sel["speed_dps"].to_numpy(float)])
    noise = float(noise_nm) if noise_nm is not None and math.isfinite(noise_nm) else math.nan
    for key in sorted({(s, d, p) for s, d, p in zip(speeds, sel["torque_direction"].astype(str),
                                                     sel["phase"].astype(str))}):
        grp = sel[(speeds == key[0]) & (sel["torque_direction"].astype(str).to_numpy() == key[1])
                  & (sel["phase"].astype(str).to_numpy() == key[2])]
        i = int(np.nanargmax(grp["peak_torque_nm"].to_numpy(float)))
        row = grp.iloc[i]
        half = 0.5 * (float(row["peak_torque_hi_nm"]) - float(row["peak_torque_lo_nm"]))
        muscle = KNEE_MUSCLES.get(key[1], key[1]) if joint == "knee" else key[1]
        out.append(Peak(speed_dps=float(key[0]), direction=key[1], muscle=muscle,
                        contraction=key[2], raw_nm=float(np.nanmax(grp["peak_torque_raw_nm"])),
                        raw_sd_nm=noise, corrected_nm=float(row["peak_torque_nm"]),
                        corrected_sd_nm=half / z if math.isfinite(half) else math.nan,
                        rep=int(row["rep"]), cv_pct=_number(row.get("peak_torque_cv_pct"))))
    return out


def file_peaks(reps, provenance: Mapping[str, Any], *, source: str, side: str | None,
               joint: str | None, subject: str | None = None,
               session: Mapping[str, Any] | None = None) -> FilePeaks:
    """:class:`FilePeaks` from a repetition table and its provenance (or summary).

    Parameters
    ----------
    reps : pandas.DataFrame
        ``CorrectionResult.reps`` or a ``<name>_corrected_reps.csv`` read back.
    provenance : mapping
        The file's provenance (``uncertainty``, ``ratios``, ``settings``...);
        a ``CorrectionResult.provenance`` updated with its ``summary`` works too.
    source, side, joint, subject
        See :class:`FilePeaks`.
    session : mapping, optional
        The session identity (default: the provenance's ``session``).

    Returns
    -------
    FilePeaks
    """
    unc = provenance.get("uncertainty") or {}
    level = float(unc.get("level", 0.95) or 0.95)
    within = [dict(r) for r in (provenance.get("ratios") or [])]
    for r in within:
        r["speed_dps"] = speed_label(r.get("speed_dps", 0.0))
    return FilePeaks(source=source, side=side, joint=joint, subject=subject,
                     calibration_id=calibration_id(provenance), level=level,
                     peaks=peaks_from_reps(reps, unc.get("noise_nm"), level, joint),
                     within=within, session=dict(session if session is not None
                                                 else provenance.get(SESSION) or {}))


__all__ = ["Peak", "FilePeaks", "KNEE_MUSCLES", "file_peaks", "peaks_from_reps",
           "session_facts", "facts_from_name", "subject_tag", "calibration_id", "speed_label",
           "z_of"]
