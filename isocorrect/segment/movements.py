"""Sweeps of the arm: runs of one velocity sign, their measured and programmed speeds, returns.

See docs/segmentation.md (movements).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from isocorrect.segment.arrays import (as_int_array, label, label_median, moving_average, runs,
                                       segment_max)
from isocorrect.segment.result import (RETURN_SPEED_FACTOR, SPEED_SMOOTH_S, STILL_DPS,
                                       SWEEP_EDGE_FRACTION, SWEEP_GAP_S, SWEEP_MIN_RANGE_DEG,
                                       SWEEP_MIN_TOP_DPS)
from isocorrect.units import DEG

_MODE_WORDS = {"con": "con", "kons": "con", "konz": "con", "conc": "con", "concentric": "con",
               "ecc": "ecc", "eks": "ecc", "exz": "ecc", "exc": "ecc", "eccentric": "ecc",
               "cpm": "passive", "pas": "passive", "passive": "passive",
               "iso": "iso", "isom": "iso", "isometric": "iso"}


@dataclass
class Sweeps:
    """The sweeps of a session, one entry per sweep, and the per-sample sweep label.

    Attributes
    ----------
    starts, stops : ndarray of int
        Sample range [start, stop).
    sign : ndarray of int
        Direction of the motion (+1 ccw, −1 cw).
    top_dps, measured_dps, programmed_dps : ndarray
        Top speed, measured speed (median over the constant-velocity part) and the
        programmed speed (0: not known), °/s.
    mode : ndarray of str
        Programmed mode (``""`` not known).
    is_return : ndarray of bool
        Faster than the programmed speed by :data:`RETURN_SPEED_FACTOR`.
    label : ndarray of int
        Per sample: 1-based sweep number, 0 outside every sweep.
    """

    starts: np.ndarray
    stops: np.ndarray
    sign: np.ndarray
    top_dps: np.ndarray
    measured_dps: np.ndarray
    programmed_dps: np.ndarray
    mode: np.ndarray
    is_return: np.ndarray
    label: np.ndarray

    @property
    def moving(self) -> np.ndarray:
        """Per sample: inside a sweep."""
        return self.label > 0

    @property
    def sample_sign(self) -> np.ndarray:
        """Per sample: the motion's direction inside a sweep, 0 elsewhere."""
        if self.starts.size == 0:
            return np.zeros(self.label.size, int)
        return np.where(self.moving, self.sign[np.maximum(self.label - 1, 0)], 0)


def program_modes(program: str | None) -> list[str]:
    """Programmed mode per movement kind from a protocol name.

    ``"isokin. ballistinen CPM/eks"`` → ``["passive", "ecc"]``;
    ``"kons/kons"`` → ``["con", "con"]``; unknown words give ``""``.

    Parameters
    ----------
    program : str or None

    Returns
    -------
    list of str
        Two modes, or none when the name has no ``a/b`` pattern.
    """
    if not program:
        return []
    m = re.search(r"([A-Za-zäöü]+)\s*/\s*([A-Za-zäöü]+)\s*$", str(program).strip())
    if not m:
        return []
    return [_MODE_WORDS.get(w.lower(), "") for w in (m.group(1), m.group(2))]


def _sample_speed(extra: dict[str, Any], n: int, mid: np.ndarray) -> np.ndarray:
    """Programmed speed at samples ``mid`` from ``extra["speed_dps"]`` (0 where unknown)."""
    speed = np.zeros(mid.size)
    if "speed_dps" not in extra or mid.size == 0:
        return speed
    try:
        nominal = np.abs(np.asarray(extra["speed_dps"], dtype=float))
    except (TypeError, ValueError):
        return speed
    if nominal.shape != (n,):
        return speed
    return np.where(np.isfinite(nominal[mid]), nominal[mid], 0.0)


def programmed(extra: dict[str, Any], metadata: dict[str, Any], n: int, mid: np.ndarray):
    """Programmed speed (0: unknown) and mode ("" unknown) for movements with middle sample ``mid``.

    Parameters
    ----------
    extra, metadata : dict
        ``Session.extra`` (``speed_dps``, ``move``) and ``Session.metadata``
        (``speeds_dps``, ``program``).
    n : int
        Samples in the session.
    mid : ndarray of int
        One sample per movement.

    Returns
    -------
    (speed_dps, mode) : ndarray of float, ndarray of str
    """
    k = mid.size
    speed = _sample_speed(extra, n, mid)
    mode = np.full(k, "", dtype=object)
    move = as_int_array(extra, "move", n)
    kind = move[mid] if (move is not None and k) else np.zeros(k, int)
    try:
        speeds = [abs(float(x)) for x in (metadata.get("speeds_dps") or [])]
    except (TypeError, ValueError):
        speeds = []
    if k and not np.any(speed > 0) and speeds:
        if len(set(speeds)) == 1:
            speed = np.full(k, speeds[0])
        elif move is not None:
            speed = np.array([0.0] + speeds[:2])[np.clip(kind, 0, 2)]
    modes = program_modes(metadata.get("program"))
    if k and modes:
        if modes[0] == modes[1]:
            mode[:] = modes[0]
        elif move is not None:
            mode = np.array(["", modes[0], modes[1]], dtype=object)[np.clip(kind, 0, 2)]
    return speed, mode


def _bridge_gaps(sgn: np.ndarray, dt: float) -> np.ndarray:
    """Still gaps shorter than :data:`SWEEP_GAP_S` between runs of one sign take that sign."""
    n = sgn.size
    s, e = runs(sgn)
    if s.size < 3:
        return sgn
    v = sgn[s]
    short = np.zeros(s.size, bool)
    short[1:-1] = ((v[1:-1] == 0) & (v[:-2] == v[2:]) & (v[:-2] != 0)
                   & ((e[1:-1] - s[1:-1]) * dt < SWEEP_GAP_S))
    if not np.any(short):
        return sgn
    fill = np.zeros(n + 1, int)
    np.add.at(fill, s[short], 1)
    np.add.at(fill, e[short], -1)
    gap = np.cumsum(fill[:-1]) > 0
    prev = np.maximum.accumulate(np.where(sgn != 0, np.arange(n), 0))
    return np.where(gap, sgn[prev], sgn)


def _trim(speed: np.ndarray, s: np.ndarray, e: np.ndarray, top: np.ndarray):
    """Each run [s, e) trimmed to its samples above :data:`SWEEP_EDGE_FRACTION` of its top."""
    n = speed.size
    if s.size == 0:  # no run left: nothing to index (a creeping hold, below the sweep speed)
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
    run_id = label(n, s, e) - 1
    inside = run_id >= 0
    own_top = np.where(inside, top[np.maximum(run_id, 0)], np.inf)
    above = inside & (speed >= SWEEP_EDGE_FRACTION * own_top)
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
    return first[good], last[good] + 1, top[good]


def find_sweeps(t: np.ndarray, vel_dps: np.ndarray):
    """Sweeps: trimmed runs of one velocity sign (docs/segmentation.md).

    Parameters
    ----------
    t : ndarray
        Sample times, s.
    vel_dps : ndarray
        Arm velocity, °/s.

    Returns
    -------
    (starts, stops, sign, top_dps) : ndarrays, one entry per sweep
    """
    n = vel_dps.size
    empty = (np.zeros(0, int),) * 3 + (np.zeros(0),)
    if n == 0:
        return empty
    speed = np.abs(vel_dps)
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0
    sgn = _bridge_gaps(np.where(speed > STILL_DPS, np.sign(vel_dps), 0.0).astype(int), dt)
    s, e = runs(sgn)
    keep = sgn[s] != 0
    s, e = s[keep], e[keep]
    if s.size == 0:
        return empty
    top = segment_max(speed, s, e)
    ok = top >= SWEEP_MIN_TOP_DPS
    first, stop, top = _trim(speed, s[ok], e[ok], top[ok])
    # the angle each sweep covers, ∫|α̇| dt: velocity noise on a still arm makes runs that
    # reach 5 °/s but cover a fraction of a degree
    cum_deg = np.concatenate(([0.0], np.cumsum(speed * dt)))
    far = cum_deg[stop] - cum_deg[first] >= SWEEP_MIN_RANGE_DEG
    first, stop, top = first[far], stop[far], top[far]
    return first, stop, sgn[first], top


def sweeps(t: np.ndarray, vel_dps: np.ndarray, extra: dict[str, Any],
           metadata: dict[str, Any]) -> Sweeps:
    """The sweeps of a session with their speeds, programmed modes and returns.

    Parameters
    ----------
    t, vel_dps : ndarray
        Sample times (s) and arm velocity (°/s).
    extra, metadata : dict
        ``Session.extra`` and ``Session.metadata`` (programmed speeds and modes).

    Returns
    -------
    Sweeps
    """
    n = vel_dps.size
    st, sp, sg, top = find_sweeps(t, vel_dps)
    lab = label(n, st, sp)
    speed = np.abs(vel_dps)
    meas = np.zeros(0)
    if st.size:
        # the constant-velocity part: samples whose SMOOTHED speed is within 5 % of the
        # sweep's smoothed top; the speed is the median of the raw speed there (velocity
        # noise would push a mean of the fastest raw samples above the true speed)
        dt = float(np.median(np.diff(t))) if n > 1 else 1.0
        w_v = max(1, int(round(SPEED_SMOOTH_S / dt)) | 1) if dt > 0 else 1
        speed_s = moving_average(speed, w_v)
        top_s = segment_max(speed_s, st, sp)
        near = (lab > 0) & (speed_s >= 0.95 * top_s[np.maximum(lab - 1, 0)])
        meas = label_median(speed[near], lab[near] - 1, st.size, top)
    prog, mode = programmed(extra, metadata, n, (st + sp) // 2)
    is_return = (prog > 0) & (meas > RETURN_SPEED_FACTOR * prog)
    return Sweeps(st, sp, sg, top, meas, prog, mode, is_return, lab)


def motion_direction(time_s: np.ndarray, alpha_dot_rad_s: np.ndarray) -> np.ndarray:
    """Per sample: the direction of the motion inside a sweep (+1 ccw, −1 cw), 0 elsewhere.

    The sweeps :func:`segment` finds (``compare``, ``diagnose`` and ``estimate-offset``
    use this, so that every command sees the same movements and holds).

    Parameters
    ----------
    time_s : ndarray
        Sample times, s (increasing).
    alpha_dot_rad_s : ndarray
        Arm velocity, rad/s.

    Returns
    -------
    ndarray of int
    """
    t = np.asarray(time_s, float)
    vel_dps = np.asarray(alpha_dot_rad_s, float) / DEG
    st, sp, sg, _ = find_sweeps(t, vel_dps)
    lab = label(vel_dps.size, st, sp)
    return np.where(lab > 0, sg[np.maximum(lab - 1, 0)] if st.size else 0, 0).astype(int)
