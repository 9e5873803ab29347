"""Which changes `progress` gives for a series of visits, and the arithmetic of each row:
three visits (each against the baseline, and each against the one before), a later baseline,
the peak per kg, a visit of one repetition, a shared calibration, the tidy frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.errors import UsageError
from isocorrect.study.progress import (NOT_JUDGED, Repeatability, measurement_sd,
                                          progress, progress_frame)
from isocorrect.study.visits import VisitValue
from test_progress_calls import visit

DAYS = ["2024-01-15", "2024-04-15", "2024-07-15", "2025-01-15"]


def _files(levels, seed=1, E=(0.03, 0.06, 0.02, 0.08)):
    rng = np.random.default_rng(seed)
    return [visit(rng, d, lv, 4.0, e, 100.0, "p") for d, lv, e in zip(DAYS, levels, E)]


def _peak_rows(res):
    return [r for r in res.changes if r["measure"] == "peak_torque"]


def test_every_visit_against_the_baseline_and_the_one_before():
    res = progress(_files([150, 170, 190, 210]))
    rows = _peak_rows(res)
    pairs = {(r["comparison"], r["from_visit"], r["to_visit"]) for r in rows}
    assert pairs == {("baseline", DAYS[0], d) for d in DAYS[1:]} | \
        {("previous", DAYS[1], DAYS[2]), ("previous", DAYS[2], DAYS[3])}
    for r in rows:
        assert r["change"] == pytest.approx(r["to_value"] - r["from_value"])
        assert r["change_pct"] == pytest.approx(100 * r["change"] / r["from_value"])
        assert r["change_lo"] < r["change"] < r["change_hi"]
        assert not r["same_calibration"]
    last = next(r for r in rows if r["to_visit"] == DAYS[3] and r["comparison"] == "baseline")
    assert last["call"] == "improved"
    assert [v["baseline"] for v in res.visits] == [True, False, False, False]


def test_a_later_baseline_compares_only_the_visits_after_it():
    res = progress(_files([150, 170, 190, 210]), baseline=DAYS[2])
    assert {(r["from_visit"], r["to_visit"]) for r in _peak_rows(res)} == {(DAYS[2], DAYS[3])}
    with pytest.raises(UsageError, match="no visit on that day"):
        progress(_files([150, 170]), baseline="2023-01-01")


def test_peak_per_kg_per_visit():
    files = _files([150, 150])
    res = progress(files, body_mass_kg={DAYS[0]: 75.0, DAYS[1]: 60.0})
    per = next(r for r in res.changes if r["measure"] == "peak_per_kg")
    peak = _peak_rows(res)[0]
    assert per["from_value"] == pytest.approx(peak["from_value"] / 75.0)
    assert per["to_value"] == pytest.approx(peak["to_value"] / 60.0)
    assert per["unit"] == "N·m/kg"
    assert not [r for r in progress(files).changes if r["measure"] == "peak_per_kg"]


def test_one_repetition_a_visit_is_not_judged_without_a_clinic_srd():
    files = _files([150, 160])
    for f in files:
        f.reps = f.reps.iloc[:1]
    res = progress(files)
    row = _peak_rows(res)[0]
    assert row["call"] == NOT_JUDGED and "no SRD" in row["reason"]
    assert "progress.one_repetition" in [n.code for n in res.notes]
    row = _peak_rows(progress(files, repeatability=Repeatability(srd_pct={"all": 10})))[0]
    assert row["call"] != NOT_JUDGED
    with pytest.raises(UsageError):
        progress(files, repeatability=Repeatability(srd_pct={"speed": 10}))
    with pytest.raises(UsageError):
        progress(files, repeatability=Repeatability(sem_pct={"peak": 0}))


def _value(sd, noise, cal="c1", value=100.0):
    return VisitValue(subject="s", side="left", joint="knee", muscle="extensor",
                      contraction="con", speed_dps=60.0, measure="peak_torque", visit="d",
                      value=value, raw=value, sd=sd, raw_sd=noise, noise_sd=noise,
                      within_sd=1.0, within_sd_raw=1.0, n_reps=3, calibration_id=cal)


def test_one_calibration_shared_by_two_visits_cancels_to_first_order():
    a, b = _value(3.0, 0.4), _value(3.0, 0.4)
    assert measurement_sd(a, b) == pytest.approx(math.hypot(0.4, 0.4))
    c = _value(3.0, 0.4, cal="c2")
    assert measurement_sd(a, c) == pytest.approx(math.hypot(3.0, 3.0))


def test_the_frame_has_one_row_per_change():
    files = _files([150, 180, 200])
    df = progress_frame(progress(files))
    assert len(df) == len(progress(files).changes) and df["call"].notna().all()


def test_visits_with_different_gravity_handling_are_warned_of():
    files = _files([150, 160])
    files[1].setup = type(files[1].setup)(**{**vars(files[1].setup), "gravity_model": "weigh"})
    res = progress(files)
    got = [m for m in res.notes if m.code == "progress.gravity_differs"]
    assert len(got) == 1 and got[0].kind == "warning" and "weigh" in got[0]
    assert not [m for m in progress(_files([150, 160])).notes
                if m.code == "progress.gravity_differs"]
