"""A ratio's call against the patient's own variation between repetitions, beside the call
from its bounds: the variation's SD of a ratio r of two peaks with coefficients of variation
CV₁ and CV₂ is r·√(CV₁² + CV₂²) (first order, independent peaks), and the call holds
against it when |r − threshold| > 1.96 SD. Checked against that formula, and against a
simulation of repetitions drawn with those CVs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.study.peaks import FilePeaks, Peak
from isocorrect.study.ratios import Thresholds, hq_ratios, symmetry


def _file(side, ext, flex, cv_e, cv_f, date="2026-01-05"):
    peaks = [Peak(60.0, "ccw", "extensor", "con", ext, 0.2, ext, 0.5, 1, cv_e),
             Peak(60.0, "cw", "flexor", "con", flex, 0.2, flex, 0.5, 1, cv_f)]
    return FilePeaks(source=f"{side}.csv", side=side, joint="knee", subject="s-1",
                     calibration_id="c", level=0.95, peaks=peaks,
                     session={"test_date": date, "test_time": "10:00:00", "key": None})


@pytest.mark.parametrize("cv, expect", [(2.0, "beyond"), (10.0, "within")])
def test_hq_call_against_the_variation(cv, expect):
    row = hq_ratios([_file("left", 200.0, 110.0, cv, cv)])[0]  # H:Q 0.55 < 0.6
    sd = 0.55 * math.sqrt(2) * cv / 100
    assert row["variation_sd"] == pytest.approx(sd, rel=1e-9)
    assert row["call_vs_variation"] == expect
    assert (abs(0.55 - 0.6) > 1.96 * sd) == (expect == "beyond")
    assert row["call_corrected"] == "low"  # the bound-based call is its own field


def test_lsi_and_deficit_share_the_variation():
    rows = symmetry([_file("left", 160.0, 100.0, 5.0, 5.0), _file("right", 200.0, 100.0, 5.0, 5.0)])
    lsi = next(r for r in rows if r["measure"] == "lsi" and r["muscle"] == "extensor")
    deficit = next(r for r in rows if r["measure"] == "deficit" and r["muscle"] == "extensor")
    sd = 80.0 * math.sqrt(2) * 0.05
    assert lsi["variation_sd"] == pytest.approx(sd) and deficit["variation_sd"] == pytest.approx(sd)
    # a deficit of 20 % against a 10 % threshold: 10 points away, 1.96·5.66 = 11.1 → within
    assert deficit["call_vs_variation"] == "within" and deficit["call_corrected"] == "deficit"


def test_no_cv_no_variation_call():
    row = hq_ratios([_file("left", 200.0, 110.0, math.nan, 3.0)])[0]
    assert row["variation_sd"] is None and row["call_vs_variation"] is None


def test_the_sd_matches_repetitions_drawn_with_those_cvs():
    """Ratios of single repetitions drawn with CVs of 6 % and 9 % spread by r·√(CV₁² + CV₂²)."""
    rng = np.random.default_rng(3)
    a = 110.0 * (1 + 0.06 * rng.standard_normal(200_000))
    b = 200.0 * (1 + 0.09 * rng.standard_normal(200_000))
    row = hq_ratios([_file("left", 200.0, 110.0, 9.0, 6.0)])[0]
    assert np.std(a / b) == pytest.approx(row["variation_sd"], rel=0.03)
    assert Thresholds().hq_conventional == 0.6
