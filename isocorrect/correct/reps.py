"""Repetitions, phases and the outcomes clinicians report.

Segmentation
------------
A *movement* is one sweep of the arm in one direction (half of an
extension–flexion cycle) or one isometric contraction. Without markers in the
file, movements are found from the velocity sign and the torque:

- moving: |α̇| > max(2 °/s, 10 % of the session's 99th-percentile speed);
- active: |C| > max(0.5 N·m, 5 σ_n, 5 % of the 99th-percentile |C|), with C
  the corrected torque (≈ 0 at rest once the limb's weight is accounted for);
- a movement is a run of constant velocity sign that has ≥ 5 active samples;
  an isometric contraction a run of active, non-moving samples ≥ 0.2 s long;
- repetition numbers count cycles: a new repetition starts each time the arm
  moves again in the direction of the session's first movement.

When the reader found repetition markers (``Session.extra["rep"]``, 1-based,
simulated files and Biodex; or ``["rep_marker"]``, a 0-based movement index,
Cybex "End Pnt 0" and CON-TREX movement markers, two movements per
repetition) they number the repetitions instead, movements outside every
marker (positioning before the test) are left out, and a valid
``extra["phase"]`` replaces the computed phase.

Phase per sample: ``con`` (active, moving, C·α̇ > 0), ``ecc`` (C·α̇ < 0),
``iso`` (active, still), ``passive`` (moving, not active), ``rest``.
Constant velocity: inside a movement, ||α̇| − ω| ≤ max(5 % ω, 1 °/s), with ω
the movement's target speed (the file's nominal speed, or the mean speed of
its samples above 90 % of its top speed).

Outcomes per movement
---------------------
- peak torque: the largest |C| in the movement's torque direction, taken on a
  Savitzky–Golay smooth (cubic, ``peak_smooth_s`` wide, default 0.1 s) that
  keeps the peak's height but damps the sensor noise that would otherwise
  inflate the maximum (isometric contractions: a 0.3 s moving average, which
  cannot overshoot a plateau); the angle of peak is read at that sample;
- work ``W = ∫ C dθ`` over the movement's active samples (trapezoidal). Raw
  work integrates the reading over the arm angle α; corrected work integrates
  the corrected torque over the LIMB angle β, because the muscle works through
  β, not α. Positive: the muscle does work (concentric); negative: eccentric;
- mean power ``W / duration`` of the active samples;
- per speed, the ratio of the largest cw peak to the largest ccw peak (for a
  knee in the model frame, ccw is extension: the ratio is flexor/extensor).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from isocorrect.units import DEG

PHASES = ("con", "ecc", "iso", "passive", "rest")


@dataclass
class Segmentation:
    """Per-sample labels and the list of movements.

    Attributes
    ----------
    phase : ndarray of str
    rep : ndarray of int
        Repetition number, 0 outside any movement.
    movement : ndarray of int
        Movement number (1-based), 0 outside.
    constant_velocity : ndarray of bool
    starts, stops : ndarray of int
        Sample range [start, stop) of each movement.
    movement_rep : ndarray of int
    direction : ndarray of int
        +1 (ccw torque) or −1 (cw) per movement.
    kind : ndarray of str
        ``dynamic`` or ``iso`` per movement.
    target_speed_dps : ndarray
        Per movement.
    method : str
        ``file markers`` or ``velocity and torque``.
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

    @property
    def n_movements(self) -> int:
        return int(self.starts.size)


def _runs(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and stop indices of runs of equal values."""
    n = values.size
    if n == 0:
        return np.zeros(0, int), np.zeros(0, int)
    cut = np.flatnonzero(values[1:] != values[:-1]) + 1
    starts = np.concatenate(([0], cut))
    stops = np.concatenate((cut, [n]))
    return starts, stops


def _marker_array(extra: dict[str, Any], n: int) -> np.ndarray | None:
    """Repetition number per sample from the reader's markers (0: outside), or None.

    ``rep``: 1-based repetition numbers as written (simulated files, Biodex).
    ``rep_marker``: 0-based movement (half-repetition) index, negative before
    the first marker (CON-TREX movement markers, Cybex "End Pnt 0"); two
    movements make one repetition.
    """
    def as_int(key):
        try:
            arr = np.asarray(extra[key], dtype=float)
        except (TypeError, ValueError):
            return None
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            return None
        return arr.astype(int)

    if "rep" in extra:
        arr = as_int("rep")
        if arr is not None and np.any(arr > 0):
            return np.maximum(arr, 0)
    if "rep_marker" in extra:
        arr = as_int("rep_marker")
        if arr is not None and np.any(arr >= 0):
            return np.where(arr >= 0, arr // 2 + 1, 0)
    return None


def segment(time_s, alpha_dot_rad_s, torque_nm, extra: dict[str, Any] | None = None, *,
            noise_nm: float = 0.0) -> Segmentation:
    """Split a session into movements and label every sample.

    Parameters
    ----------
    time_s, alpha_dot_rad_s : ndarray
        Sample times (s) and arm velocity (rad/s).
    torque_nm : ndarray
        Corrected torque C, N·m (used to tell active from passive samples).
    extra : dict, optional
        ``Session.extra``: ``rep``/``rep_marker``, ``phase``, ``speed_dps``.
    noise_nm : float
        Sensor-noise SD, for the activity threshold.

    Returns
    -------
    Segmentation
    """
    extra = extra or {}
    t = np.asarray(time_s, float)
    vel_dps = np.asarray(alpha_dot_rad_s, float) / DEG
    c = np.asarray(torque_nm, float)
    n = c.size
    speed = np.abs(vel_dps)
    top = float(np.percentile(speed, 99)) if n else 0.0
    v_thr = max(2.0, 0.1 * top) if top > 5.0 else np.inf
    moving = speed > v_thr
    a_thr = max(0.5, 5.0 * noise_nm, 0.05 * (float(np.percentile(np.abs(c), 99)) if n else 0.0))
    active = np.abs(c) > a_thr
    dt = float(np.median(np.diff(t))) if n > 1 else 1.0

    sgn = np.where(moving, np.sign(vel_dps), 0.0).astype(int)
    starts, stops = _runs(sgn)
    cum_active = np.concatenate(([0], np.cumsum(active)))
    n_act = cum_active[stops] - cum_active[starts]
    dyn = (sgn[starts] != 0) & (n_act >= 5)
    # isometric contractions: active runs while still
    still_active = (active & ~moving).astype(int)
    s2, e2 = _runs(still_active)
    iso = (still_active[s2] == 1) & ((e2 - s2) * dt >= 0.2)
    m_start = np.concatenate((starts[dyn], s2[iso]))
    m_stop = np.concatenate((stops[dyn], e2[iso]))
    m_kind = np.array(["dynamic"] * int(dyn.sum()) + ["iso"] * int(iso.sum()), dtype=object)
    order = np.argsort(m_start, kind="stable")
    m_start, m_stop, m_kind = m_start[order], m_stop[order], m_kind[order]
    k = m_start.size

    movement = np.zeros(n, int)
    if k:
        mark = np.zeros(n + 1, int)
        ids = np.arange(1, k + 1)
        np.add.at(mark, m_start, ids)
        np.add.at(mark, m_stop, -ids)
        movement = np.cumsum(mark[:-1])

    # direction of the torque in each movement (sum of C over active samples)
    cum_c = np.concatenate(([0.0], np.cumsum(np.where(active, c, 0.0))))
    csum = cum_c[m_stop] - cum_c[m_start]
    direction = np.where(csum >= 0, 1, -1).astype(int)
    move_dir = sgn[m_start] if k else np.zeros(0, int)

    # repetition numbers
    markers = _marker_array(extra, n)
    notes: list[str] = []
    if markers is not None:
        method = "file markers"
        m_rep = markers[(m_start + m_stop) // 2] if k else np.zeros(0, int)
        for i in np.flatnonzero(m_rep == 0):  # rare: the middle sample is unmarked
            m_rep[i] = _mode_positive(markers[m_start[i]:m_stop[i]])
        outside = m_rep == 0
        if k and np.any(outside):
            notes.append(f"{int(outside.sum())} movement(s) outside the file's repetition "
                         "markers left out (positioning before the test)")
            keep = ~outside
            m_start, m_stop, m_kind, m_rep = (m_start[keep], m_stop[keep], m_kind[keep],
                                             m_rep[keep])
            direction, move_dir = direction[keep], move_dir[keep]
            k = int(m_start.size)
            movement = np.zeros(n, int)
            if k:
                mark = np.zeros(n + 1, int)
                ids = np.arange(1, k + 1)
                np.add.at(mark, m_start, ids)
                np.add.at(mark, m_stop, -ids)
                movement = np.cumsum(mark[:-1])
    else:
        method = "velocity and torque"
        m_rep = np.zeros(k, int)
        if k:
            first = None
            rep = 0
            for i in range(k):  # per movement, not per sample
                key = (m_kind[i], int(move_dir[i]))
                if m_kind[i] == "iso" or first is None or key == first:
                    rep += 1
                    if first is None and m_kind[i] != "iso":
                        first = key
                m_rep[i] = rep
    rep_arr = np.zeros(n, int)
    if k:
        rep_arr = np.where(movement > 0, m_rep[np.maximum(movement - 1, 0)], 0)

    # phase
    phase = np.full(n, "rest", dtype=object)
    phase[moving & ~active] = "passive"
    phase[active & ~moving] = "iso"
    power = c * vel_dps
    phase[active & moving & (power > 0)] = "con"
    phase[active & moving & (power < 0)] = "ecc"
    if "phase" in extra:
        given = np.asarray(extra["phase"]).astype(str)
        if given.shape == (n,) and np.all(np.isin(given, PHASES)):
            phase = given.astype(object)
            method = method + ", file phases"

    # target speed and constant-velocity flag
    nominal = None
    if "speed_dps" in extra:
        try:
            nominal = np.abs(np.asarray(extra["speed_dps"], dtype=float))
        except (TypeError, ValueError):
            nominal = None
    target = np.zeros(k)
    if k:
        mov0 = np.maximum(movement - 1, 0)
        inside = movement > 0
        top = segment_max(speed, m_start, m_stop)
        near_top = inside & (speed >= 0.9 * top[mov0])
        cnt = np.bincount(mov0[near_top], minlength=k)
        tot = np.bincount(mov0[near_top], weights=speed[near_top], minlength=k)
        target = np.where(cnt > 0, tot / np.maximum(cnt, 1), 0.0)
        if nominal is not None and nominal.shape == (n,):
            nom = nominal[(m_start + m_stop) // 2]
            target = np.where(nom > 0, nom, target)
        target = np.where(m_kind == "iso", 0.0, target)
    tgt = np.zeros(n)
    if k:
        tgt = np.where(movement > 0, target[np.maximum(movement - 1, 0)], 0.0)
    tol = np.maximum(0.05 * tgt, 1.0)
    const = (movement > 0) & (tgt > 0) & moving & (np.abs(speed - tgt) <= tol)

    return Segmentation(phase=np.asarray(phase, dtype=str), rep=rep_arr, movement=movement,
                        constant_velocity=const, starts=m_start.astype(int),
                        stops=m_stop.astype(int), movement_rep=m_rep, direction=direction,
                        kind=np.asarray(m_kind, dtype=str), target_speed_dps=target,
                        method=method, notes=notes)


def _mode_positive(x: np.ndarray) -> int:
    x = x[x > 0]
    if x.size == 0:
        return 0
    vals, counts = np.unique(x, return_counts=True)
    return int(vals[np.argmax(counts)])


def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over ``width`` samples (edges average what exists).

    Never exceeds the signal's own maximum, so it cannot overshoot a plateau.
    """
    x = np.asarray(x, float)
    if width <= 1 or x.size == 0:
        return x
    half = width // 2
    cs = np.concatenate(([0.0], np.cumsum(x)))
    idx = np.arange(x.size)
    lo = np.maximum(idx - half, 0)
    hi = np.minimum(idx + half + 1, x.size)
    return (cs[hi] - cs[lo]) / (hi - lo)


def peak_smooth(x: np.ndarray, width: int, order: int = 3) -> np.ndarray:
    """Savitzky–Golay smooth (cubic, ``width`` samples, odd) with reflected ends.

    A local cubic keeps the height of a smooth peak (no curvature bias, unlike a
    moving average) while averaging out part of the sensor noise.
    """
    from isocorrect.correct.uncertainty import savgol_centre_weights

    x = np.asarray(x, float)
    width = int(width) | 1
    if width <= order + 1 or x.size < width:
        return x
    h = savgol_centre_weights(width, order)
    half = width // 2
    padded = np.concatenate((x[half:0:-1], x, x[-2:-half - 2:-1]))
    return np.convolve(padded, h[::-1], mode="valid")


def segment_max(x: np.ndarray, starts: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """Maximum of ``x`` over each [start, stop) (non-empty, increasing, non-overlapping)."""
    if starts.size == 0:
        return np.zeros(0)
    xs = np.concatenate((x, [x[-1]]))
    idx = np.empty(2 * starts.size, int)
    idx[0::2] = starts
    idx[1::2] = stops
    return np.maximum.reduceat(xs, idx)[0::2]


def _smoothers(seg: Segmentation, smooth_n: int, smooth_n_iso: int | None) -> bool:
    """True when isometric contractions get their own (moving-average) smooth."""
    return smooth_n_iso is not None and smooth_n_iso > 1 and bool(np.any(seg.kind == "iso"))


def peak_values(seg: Segmentation, torque_nm: np.ndarray, *, smooth_n: int = 1,
                smooth_n_iso: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Peak (in each movement's torque direction, smoothed) and its sample index.

    Returns
    -------
    (peak_nm, index) : ndarray, ndarray
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0), np.zeros(0, int)
    c = np.asarray(torque_nm, float)
    sm = peak_smooth(c, smooth_n)
    if _smoothers(seg, smooth_n, smooth_n_iso):
        is_iso = np.isin(seg.movement, np.flatnonzero(seg.kind == "iso") + 1)
        sm = np.where(is_iso, moving_average(c, smooth_n_iso), sm)
    mov0 = np.maximum(seg.movement - 1, 0)
    inside = seg.movement > 0
    vals = np.where(inside, seg.direction[mov0] * sm, -np.inf)
    peak = segment_max(vals, seg.starts, seg.stops)
    hit = np.flatnonzero(inside & (vals == peak[mov0]))
    _, first = np.unique(seg.movement[hit], return_index=True)
    return peak, hit[first]


def peak_at(seg: Segmentation, torque_nm: np.ndarray, index: np.ndarray, *, smooth_n: int = 1,
            smooth_n_iso: int | None = None) -> np.ndarray:
    """The smoothed torque, signed by each movement's direction, at given samples.

    The same smooth as :func:`peak_values`, evaluated only at ``index`` (one
    per movement): how a peak moves when the torque curve is perturbed.
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0)
    c = np.asarray(torque_nm, float)
    n = c.size
    out = np.empty(k)
    w = int(smooth_n) | 1
    from isocorrect.correct.uncertainty import savgol_centre_weights

    if w > 4 and n >= w:
        h = savgol_centre_weights(w, 3)
        half = w // 2
        padded = np.concatenate((c[half:0:-1], c, c[-2:-half - 2:-1]))
        win = padded[index[:, None] + np.arange(w)[None, :]]
        out[:] = win @ h
    else:
        out[:] = c[index]
    if _smoothers(seg, smooth_n, smooth_n_iso):
        iso = seg.kind == "iso"
        half = int(smooth_n_iso) // 2
        cs = np.concatenate(([0.0], np.cumsum(c)))
        lo = np.maximum(index - half, 0)
        hi = np.minimum(index + half + 1, n)
        out[iso] = ((cs[hi] - cs[lo]) / (hi - lo))[iso]
    return seg.direction * out


def work_values(seg: Segmentation, angle_rad: np.ndarray, torque_nm: np.ndarray,
                time_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Work ∫ C dθ over each movement's active (con/ecc) samples, and their duration.

    Trapezoidal over consecutive active samples of the same movement; NaN for
    isometric contractions.
    """
    k = seg.n_movements
    if k == 0:
        return np.zeros(0), np.zeros(0)
    c = np.asarray(torque_nm, float)
    th = np.asarray(angle_rad, float)
    active = (seg.phase == "con") | (seg.phase == "ecc")
    same = ((seg.movement[1:] == seg.movement[:-1]) & active[1:] & active[:-1]
            & (seg.movement[1:] > 0))
    dw = np.where(same, 0.5 * (c[1:] + c[:-1]) * np.diff(th), 0.0)
    dtt = np.where(same, np.diff(time_s), 0.0)
    cw = np.concatenate(([0.0], np.cumsum(dw)))
    ct = np.concatenate(([0.0], np.cumsum(dtt)))
    a, b = seg.starts, seg.stops - 1
    iso = seg.kind == "iso"
    work = np.where(iso, np.nan, cw[b] - cw[a])
    dur = np.where(iso, 0.0, ct[b] - ct[a])
    return work, dur


def outcomes(seg: Segmentation, angle_rad: np.ndarray, torque_nm: np.ndarray,
             time_s: np.ndarray, *, smooth_n: int = 1,
             smooth_n_iso: int | None = None) -> dict[str, np.ndarray]:
    """Peak, angle of peak, work and mean power of every movement.

    Parameters
    ----------
    seg : Segmentation
    angle_rad : ndarray
        The angle the torque works through: α for the raw reading, β for the
        corrected torque.
    torque_nm : ndarray
        Raw reading or corrected torque, N·m.
    time_s : ndarray
    smooth_n : int
        Savitzky–Golay (cubic) window for the peak, samples.
    smooth_n_iso : int, optional
        Moving-average window for isometric contractions (default: the
        Savitzky–Golay smooth): a plateau lets noise inflate the maximum most,
        and a moving average cannot overshoot it as a local cubic does at the
        plateau's corners.

    Returns
    -------
    dict of ndarray (one value per movement)
        ``peak_nm`` (magnitude), ``peak_index``, ``peak_angle_deg``,
        ``work_j`` = ∫ C dθ over the active samples (trapezoidal; positive
        concentric), ``power_w`` = work / active duration, ``duration_s``.
    """
    th = np.asarray(angle_rad, float)
    peak, pidx = peak_values(seg, torque_nm, smooth_n=smooth_n, smooth_n_iso=smooth_n_iso)
    work, dur = work_values(seg, th, torque_nm, time_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        power = np.where(dur > 0, work / np.where(dur > 0, dur, 1.0), np.nan)
    return {"peak_nm": peak, "peak_index": pidx, "peak_angle_deg": th[pidx] / DEG,
            "work_j": work, "power_w": power, "duration_s": dur}


def ratios(seg: Segmentation, peak_nm: np.ndarray) -> list[dict[str, Any]]:
    """Largest cw peak / largest ccw peak, per target speed (5 °/s bins).

    Returns
    -------
    list of dict
        ``speed_dps``, ``ratio``, ``cw_peak_nm``, ``ccw_peak_nm``, and the
        movement indices used (``cw_index``, ``ccw_index``).
    """
    out = []
    if seg.n_movements == 0:
        return out
    keys = np.round(seg.target_speed_dps / 5.0) * 5.0
    for key in np.unique(keys):
        sel = keys == key
        cw = np.flatnonzero(sel & (seg.direction < 0))
        ccw = np.flatnonzero(sel & (seg.direction > 0))
        if cw.size == 0 or ccw.size == 0:
            continue
        i = int(cw[np.argmax(peak_nm[cw])])
        j = int(ccw[np.argmax(peak_nm[ccw])])
        out.append({"speed_dps": float(key), "cw_index": i, "ccw_index": j,
                    "cw_peak_nm": float(peak_nm[i]), "ccw_peak_nm": float(peak_nm[j]),
                    "ratio": float(peak_nm[i] / peak_nm[j]) if peak_nm[j] > 0 else float("nan")})
    return out


__all__ = ["Segmentation", "segment", "outcomes", "ratios", "peak_smooth", "moving_average", "peak_values", "peak_at",
           "work_values", "segment_max", "PHASES"]
