"""The vendor sheet's outcomes beyond the per-movement peak: acceleration time, and per set
the best and mean repetition, total work, the work fatigue index and peak torque per body
mass, raw and corrected.

A *set* is the dynamic movements of one speed (speeds within 10 % are one), one torque
direction and one phase (con or ecc), in repetition order: the concentric extensions of a
20-repetition 180 °/s series are one set, its flexions another. Pure numpy functions; the
pipeline gives :func:`sets_of` its per-movement table (``summary["sets"]``, the provenance's
``sets``). See docs/commands/apply.md (per-set outcomes).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from isocorrect.correct.outcomes import speed_group_labels
from isocorrect.correct.variation import mean_sd_cv

#: Share of the programmed speed the arm must reach for the acceleration time.
SPEED_REACHED_SHARE = 0.95
#: Fewest repetitions of a set for its work fatigue index (three in each third).
FATIGUE_MIN_REPS = 9


def acceleration_times(time_s: np.ndarray, speed_dps: np.ndarray, starts: np.ndarray,
                       stops: np.ndarray, target_dps: np.ndarray,
                       share: float = SPEED_REACHED_SHARE) -> np.ndarray:
    """Time from each movement's first sample until its programmed speed is first reached.

    ``T_acc,i = t[j_i] − t[a_i]``, ``j_i`` the first sample of movement ``i`` (samples
    ``a_i … b_i − 1``) with ``|ω_j| ≥ share · v_i``, ``v_i`` the programmed speed (°/s)
    and ``ω`` the measured arm speed. ``share`` < 1 because a speed-controlled arm
    reaches its set speed from below and its measured speed carries noise: with
    ``share`` = 1 a sample just under the set speed would count as not reached
    (0.95 by default, the speed "reached" when within 5 % of it).

    Parameters
    ----------
    time_s, speed_dps : ndarray
        Sample times, s, and the arm's measured speed, °/s (either sign).
    starts, stops : ndarray of int
        Each movement's sample range ``[a_i, b_i)``.
    target_dps : ndarray
        The programmed speed of each movement, °/s; 0 or NaN: not known (NaN out).
    share : float
        Share of the programmed speed that counts as reached.

    Returns
    -------
    ndarray
        Seconds, one per movement; NaN where the speed is not known or never reached.
    """
    t = np.asarray(time_s, float)
    w = np.abs(np.asarray(speed_dps, float))
    a = np.asarray(starts, dtype=np.int64)
    b = np.asarray(stops, dtype=np.int64)
    v = np.abs(np.asarray(target_dps, float))
    out = np.full(a.size, np.nan)
    for i in range(a.size):  # per movement: the first sample at speed
        if not (np.isfinite(v[i]) and v[i] > 0) or b[i] <= a[i]:
            continue
        hit = np.flatnonzero(w[a[i]:b[i]] >= share * v[i])
        if hit.size:
            out[i] = t[a[i] + hit[0]] - t[a[i]]
    return out


def work_fatigue_index(work_j: np.ndarray, min_reps: int = FATIGUE_MIN_REPS) -> float:
    """Work fatigue of one set, %: the drop in work from its first third to its last.

    ``WF = (W_first − W_last) / W_first · 100``, ``W_first`` the summed work of the
    first ``k = ⌊n / 3⌋`` repetitions and ``W_last`` that of the last ``k`` (``n``
    repetitions in set order). This is the "work fatigue" of the Biodex System 3/4
    reports (work in the first third against the last third of an endurance set; the
    convention as the vendors' descriptions give it, not checked here against a vendor's
    own report) and the HUMAC/NORM "work fatigue"; positive when the work falls. Other
    fatigue indices (peak torque of the first and last 3 or 5 repetitions, slopes) give
    other numbers for the same set ("Methodological differences in the interpretation of
    fatigue data from repeated maximal effort knee extensions", *The Open Sports Sciences
    Journal* 10: 37). When ``n`` is not a multiple of 3 the middle third takes the
    remainder, so the first and last thirds hold the same count.

    Parameters
    ----------
    work_j : ndarray
        Work of each repetition, J, in the order they were done.
    min_reps : int
        Fewest repetitions for an index (default 9, three per third): below it, one
        repetition's variation is the index; strength sets of 3–5 repetitions are no
        endurance test.

    Returns
    -------
    float
        Percent; NaN for fewer than ``min_reps`` repetitions, any non-finite work, or a
        first third without positive work.
    """
    w = np.asarray(work_j, float)
    n = w.size
    if n < max(int(min_reps), 3) or not np.all(np.isfinite(w)):
        return math.nan
    k = n // 3
    first, last = float(np.sum(w[:k])), float(np.sum(w[n - k:]))
    if not first > 0:
        return math.nan
    return (first - last) / first * 100.0


def per_body_mass(torque_nm: np.ndarray, body_mass_kg: float | None) -> np.ndarray:
    """Torque per body mass, N·m/kg: ``T / m`` (×100 gives the reports' "% BW").

    Parameters
    ----------
    torque_nm : ndarray
    body_mass_kg : float or None
        None: NaN out.

    Returns
    -------
    ndarray
    """
    x = np.asarray(torque_nm, float)
    if body_mass_kg is None or not body_mass_kg > 0:
        return np.full(x.shape, np.nan)
    return x / float(body_mass_kg)


#: The per-set outcomes of :func:`set_outcomes`, raw and corrected (``_raw`` before the unit).
SET_OUTCOMES = ("best_peak_torque_nm", "mean_peak_torque_nm", "total_work_j",
                "work_fatigue_pct")


def set_outcomes(speed_dps: np.ndarray, direction: np.ndarray, phase: np.ndarray,
                 rep: np.ndarray, peak_raw_nm: np.ndarray, peak_nm: np.ndarray,
                 work_raw_j: np.ndarray, work_j: np.ndarray, *, kind: np.ndarray | None = None,
                 after_set: np.ndarray | None = None,
                 body_mass_kg: float | None = None,
                 min_fatigue_reps: int = FATIGUE_MIN_REPS) -> list[dict[str, Any]]:
    """The vendor sheet's per-set numbers, raw and corrected.

    Per set (see the module docstring), with ``P_i`` the repetitions' peaks and ``W_i``
    their work:

    - best repetition ``argmax P_i`` (its number) and best peak ``max P_i``;
    - mean peak ``(1/n) Σ P_i``;
    - total work ``Σ W_i``;
    - work fatigue :func:`work_fatigue_index` of ``|W_i|`` (NaN below
      ``min_fatigue_reps``);
    - with a body mass ``m``: ``max P_i / m`` (N·m/kg) and the same × 100 (% BW).

    The corrected best repetition is chosen on the corrected peaks, the raw one on the
    raw peaks (they may differ).

    Parameters
    ----------
    speed_dps, direction, phase, rep : ndarray
        Per movement: speed, torque direction (±1 or ``ccw``/``cw``), majority phase,
        repetition number.
    peak_raw_nm, peak_nm, work_raw_j, work_j : ndarray
        Per movement, raw and corrected.
    kind : ndarray of str, optional
        ``dynamic``/``iso`` per movement (isometric contractions are no set here).
    after_set : ndarray of bool, optional
        Per movement: an effort after the repetitions the file states (in no set).
    body_mass_kg : float, optional
    min_fatigue_reps : int

    Returns
    -------
    list of dict
        One per set (JSON-friendly: None where a value is not known, e.g. the fatigue index
        of a short set): ``speed_dps``, ``torque_direction``, ``phase``, ``n_repetitions``,
        ``reps`` (their numbers), ``best_rep``, ``best_rep_raw``, and each of
        :data:`SET_OUTCOMES` corrected (``best_peak_torque_nm``) and raw
        (``best_peak_torque_raw_nm``); with a body mass ``best_peak_torque_per_kg_nm_kg``,
        ``best_peak_torque_bw_pct`` and their ``_raw`` forms.
    """
    speed = np.asarray(speed_dps, float)
    k = speed.size
    if k == 0:
        return []
    d = np.asarray(direction)
    d = (np.where(d > 0, "ccw", "cw") if d.dtype.kind in "iuf"
         else np.where(d.astype(str) == "ccw", "ccw", "cw"))
    ph = np.asarray(phase, dtype=str)
    ok = np.isin(ph, ("con", "ecc")) & np.isfinite(speed) & (speed > 0)
    if kind is not None:
        ok &= np.asarray(kind, dtype=str) == "dynamic"
    if after_set is not None:  # an effort after the set is not one of its repetitions
        ok &= ~np.asarray(after_set, bool)
    groups = np.full(k, np.nan)
    if np.any(ok):
        groups[ok] = speed_group_labels(speed[ok])
    rep = np.asarray(rep)
    vals = {"_raw": (np.asarray(peak_raw_nm, float), np.asarray(work_raw_j, float)),
            "": (np.asarray(peak_nm, float), np.asarray(work_j, float))}
    out = []
    for g in np.unique(groups[ok]):  # per speed, then direction and phase
        for dd in ("ccw", "cw"):
            for p in ("con", "ecc"):
                idx = np.flatnonzero(ok & (groups == g) & (d == dd) & (ph == p))
                if idx.size == 0:
                    continue
                idx = idx[np.argsort(rep[idx], kind="stable")]
                row: dict[str, Any] = {"speed_dps": float(g), "torque_direction": dd,
                                       "phase": p, "n_repetitions": int(idx.size),
                                       "reps": [int(x) for x in rep[idx]]}
                for sfx, (pk, wk) in vals.items():
                    row.update(_set_values(rep[idx], pk[idx], wk[idx], sfx, body_mass_kg,
                                           min_fatigue_reps))
                # the patient's variation between the set's own repetitions (corrected)
                for key, v in (("peak_torque_cv_pct", vals[""][0][idx]),
                               ("work_cv_pct", vals[""][1][idx])):
                    cv = mean_sd_cv(np.abs(v))[2]
                    row[key] = cv if math.isfinite(cv) else None
                out.append(row)
    return out


def _set_values(rep, P, W, sfx: str, body_mass_kg, min_fatigue_reps) -> dict[str, Any]:
    """One set's numbers from its peaks ``P`` and work ``W`` (keys with ``sfx`` before the
    unit: ``_raw`` or nothing)."""
    fin = np.isfinite(P)
    best = int(np.nanargmax(P)) if fin.any() else None
    row: dict[str, Any] = {
        f"best_rep{sfx}": None if best is None else int(rep[best]),
        f"best_peak_torque{sfx}_nm": float(np.nanmax(P)) if fin.any() else math.nan,
        f"mean_peak_torque{sfx}_nm": float(np.nanmean(P)) if fin.any() else math.nan,
        f"total_work{sfx}_j": float(np.sum(W)) if np.all(np.isfinite(W)) else math.nan,
        # on the work's magnitude: an eccentric set's work is negative
        f"work_fatigue{sfx}_pct": work_fatigue_index(np.abs(W), min_fatigue_reps),
    }
    if body_mass_kg is not None:
        per = float(per_body_mass(row[f"best_peak_torque{sfx}_nm"], body_mass_kg))
        row[f"best_peak_torque_per_kg{sfx}_nm_kg"] = per
        row[f"best_peak_torque_bw{sfx}_pct"] = 100.0 * per
    # a record for JSON: what is not known is None, not NaN
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in row.items()}

def sets_of(rep_columns: dict, body_mass_kg: float | None = None) -> list[dict[str, Any]]:
    """:func:`set_outcomes` of a correction's per-movement table (its columns by name).

    Parameters
    ----------
    rep_columns : dict of ndarray
        The table of :mod:`isocorrect.correct.reptable` (``speed_dps``,
        ``torque_direction``, ``phase``, ``rep``, ``kind``, peaks and work raw and corrected).
    body_mass_kg : float, optional

    Returns
    -------
    list of dict
    """
    c = rep_columns
    if not len(c.get("rep", ())):
        return []
    return set_outcomes(c["speed_dps"], c["torque_direction"], c["phase"], c["rep"],
                        c["peak_torque_raw_nm"], c["peak_torque_nm"], c["work_raw_j"],
                        c["work_j"], kind=c.get("kind"), after_set=c.get("after_set"),
                        body_mass_kg=body_mass_kg)


def with_sets(rep_columns: dict, body_mass_kg: float | None = None) -> list[dict[str, Any]]:
    """Add the peak torque per body mass to a correction's per-movement table (in place,
    ``peak_torque_per_kg_nm_kg`` and ``peak_torque_raw_per_kg_nm_kg``, only with a body
    mass) and return its sets (:func:`sets_of`)."""
    if body_mass_kg is not None:
        for key in ("peak_torque_raw", "peak_torque"):
            rep_columns[f"{key}_per_kg_nm_kg"] = per_body_mass(rep_columns[f"{key}_nm"],
                                                               body_mass_kg)
    return sets_of(rep_columns, body_mass_kg)


__all__ = ["acceleration_times", "work_fatigue_index", "per_body_mass", "set_outcomes",
           "sets_of", "with_sets", "SET_OUTCOMES", "SPEED_REACHED_SHARE", "FATIGUE_MIN_REPS"]
