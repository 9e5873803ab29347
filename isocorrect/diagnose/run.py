"""A run prepared for comparison: samples, kinematics, reference and condition labels.

Reading goes through :func:`isocorrect.io.readers.read_session` when that
module is installed, and otherwise through
:func:`isocorrect.io.session.session_from_frame` for tables with isocorrect's
own column names (what ``isocorrect simulate`` writes).

Condition labels (per sample) used to say *where* a model fails:

- ``direction``: ``con``, ``ecc`` (sign of C_m·α̇), ``iso`` (still, active),
  ``passive`` (moving, no torque), ``rest``.
- ``speed_dps``: the set speed (from the file, else the median |α̇| of each
  movement, rounded to 5 °/s).
- ``torque_level_nm``: the set torque level (from the file, else the median
  |C_m| of each movement or hold, rounded to 5 N·m).
- ``condition``: equal for samples of the same set (the file's set number,
  else speed × level).
- ``rep``: repetition number (0: not in one), when the file has it.
- ``fold``: cross-validation fold, blocked by repetition (−1: always trained on).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from isocorrect.diagnose.noise import movement_direction
from isocorrect.errors import InputError
from isocorrect.io import readers
from isocorrect.io.atomic import stat_or_fail
from isocorrect.io.session import session_from_frame
from isocorrect.io.write import file_sha256, read_provenance
from isocorrect.physics.kinematics import Kinematics
from isocorrect.messages import note
from isocorrect.units import DEG


@dataclass
class Run:
    """One run ready for fitting. Arrays are per sample, SI, model frame."""

    session: Any
    kin: Kinematics
    reading_nm: np.ndarray
    reference_nm: np.ndarray | None
    limb_angle_rad: np.ndarray | None
    direction: np.ndarray
    motion: np.ndarray
    speed_dps: np.ndarray
    torque_level_nm: np.ndarray
    condition: np.ndarray
    rep: np.ndarray | None
    source: str = ""
    sha256: str = ""
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.reading_nm.size)

    @property
    def alpha_deg(self) -> np.ndarray:
        return self.kin.alpha_rad / DEG

    def folds(self, k: int = 5) -> np.ndarray:
        """Fold per sample, blocked by repetition (whole repetitions held out together).

        Repetitions are numbered in time order and dealt to folds in turn
        (rep i → fold i mod k), so each fold holds repetitions of every set.
        Samples outside any repetition get −1 (always in the training data).
        Without repetition labels, each up-and-back movement is a block.
        """
        if self.rep is not None:
            block = np.asarray(self.rep, dtype=float)
            valid = block > 0
        else:
            m = self.motion
            new_move = np.concatenate([[m[0] != 0], (m[1:] != m[:-1]) & (m[1:] != 0)])
            block = (np.maximum(np.cumsum(new_move) - 1, 0) // 2).astype(float)
            valid = np.ones(len(self), dtype=bool)
        out = np.full(len(self), -1, dtype=int)
        ids = np.unique(block[valid])
        if ids.size < 2:
            return out
        k = int(min(k, ids.size))
        rank = np.searchsorted(ids, block[valid])
        out[valid] = rank % k
        return out

    def subset(self, mask: np.ndarray) -> "Run":
        """The samples where ``mask`` is true (a new Run)."""
        m = np.asarray(mask, bool)
        kin = Kinematics(self.kin.alpha_rad[m], self.kin.alpha_dot_rad_s[m],
                         self.kin.alpha_ddot_rad_s2[m],
                         None if self.kin.time_s is None else self.kin.time_s[m])

        def cut(x):
            return None if x is None else np.asarray(x)[m]
        return Run(self.session, kin, self.reading_nm[m], cut(self.reference_nm),
                   cut(self.limb_angle_rad), self.direction[m], self.motion[m],
                   self.speed_dps[m], self.torque_level_nm[m], self.condition[m],
                   cut(self.rep), self.source, self.sha256, list(self.notes))


def read_run_session(path: str | Path, **kwargs):
    """Read a file into a :class:`~isocorrect.io.session.Session`.

    Uses ``isocorrect.io.readers.read_session`` when available (any vendor
    format), else reads isocorrect's own CSV/Parquet layout.
    """
    path = Path(path)
    stat_or_fail(path, "file not found", "cannot read")  # a loop, a name too long: one line
    if importlib.util.find_spec("isocorrect.io.readers") is not None:
        if hasattr(readers, "read_session"):
            s = readers.read_session(path, **{k: v for k, v in kwargs.items() if v is not None})
            _add_acceleration(s, path)
            return s
    import pandas as pd

    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(path, comment="#")
    except Exception as exc:  # noqa: BLE001 - any parser failure is a bad input file
        raise InputError(f"cannot read as a table: {exc}", path=path) from None
    need = ["time_s", "angle_deg", "velocity_deg_s", "torque_nm"]
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(f"missing column(s) {', '.join(missing)} (expected isocorrect's "
                         "own layout: time_s, angle_deg, velocity_deg_s, torque_nm)", path=path)
    s = session_from_frame(df, source=path)
    s.sha256 = file_sha256(path)
    s.provenance = read_provenance(path)
    if "acceleration_deg_s2" in df.columns:
        s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy(dtype=float)
    return s


def _add_acceleration(session, path: Path) -> None:
    """Own-layout files carry the exact α̈; keep it when the reader did not."""
    if "acceleration_deg_s2" in session.extra or path.suffix.lower() != ".csv":
        return
    try:
        import pandas as pd

        head = pd.read_csv(path, comment="#", nrows=0)
        if "acceleration_deg_s2" in head.columns:
            col = pd.read_csv(path, comment="#", usecols=["acceleration_deg_s2"])
            if len(col) == len(session):
                session.extra["acceleration_deg_s2"] = col.iloc[:, 0].to_numpy(dtype=float)
    except Exception:  # noqa: BLE001 - optional extra only
        return


def run_from_session(session, *, source: str = "") -> Run:
    """Prepare a :class:`Run` from a Session (kinematics, labels)."""
    n = len(session)
    if n < 20:
        raise InputError("too few samples to compare a model with (need at least 20)",
                         path=session.source)
    ex = session.extra or {}
    if "acceleration_deg_s2" in ex:
        kin = Kinematics(session.alpha_rad, session.alpha_dot_rad_s,
                         np.asarray(ex["acceleration_deg_s2"], float) * DEG, session.time_s)
    else:
        kin = session.kinematics()
    ref = session.reference_torque_nm
    motion = movement_direction(kin.alpha_dot_rad_s, session.time_s)
    notes: list[str] = []
    direction = _direction(ex.get("phase"), ref, kin.alpha_dot_rad_s, motion)
    speed = (np.asarray(ex["speed_dps"], float) if "speed_dps" in ex
             else _per_run(np.abs(kin.alpha_dot_rad_s) / DEG, motion, 5.0))
    if "torque_level_nm" in ex:
        level = np.abs(np.asarray(ex["torque_level_nm"], float))
    elif ref is not None:
        level = _per_run(np.abs(ref), motion, 5.0)
    else:
        level = np.zeros(n)
    if "set" in ex:
        cond = np.asarray(ex["set"]).astype(float)
    else:
        cond = np.round(speed) * 1e4 + np.round(level)
    rep = np.asarray(ex["rep"]).astype(float) if "rep" in ex else None
    if rep is None:
        notes.append(note("diagnose.no_repetition_numbers",
                          "no repetition numbers in the file: each movement counts as one"))
    return Run(session=session, kin=kin, reading_nm=np.asarray(session.torque_nm, float),
               reference_nm=None if ref is None else np.asarray(ref, float),
               limb_angle_rad=session.limb_angle_rad, direction=direction, motion=motion,
               speed_dps=speed, torque_level_nm=level, condition=cond, rep=rep,
               source=str(session.source or source), sha256=session.sha256 or "", notes=notes)


def load_run(path: str | Path, **kwargs) -> Run:
    """Read ``path`` and prepare it (:func:`read_run_session` + :func:`run_from_session`)."""
    s = read_run_session(path, **kwargs)
    return run_from_session(s, source=str(path))


def _direction(phase, ref, alpha_dot, motion) -> np.ndarray:
    if phase is not None:
        out = np.asarray(phase).astype(str)
        return np.array([p.lower() for p in out], dtype=object).astype(str)
    n = motion.size
    out = np.full(n, "rest", dtype=object)
    if ref is None:
        out[motion != 0] = "moving"
        return out.astype(str)
    active = np.abs(ref) > 1e-3 * max(float(np.max(np.abs(ref))), 1e-12)
    power = ref * alpha_dot
    out[(motion != 0) & ~active] = "passive"
    out[active & (motion == 0)] = "iso"
    out[active & (motion != 0) & (power > 0)] = "con"
    out[active & (motion != 0) & (power < 0)] = "ecc"
    return out.astype(str)


def _per_run(values: np.ndarray, motion: np.ndarray, step: float) -> np.ndarray:
    """Median of ``values`` over each run of constant motion, rounded to ``step``."""
    n = values.size
    change = np.concatenate([[True], motion[1:] != motion[:-1]])
    starts = np.flatnonzero(change)
    ends = np.concatenate([starts[1:], [n]])
    out = np.zeros(n)
    for s, e in zip(starts, ends):  # one median per run (runs, not samples)
        out[s:e] = step * round(float(np.median(values[s:e])) / step)
    return out


__all__ = ["Run", "load_run", "read_run_session", "run_from_session"]
