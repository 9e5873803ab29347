"""Repetition-to-repetition variation: SD (ddof = 1) and CV = SD / mean · 100 per group."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.correct.variation import (mean_sd_cv, set_variation, speed_labels,
                                          variation_columns)


def test_mean_sd_cv_by_hand():
    mean, sd, cv = mean_sd_cv([10.0, 12.0, 14.0])
    assert (mean, sd) == pytest.approx((12.0, 2.0))  # √((4 + 0 + 4) / 2)
    assert cv == pytest.approx(100 * 2.0 / 12.0)
    assert mean_sd_cv([5.0, float("nan"), 7.0])[1] == pytest.approx(math.sqrt(2.0))
    one = mean_sd_cv([3.0])
    assert one[0] == 3.0 and math.isnan(one[1]) and math.isnan(one[2])
    assert math.isnan(mean_sd_cv([-1.0, 1.0])[2])  # a zero mean has no CV
    assert all(math.isnan(x) for x in mean_sd_cv([]))


def test_the_cv_of_draws_is_their_true_cv():
    """Peaks drawn with a known CV of 8 %: the reported CV, pooled over many sets of five
    repetitions, is 8 % (the mean of SD² is σ² with ddof = 1)."""
    rng = np.random.default_rng(4)
    sds = [mean_sd_cv(rng.normal(150.0, 12.0, 5))[1] for _ in range(4000)]
    assert math.sqrt(np.mean(np.square(sds))) / 150.0 * 100 == pytest.approx(8.0, rel=0.03)


def _reps():
    return {"torque_direction": np.array(["ccw", "cw"] * 3 + ["ccw", "cw"]),
            "speed_dps": np.array([59.8, 60.1, 60.0, 59.9, 60.2, 60.0, 180.0, 181.0]),
            "phase": np.array(["con"] * 8),
            "peak_torque_nm": np.array([100.0, -50.0, 110.0, -60.0, 120.0, -70.0, 80.0, -40.0]),
            "work_j": np.array([90.0, 40.0, 100.0, 50.0, 110.0, 60.0, 70.0, 30.0])}


def test_groups_by_direction_speed_and_contraction():
    rows = set_variation(_reps())
    keyed = {(r["torque_direction"], r["speed_dps"]): r for r in rows}
    assert len(rows) == 4
    ext = keyed[("ccw", 60.0)]
    assert ext["n_repetitions"] == 3 and ext["peak_torque_sd_nm"] == pytest.approx(10.0)
    assert ext["peak_torque_cv_pct"] == pytest.approx(100 * 10.0 / 110.0)
    flex = keyed[("cw", 60.0)]  # magnitudes: a cw peak counts as positive
    assert flex["peak_torque_mean_nm"] == pytest.approx(60.0)
    assert flex["work_cv_pct"] == pytest.approx(100 * 10.0 / 50.0)
    # 180 and 181 °/s: one speed, labelled as the sets and the ratios label it (to 5 °/s)
    single = keyed[("ccw", 180.0)]
    assert single["n_repetitions"] == 1 and single["peak_torque_sd_nm"] is None
    cols = variation_columns(_reps(), rows)
    assert cols["peak_torque_cv_pct"][:6:2] == pytest.approx([100 * 10.0 / 110.0] * 3)
    assert np.isnan(cols["work_cv_pct"][6])


def test_speeds_within_ten_percent_are_one_speed():
    got = speed_labels([59.7, 60.3, 180.0, 300.0, 179.0, float("nan"), 0.0, 0.4])
    assert got[0] == got[1] == pytest.approx(60.0)
    assert got[2] == got[4] and got[3] == 300.0 and np.isnan(got[5])
    assert got[6] == got[7]
    assert set_variation({"torque_direction": np.array([])}) == []


def test_a_set_gives_the_cv_of_all_its_repetitions():
    """Speeds that drift within a set (each within 10 % of the one before) are one set for the
    sets and the ratios; its CV is that of all its repetitions, not of a sub-group."""
    from isocorrect.correct.sets import set_outcomes

    speed = np.array([100.0, 105.0, 110.5, 116.0, 121.0])
    peaks = np.array([100.0, 100.0, 150.0, 150.0, 150.0])
    work = peaks * 1.5
    d = np.array(["ccw"] * 5)
    ph = np.array(["con"] * 5)
    [st] = set_outcomes(speed, d, ph, np.arange(1, 6), peaks, peaks, work, work)
    assert st["n_repetitions"] == 5
    want = np.std(peaks, ddof=1) / np.mean(peaks) * 100
    assert st["peak_torque_cv_pct"] == pytest.approx(want)
    assert st["work_cv_pct"] == pytest.approx(want)
    rows = set_variation({"torque_direction": d, "speed_dps": speed, "phase": ph,
                          "peak_torque_nm": peaks, "work_j": work})
    assert [r["n_repetitions"] for r in rows] == [5]
    assert rows[0]["peak_torque_cv_pct"] == pytest.approx(want)
