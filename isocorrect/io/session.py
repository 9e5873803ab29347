"""The in-memory form of one recorded (or simulated) session.

Every reader returns a :class:`Session`: samples in SI and in the model frame
(docs/physics.md §1), plus what was detected about the file. Nothing downstream looks
at vendor formats again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect.errors import InputError
from isocorrect.io.privacy import public_path
from isocorrect.physics.kinematics import Kinematics
from isocorrect.messages import Message, warning
from isocorrect.units import DEG


@dataclass
class Session:
    """One session's samples and what is known about them.

    Attributes
    ----------
    time_s, alpha_rad, alpha_dot_rad_s, torque_nm : ndarray
        Sample time, arm angle (model frame), arm velocity and the ergometer's
        torque reading (signed, model frame: positive counter-clockwise).
    reference_torque_nm, limb_angle_rad : ndarray or None
        Known muscle torque and true limb angle β, when the file has them
        (simulated sessions, calibration rigs, motion capture).
    source : Path or None
        The file it came from.
    dialect : str
        ``plain``, ``simulated``, ``cybex-5col``, ``cybex-16col``, ``contrex-ctm``,
        ``biodex``, ``isomed``...
    columns : dict
        Role → column name in the file.
    units : dict
        Role → unit as found in the file.
    frame : dict
        The angle-frame mapping used: ``{"name", "sign", "zero_deg"}`` with
        α_model = sign·(angle_file − zero_deg)... see :mod:`isocorrect.io.frames`.
    gravity_corrected : bool or None
        Whether the reading already had the ergometer's gravity model removed.
    gravity_table : tuple(ndarray, ndarray) or None
        The ergometer's own gravity table (angles_deg model frame, torque N·m).
    gravity_table_candidates : dict or None
        Every way the file's table could map to the model frame (mapping label →
        (angles_deg, G_erg N·m)), the one in ``gravity_table`` among them; checked
        against the file's passive segments by :mod:`isocorrect.io.gravity_table`.
    extra : dict of ndarray
        Other per-sample channels (``status``, ``rep_marker``, ``phase``...).
    metadata : dict
        Non-personal facts (side, program, speeds, sampling rate...). Never
        names or body data unless the user asked for them.
    warnings : list of Message
        Things the user should know about the file (:mod:`isocorrect.messages`).
    sha256 : str
        Hash of the input bytes.
    provenance : dict
        For files written by isocorrect: the record that made them.
    """

    time_s: np.ndarray
    alpha_rad: np.ndarray
    alpha_dot_rad_s: np.ndarray
    torque_nm: np.ndarray
    reference_torque_nm: np.ndarray | None = None
    limb_angle_rad: np.ndarray | None = None
    source: Path | None = None
    dialect: str = "plain"
    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    frame: dict[str, Any] = field(default_factory=lambda: {"name": "model", "sign": 1.0,
                                                           "zero_deg": 0.0})
    gravity_corrected: bool | None = None
    gravity_table: tuple[np.ndarray, np.ndarray] | None = None
    gravity_table_candidates: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    sha256: str = ""
    provenance: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.time_s.size)

    @property
    def time_known(self) -> bool:
        """False for an isometric table read without time or rate: :attr:`time_s` counts
        samples (:data:`SAMPLE_INDEX_TIME`), and nothing in seconds can be taken from it."""
        return not (self.metadata or {}).get(SAMPLE_INDEX_TIME)

    @property
    def sampling_rate_hz(self) -> float:
        """Median sampling rate, Hz (NaN when :attr:`time_known` is False)."""
        if self.time_s.size < 2 or not self.time_known:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.time_s)))

    def public_name(self, include_personal: bool = False, *, full_path: bool = False) -> str:
        """The source's name as isocorrect prints and records it.

        A file name that starts with the subject's name, as Cybex/HUMAC exports'
        do, loses that prefix unless ``include_personal``
        (:mod:`isocorrect.io.privacy`); ``full_path`` keeps the folder.
        """
        if self.source is None:
            return "<memory>"
        shown = public_path(self.source, include_personal)
        return shown if full_path else Path(shown).name

    def kinematics(self, smooth_s: float | None = None):
        """:class:`~isocorrect.physics.kinematics.Kinematics` of the arm (α̈ by the Savitzky–Golay
        derivative of the velocity; ``smooth_s``: its window, s, None: from the rate)."""
        speed = (self.extra or {}).get("speed_dps")
        return Kinematics.from_samples(
            self.time_s, self.alpha_rad, self.alpha_dot_rad_s, smooth_s=smooth_s,
            commanded_speed_rad_s=None if speed is None else np.asarray(speed, float) * DEG)


#: ``Session.metadata`` key: True when the table had neither a time column nor a sampling
#: rate and its ``time_s`` is the sample index (an isometric table, :func:`angle_is_held`).
SAMPLE_INDEX_TIME = "time_from_sample_index"
#: The one warning such a session carries.
SAMPLE_INDEX_WARNING = warning(
    "read.time_from_sample_index",
    "no time column and no sampling rate: the isometric table is read "
    "sample by sample; time to peak, rate of torque development and the "
    "noise's correlation in seconds are left empty (a sampling rate, "
    "`fs_hz`, would give them)")
#: An arm held still stays within this many degrees of its hold angle.
HOLD_WIDTH_DEG = 2.0
#: Share of the samples that must sit at a hold angle (the rest: moves between holds).
HOLD_SHARE = 0.8
#: The arm goes from hold to hold at most this many times the span of the hold angles.
HOLD_ARC_FACTOR = 2.5
#: Samples of the running median the angle is read through before its holds are found.
HOLD_MEDIAN_SAMPLES = 9
#: A held arm's velocity stays under this, °/s, where the table gives a velocity.
HOLD_SPEED_DPS = 2.0


def _hold_runs(a: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of consecutive samples within ±HOLD_WIDTH_DEG/2 of their
    run's first sample."""
    runs, start = [], 0
    half = HOLD_WIDTH_DEG / 2.0
    while start < a.size:
        away = np.flatnonzero(np.abs(a[start:] - a[start]) > half)
        stop = start + int(away[0]) if away.size else a.size
        runs.append((start, stop))
        start = stop
    return runs


def _drifts(run: np.ndarray) -> bool:
    """Whether a run of angles moves across its width as a sweep does, rather than sitting
    at one angle or stepping between two holds closer than the width.

    Its first and last tenths must differ by a quarter of :data:`HOLD_WIDTH_DEG`, and a
    straight line must fit the run better than one step between two levels (a sweep is a
    line; two nearby holds are a step)."""
    m = run.size
    tenth = max(m // 10, 1)
    if abs(float(np.median(run[-tenth:])) - float(np.median(run[:tenth]))) \
            < HOLD_WIDTH_DEG / 4.0:
        return False
    x = run - float(np.mean(run))
    i = np.arange(m) - (m - 1) / 2.0
    line_rss = float(np.sum(x * x) - np.sum(i * x) ** 2 / np.sum(i * i))
    k = np.arange(1, m)  # a step after sample k: the two levels' sums of squares
    c1, c2 = np.cumsum(x)[:-1], np.cumsum(x * x)[:-1]
    step_rss = (c2 - c1 ** 2 / k) + ((np.sum(x * x) - c2) - (-c1) ** 2 / (m - k))
    return float(np.min(step_rss)) >= line_rss


def angle_is_held(angle_deg, velocity_deg_s=None) -> bool:
    """Whether a table without time is isometric: its angle held at a few hold angles.

    Time is not known, so speed is not either. Read through a running median of
    :data:`HOLD_MEDIAN_SAMPLES` samples (the jitter of a held arm removed, a sweep
    unchanged; a sample counts only where it is near that median), the samples are cut into
    runs that stay
    within ±:data:`HOLD_WIDTH_DEG`/2 of their first sample; a run is a hold when it holds
    at least 1 % of the samples (10 at least) and its angle does not drift across it as a
    sweep does (:func:`_drifts`: a sweep drifts the whole half width in every run). Holds must cover :data:`HOLD_SHARE` of the samples, the arm must
    go from hold to hold no further than :data:`HOLD_ARC_FACTOR` times the span of the
    hold angles (sweeps back and forth between rests at the ends go many times that), and
    a velocity column, if any, must stay under :data:`HOLD_SPEED_DPS` for that share.

    Parameters
    ----------
    angle_deg : array_like
    velocity_deg_s : array_like, optional

    Returns
    -------
    bool
    """
    a = np.asarray(angle_deg, dtype=float)
    a = a[np.isfinite(a)]
    if a.size < 10:
        return False
    if velocity_deg_s is not None:
        v = np.abs(np.asarray(velocity_deg_s, dtype=float))
        if np.mean(v[np.isfinite(v)] < HOLD_SPEED_DPS) < HOLD_SHARE:
            return False
    from scipy.ndimage import median_filter  # only for tables without time

    # a running median first: a held arm's jitter (and a lone spike) does not break its hold,
    # while a sweep, monotone, passes unchanged; a sample counts as held only where it is
    # near that median too (a sweep shorter than the window is flattened by it, not held)
    med = median_filter(a, size=HOLD_MEDIAN_SAMPLES, mode="nearest")
    near = np.abs(a - med) <= HOLD_WIDTH_DEG / 2.0
    held, least, levels = 0, max(10, int(0.01 * a.size)), []
    for start, stop in _hold_runs(med):
        if stop - start >= least and not _drifts(med[start:stop]):
            held += int(np.count_nonzero(near[start:stop]))
            levels.append(float(np.median(med[start:stop])))
    if held < HOLD_SHARE * a.size:
        return False
    arc = float(np.sum(np.abs(np.diff(levels)))) if len(levels) > 1 else 0.0
    return arc <= HOLD_ARC_FACTOR * (max(levels) - min(levels)) + HOLD_WIDTH_DEG


#: Sampling rates a dynamometer recording can have, Hz (lowest, highest).
RATE_RANGE_HZ = (0.01, 1e6)

#: Largest torque magnitude a dynamometer reads, N·m: beyond it a unit or a column is wrong.
TORQUE_LIMIT_NM = 1e5

#: Largest arm speed a dynamometer records, rad/s (about 100,000 °/s).
SPEED_LIMIT_RAD_S = 1745.0


def check_values(s: "Session") -> "Session":
    """``s`` unchanged when its samples can be a dynamometer recording.

    Raises
    ------
    InputError
        A sampling rate outside :data:`RATE_RANGE_HZ`, or a torque or arm speed beyond
        :data:`TORQUE_LIMIT_NM` / :data:`SPEED_LIMIT_RAD_S` (the sample named): arithmetic
        on such numbers overflows to infinities instead of a correction.
    """
    t = np.asarray(s.time_s, dtype=float)
    if t.size >= 2:
        fs = 1.0 / float(np.median(np.diff(t)))
        lo, hi = RATE_RANGE_HZ
        if not lo <= fs <= hi:
            raise InputError(f"the sampling rate is {fs:.3g} Hz, outside {lo:g} to {hi:g} Hz: "
                             "not a dynamometer recording (check the time column and its unit)",
                             path=s.source)
    for what, values, limit, unit, factor in (
            ("torque", s.torque_nm, TORQUE_LIMIT_NM, "N·m", 1.0),
            ("reference torque", s.reference_torque_nm, TORQUE_LIMIT_NM, "N·m", 1.0),
            ("arm speed", s.alpha_dot_rad_s, SPEED_LIMIT_RAD_S, "°/s", 180.0 / np.pi)):
        if values is None:
            continue
        v = np.abs(np.asarray(values, dtype=float))
        over = np.flatnonzero(v > limit)
        if over.size:
            i = int(over[0])
            raise InputError(f"{what} reaches {v[i] * factor:.3g} {unit} at sample {i + 1} "
                             f"(t = {t[i]:g} s), beyond ±{limit * factor:.3g} {unit}: not a "
                             f"dynamometer reading (check the column and its unit)",
                             path=s.source)
    return s


#: Largest arm angle (magnitude) and angle range a dynamometer session can have, deg.
ANGLE_LIMIT_DEG = 360.0


def angle_range_warning(alpha_rad) -> Message | None:
    """A warning when the arm angle cannot be one turn of a dynamometer arm, else None.

    An arm turns less than one revolution and its angle in the model frame
    stays within ±360°: a range ``max − min > 360°``, or a value beyond ±360°,
    means the angle was read in the wrong unit (radians taken as degrees or
    the reverse, 0.1° steps) or with a wrong frame zero.

    Parameters
    ----------
    alpha_rad : array_like
        Arm angle α in the model frame, rad.

    Returns
    -------
    Message or None
        Code ``read.angle_range``; its value: the angle's (min, max), rad.
    """
    a = np.asarray(alpha_rad, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return None
    lo, hi = float(np.min(a)) * 180.0 / np.pi, float(np.max(a)) * 180.0 / np.pi
    if hi - lo <= ANGLE_LIMIT_DEG and max(abs(lo), abs(hi)) <= ANGLE_LIMIT_DEG:
        return None
    what = ("more than one turn" if hi - lo > ANGLE_LIMIT_DEG
            else f"beyond ±{ANGLE_LIMIT_DEG:g}°")
    return warning(
        "read.angle_range",
        f"the arm angle spans {lo:.0f}…{hi:.0f}° in the model frame, {what}, which no "
        "dynamometer arm does: is the angle column in another unit (radians, 0.1°)? "
        "state it with `units` angle=deg or `units` angle=rad, and check `angle_frame`",
        value=(float(np.min(a)), float(np.max(a))))


def session_from_frame(df, *, source=None, dialect: str = "simulated") -> Session:
    """A :class:`Session` from a table with isocorrect's own column names.

    Expects ``time_s, angle_deg, velocity_deg_s, torque_nm`` (model frame) and
    uses ``reference_torque_nm``, ``limb_angle_deg`` and the ``set``, ``rep``,
    ``phase`` columns when present. This is the form ``isocorrect simulate``
    writes; files in other layouts go through :func:`isocorrect.io.read_session`.
    """
    def col(name):
        return None if name not in df.columns else df[name].to_numpy(dtype=float)

    extra = {k: df[k].to_numpy() for k in ("set", "rep", "phase", "speed_dps",
                                           "torque_level_nm") if k in df.columns}
    limb = col("limb_angle_deg")
    return Session(
        time_s=col("time_s"), alpha_rad=col("angle_deg") * DEG,
        alpha_dot_rad_s=col("velocity_deg_s") * DEG, torque_nm=col("torque_nm"),
        reference_torque_nm=col("reference_torque_nm"),
        limb_angle_rad=None if limb is None else limb * DEG,
        source=source, dialect=dialect,
        columns={r: r for r in ("time_s", "angle_deg", "velocity_deg_s", "torque_nm")},
        units={"time": "s", "angle": "deg", "velocity": "deg/s", "torque": "N·m"},
        gravity_corrected=True, extra=extra,
        provenance=dict(df.attrs.get("isocorrect", {})),
    )
