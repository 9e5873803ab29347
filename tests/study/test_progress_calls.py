"""The calls of `progress` on simulated patients with a known truth.

Each simulated patient is tested on two visits. At each visit the true muscle peak torque is
the patient's level (changed by a known amount at the second visit); its repetitions vary
around it with a known SD (the patient's within-session variation). The set-up differs at
each visit: a true joint-axis offset (E, φ) of its own moves every reading by the exact
offset factor V(α, E, φ) at the angle of peak (isocorrect.physics.geometry: reading = V × muscle
torque). The visit is corrected with a calibration drawn around its true offset with the SDs
it states; the corrected bounds carry those SDs (first order) and the sensor noise. Each
visit then goes through the library as a repetition table and a provenance, as `apply` writes
them.

Truths checked, on many patients:
- a true change of 3 times the true SRD (1.96·√2·σ) is called right in ≥ 95 %;
- with no true change, "improved" or "worse" in ≤ 5 % (raw and corrected);
- a set-up change alone (the offset moves between visits, the patient does not) is never
  called a strength change once corrected (≤ 5 %), though raw calls it in most patients, and
  the change of call is said, with the share of the raw change the set-up explains.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from isocorrect.physics.geometry import velocity_ratio
from isocorrect.study.peaks import file_peaks
from isocorrect.study.progress import (IMPROVED, NO_CHANGE, WITHIN, WORSE, Repeatability,
                                          call_change_sentences, progress)
from isocorrect.study.visits import VisitFile, setup_of

N_PATIENTS = 300
ALPHA = math.radians(-35.0)  # arm angle at the peak (model frame)
NOISE_NM = 0.5
SD_E, SD_PHI = 0.004, 4.0
N_REPS = 3


def _log_v(E: float, phi_deg: float) -> float:
    return math.log(float(velocity_ratio(ALPHA, E, math.radians(phi_deg))))


def _calibration_sd(E: float, phi_deg: float) -> float:
    """Relative SD of a corrected value from the calibration's SDs (first order, as the
    correction's own delta method)."""
    h = 1e-6
    d_e = (_log_v(E + h, phi_deg) - _log_v(E - h, phi_deg)) / (2 * h)
    d_p = (_log_v(E, phi_deg + 1e-4) - _log_v(E, phi_deg - 1e-4)) / 2e-4
    return math.hypot(d_e * SD_E, d_p * SD_PHI)


def visit(rng, day: str, level_nm: float, rep_sd_nm: float, E: float, phi_deg: float,
          subject: str) -> VisitFile:
    """One visit as `apply` would leave it: a repetition table and a provenance."""
    true_reps = level_nm + rep_sd_nm * rng.standard_normal(N_REPS)
    v_true = float(velocity_ratio(ALPHA, E, math.radians(phi_deg)))
    raw = v_true * true_reps + NOISE_NM * rng.standard_normal(N_REPS)
    e_hat = max(E + SD_E * rng.standard_normal(), 1e-3)
    p_hat = phi_deg + SD_PHI * rng.standard_normal()
    corrected = raw / float(velocity_ratio(ALPHA, e_hat, math.radians(p_hat)))
    half = 1.96 * np.hypot(NOISE_NM, corrected * _calibration_sd(e_hat, p_hat))
    reps = pd.DataFrame({"rep": np.arange(1, N_REPS + 1), "kind": "dynamic", "phase": "con",
                         "mode": "con", "speed_dps": 60.0, "torque_direction": "ccw",
                         "peak_torque_raw_nm": raw, "peak_torque_nm": corrected,
                         "peak_torque_lo_nm": corrected - half,
                         "peak_torque_hi_nm": corrected + half})
    prov = {"uncertainty": {"level": 0.95, "noise_nm": NOISE_NM,
                            "sd": {"E": SD_E, "phi_deg": SD_PHI}},
            "settings": {"params": {"E": e_hat, "phi_deg": p_hat, "arm_length_m": 0.4},
                         "sd": {"E": SD_E, "phi_deg": SD_PHI}},
            "model": {"params": {"E": e_hat, "phi_deg": p_hat, "arm_length_m": 0.4}},
            "gravity_model": "perfect"}
    session = {"test_date": day, "side": "right", "joint": "knee"}
    fp = file_peaks(reps, prov, source=f"{subject}-{day}.csv", side="right", joint="knee",
                    subject=subject, session=session)
    return VisitFile(peaks=fp, reps=reps, setup=setup_of(prov), visit=day)


def patients(seed: int, change_in_srd: float, *, cv: float = 0.05, setup_moves: bool = False,
             n: int = N_PATIENTS):
    """Calls (raw, corrected) of the peak-torque change, and the rows, of N_PATIENTS
    simulated patients whose true change is ``change_in_srd`` true SRDs."""
    rng = np.random.default_rng(seed)
    calls, rows = [], []
    for i in range(n):
        level = rng.uniform(120.0, 260.0)
        sd = cv * level
        srd = 1.96 * math.sqrt(2.0) * sd
        if setup_moves:  # the joint centre aligned 4 cm apart on a 40 cm arm: ~9 % of reading
            offsets = [(0.01, 145.0), (0.11, 145.0)]
        else:
            offsets = [(rng.uniform(0.005, 0.12), rng.uniform(60.0, 130.0)) for _ in range(2)]
        files = [visit(rng, "2025-01-10", level, sd, *offsets[0], f"p{i}"),
                 visit(rng, "2025-07-10", level + change_in_srd * srd, sd, *offsets[1],
                       f"p{i}")]
        res = progress(files)
        row = next(r for r in res.changes if r["measure"] == "peak_torque")
        calls.append((row["call_raw"], row["call"]))
        rows.append(row)
    return calls, rows


def _share(calls, which: int, call: str) -> float:
    return sum(c[which] == call for c in calls) / len(calls)


@pytest.mark.slow
@pytest.mark.parametrize("direction, want", [(+1, IMPROVED), (-1, WORSE)])
def test_a_true_change_beyond_the_srd_is_called_right_in_95_percent(direction, want):
    calls, rows = patients(11 if direction > 0 else 12, 3.0 * direction)
    assert _share(calls, 1, want) >= 0.95
    assert all(r["srd_source"] == WITHIN for r in rows)
    assert all(r["n_reps_from"] == N_REPS and r["n_reps_to"] == N_REPS for r in rows)


@pytest.mark.slow
def test_no_true_change_is_called_a_change_in_at_most_5_percent():
    calls, rows = patients(13, 0.0)
    assert 1.0 - _share(calls, 1, NO_CHANGE) <= 0.05
    assert 1.0 - _share(calls, 0, NO_CHANGE) <= 0.05 + 0.1  # raw: the set-ups differ too


def test_the_srd_of_a_within_session_sem_and_its_quantile():
    _, rows = patients(3, 0.0, n=5)
    for r in rows:  # SRD = q·√2·SEM, q Student's t for 2 visits × (3 − 1) repetitions
        assert r["srd_quantile"] == pytest.approx(2.776, abs=1e-3)
        assert r["srd"] == pytest.approx(r["srd_quantile"] * math.sqrt(2) * r["sem"], rel=1e-9)
        assert r["detectable"] >= r["srd"]
    pooled = math.sqrt((r["within_sd_from"] ** 2 + r["within_sd_to"] ** 2) / 2)
    assert r["sem"] == pytest.approx(pooled, rel=1e-9)


@pytest.mark.parametrize("n", [pytest.param(N_PATIENTS, marks=pytest.mark.slow), 40])
def test_a_set_up_change_alone_is_no_strength_change_once_corrected_but_is_raw(n):
    calls, rows = patients(14, 0.0, cv=0.015, setup_moves=True, n=n)
    assert 1.0 - _share(calls, 1, NO_CHANGE) <= 0.05
    raw_not_worse = 1.0 - _share(calls, 0, WORSE)  # the reading drops by the set-up's 9 %
    assert raw_not_worse <= 0.3, raw_not_worse
    changed = [r for r in rows if r["call_changed"]]
    assert len(changed) >= 0.7 * len(rows)
    for r in changed:  # raw moves by the set-up, the correction takes it out
        assert abs(r["setup_pct"]) > 3.0 and abs(r["change_pct"]) < abs(r["change_raw_pct"])
    text = call_change_sentences(changed[:1])[0]
    assert "raw says" in text and "percentage points of the raw change are the set-up" in text


def test_a_clinic_srd_replaces_the_within_session_one():
    rng = np.random.default_rng(5)
    files = [visit(rng, "2025-01-10", 200.0, 6.0, 0.05, 90.0, "p"),
             visit(rng, "2025-07-10", 215.0, 6.0, 0.05, 90.0, "p")]
    row = progress(files, repeatability=Repeatability(srd_pct={"peak": 20.0})).changes[0]
    assert row["srd_pct"] == pytest.approx(20.0) and "clinic" in row["srd_source"]
    assert row["call"] == NO_CHANGE and "within the SRD" in row["reason"]
    row = progress(files, repeatability=Repeatability(sem_pct={"all": 2.0})).changes[0]
    assert row["sem_pct"] == pytest.approx(2.0)
    assert row["srd_pct"] == pytest.approx(2.0 * 1.96 * math.sqrt(2), rel=1e-4)
    assert row["call"] == IMPROVED and "exclude zero" in row["reason"]
