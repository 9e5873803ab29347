"""Ratio rows under an alternative assumption: the values are the ratios of the alternative's
peaks, matched to the row they stand beside, and only rows that use the file get any."""

from __future__ import annotations

import pytest

from isocorrect.correct.assumptions import Alternative, assumption_calls, ratio_alternatives
from isocorrect.correct.settings import ApplySettings
from isocorrect.study.peaks import FilePeaks, Peak
from isocorrect.study.ratios import Thresholds, subject_ratios


def _file(source, side, ext, flex):
    peaks = [Peak(60.0, "ccw", "extensor", "con", ext, 0.5, ext, 0.5, 1),
             Peak(60.0, "cw", "flexor", "con", flex, 0.5, flex, 0.5, 1)]
    return FilePeaks(source=source, side=side, joint="knee", subject="s1",
                     calibration_id="c", level=0.95, peaks=peaks)


def test_alternative_values_and_calls():
    th = Thresholds()
    left = _file("L.CTM", "left", 200.0, 118.0)     # H:Q 0.59: low
    right = _file("R.CTM", "right", 240.0, 150.0)   # H:Q 0.625; left extensor LSI 83 %: deficit
    left_alt = _file("L.CTM", "left", 180.0, 120.0)  # H:Q 0.667: normal; LSI 75 %
    rows = subject_ratios([left, right], th)
    alt = Alternative("correct.gravity_table_unconfirmed", "without the table", ApplySettings())
    out = ratio_alternatives(rows, [left, right], {"L.CTM": [(alt, left_alt)]},
                             lambda fs, inv: subject_ratios(fs, th, inv))
    by = {(r["measure"], r["side"], r["muscle"]): r for r in out}
    hq_left = by[("hq_conventional", "left", "flexor/extensor")]
    (a,) = hq_left["alternatives"]
    assert a["corrected"] == pytest.approx(120.0 / 180.0)
    assert (hq_left["call_corrected"], a["call_corrected"], a["call_changed"]) == \
        ("low", "normal", True)
    # the right H:Q does not use the left file: nothing beside it
    assert by[("hq_conventional", "right", "flexor/extensor")]["alternatives"] == []
    # side to side, in the row's own orientation (left involved): 180 / 240
    lsi = by[("lsi", "left", "extensor")]
    (a,) = lsi["alternatives"]
    assert a["corrected"] == pytest.approx(100.0 * 180.0 / 240.0)
    assert a["call_changed"] is False  # a deficit either way
    # flexor LSI: 118/150 → 120/150, 78.7 → 80 %: a deficit either way
    assert by[("lsi", "left", "flexor")]["alternatives"][0]["corrected"] == pytest.approx(80.0)
    calls = assumption_calls(out)
    assert calls == ["H:Q conventional (left flexor/extensor con/con, 60 °/s): 0.590 (low); "
                     "without the table: 0.667 (normal)"]


def test_rows_of_two_test_days_keep_their_own_alternatives():
    """One measure on two test days is two rows: an alternative is matched to its own day."""
    from isocorrect.correct.assumptions import _key

    a = {"measure": "hq_conventional", "side": "left", "speed_dps": 60.0,
         "muscle": "flexor/extensor", "contraction": "con/con", "test_date": "2024-10-29"}
    b = dict(a, test_date="2025-08-21")
    assert _key(a) != _key(b) and _key(a) == _key(dict(a))
