"""The segmentation's result (:class:`Segmentation`) and the constants of its rules.

The rules are described for users in docs/segmentation.md.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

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
#: The peak smooth of a dynamic movement spans at most this arc (°, first to last sample).
#: Isometric contractions: samples below this fraction of the file's 99th-percentile |C| on a
#: still arm are candidates for the resting level.
REST_FRACTION = 0.1
#: Isometric contractions: active when |C − resting level| exceeds this fraction of the file's
#: 99th-percentile |C − resting level| (and 0.5 N·m, and 5 noise SD).
ISO_ACTIVE_FRACTION = 0.05
#: Two contractions run together are split where the torque falls below this fraction of the
#: smaller of the two peaks on either side.
ISO_VALLEY_FRACTION = 0.5
#: Windows of the rate of torque development from a contraction's onset (s).
RFD_WINDOWS_S = (0.05, 0.1, 0.2)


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
    notes : list of Message
        What was left out or taken as passive, as notes (:mod:`isocorrect.messages`).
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
    warnings : list of Message
        What the user must check (isometric holds left out, counts that differ from the
        file's), as warnings (:mod:`isocorrect.messages`).
    sample_interval_s : float
        Median sample interval (0: not known); with ``measured_speed_dps`` it
        gives the arc each sample spans (:func:`peak_widths`).
    checks : dict
        The cross-checks (:func:`isocorrect.segment.checks.cross_checks`): the count
        found, the counts the file states and where the file's largest |torque| lies.
    after_set : ndarray of bool or None
        Per movement: an effort after the repetitions the file states (scored, but not
        one of the set's repetitions: out of the count, the ratios and the best
        repetition). None: none.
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
    checks: dict = field(default_factory=dict)
    after_set: np.ndarray | None = None

    @property
    def n_movements(self) -> int:
        """Movements (sweeps and isometric contractions) found."""
        return int(self.starts.size)

    @property
    def n_repetitions(self) -> int:
        """Distinct repetition numbers among the movements (efforts after the set aside)."""
        in_set = self.movement_rep > 0
        if self.after_set is not None and self.after_set.size == in_set.size:
            in_set &= ~self.after_set
        return int(np.unique(self.movement_rep[in_set]).size)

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

