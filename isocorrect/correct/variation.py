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


#: Speeds within this fraction of a group's slowest are one speed (a measured 59.7 and
#: 60.1 °/s are the same programmed 60 °/s; 60 and 180 °/s are not).
SPEED_TOLERANCE = 0.1


def speed_groups(speed_dps) -> np.ndarray:
    """Each movement's speed as the median of its group: speeds sorted, a new group wherever
    one exceeds the group's slowest by more than :data:`SPEED_TOLERANCE` (and 1 °/s); NaN
    stays NaN."""
    v = np.asarray(speed_dps, dtype=float)
    out = np.full(v.size, np.nan)
    order = [i for i in np.argsort(v, kind="stable") if math.isfinite(v[i])]
    group: list[int] = []
    for i in [*order, None]:
        if group and (i is None or v[i] > max(v[group[0]] * (1 + SPEED_TOLERANCE),
                                              v[group[0]] + 1.0)):
            out[group] = float(np.median(v[group]))
            group = []
        if i is not None:
            group.append(i)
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
    speed = speed_groups(rep_columns.get("speed_dps", np.zeros(k)))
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
    speed = speed_groups(rep_columns.get("speed_dps", np.zeros(k)))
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


__all__ = ["OUTCOMES", "SPEED_TOLERANCE", "mean_sd_cv", "speed_groups", "set_variation",
           "variation_columns"]


def sets_with_cv(sets: list[dict], rows: list[dict]) -> list[dict]:
    """The per-set records (:func:`isocorrect.correct.sets.set_outcomes`) with their CVs
    between repetitions (``peak_torque_cv_pct``, ``work_cv_pct``) from :func:`set_variation`:
    the row of the same torque direction and phase whose speed is within 10 % of the set's."""
    out = []
    for st in sets:
        st = dict(st)
        for r in rows:
            v, s = r.get("speed_dps"), st.get("speed_dps")
            if (r["torque_direction"] == st.get("torque_direction") and r["phase"] == st.get("phase")
                    and v is not None and s is not None and abs(v - s) <= 0.1 * max(abs(s), 1.0)):
                st["peak_torque_cv_pct"] = r.get("peak_torque_cv_pct")
                st["work_cv_pct"] = r.get("work_cv_pct")
                break
        out.append(st)
    return out
