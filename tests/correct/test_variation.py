"""Repetition-to-repetition variation: SD (ddof = 1) and CV = SD / mean · 100 per group."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.correct.variation import (mean_sd_cv, set_variation, speed_groups,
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
    single = keyed[("ccw", 180.5)]  # 180 and 181 °/s: one speed, their median
    assert single["n_repetitions"] == 1 and single["peak_torque_sd_nm"] is None
    cols = variation_columns(_reps(), rows)
    assert cols["peak_torque_cv_pct"][:6:2] == pytest.approx([100 * 10.0 / 110.0] * 3)
    assert np.isnan(cols["work_cv_pct"][6])


def test_speeds_within_ten_percent_are_one_speed():
    got = speed_groups([59.7, 60.3, 180.0, 300.0, 179.0, float("nan"), 0.0, 0.4])
    assert got[0] == got[1] == pytest.approx(60.0)
    assert got[2] == got[4] and got[3] == 300.0 and np.isnan(got[5])
    assert got[6] == got[7]
    assert set_variation({"torque_direction": np.array([])}) == []
