"""The noise in apply's bounds is the recording's measurement noise, on every real export.

The bounds of a corrected peak with E and φ exact hold the sensor noise only. On the
bilateral Cybex sessions that noise was once taken from the differences between
repetitions (3.8–10.6 N·m, bounds ±10–19 % of the peak): what differs between a subject's
repetitions is the subject's variation, reported as its own number (SD and CV per
direction, speed and contraction), never the sensor's noise. Here, on every shared Cybex
and CON-TREX export: the noise used for the bounds is at most 1 N·m, the bounds of the
clinical peaks (≥ 60 N·m) lie within ±2 % of the peak, and the variation is reported. On
mutated copies of a Cybex export: repetitions scaled ×0.8/×1.2 alternately leave the noise
as it was while the CV grows; noise added at rest is read; with the rest removed the
noise of a coloured reading is said to be a lower bound.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_file
from isocorrect.correct.settings import settings_from_values

#: E and φ exact: the bounds hold the sensor noise alone.
EXACT = dict(E=0.05, phi_deg=90.0)
FT_LB = 1.3558179483314004  # N·m per foot-pound
TIM_180 = "Tim 10_59_09 AM 180 5 Right 2.csv"
TIM_60 = "Tim 10_59_09 AM 60 5 Left 1.csv"


def _exports(real_data):
    files = sorted((real_data / "cybex").glob("*.csv")) + sorted(
        (real_data / "contrex").glob("*.CTM"))
    assert len(files) >= 16
    return files


def _correct(path):
    return correct_file(path, settings_from_values(**EXACT))


def _codes(res):
    return [getattr(w, "code", "") for w in res.summary["warnings"]]


@pytest.mark.slow
def test_every_real_export_has_bounds_of_its_measurement_noise(real_data):
    for path in _exports(real_data):
        res = _correct(path)
        noise = res.summary["uncertainty"]["noise_nm"]
        assert noise is not None and 0 < noise <= 1.0, (path.name, noise)
        reps = res.reps
        half = (reps["peak_torque_hi_nm"] - reps["peak_torque_lo_nm"]) / 2
        peak = reps["peak_torque_smoothed_nm"].abs()
        # a contraction the recording cut while it rose has its peak at its edge: said, and
        # its bound (an edge of a steep rise) is not a measurement of a maximum
        cut = {w.value for w in res.summary["warnings"] if w.code == "segment.contraction_cut"}
        clinical = (peak >= 60.0) & ~reps["rep"].isin(cut)
        assert (half[clinical] <= 0.02 * peak[clinical]).all(), (
            path.name, (half / peak)[clinical].max())
        # a noise of at most 1 N·m bounds no peak by more than a few N·m (before: 21 N·m)
        assert (half[~reps["rep"].isin(cut)] <= 3.0).all(), (path.name, half.max())


def test_every_real_export_reports_its_variation(real_data):
    for path in _exports(real_data):
        res = _correct(path)
        rows = res.summary["variation"]
        assert rows, path.name
        # every repetition of a set is in one row; an effort after the set in none
        assert sum(r["n_repetitions"] for r in rows) == int((~res.reps["after_set"]).sum())
        assert res.reps.loc[res.reps["after_set"], "peak_torque_cv_pct"].isna().all()
        assert res.provenance["variation"] == rows
        for r in rows:
            if r["n_repetitions"] >= 2:
                assert r["peak_torque_cv_pct"] is not None and r["peak_torque_cv_pct"] >= 0
                if r["phase"] in ("con", "ecc"):  # a hold does no work, a passive arm none of its own
                    assert r["work_sd_j"] is not None
        assert "peak_torque_cv_pct" in res.reps and "work_cv_pct" in res.reps


def test_the_bilateral_cybex_sessions_vary_more_than_their_noise(real_data):
    """The case that was read wrong: the CV of the peaks (8–26 %) is the subject's, the
    bounds (noise ≤ 1 N·m) are the machine's."""
    for name in (TIM_60, TIM_180):
        res = _correct(real_data / "cybex" / name)
        noise = res.summary["uncertainty"]["noise_nm"]
        for row in res.summary["variation"]:
            assert row["peak_torque_sd_nm"] > 5 * noise, (name, row)
            assert row["peak_torque_cv_pct"] > 5.0


# -- mutated copies of a real export ------------------------------------------------

def _table(path):
    rows = list(csv.reader(path.read_text(encoding="utf-8-sig").splitlines()))
    return rows[0], [r for r in rows[1:] if r]


def _write(tmp_path, name, header, rows):
    buf = io.StringIO()
    w = csv.writer(buf, quoting=csv.QUOTE_ALL, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    p = tmp_path / name
    p.write_text(buf.getvalue(), encoding="utf-8")
    return p


def _columns(header):
    torque = next(j for j, h in enumerate(header) if h.startswith("Torque("))
    speed = next(j for j, h in enumerate(header) if h.startswith("Speed("))
    return torque, speed, header.index("End Pnt 0")


def _first_move(rows, speed):
    """Index of the first row of the first movement (|speed| above 5 °/s)."""
    return next(i for i, r in enumerate(rows) if abs(float(r[speed] or 0)) > 5.0)


def _with_torque(rows, j, values):
    return [r[:j] + [f"{v:.4f}"] + r[j + 1:] for r, v in zip(rows, values)]


@pytest.mark.parametrize("name", [TIM_60, TIM_180])
def test_repetitions_that_vary_more_leave_the_noise_as_it_was(real_data, tmp_path, name):
    header, rows = _table(real_data / "cybex" / name)
    jt, jv, jh = _columns(header)
    start = _first_move(rows, jv)
    torque = np.array([float(r[jt]) for r in rows])
    half = np.array([int(r[jh]) if r[jh] else 0 for r in rows])
    factor = np.where((half // 2) % 2 == 0, 0.8, 1.2)
    factor[:start] = 1.0  # the rest before the first movement stays as it was
    mutated = _write(tmp_path, name, header, _with_torque(rows, jt, torque * factor))
    base, scaled = _correct(real_data / "cybex" / name), _correct(mutated)
    n0, n1 = (r.summary["uncertainty"]["noise_nm"] for r in (base, scaled))
    # the movements' own noise is scaled by 0.8/1.2 where a smooth reads it: at most 20 %
    assert abs(n1 / n0 - 1.0) <= 0.2, (n0, n1)
    assert len(base.summary["variation"]) == len(scaled.summary["variation"]) == 2
    for b, s in zip(base.summary["variation"], scaled.summary["variation"]):
        assert (b["torque_direction"], b["n_repetitions"]) == (s["torque_direction"],
                                                               s["n_repetitions"])
        # ±20 % alternately on top of the subject's own variation
        assert s["peak_torque_cv_pct"] > b["peak_torque_cv_pct"] + 3.0, (b, s)
        assert s["work_cv_pct"] > b["work_cv_pct"] + 3.0, (b, s)
    assert scaled.summary["uncertainty"]["noise_nm"] <= 1.0


def test_noise_added_at_rest_is_read(real_data, tmp_path):
    """2 N·m of white noise added to the rest before the first movement (the rest the
    180 °/s session's noise is read from): the noise read is of that size."""
    header, rows = _table(real_data / "cybex" / TIM_180)
    jt, jv, _ = _columns(header)
    start = _first_move(rows, jv)
    torque = np.array([float(r[jt]) for r in rows])
    rng = np.random.default_rng(3)
    torque[:start] += rng.normal(0.0, 2.0 / FT_LB, start)
    res = _correct(_write(tmp_path, TIM_180, header, _with_torque(rows, jt, torque)))
    noise = res.summary["uncertainty"]["noise_nm"]
    truth = math.hypot(2.0, _correct(real_data / "cybex" / TIM_180)
                       .summary["uncertainty"]["noise_nm"])
    assert 0.6 * truth <= noise <= 1.4 * truth, (noise, truth)


def test_without_its_rest_a_coloured_reading_is_a_lower_bound(real_data, tmp_path):
    """The 180 °/s session without the rest before its first movement: its noise is more
    correlated than the fast movements' smooth can see; the estimate says it is a lower bound
    and is not widened by what differs between the repetitions."""
    header, rows = _table(real_data / "cybex" / TIM_180)
    _, jv, _ = _columns(header)
    res = _correct(_write(tmp_path, TIM_180, header, rows[_first_move(rows, jv):]))
    assert "correct.noise_lower_bound" in _codes(res)
    assert "lower bound" in res.summary["uncertainty"]["noise_source"]
    sd_reps = min(r["peak_torque_sd_nm"] for r in res.summary["variation"])
    assert res.summary["uncertainty"]["noise_nm"] < 0.2 * sd_reps


def test_apply_prints_and_writes_the_variation(real_data, tmp_path, capsys):
    """What a clinician reads: the CV line in the terminal, the CV columns in the reps CSV,
    the records in --json; the bounds of the extension peaks within ±2 %."""
    import json

    import pandas as pd

    from tests._cli import run

    src = real_data / "cybex" / TIM_60
    code, out, err = run(["apply", src, "--E", "0.05", "--phi-deg", "90", "--out",
                          f"{tmp_path}/", "--json"], capsys)
    assert code == 0, err
    assert "variation between repetitions (the subject's, not in the bounds)" in err
    assert "extension 60 °/s con, 5 reps: peak" in err
    doc = json.loads(out)
    assert [r["torque_direction"] for r in doc["variation"]] == ["ccw", "cw"]
    assert doc["uncertainty"]["noise_method"] in ("rest", "smooth-residual")
    reps = pd.read_csv(next(tmp_path.glob("*_reps.csv")))
    groups = reps.groupby(["torque_direction", "speed_dps", "phase"]).first()
    cv = {r["torque_direction"]: r["peak_torque_cv_pct"] for r in doc["variation"]}
    for direction, value in cv.items():
        assert groups.loc[direction, "peak_torque_cv_pct"].iloc[0] == pytest.approx(value, rel=1e-5)
    ext = reps[reps.torque_direction == "ccw"]
    half = (ext.peak_torque_hi_nm - ext.peak_torque_lo_nm) / 2
    assert (half <= 0.02 * ext.peak_torque_smoothed_nm.abs()).all()
