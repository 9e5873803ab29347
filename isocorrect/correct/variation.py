"""Repetition-to-repetition variation: the SD and coefficient of variation of a set's outcomes.

How much a subject's repetitions differ from one another (fatigue, effort, learning) is an
outcome of the session, as the vendors' sheets report it ("CV"), not an error of the
measurement: it never enters the error bounds, which hold the sensor noise and the stated
parameter uncertainty only (docs/uncertainty.md). Per group of movements of one torque
direction, speed (measured speeds within 10 % are one speed) and contraction (con/ecc/iso/
passive), of the corrected peak torque and work:

    mean = Σ xᵢ / n,    SD = √(Σ (xᵢ − mean)² / (n − 1)),    CV = SD / mean · 100 %

(SD with ddof = 1; CV of the magnitudes |xᵢ|; undefined, NaN, below two repetitions or for a
zero mean).
"""

from __future__ import annotations

import math

import numpy as np

from isocorrect.correct.outcomes import speed_group_labels

#: The outcomes whose variation is reported: (rep-table column, name in the records, unit).
OUTCOMES = (("peak_torque_nm", "peak_torque", "nm"), ("work_j", "work", "j"))


def mean_sd_cv(values) -> tuple[float, float, float]:
    """Mean, SD (ddof = 1) and coefficient of variation (%) of ``values``.

    Parameters
    ----------
    values : array_like
        One outcome per repetition (NaNs are left out).

    Returns
    -------
    (float, float, float)
        mean, SD = √(Σ (xᵢ − mean)² / (n − 1)), CV = SD / |mean| · 100. SD and CV are NaN
        with fewer than two values; CV is NaN for a zero mean.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(np.mean(x))
    if x.size < 2:
        return mean, float("nan"), float("nan")
    sd = float(np.std(x, ddof=1))
    cv = sd / abs(mean) * 100.0 if mean != 0 else float("nan")
    return mean, sd, cv


def speed_labels(speed_dps) -> np.ndarray:
    """Each movement's speed as the label of its speed group, the one the ratios and the sets
    use (:func:`isocorrect.correct.outcomes.speed_group_labels`: speeds within 10 % are one);
    NaN stays NaN."""
    v = np.asarray(speed_dps, dtype=float)
    out = np.full(v.size, np.nan)
    fin = np.isfinite(v)
    if fin.any():
        out[fin] = speed_group_labels(v[fin])
    return out


def _or_none(x: float) -> float | None:
    """``x``, or None when it is not finite."""
    return float(x) if math.isfinite(x) else None


def set_variation(rep_columns: dict) -> list[dict]:
    """The repetition-to-repetition variation of each torque direction, speed and contraction.

    Parameters
    ----------
    rep_columns : dict of ndarray
        The per-movement table (``torque_direction``, ``speed_dps``, ``phase``, and the
        columns of :data:`OUTCOMES`).

    Returns
    -------
    list of dict
        One record per group, in the order the groups first occur: ``torque_direction``,
        ``speed_dps``, ``phase``, ``n_repetitions`` and, per outcome, ``<name>_mean_<unit>``,
        ``<name>_sd_<unit>`` and ``<name>_cv_pct`` (magnitudes: a cw peak counts as positive;
        None where undefined, so that the records are JSON as they are).
    """
    k = len(np.asarray(rep_columns.get("torque_direction", [])))
    if k == 0:
        return []
    direction = np.asarray(rep_columns["torque_direction"]).astype(str)
    speed = speed_labels(rep_columns.get("speed_dps", np.zeros(k)))
    phase = np.asarray(rep_columns.get("phase", np.full(k, ""))).astype(str)
    after = np.asarray(rep_columns.get("after_set", np.zeros(k, bool)), bool)
    keys, groups = [], {}
    for i in range(k):
        if after[i]:  # an effort after the set is not one of its repetitions
            continue
        key = (direction[i], float(speed[i]) if math.isfinite(speed[i]) else None, phase[i])
        if key not in groups:
            keys.append(key)
            groups[key] = []
        groups[key].append(i)
    rows = []
    for key in keys:
        idx = np.array(groups[key])
        row = {"torque_direction": str(key[0]), "speed_dps": key[1], "phase": str(key[2]),
               "n_repetitions": int(idx.size)}
        for column, name, unit in OUTCOMES:
            if column not in rep_columns:
                continue
            mean, sd, cv = mean_sd_cv(np.abs(np.asarray(rep_columns[column], float)[idx]))
            row |= {f"{name}_mean_{unit}": _or_none(mean), f"{name}_sd_{unit}": _or_none(sd),
                    f"{name}_cv_pct": _or_none(cv)}
        rows.append(row)
    return rows


def variation_columns(rep_columns: dict, rows: list[dict] | None = None) -> dict:
    """Per movement, the CV of its group (:func:`set_variation`): columns
    ``peak_torque_cv_pct`` and ``work_cv_pct`` for the per-repetition table."""
    rows = set_variation(rep_columns) if rows is None else rows
    k = len(np.asarray(rep_columns.get("torque_direction", [])))
    out = {f"{name}_cv_pct": np.full(k, np.nan) for column, name, _ in OUTCOMES
           if column in rep_columns}
    if not k:
        return out
    direction = np.asarray(rep_columns["torque_direction"]).astype(str)
    speed = speed_labels(rep_columns.get("speed_dps", np.zeros(k)))
    phase = np.asarray(rep_columns.get("phase", np.full(k, ""))).astype(str)
    after = np.asarray(rep_columns.get("after_set", np.zeros(k, bool)), bool)
    for row in rows:
        same = (direction == row["torque_direction"]) & (phase == row["phase"]) & ~after
        same &= (speed == row["speed_dps"]) if row["speed_dps"] is not None \
            else ~np.isfinite(speed)
        for key in out:
            value = row.get(key)
            out[key][same] = np.nan if value is None else value
    return out


__all__ = ["OUTCOMES", "mean_sd_cv", "speed_labels", "set_variation", "variation_columns"]
