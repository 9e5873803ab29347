"""Split a session into movements (sweeps, isometric contractions) and label every sample.

The steps: sweeps from the velocity (:mod:`.movements`), isometric contractions from the
torque against its resting level (:mod:`.contractions`), repetition numbers from the file's
markers or the motion (:mod:`.repetitions`), per-sample phases, and the cross-checks
against what the file states (:mod:`.checks`). The rules: docs/segmentation.md.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from isocorrect.messages import Message, note, warning
from isocorrect.segment.arrays import label, majority_phases, segment_max
from isocorrect.segment.checks import cross_checks
from isocorrect.segment.contractions import (cut_contractions, separate_from_sweeps,
                                             still_contractions, still_torque)
from isocorrect.segment.movements import Sweeps, sweeps
from isocorrect.segment.repetitions import (Movements, by_markers, by_motion, marker_array,
                                            split_at_markers)
from isocorrect.segment.result import (ISO_MIN_S, PASSIVE_FRACTION, PHASES, SPEED_GROUP_REL,
                                       SWEEP_ACTIVE_FRACTION, SWEEP_CORE_S, Segmentation)
from isocorrect.units import DEG

_P = {name: i for i, name in enumerate(PHASES)}


def _interval(t: np.ndarray) -> float:
    """Median sample interval (1 for fewer than two samples)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 1.0


def _sweep_contraction(sw: Sweeps, active: np.ndarray, dt: float) -> np.ndarray:
    """Per sweep: a contraction (torque active over most of it, or away from its ends)."""
    cum = np.concatenate(([0], np.cumsum(active)))
    n_act = cum[sw.stops] - cum[sw.starts]
    core = int(round(SWEEP_CORE_S / dt)) if dt > 0 else 0
    lo = np.minimum(sw.starts + core, sw.stops)
    hi = np.maximum(sw.stops - core, lo)
    return (n_act >= 5) & ((n_act > SWEEP_ACTIVE_FRACTION * (sw.stops - sw.starts))
                           | (cum[hi] - cum[lo] > 0))


def _movements(t, c, active, sw: Sweeps, markers, noise_nm: float, notes: list[str],
               warnings: list[str]) -> tuple[Movements, np.ndarray]:
    """The dynamic movements and isometric contractions, in time order.

    Returns
    -------
    (Movements, iso_sample) : the movements, and per sample: inside an isometric
    contraction above its onset threshold.
    """
    abs_c = np.abs(c)
    still = ~sw.moving
    substantial = _sweep_contraction(sw, active, _interval(t))
    s_peak = segment_max(abs_c, sw.starts, sw.stops)
    st = still_torque(t, c, still, noise_nm)
    s2, e2 = still_contractions(t, still, st)
    iso_peak = segment_max(abs_c, s2, e2)
    largest = max(float(np.max(s_peak[~sw.is_return & substantial], initial=0.0)),
                  float(np.max(iso_peak, initial=0.0)))
    weak = s_peak < PASSIVE_FRACTION * largest
    s_dyn = ~sw.is_return & (substantial | (markers is not None))
    if np.any(~sw.is_return & substantial & ~weak) and s2.size and sw.starts.size:
        keep = separate_from_sweeps(t, abs_c, s2, e2, sw.starts, sw.stops, s_peak, largest,
                                    None if markers is None else markers[0], notes, warnings)
        s2, e2 = s2[keep], e2[keep]
    if markers is not None and s2.size:
        dt = _interval(t)
        min_n = max(1, int(round(ISO_MIN_S / dt))) if dt > 0 else 1
        s2, e2 = split_at_markers(s2, e2, markers[0], min_n)
    k_iso, d = s2.size, np.flatnonzero(s_dyn)
    mv = Movements(start=np.concatenate((sw.starts[d], s2)),
                   stop=np.concatenate((sw.stops[d], e2)),
                   kind=np.array(["dynamic"] * d.size + ["iso"] * k_iso, dtype=object),
                   motion=np.concatenate((sw.sign[d], np.zeros(k_iso, int))),
                   measured_dps=np.concatenate((sw.measured_dps[d], np.zeros(k_iso))),
                   programmed_dps=np.concatenate((sw.programmed_dps[d], np.zeros(k_iso))),
                   mode=np.concatenate((sw.mode[d], np.full(k_iso, "", dtype=object))),
                   weak=np.concatenate((weak[d], np.zeros(k_iso, bool))))
    iso_sample = (label(c.size, s2, e2) > 0) & (st.excess_nm > st.edge_nm)
    return mv.take(np.argsort(mv.start, kind="stable")), iso_sample


def _directions(c: np.ndarray, active: np.ndarray, mv: Movements) -> np.ndarray:
    """Torque direction per movement: sign of ΣC over its active samples (all if none)."""
    cum_c = np.concatenate(([0.0], np.cumsum(np.where(active, c, 0.0))))
    cum_all = np.concatenate(([0.0], np.cumsum(c)))
    cum_n = np.concatenate(([0], np.cumsum(active)))
    csum = cum_c[mv.stop] - cum_c[mv.start]
    csum = np.where(cum_n[mv.stop] - cum_n[mv.start] > 0, csum,
                    cum_all[mv.stop] - cum_all[mv.start])
    return np.where(csum >= 0, 1, -1).astype(int)


def _phase_codes(c, active, iso_sample, sw: Sweeps, mv: Movements, movement: np.ndarray,
                 notes: list[str]) -> np.ndarray:
    """Phase per sample as indices into :data:`PHASES` (module docstring of :mod:`.result`)."""
    moving = sw.moving
    code = np.full(c.size, _P["rest"], dtype=np.int8)
    code[moving & ~active] = _P["passive"]
    code[~moving & (active | iso_sample)] = _P["iso"]
    power = c * sw.sample_sign
    code[active & moving & (power > 0)] = _P["con"]
    code[active & moving & (power < 0)] = _P["ecc"]
    if sw.starts.size:
        code[moving & sw.is_return[np.maximum(sw.label - 1, 0)]] = _P["return"]
    # passive movements: programmed passive (CPM), or torque small against the file's
    # contractions (a residual limb weight is not a contraction)
    passive_m = (mv.kind == "dynamic") & (mv.weak | (mv.mode == "passive"))
    if np.any(passive_m):
        in_passive = (movement > 0) & passive_m[np.maximum(movement - 1, 0)]
        code[in_passive & ((code == _P["con"]) | (code == _P["ecc"]))] = _P["passive"]
        n_weak = int(np.sum(passive_m & mv.weak & (mv.mode != "passive")))
        if n_weak:
            notes.append(note("segment.weak_as_passive",
                              f"{n_weak} movement(s) with torque below {PASSIVE_FRACTION:.0%} "
                              "of the file's largest taken as passive (no contraction; out of "
                              "the ratios)", value=n_weak))
    n_ret = int(np.sum(sw.is_return))
    if n_ret:
        notes.append(note("segment.returns_left_out",
                          f"{n_ret} return movement(s) faster than the programmed speed "
                          f"(median {float(np.median(sw.measured_dps[sw.is_return])):.0f} °/s "
                          f"against {float(np.median(sw.programmed_dps[sw.is_return])):.0f} "
                          "°/s) left out of the outcomes (phase 'return')", value=n_ret))
    return code


def _after_set_speeds(mv: Movements, after_set: np.ndarray) -> Movements:
    """Efforts after the set away from the test speed (by more than
    :data:`SPEED_GROUP_REL`) are scored at their measured speed: no programmed speed."""
    prog = mv.programmed_dps.astype(float).copy()
    off = after_set & (prog > 0) & (np.abs(mv.measured_dps - prog) > SPEED_GROUP_REL * prog)
    prog[off] = 0.0
    return dataclasses.replace(mv, programmed_dps=prog)


def _after_set_warnings(mv: Movements, m_rep: np.ndarray, after_set: np.ndarray,
                        peak_nm: np.ndarray) -> list[Message]:
    """One warning per effort after the repetitions the file states: what it is, its speed
    and its largest |torque|, and that it is kept out of the set's outcomes."""
    out = []
    set_reps = np.unique(m_rep[(m_rep > 0) & ~after_set])
    for i in np.flatnonzero(after_set):  # per effort after the set (one or two)
        way = {1: "counter-clockwise", -1: "clockwise"}.get(int(mv.motion[i]), "still")
        out.append(warning(
            "segment.effort_after_set",
            f"a movement after the {set_reps.size} repetition(s) the file states is an effort "
            f"(motion {way} at {float(mv.measured_dps[i]):.0f} °/s, largest |torque| "
            f"{float(peak_nm[i]):.1f} N·m): scored as repetition {int(m_rep[i])} with "
            "after_set = true, kept out of the set's ratios and best repetition",
            value=float(peak_nm[i])))
    return out


def _file_phases(extra: dict[str, Any], n: int) -> np.ndarray | None:
    """The file's own phase column as codes, when every value is a known phase."""
    if "phase" not in extra:
        return None
    given = np.asarray(extra["phase"])
    if given.shape != (n,):
        return None
    if given.dtype.kind not in "US":
        given = given.astype(str)
    g_code = np.full(n, -1, dtype=np.int8)
    for name, i in _P.items():
        g_code[given == name] = i
    return g_code if np.all(g_code >= 0) else None


def _targets(mv: Movements, movement: np.ndarray, speed_dps: np.ndarray, moving: np.ndarray):
    """Target speed per movement (programmed, else measured; 0 isometric) and the per-sample
    constant-velocity flag."""
    target = np.where(mv.programmed_dps > 0, mv.programmed_dps, mv.measured_dps)
    target = np.where(mv.kind == "iso", 0.0, target)
    inside = movement > 0
    tgt = np.where(inside, target[np.maximum(movement - 1, 0)], 0.0) if mv.size else \
        np.zeros(movement.size)
    const = inside & (tgt > 0) & moving & (np.abs(speed_dps - tgt) <= np.maximum(0.05 * tgt, 1))
    return target.astype(float), const


def segment(time_s, alpha_dot_rad_s, torque_nm, extra: dict[str, Any] | None = None, *,
            noise_nm: float = 0.0, metadata: dict[str, Any] | None = None,
            raw_torque_nm=None) -> Segmentation:
    """Split a session into movements and label every sample (docs/segmentation.md).

    Parameters
    ----------
    time_s, alpha_dot_rad_s : ndarray
        Sample times (s) and arm velocity (rad/s).
    torque_nm : ndarray
        Torque, N·m: the corrected torque C, or the reading (``inspect``); it tells
        active from passive samples and finds the isometric contractions.
    extra : dict, optional
        ``Session.extra``: ``rep``/``rep_marker``, ``move``, ``phase``, ``speed_dps``.
    noise_nm : float
        Sensor-noise SD, for the activity threshold.
    metadata : dict, optional
        ``Session.metadata``: ``speeds_dps``, ``program``, ``repetitions`` and the
        counts the file states (:func:`isocorrect.segment.checks.stated_counts`).
    raw_torque_nm : ndarray, optional
        The file's own reading, N·m, when ``torque_nm`` is the corrected torque: the
        largest-|torque| cross-check compares the file's values (default: ``torque_nm``).

    Returns
    -------
    Segmentation
    """
    extra, metadata = extra or {}, metadata or {}
    t = np.asarray(time_s, float)
    vel_dps = np.asarray(alpha_dot_rad_s, float) / DEG
    c = np.asarray(torque_nm, float)
    n, dt = c.size, _interval(t)
    a_thr = max(0.5, 5.0 * noise_nm, 0.05 * (float(np.percentile(np.abs(c), 99)) if n else 0.0))
    active = np.abs(c) > a_thr
    notes: list[Message] = []
    warns: list[Message] = []
    sw = sweeps(t, vel_dps, extra, metadata)
    markers = marker_array(extra, n)
    mv, iso_sample = _movements(t, c, active, sw, markers, noise_nm, notes, warns)
    q = c if raw_torque_nm is None else np.asarray(raw_torque_nm, float)
    if markers is not None:
        method = "file markers"
        mv, m_rep, after_set = by_markers(mv, markers, metadata, notes,
                                          segment_max(np.abs(q), mv.start, mv.stop))
    else:
        method = "velocity and torque"
        m_rep, after_set = by_motion(mv), np.zeros(mv.size, bool)
    if np.any(after_set):
        mv = _after_set_speeds(mv, after_set)
        warns.extend(_after_set_warnings(mv, m_rep, after_set,
                                         segment_max(np.abs(q), mv.start, mv.stop)))
    warns.extend(cut_contractions(q, mv.start, mv.stop, mv.kind, m_rep))
    movement = label(n, mv.start, mv.stop)
    rep_arr = np.where(movement > 0, m_rep[np.maximum(movement - 1, 0)], 0) if mv.size else \
        np.zeros(n, int)
    code = _phase_codes(c, active, iso_sample, sw, mv, movement, notes)
    given = _file_phases(extra, n)
    if given is not None:
        code, method = given, method + ", file phases"
    target, const = _targets(mv, movement, np.abs(vel_dps), sw.moving)
    phase_arr = np.asarray(PHASES)[code]
    found = int(np.unique(m_rep[(m_rep > 0) & ~after_set]).size)
    what = "isometric contractions" if mv.size and np.all(mv.kind == "iso") else "repetitions"
    checks, check_warns = cross_checks(t, q, movement, found, what, metadata, noise_nm)
    return Segmentation(phase=phase_arr, rep=rep_arr, movement=movement,
                        constant_velocity=const, starts=mv.start.astype(int),
                        stops=mv.stop.astype(int), movement_rep=m_rep.astype(int),
                        direction=_directions(c, active, mv), kind=np.asarray(mv.kind, str),
                        target_speed_dps=target, method=method, notes=notes,
                        motion=mv.motion.astype(int), measured_speed_dps=mv.measured_dps.astype(float),
                        programmed_speed_dps=mv.programmed_dps.astype(float),
                        mode=np.asarray(mv.mode, dtype=str),
                        movement_phase=majority_phases(phase_arr, movement, mv.size),
                        n_returns=int(np.sum(sw.is_return)), warnings=[*warns, *check_warns],
                        sample_interval_s=dt if (n > 1 and math.isfinite(dt)) else 0.0,
                        checks=checks, after_set=after_set.astype(bool))
