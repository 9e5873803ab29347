"""Repetitions, phases and the outcomes clinicians report.

Segmentation
------------
A *movement* is one sweep of the arm in one direction (half of an
extension–flexion cycle) or one isometric contraction. Movements are found
from the velocity and the torque, each against its own scale, so that a file
mixing speeds (a 30 °/s passive sweep and a 300 °/s eccentric return, say)
keeps every sweep whole:

- a *sweep* is a run of one velocity sign with |α̇| > 2 °/s (still gaps
  shorter than 0.05 s inside it bridged), whose top speed reaches 5 °/s;
  it is trimmed at both ends to the samples above 10 % of its OWN top speed
  (hysteresis: inside the trimmed sweep the arm counts as moving even where
  it slows down), and must then cover ≥ 3° (∫|α̇| dt: velocity noise on a
  still arm makes short runs above 5 °/s that cover a fraction of a degree);
- active: |C| > max(0.5 N·m, 5 σ_n, 5 % of the 99th-percentile |C|), with C
  the corrected torque (≈ 0 at rest once the limb's weight is accounted for);
- a dynamic movement is a sweep with ≥ 5 active samples that are more than
  half of its samples or reach ≥ 0.2 s inside both of its ends (torque that
  only builds while the arm arrives at a hold is no movement); with the file's
  markers, every marked sweep, passive ones too;
- a *passive* movement is a dynamic movement the protocol programs as passive
  (CPM), or whose largest |C| stays below 10 % of the largest in the file's
  contractions (a residual limb weight): its samples get the phase
  ``passive``, it joins the repetition it is in and never enters a ratio;
- an isometric contraction is a run of active, still samples ≥ 0.2 s long.
  In a file with dynamic contractions (not passive) it must also be ≥ 0.5 s
  away from every sweep on both sides, unless its plateau (median |C|) is
  more than twice the largest |C| of the sweep(s) next to it: torque held
  against the end stop at a reversal is not an isometric contraction. A
  stretch ≥ 1 s left out that way, with a plateau ≥ half the file's largest
  torque, inside the file's markers, gives a warning (it may be a hold);
- a *return* is a sweep more than 1.5 × faster than the programmed speed
  (``extra["speed_dps"]``, or ``metadata["speeds_dps"]``): the machine
  bringing the arm back (Cybex fast returns). Returns are not movements:
  their samples get the phase ``return`` (movement 0) and stay out of the
  outcomes and ratios (on a Cybex export the torque sign is unknown there);
- repetition numbers count cycles: a new repetition starts each time the arm
  moves again in the direction of the session's first movement.

When the reader found repetition markers (``Session.extra["rep"]``, 1-based,
simulated files and Biodex; or ``["rep_marker"]``, a 0-based movement index,
Cybex "End Pnt 0" and CON-TREX movement markers, two movements per
repetition) they number the repetitions instead; movements outside every
marker (positioning before the test) are left out, and so is the lone
movement marker after the last complete repetition (a CON-TREX file marks
the start of the return to the end position: beyond ``2 × repetitions`` of
``metadata["repetitions"]``, or the last of an odd number of markers); one
movement-index marker holds at most one movement (the longest sweep). A
valid ``extra["phase"]`` replaces the computed phase.

Phase per sample: ``con`` (active, moving, C·(direction of motion) > 0),
``ecc`` (< 0), ``iso`` (active, still), ``passive`` (moving, not active),
``return``, ``rest``. Constant velocity: inside a movement,
||α̇| − ω| ≤ max(5 % ω, 1 °/s), with ω the movement's target speed.

Speeds and modes
----------------
Each movement has a measured speed (the median raw speed over its
constant-velocity part: the samples whose speed, smoothed over 0.1 s, is
within 5 % of the smoothed top; velocity noise would raise a mean of the
fastest raw samples), a programmed speed where the file gives one (per sample in
``extra["speed_dps"]``; ``metadata["speeds_dps"]``: one speed, or one per
CON-TREX movement kind ``extra["move"]`` = 1, 2) and a programmed mode where
the protocol names it (CON-TREX ``metadata["program"]`` such as
``kons/kons``, ``eks/eks``, ``CPM/eks``: con, ecc, passive per movement
kind). The target speed is the programmed one, else the measured one.

Per-movement outcomes (peaks, work, power, ratios): :mod:`isocorrect.correct.outcomes`.
"""

from __future__ import annotations

import functools

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from isocorrect.signal.smooth import moving_average, segment_max
from isocorrect.units import DEG

PHASES = ("con", "ecc", "iso", "passive", "rest", "return")

#: Below this speed the arm is still (°/s).
STILL_DPS = 2.0
#: A sweep whose top speed stays below this is compliance or noise (°/s).
SWEEP_MIN_TOP_DPS = 5.0
#: A sweep is trimmed to the samples above this fraction of its own top speed.
SWEEP_EDGE_FRACTION = 0.1
#: Still gaps shorter than this inside a sweep are bridged (s).
SWEEP_GAP_S = 0.05
#: Shortest isometric contraction (s).
ISO_MIN_S = 0.2
#: In a dynamic file, an isometric contraction is this far from every sweep (s).
ISO_SEPARATION_S = 0.5
#: A sweep faster than this multiple of the programmed speed is a return.
RETURN_SPEED_FACTOR = 1.5
#: Target speeds within this relative distance are one speed for the ratios.
SPEED_GROUP_REL = 0.1
#: A sweep covers at least this angle (°): velocity noise alone covers a fraction of it.
SWEEP_MIN_RANGE_DEG = 3.0
#: Moving-average width of the velocity for the measured speed (s).
SPEED_SMOOTH_S = 0.1
#: A sweep is a contraction when torque is active over more than this fraction of it ...
SWEEP_ACTIVE_FRACTION = 0.5
#: ... or at least this far (s) from both of its ends (not only while the arm arrives or leaves).
SWEEP_CORE_S = 0.2
#: A contraction sweep whose largest |C| stays below this fraction of the file's largest is passive.
PASSIVE_FRACTION = 0.1
#: A still stretch next to a sweep is still an isometric contraction when its plateau (median
#: |C|) is more than this multiple of the largest |C| in the adjacent sweep(s).
ISO_PLATEAU_FACTOR = 2.0
#: Still stretches with torque at least this long (s) that are left out give a warning.
ISO_WARN_S = 1.0

_MODE_WORDS = {"con": "con", "kons": "con", "konz": "con", "conc": "con", "concentric": "con",
               "ecc": "ecc", "eks": "ecc", "exz": "ecc", "exc": "ecc", "eccentric": "ecc",
               "cpm": "passive", "pas": "passive", "passive": "passive",
               "iso": "iso", "isom": "iso", "isometric": "iso"}


@dataclass
class Segmentation:
    """Per-sample labels and the list of movements.

    Attributes
    ----------
    phase : ndarray of str
    rep : ndarray of int
        Repetition number, 0 outside any movement.
    movement : ndarray of int
        Movement number (1-based), 0 outside (returns included).
    constant_velocity : ndarray of bool
    starts, stops : ndarray of int
        Sample range [start, stop) of each movement.
    movement_rep : ndarray of int
    direction : ndarray of int
        Direction of the TORQUE per movement: +1 ccw, −1 cw.
    kind : ndarray of str
        ``dynamic`` or ``iso`` per movement.
    target_speed_dps : ndarray
        Per movement: the programmed speed where known, else the measured one
        (0 for isometric contractions).
    method : str
        ``file markers`` or ``velocity and torque``.
    notes : list of str
    motion : ndarray of int
        Direction of the MOTION per movement: +1 ccw, −1 cw, 0 still (isometric).
    measured_speed_dps : ndarray
        Median speed over the movement's constant-velocity part (module docstring).
    programmed_speed_dps : ndarray
        The file's programmed speed (0: not known).
    mode : ndarray of str
        The programmed mode (``con``, ``ecc``, ``passive``, ``iso``; ``""``
        not known).
    movement_phase : ndarray of str
        Most frequent of con/ecc/iso among the movement's samples
        (``passive`` if none).
    n_returns : int
        Sweeps taken as returns (left out).
    warnings : list of str
        What the user must check (isometric holds left out).
    sample_interval_s : float
        Median sample interval (0: not known); with ``measured_speed_dps`` it
        gives the arc each sample spans (:func:`peak_widths`).
    """

    phase: np.ndarray
    rep: np.ndarray
    movement: np.ndarray
    constant_velocity: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    movement_rep: np.ndarray
    direction: np.ndarray
    kind: np.ndarray
    target_speed_dps: np.ndarray
    method: str = "velocity and torque"
    notes: list[str] = field(default_factory=list)
    motion: np.ndarray | None = None
    measured_speed_dps: np.ndarray | None = None
    programmed_speed_dps: np.ndarray | None = None
    mode: np.ndarray | None = None
    movement_phase: np.ndarray | None = None
    n_returns: int = 0
    warnings: list[str] = field(default_factory=list)
    sample_interval_s: float = 0.0

    @property
    def n_movements(self) -> int:
        return int(self.starts.size)

    @functools.cached_property
    def active(self) -> np.ndarray:
        """Per sample: in a concentric or eccentric phase (computed once)."""
        return np.isin(self.phase, ("con", "ecc"))

    @functools.cached_property
    def sample_direction(self) -> np.ndarray:
        """Per sample: its movement's torque direction (±1), 0 outside movements (once)."""
        if self.n_movements == 0:
            return np.zeros(self.movement.size)
        mov0 = np.maximum(self.movement - 1, 0)
        return np.where(self.movement > 0, self.direction[mov0], 0).astype(float)

    @functools.cached_property
    def active_pairs(self) -> np.ndarray:
        """Per pair of consecutive samples: both active, in the same movement (computed once)."""
        a = self.active
        return ((self.movement[1:] == self.movement[:-1]) & a[1:] & a[:-1]
                & (self.movement[1:] > 0))


def _runs(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of runs of equal values."""
    n = values.size
    if n == 0:
        return np.zeros(0, int), np.zeros(0, int)
    cut = np.flatnonzero(values[1:] != values[:-1]) + 1
    starts = np.concatenate(([0], cut))
    stops = np.concatenate((cut, [n]))
    return starts, stops


def _as_int_array(extra: dict[str, Any], key: str, n: int) -> np.ndarray | None:
    try:
        arr = np.asarray(extra[key], dtype=float)
    except (KeyError, TypeError, ValueError):
        return None
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        return None
    return arr.astype(int)


def _marker_array(extra: dict[str, Any], n: int) -> tuple[np.ndarray, np.ndarray | None] | None:
    """Repetition number per sample from the reader's markers (0: outside), or None.

    ``rep``: 1-based repetition numbers as written (simulated files, Biodex).
    ``rep_marker``: 0-based movement (half-repetition) index, negative before
    the first marker (CON-TREX movement markers, Cybex "End Pnt 0"); two
    movements make one repetition.

    Returns
    -------
    (rep, movement_index) or None
        ``movement_index`` (−1 outside) only for ``rep_marker``.
    """
    if "rep" in extra:
        arr = _as_int_array(extra, "rep", n)
        if arr is not None and np.any(arr > 0):
            return np.maximum(arr, 0), None
    if "rep_marker" in extra:
        arr = _as_int_array(extra, "rep_marker", n)
        if arr is not None and np.any(arr >= 0):
            return np.where(arr >= 0, arr // 2 + 1, 0), np.where(arr >= 0, arr, -1)
    return None


def program_modes(program: str | None) -> list[str]:
    """Programmed mode per movement kind from a protocol name.

    ``"isokin. ballistinen CPM/eks"`` → ``["passive", "ecc"]``;
    ``"kons/kons"`` → ``["con", "con"]``; unknown words give ``""``.
    """
    if not program:
        return []
    m = re.search(r"([A-Za-zäöü]+)\s*/\s*([A-Za-zäöü]+)\s*$", str(program).strip())
    if not m:
        return []
    return [_MODE_WORDS.get(w.lower(), "") for w in (m.group(1), m.group(2))]


def _programmed(extra: dict[str, Any], metadata: dict[str, Any], n: int, mid: np.ndarray):
    """Programmed speed (0: unknown) and mode ("" unknown) for movements with middle sample ``mid``."""
    k = mid.size
    speed = np.zeros(k)
    mode = np.full(k, "", dtype=object)
    if "speed_dps" in extra:
        try:
            nominal = np.abs(np.asarray(extra["speed_dps"], dtype=float))
        except (TypeError, ValueError):
            nominal = None
        if nominal is not None and nominal.shape == (n,):
            speed = np.where(np.isfinite(nominal[mid]), nominal[mid], 0.0) if k else speed
    move = _as_int_array(extra, "move", n)
    kind = move[mid] if (move is not None and k) else np.zeros(k, int)
    speeds = []
    try:
        speeds = [abs(float(x)) for x in (metadata.get("speeds_dps") or [])]
    except (TypeError, ValueError):
        speeds = []
    if k and not np.any(speed > 0) and speeds:
        if len(speeds) == 1 or len(set(speeds)) == 1:
            speed = np.full(k, speeds[0])
        elif len(speeds) >= 2 and move is not None:
            sp = np.array([0.0] + speeds[:2])
            speed = sp[np.clip(kind, 0, 2)]
    modes = program_modes(metadata.get("program"))
    if k and modes:
        if modes[0] == modes[1]:
            mode[:] = modes[0]
        elif move is not None:
            md = np.array(["", modes[0], modes[1]], dtype=object)
            mode = md[np.clip(kind, 0, 2)]
    return speed, mode


def _sweeps(t: np.ndarray, vel_dps: np.ndarray):
    """Sweeps: trimmed runs of one velocity sign (see the module docstring).

    Returns
    -------
    (starts, stops, sign, top_dps) : ndarrays, one entry per sweep
    """
    n = vel_dps.size
    speed = np.abs(vel_dps)
    sgn = np.where(speed > STILL_DPS, np.sign(vel_dps), 0.0).astype(int)
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    s, e = _runs(sgn)
    if s.size >= 3:  # bridge short still gaps between runs of the same sign
        v = sgn[s]
        short = np.zeros(s.size, bool)
        short[1:-1] = ((v[1:-1] == 0) & (v[:-2] == v[2:]) & (v[:-2] != 0)
                       & ((e[1:-1] - s[1:-1]) * dt < SWEEP_GAP_S))
        if np.any(short):
            fill = np.zeros(n + 1, int)
            np.add.at(fill, s[short], 1)
            np.add.at(fill, e[short], -1)
            gap = np.cumsum(fill[:-1]) > 0
            prev = np.maximum.accumulate(np.where(sgn != 0, np.arange(n), 0))
            sgn = np.where(gap, sgn[prev], sgn)
            s, e = _runs(sgn)
    keep = sgn[s] != 0
    s, e = s[keep], e[keep]
    if s.size == 0:
        return (np.zeros(0, int),) * 3 + (np.zeros(0),)
    top = segment_max(speed, s, e)
    ok = top >= SWEEP_MIN_TOP_DPS
    s, e, top = s[ok], e[ok], top[ok]
    # trim each sweep to the samples above 10 % of its own top speed
    run_id = np.full(n, -1)
    for i, (a, b) in enumerate(zip(s, e)):  # per sweep, not per sample
        run_id[a:b] = i
    above = (run_id >= 0) & (speed >= SWEEP_EDGE_FRACTION * np.where(run_id >= 0,
                                                                      top[run_id], np.inf))
    idx = np.flatnonzero(above)
    rid = run_id[idx]
    first = np.full(s.size, -1)
    last = np.full(s.size, -1)
    if idx.size:
        u, fi = np.unique(rid, return_index=True)
        first[u] = idx[fi]
        u2, li = np.unique(rid[::-1], return_index=True)
        last[u2] = idx[::-1][li]
    good = first >= 0
    first, stop, top = first[good], last[good] + 1, top[good]
    # the angle each sweep covers, ∫|α̇| dt: velocity noise on a still arm makes runs that
    # reach 5 °/s but cover a fraction of a degree
    cum_deg = np.concatenate(([0.0], np.cumsum(speed * dt)))
    far = cum_deg[stop] - cum_deg[first] >= SWEEP_MIN_RANGE_DEG
    first, stop, top = first[far], stop[far], top[far]
    return first, stop, sgn[first], top


def _label_median(values: np.ndarray, label0: np.ndarray, k: int,
                  default: np.ndarray) -> np.ndarray:
    """Median of ``values`` per 0-based label (``k`` labels; ``default`` where a label is empty)."""
    out = np.asarray(default, float).copy()
    if values.size == 0:
        return out
    order = np.lexsort((values, label0))
    v, lab = values[order], label0[order]
    cnt = np.bincount(lab, minlength=k)
    first = np.concatenate(([0], np.cumsum(cnt)[:-1]))
    has = cnt > 0
    lo = first[has] + (cnt[has] - 1) // 2
    hi = first[has] + cnt[has] // 2
    out[has] = 0.5 * (v[lo] + v[hi])
    return out


def _label(n: int, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """1-based interval number per sample (0 outside), intervals non-overlapping."""
    lab = np.zeros(n, int)
    if starts.size:
        mark = np.zeros(n + 1, int)
        ids = np.arange(1, starts.size + 1)
        np.add.at(mark, starts, ids)
        np.add.at(mark, stops, -ids)
        lab = np.cumsum(mark[:-1])
    return lab


def majority_phases(phase: np.ndarray, movement: np.ndarray, k: int) -> np.ndarray:
    """Most frequent of con/ecc/iso among each movement's samples (``passive`` if none)."""
    if k == 0:
        return np.zeros(0, dtype=str)
    codes = ("con", "ecc", "iso")
    code = np.full(phase.size, -1)
    for i, name in enumerate(codes):
        code[phase == name] = i
    sel = (movement > 0) & (code >= 0)
    counts = np.bincount((movement[sel] - 1) * 3 + code[sel], minlength=3 * k).reshape(k, 3)
    out = np.array(codes, dtype=object)[np.argmax(counts, axis=1)]
    out[counts.sum(axis=1) == 0] = "passive"
    return out.astype(str)


def segment(time_s, alpha_dot_rad_s, torque_nm, extra: dict[str, Any] | None = None, *,
            noise_nm: float = 0.0, metadata: dict[str, Any] | None = None) -> Segmentation:
    """Split a session into movements and label every sample.

    Parameters
    ----------
    time_s, alpha_dot_rad_s : ndarray
        Sample times (s) and arm velocity (rad/s).
    torque_nm : ndarray
        Corrected torque C, N·m (used to tell active from passive samples).
    extra : dict, optional
        ``Session.extra``: ``rep``/``rep_marker``, ``move``, ``phase``, ``speed_dps``.
    noise_nm : float
        Sensor-noise SD, for the activity threshold.
    metadata : dict, optional
        ``Session.metadata``: ``speeds_dps``, ``program``, ``repetitions``
        (programmed speeds and modes, the number of repetitions).

    Returns
    -------
    Segmentation
    """
    extra = extra or {}
    metadata = metadata or {}
    t = np.asarray(time_s, float)
    vel_dps = np.asarray(alpha_dot_rad_s, float) / DEG
    c = np.asarray(torque_nm, float)
    n = c.size
    speed = np.abs(vel_dps)
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    a_thr = max(0.5, 5.0 * noise_nm, 0.05 * (float(np.percentile(np.abs(c), 99)) if n else 0.0))
    active = np.abs(c) > a_thr
    notes: list[str] = []
    seg_warnings: list[str] = []

    s_st, s_sp, s_sg, s_top = _sweeps(t, vel_dps) if n else (np.zeros(0, int),) * 3 + (np.zeros(0),)
    sweep_id = _label(n, s_st, s_sp)  # 1-based
    moving = sweep_id > 0
    move_sign = np.where(moving, s_sg[np.maximum(sweep_id - 1, 0)] if s_st.size else 0, 0)
    cum_active = np.concatenate(([0], np.cumsum(active)))
    s_act = cum_active[s_sp] - cum_active[s_st]

    # measured and programmed speed per sweep; returns
    if s_st.size:
        # the constant-velocity part: samples whose SMOOTHED speed is within 5 % of the
        # sweep's smoothed top; the speed is the median of the raw speed there (velocity
        # noise would push a mean of the fastest raw samples above the true speed)
        w_v = max(1, int(round(SPEED_SMOOTH_S / dt)) | 1) if dt > 0 else 1
        speed_s = moving_average(speed, w_v)
        top_s = segment_max(speed_s, s_st, s_sp)
        sid0 = np.maximum(sweep_id - 1, 0)
        near = moving & (speed_s >= 0.95 * top_s[sid0])
        s_meas = _label_median(speed[near], sweep_id[near] - 1, s_st.size, s_top)
    else:
        s_meas = np.zeros(0)
    s_prog, s_mode = _programmed(extra, metadata, n, (s_st + s_sp) // 2)
    s_return = (s_prog > 0) & (s_meas > RETURN_SPEED_FACTOR * s_prog)

    markers = _marker_array(extra, n)
    # a sweep is a contraction when its torque is active over most of it, or also away from
    # its ends: torque that only builds while the arm arrives at a hold (or fades as it
    # leaves one) does not make a dynamic movement
    core = int(round(SWEEP_CORE_S / dt)) if dt > 0 else 0
    c_lo = np.minimum(s_st + core, s_sp)
    c_hi = np.maximum(s_sp - core, c_lo)
    s_core = cum_active[c_hi] - cum_active[c_lo]
    s_substantial = (s_act >= 5) & ((s_act > SWEEP_ACTIVE_FRACTION * (s_sp - s_st))
                                    | (s_core > 0))
    abs_c = np.abs(c)
    s_peak = segment_max(abs_c, s_st, s_sp) if s_st.size else np.zeros(0)

    # isometric candidates: active, still runs
    still_active = (active & ~moving).astype(int)
    s2, e2 = _runs(still_active)
    iso = (still_active[s2] == 1) & ((e2 - s2) * dt >= ISO_MIN_S) if n else np.zeros(0, bool)
    # weak sweeps: torque small against the file's contractions (residual limb weight)
    iso_peak = segment_max(abs_c, s2[iso], e2[iso]) if np.any(iso) else np.zeros(0)
    largest = max(float(np.max(s_peak[~s_return & s_substantial], initial=0.0)),
                  float(np.max(iso_peak, initial=0.0)))
    s_weak = s_peak < PASSIVE_FRACTION * largest
    s_dyn = ~s_return & (s_substantial | (markers is not None))
    dynamic_file = bool(np.any(~s_return & s_substantial & ~s_weak))

    if dynamic_file and np.any(iso) and s_st.size:
        # far from every sweep (returns included) on both sides, unless the plateau is far
        # above the torque of the sweep(s) next to it (a hold, not torque kept at a reversal)
        j = np.searchsorted(s_st, s2)  # first sweep starting at or after the run's start
        jp, jn = np.maximum(j - 1, 0), np.minimum(j, s_st.size - 1)
        prev_stop = np.where(j > 0, t[np.maximum(s_sp[jp] - 1, 0)], -np.inf)
        next_start = np.where(j < s_st.size, t[s_st[jn]], np.inf)
        prev_near = t[s2] - prev_stop < ISO_SEPARATION_S
        next_near = next_start - t[np.maximum(e2 - 1, 0)] < ISO_SEPARATION_S
        sep = ~prev_near & ~next_near
        adjacent = np.maximum(np.where(prev_near, s_peak[jp], 0.0),
                              np.where(next_near, s_peak[jn], 0.0))
        cand = np.flatnonzero(iso & ~sep)
        plateau = np.zeros(s2.size)
        if cand.size:  # median |C| of each candidate run
            run_lab = _label(n, s2[cand], e2[cand])
            plateau[cand] = _label_median(abs_c[run_lab > 0], run_lab[run_lab > 0] - 1,
                                          cand.size, np.zeros(cand.size))
        held = ~sep & (plateau > ISO_PLATEAU_FACTOR * adjacent)
        dropped = iso & ~sep & ~held
        # a warning for what looks like a real hold: long, with a plateau comparable to the
        # file's contractions, inside the file's markers (not positioning before the test)
        long_drop = dropped & ((e2 - s2) * dt >= ISO_WARN_S) & (plateau >= 0.5 * largest)
        if markers is not None:
            long_drop &= markers[0][(s2 + e2) // 2] > 0
        n_near = int(np.sum(dropped & ~long_drop))
        iso = iso & (sep | held)
        if n_near:
            notes.append(f"{n_near} still stretch(es) with torque next to a reversal not counted "
                         "as isometric contractions")
        if np.any(long_drop):
            dur = (e2 - s2)[long_drop] * dt
            seg_warnings.append(
                f"{int(long_drop.sum())} still stretch(es) with torque of "
                f"{float(dur.min()):.1f}–{float(dur.max()):.1f} s (isometric holds?) within "
                f"{ISO_SEPARATION_S:g} s of a movement left out: taken as torque kept at a "
                "reversal; check the per-sample phases")

    d_idx = np.flatnonzero(s_dyn)
    m_start = np.concatenate((s_st[d_idx], s2[iso]))
    m_stop = np.concatenate((s_sp[d_idx], e2[iso]))
    k_dyn = d_idx.size
    m_kind = np.array(["dynamic"] * k_dyn + ["iso"] * int(iso.sum()), dtype=object)
    m_motion = np.concatenate((s_sg[d_idx], np.zeros(int(iso.sum()), int)))
    m_meas = np.concatenate((s_meas[d_idx], np.zeros(int(iso.sum()))))
    m_prog = np.concatenate((s_prog[d_idx], np.zeros(int(iso.sum()))))
    m_mode = np.concatenate((s_mode[d_idx], np.full(int(iso.sum()), "", dtype=object)))
    m_weak = np.concatenate((s_weak[d_idx], np.zeros(int(iso.sum()), bool)))
    order = np.argsort(m_start, kind="stable")
    m_start, m_stop, m_kind, m_motion, m_meas, m_prog, m_mode, m_weak = (
        x[order] for x in (m_start, m_stop, m_kind, m_motion, m_meas, m_prog, m_mode, m_weak))

    # repetition numbers
    keep = np.ones(m_start.size, bool)
    if markers is not None:
        method = "file markers"
        rep_mark, mov_mark = markers
        mid = (m_start + m_stop) // 2
        m_rep = rep_mark[mid] if mid.size else np.zeros(0, int)
        for i in np.flatnonzero(m_rep == 0):  # rare: the middle sample is unmarked
            m_rep[i] = _mode_positive(rep_mark[m_start[i]:m_stop[i]])
        outside = m_rep == 0
        if np.any(outside):
            notes.append(f"{int(outside.sum())} movement(s) outside the file's repetition "
                         "markers left out (positioning before the test)")
        keep &= ~outside
        if mov_mark is not None and m_start.size:
            mi = mov_mark[mid]
            marked = np.unique(mov_mark[mov_mark >= 0])
            reps_md = metadata.get("repetitions")
            try:
                limit = 2 * int(reps_md) if reps_md else None
            except (TypeError, ValueError):
                limit = None
            if limit is None and marked.size > 1 and marked.size % 2 == 1:
                limit = int(marked.max())
            if limit is not None:
                after = keep & (mi >= limit)
                if np.any(after):
                    notes.append(f"{int(after.sum())} movement(s) after the last complete "
                                 "repetition left out (the return to the end position)")
                keep &= ~after
            # at most one dynamic movement per movement marker: the longest
            dyn = keep & (m_kind == "dynamic")
            if np.any(dyn):
                length = np.where(dyn, m_stop - m_start, -1)
                best = {}
                for i in np.flatnonzero(dyn):  # per movement
                    if mi[i] not in best or length[i] > length[best[mi[i]]]:
                        best[mi[i]] = i
                extra_mv = dyn.copy()
                extra_mv[list(best.values())] = False
                if np.any(extra_mv):
                    notes.append(f"{int(extra_mv.sum())} short sweep(s) inside a marked movement "
                                 "left out")
                keep &= ~extra_mv
        m_start, m_stop, m_kind, m_motion, m_meas, m_prog, m_mode, m_rep, m_weak = (
            x[keep] for x in (m_start, m_stop, m_kind, m_motion, m_meas, m_prog, m_mode, m_rep,
                              m_weak))
    else:
        method = "velocity and torque"
        k = m_start.size
        m_rep = np.zeros(k, int)
        first = None
        rep = 0
        passive_mv = m_weak | (m_mode == "passive")
        contractions = 0
        for i in range(k):  # per movement, not per sample
            key = (m_kind[i], int(m_motion[i]))
            if passive_mv[i]:  # a passive sweep joins the repetition it is in
                rep = max(rep, 1)
            else:
                if m_kind[i] == "iso" or first is None or key == first:
                    rep = rep if (contractions == 0 and rep == 1) else rep + 1
                    if first is None and m_kind[i] != "iso":
                        first = key
                contractions += 1
            m_rep[i] = rep
    k = int(m_start.size)
    movement = _label(n, m_start, m_stop)
    mov0 = np.maximum(movement - 1, 0)
    inside = movement > 0
    rep_arr = np.where(inside, m_rep[mov0], 0) if k else np.zeros(n, int)

    # direction of the torque in each movement (sum of C over active samples; all if none)
    cum_c = np.concatenate(([0.0], np.cumsum(np.where(active, c, 0.0))))
    cum_all = np.concatenate(([0.0], np.cumsum(c)))
    csum = cum_c[m_stop] - cum_c[m_start]
    n_act = cum_active[m_stop] - cum_active[m_start]
    csum = np.where(n_act > 0, csum, cum_all[m_stop] - cum_all[m_start])
    direction = np.where(csum >= 0, 1, -1).astype(int)

    # phase
    returning = moving & s_return[np.maximum(sweep_id - 1, 0)] if s_st.size else np.zeros(n, bool)
    # phases as small integer codes (indices into PHASES), turned into text once at the end
    P = {name: i for i, name in enumerate(PHASES)}
    code = np.full(n, P["rest"], dtype=np.int8)
    code[moving & ~active] = P["passive"]
    code[active & ~moving] = P["iso"]
    power = c * move_sign
    code[active & moving & (power > 0)] = P["con"]
    code[active & moving & (power < 0)] = P["ecc"]
    code[returning] = P["return"]
    # passive movements: programmed passive (CPM), or torque small against the file's
    # contractions (a residual limb weight is not a contraction)
    passive_m = (m_kind == "dynamic") & (m_weak | (m_mode == "passive")) if k else np.zeros(0,
                                                                                          bool)
    if np.any(passive_m):
        in_passive = inside & passive_m[mov0]
        code[in_passive & ((code == P["con"]) | (code == P["ecc"]))] = P["passive"]
        n_weak = int(np.sum(passive_m & m_weak & (m_mode != "passive")))
        if n_weak:
            notes.append(f"{n_weak} movement(s) with torque below {PASSIVE_FRACTION:.0%} of the "
                         "file's largest taken as passive (no contraction; out of the ratios)")
    n_ret = int(np.sum(s_return))
    if n_ret:
        notes.append(f"{n_ret} return movement(s) faster than the programmed speed "
                     f"(median {float(np.median(s_meas[s_return])):.0f} °/s against "
                     f"{float(np.median(s_prog[s_return])):.0f} °/s) left out of the outcomes "
                     "(phase 'return')")
    if "phase" in extra:
        given = np.asarray(extra["phase"])
        if given.shape == (n,):
            if given.dtype.kind not in "US":
                given = given.astype(str)
            g_code = np.full(n, -1, dtype=np.int8)
            for name, i in P.items():
                g_code[given == name] = i
            if np.all(g_code >= 0):
                code = g_code
                method = method + ", file phases"

    # target speed and constant-velocity flag
    target = np.where(m_prog > 0, m_prog, m_meas) if k else np.zeros(0)
    target = np.where(m_kind == "iso", 0.0, target) if k else target
    tgt = np.where(inside, target[mov0], 0.0) if k else np.zeros(n)
    tol = np.maximum(0.05 * tgt, 1.0)
    const = inside & (tgt > 0) & moving & (np.abs(speed - tgt) <= tol)
    phase_arr = np.asarray(PHASES)[code]
    return Segmentation(phase=phase_arr, rep=rep_arr, movement=movement,
                        constant_velocity=const, starts=m_start.astype(int),
                        stops=m_stop.astype(int), movement_rep=m_rep.astype(int),
                        direction=direction, kind=np.asarray(m_kind, dtype=str),
                        target_speed_dps=target.astype(float), method=method, notes=notes,
                        motion=m_motion.astype(int), measured_speed_dps=m_meas.astype(float),
                        programmed_speed_dps=m_prog.astype(float),
                        mode=np.asarray(m_mode, dtype=str),
                        movement_phase=majority_phases(phase_arr, movement, k),
                        n_returns=n_ret, warnings=seg_warnings,
                        sample_interval_s=dt if (n > 1 and math.isfinite(dt)) else 0.0)


def _mode_positive(x: np.ndarray) -> int:
    x = x[x > 0]
    if x.size == 0:
        return 0
    vals, counts = np.unique(x, return_counts=True)
    return int(vals[np.argmax(counts)])


__all__ = ["Segmentation", "segment", "majority_phases", "program_modes", "PHASES"]
