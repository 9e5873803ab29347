"""Does an ergometer's own gravity table fit the file it came with?

Where a file holds passive movement (a CPM phase, a passive sweep) with the limb relaxed and
the machine's gravity correction off, the reading there is the limb's weight as the ergometer
sees it: R ≈ G_erg(α). Each candidate mapping of the table (which system degree is which arm
angle, which sign) predicts that reading; the one that removes most of it is the one the
file supports. When none does, the limb was not relaxed or the data were corrected already,
and the user is told. See docs/formats.md (CON-TREX gravity table) for the evidence on real
exports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from isocorrect.physics.effects.gravity import table_torque
from isocorrect.messages import Message, warning

#: A mapping fits when it leaves at most this share of the passive reading's RMS ...
FIT_RMS_RATIO = 0.7
#: ... explains at least this share of its variance (linear regression on G_erg) ...
FIT_MIN_R2 = 0.3
#: ... with a regression slope in this range (1 would be a perfect weighing).
FIT_SLOPE = (0.5, 1.5)
#: Passive samples needed, and the arc they must span, for any verdict.
MIN_PASSIVE_SAMPLES = 100
MIN_PASSIVE_ARC_DEG = 20.0


@dataclass(frozen=True)
class MappingFit:
    """How one candidate mapping of the table predicts the passive reading."""

    mapping: str
    rms_after_nm: float
    slope: float
    r2: float

    def fits(self, rms_raw_nm: float) -> bool:
        """The mapping removes most of the passive reading, with a weighing-like slope."""
        return (self.rms_after_nm <= FIT_RMS_RATIO * rms_raw_nm and self.r2 >= FIT_MIN_R2
                and FIT_SLOPE[0] <= self.slope <= FIT_SLOPE[1])


@dataclass
class TableEvidence:
    """The verdict of :func:`check_table` on one file.

    Attributes
    ----------
    rule : str
        The mapping the reader's side rule chose.
    n_passive : int
        Passive constant-velocity samples used.
    rms_raw_nm : float
        RMS of the passive reading with no table removed.
    candidates : list of MappingFit
        Every mapping, best (lowest RMS after removal) first.
    verdict : str
        ``rule confirmed``, ``another mapping fits``, ``none fits`` or ``no passive segment``.
    """

    rule: str
    n_passive: int
    rms_raw_nm: float = float("nan")
    candidates: list[MappingFit] = field(default_factory=list)
    verdict: str = "no passive segment"

    @property
    def best(self) -> MappingFit | None:
        """The best candidate if it fits, else None."""
        if self.candidates and self.candidates[0].fits(self.rms_raw_nm):
            return self.candidates[0]
        return None

    def warnings(self) -> list[Message]:
        """What the user must know (nothing when the rule is confirmed or cannot be checked):
        ``read.gravity_table_other_mapping`` (its value: the mapping that fits) or
        ``read.gravity_table_fits_none``."""
        if self.verdict == "another mapping fits":
            b = self.best
            return [warning(
                "read.gravity_table_other_mapping",
                f"the gravity table does not fit this file's passive movement as the side "
                f"rule maps it ({self.rule}); {b.mapping} fits (passive RMS "
                f"{self.rms_raw_nm:.1f} → {b.rms_after_nm:.1f} N·m): check the side "
                "stated in the file", value=b.mapping)]
        if self.verdict == "none fits":
            by_rule = next(c for c in self.candidates if c.mapping == self.rule)
            return [warning(
                "read.gravity_table_fits_none",
                f"the gravity table fits none of this file's passive movement under any "
                f"mapping (passive RMS {self.rms_raw_nm:.1f} N·m; removing it as the side "
                f"rule maps it gives {by_rule.rms_after_nm:.1f} N·m): the limb may not "
                "have been relaxed, or the data may be gravity corrected already; the table "
                "is removed as the rule says (`gravity` none keeps the reading as it is)",
                value=self.rms_raw_nm)]
        return []

    def to_dict(self) -> dict[str, Any]:
        return {"rule": self.rule, "verdict": self.verdict, "n_passive": self.n_passive,
                "rms_raw_nm": self.rms_raw_nm,
                "candidates": [{"mapping": c.mapping, "rms_after_nm": c.rms_after_nm,
                                "slope": c.slope, "r2": c.r2} for c in self.candidates]}


def passive_samples(segmentation) -> np.ndarray:
    """Samples of passive movement at constant velocity (ramps and stops left out)."""
    return (np.asarray(segmentation.phase) == "passive") & np.asarray(
        segmentation.constant_velocity, dtype=bool)


def _mapping_fit(label: str, table, alpha_rad: np.ndarray, reading_nm: np.ndarray) -> MappingFit:
    g = table_torque(table, alpha_rad)
    after = reading_nm - g
    slope, r2 = 0.0, 0.0
    if np.ptp(g) > 0:
        x = np.column_stack([np.ones_like(g), g])
        coef, *_ = np.linalg.lstsq(x, reading_nm, rcond=None)
        ss = float(np.sum((reading_nm - reading_nm.mean()) ** 2))
        slope = float(coef[1])
        r2 = 1.0 - float(np.sum((reading_nm - x @ coef) ** 2)) / ss if ss > 0 else 0.0
    return MappingFit(label, float(np.sqrt(np.mean(after ** 2))), slope, r2)


def check_table(alpha_rad, reading_nm, passive, candidates: dict, rule: str) -> TableEvidence:
    """Test every mapping of a gravity table against the passive part of a reading.

    Parameters
    ----------
    alpha_rad, reading_nm : ndarray
        Arm angle (model frame) and the ergometer's reading R, per sample.
    passive : ndarray of bool
        The passive constant-velocity samples (:func:`passive_samples`).
    candidates : dict
        Mapping label → (angles_deg, G_erg N·m), as ``Session.gravity_table_candidates``.
    rule : str
        The label of the mapping the reader chose.

    Returns
    -------
    TableEvidence
        ``no passive segment`` when fewer than :data:`MIN_PASSIVE_SAMPLES` passive samples
        or an arc under :data:`MIN_PASSIVE_ARC_DEG` are available.
    """
    passive = np.asarray(passive, dtype=bool)
    a = np.asarray(alpha_rad, dtype=float)[passive]
    r = np.asarray(reading_nm, dtype=float)[passive]
    ok = np.isfinite(a) & np.isfinite(r)
    a, r = a[ok], r[ok]
    if a.size < MIN_PASSIVE_SAMPLES or np.degrees(np.ptp(a)) < MIN_PASSIVE_ARC_DEG:
        return TableEvidence(rule=rule, n_passive=int(a.size))
    fits = sorted((_mapping_fit(k, t, a, r) for k, t in candidates.items()),
                  key=lambda c: c.rms_after_nm)
    ev = TableEvidence(rule=rule, n_passive=int(a.size),
                       rms_raw_nm=float(np.sqrt(np.mean(r ** 2))), candidates=fits)
    best = ev.best
    if best is None:
        ev.verdict = "none fits"
    elif best.mapping == rule:
        ev.verdict = "rule confirmed"
    else:
        ev.verdict = "another mapping fits"
    return ev


def session_table_evidence(session, segmentation) -> TableEvidence | None:
    """:func:`check_table` on a session's own table and passive movement (None: no table)."""
    cands = getattr(session, "gravity_table_candidates", None)
    if not cands or session.gravity_table is None:
        return None
    rule = next((k for k, v in cands.items() if v is session.gravity_table), None)
    if rule is None:
        return None
    return check_table(session.alpha_rad, session.torque_nm, passive_samples(segmentation),
                       cands, rule)
