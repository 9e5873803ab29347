"""Ratios with bounds: the first-order propagation against Monte Carlo, the clinical calls,
and the ratios of the real CON-TREX and Cybex left/right files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from isocorrect.correct import ApplySettings, correct_file
from isocorrect.io.readers import read_session
from isocorrect.study.peaks import FilePeaks, Peak, file_peaks, session_facts
from isocorrect.study.ratios import (Thresholds, call_changes, hq_ratios, ratio_with_bounds,
                                        side_to_side, subject_ratios, symmetry)

ROOT = Path(__file__).resolve().parents[2]
CLINIC = ROOT / "sample_data" / "clinic"


@settings(max_examples=25, deadline=None)
@given(a=st.floats(50, 400), b=st.floats(50, 400), ra=st.floats(0.002, 0.04),
       rb=st.floats(0.002, 0.04))
def test_ratio_bounds_match_monte_carlo(a, b, ra, rb):
    """Two independent normal peaks: the quantiles of a/b match the first-order bounds."""
    rng = np.random.default_rng(1)
    n = 200_000
    draws = rng.normal(a, ra * a, n) / rng.normal(b, rb * b, n)
    r, sd, lo, hi = ratio_with_bounds(a, ra * a, b, rb * b)
    assert r == pytest.approx(a / b)
    q_lo, q_hi = np.quantile(draws, [0.025, 0.975])
    half = 0.5 * (q_hi - q_lo)
    assert 0.5 * (hi - lo) == pytest.approx(half, rel=0.03)
    assert sd == pytest.approx(np.std(draws), rel=0.03)


def _fp(side, peaks, source=None, level=0.95):
    return FilePeaks(source=source or f"{side}.csv", side=side, joint="knee", subject="s-1",
                     calibration_id=f"cal-{side}", level=level, peaks=peaks)


def _peak(speed, muscle, contraction, raw, cor, sd_raw=0.5, sd_cor=2.0):
    d = {"extensor": "ccw", "flexor": "cw"}[muscle]
    return Peak(speed, d, muscle, contraction, raw, sd_raw, cor, sd_cor)


def test_deficit_monte_carlo_of_two_sides():
    """LSI and deficit bounds from two set-ups: a Monte Carlo of both sides' peaks."""
    left = _fp("left", [_peak(60, "extensor", "con", 150, 160, 0.4, 3.0)])
    right = _fp("right", [_peak(60, "extensor", "con", 180, 175, 0.4, 4.0)])
    lsi, deficit = side_to_side((left, left.peaks[0]), (right, right.peaks[0]))
    rng = np.random.default_rng(7)
    mc = 100 * rng.normal(160, 3.0, 400_000) / rng.normal(175, 4.0, 400_000)
    lo, hi = np.quantile(mc, [0.025, 0.975])
    assert lsi["corrected"] == pytest.approx(100 * 160 / 175)
    assert lsi["corrected_lo"] == pytest.approx(lo, abs=0.05 * (hi - lo))
    assert lsi["corrected_hi"] == pytest.approx(hi, abs=0.05 * (hi - lo))
    assert deficit["corrected_lo"] == pytest.approx(100 - hi, abs=0.05 * (hi - lo))
    assert deficit["corrected"] == pytest.approx(100 - lsi["corrected"])
    assert lsi["raw"] == pytest.approx(100 * 150 / 180)


def test_call_changes_when_the_deficit_crosses_the_threshold():
    left = _fp("left", [_peak(60, "extensor", "con", 150, 171)])
    right = _fp("right", [_peak(60, "extensor", "con", 170, 180)])
    rows = symmetry([left, right])
    deficit = next(r for r in rows if r["measure"] == "deficit")
    assert deficit["involved"] == "left"
    assert deficit["raw"] == pytest.approx(100 * (1 - 150 / 170))  # 11.8 %: a deficit
    assert deficit["corrected"] == pytest.approx(5.0)  # 5 %: none
    assert deficit["call_raw"] == "deficit" and deficit["call_corrected"] == "symmetric"
    assert deficit["call_changed"]
    assert any("deficit" in s and "threshold 10" in s for s in call_changes(rows))
    # the threshold is an option: at 4 % both are deficits, nothing changes
    rows4 = symmetry([left, right], Thresholds(deficit_pct=4.0))
    assert not any(r["call_changed"] for r in rows4)


def test_hq_calls_and_functional_ratio():
    peaks = [_peak(60, "extensor", "con", 200, 190), _peak(60, "flexor", "con", 125, 110),
             _peak(60, "flexor", "ecc", 205, 185)]
    rows = hq_ratios([_fp("right", peaks)])
    conv = next(r for r in rows if r["measure"] == "hq_conventional")
    func = next(r for r in rows if r["measure"] == "hq_functional")
    assert conv["raw"] == pytest.approx(0.625) and conv["call_raw"] == "normal"
    assert conv["corrected"] == pytest.approx(110 / 190) and conv["call_corrected"] == "low"
    assert conv["call_changed"]
    assert func["raw"] == pytest.approx(1.025) and func["corrected"] == pytest.approx(185 / 190)
    assert func["call_changed"] and func["contraction"] == "ecc/con"
    assert not any(r["call_changed"] for r in hq_ratios([_fp("right", peaks)],
                                                        Thresholds(hq_conventional=0.5,
                                                                   hq_functional=0.9)))


def _sample_peaks(path, e, phi, side):
    s = ApplySettings(params={"E": e, "phi_deg": phi, "arm_length_m": 0.4, "limb_mass_kg": 4.5,
                              "limb_com_m": 0.2}, noise_nm=0.01)
    res = correct_file(path, s)
    return next(p.corrected_nm for p in file_peaks(res.reps, res.provenance, source=path.name,
                                                   side=side, joint="knee").peaks
                if p.muscle == "extensor")


@pytest.mark.slow
def test_lsi_bounds_against_a_monte_carlo_of_both_calibrations():
    """Each side corrected with its own calibration drawn from its own distribution: the
    spread of the LSI matches the first-order bounds of two independent peaks."""
    left, right = CLINIC / "Patient 01" / "knee 60dps left.csv", \
        CLINIC / "Patient 02" / "knee 60dps right.csv"
    cal = {"left": (0.075, 0.012, 100.0, 8.0), "right": (0.05, 0.01, 90.0, 10.0)}
    fps = {}
    for side, path in (("left", left), ("right", right)):
        e, se, phi, sphi = cal[side]
        s = ApplySettings(params={"E": e, "phi_deg": phi, "arm_length_m": 0.4,
                                  "limb_mass_kg": 4.5, "limb_com_m": 0.2},
                          sd={"E": se, "phi_deg": sphi}, noise_nm=0.01)
        res = correct_file(path, s)
        fps[side] = file_peaks(res.reps, res.provenance, source=path.name, side=side,
                               joint="knee", subject="s-1")
    assert fps["left"].calibration_id != fps["right"].calibration_id
    lsi = next(r for r in symmetry(list(fps.values()), involved="left")
               if r["measure"] == "lsi" and r["muscle"] == "extensor")
    rng = np.random.default_rng(3)
    n = 60
    draws = {side: [_sample_peaks(path, rng.normal(cal[side][0], cal[side][1]),
                                  rng.normal(cal[side][2], cal[side][3]), side)
                    for _ in range(n)] for side, path in (("left", left), ("right", right))}
    mc = 100 * np.array(draws["left"]) / np.array(draws["right"])
    sd_fo = (lsi["corrected_hi"] - lsi["corrected_lo"]) / (2 * 1.959964)
    assert np.std(mc, ddof=1) == pytest.approx(sd_fo, rel=0.3)
    assert abs(np.mean(mc) - lsi["corrected"]) < 3 * sd_fo / math.sqrt(n) + 0.02 * sd_fo


def _real(path, e, phi, sd_e=0.01, sd_phi=8.0):
    s = ApplySettings(params={"E": e, "phi_deg": phi, "arm_length_m": 0.4},
                      sd={"E": sd_e, "phi_deg": sd_phi})
    res = correct_file(path, s)
    ses = read_session(path)
    facts = session_facts(ses.metadata, ses.dialect, res.summary["input"])
    prov = dict(res.provenance) | {"ratios": res.summary["ratios"]}
    return res, file_peaks(res.reps, prov, source=res.summary["input"], subject="s-1", **facts)


def test_contrex_right_and_left_ratios(real_data):
    """CTM380 (right, 60 °/s) and CTM389 (left, 60 °/s), each with its own set-up."""
    r_res, right = _real(real_data / "contrex" / "CTM380.CTM", 0.06, 100.0)
    l_res, left = _real(real_data / "contrex" / "CTM389.CTM", 0.045, 95.0)
    assert (right.side, left.side, right.joint) == ("right", "left", "knee")
    rows = subject_ratios([right, left])
    hq = {r["side"]: r for r in rows if r["measure"] == "hq_conventional"}
    assert set(hq) == {"left", "right"}
    for side, res in (("right", r_res), ("left", l_res)):
        reps = res.reps
        ext = reps[(reps.torque_direction == "ccw") & (reps.phase == "con")]
        flx = reps[(reps.torque_direction == "cw") & (reps.phase == "con")]
        assert hq[side]["corrected"] == pytest.approx(flx.peak_torque_nm.max()
                                                      / ext.peak_torque_nm.max())
        assert hq[side]["raw"] == pytest.approx(flx.peak_torque_raw_nm.max()
                                                / ext.peak_torque_raw_nm.max())
        assert hq[side]["corrected_lo"] < hq[side]["corrected"] < hq[side]["corrected_hi"]
        assert hq[side]["raw_lo"] < hq[side]["raw"] < hq[side]["raw_hi"]
    lsi = [r for r in rows if r["measure"] == "lsi"]
    assert {r["muscle"] for r in lsi} == {"extensor", "flexor"}
    for r in lsi:
        assert r["speed_dps"] == 60.0 and r["involved"] == "left"  # the weaker side
        assert r["corrected_lo"] < r["corrected"] < r["corrected_hi"]
        assert r["corrected"] != pytest.approx(r["raw"], abs=1e-6)
    assert not [r for r in rows if r["measure"] == "hq_functional"]  # no eccentric file


def test_cybex_left_and_right_ratios(real_data):
    """Tim 60 °/s left and 180 °/s right: H:Q per side; no side-to-side at a shared speed,
    and an explicit comparison says the speeds differ."""
    cy = real_data / "cybex"
    _, left = _real(cy / "Tim 10_59_09 AM 60 5 Left 1.csv", 0.05, 100.0)
    _, right = _real(cy / "Tim 10_59_09 AM 180 5 Right 2.csv", 0.07, 105.0)
    assert "Tim" not in left.source and (left.side, right.side) == ("left", "right")
    rows = subject_ratios([left, right])
    assert {(r["measure"], r["side"], r["speed_dps"]) for r in rows} == {
        ("hq_conventional", "left", 60.0), ("hq_conventional", "right", 180.0)}
    ext = {f.side: next(p for p in f.peaks if p.muscle == "extensor") for f in (left, right)}
    lsi, deficit = side_to_side((left, ext["left"]), (right, ext["right"]))
    assert "speeds differ" in lsi["note"]
    assert lsi["corrected"] == pytest.approx(100 * ext["left"].corrected_nm
                                             / ext["right"].corrected_nm)
    assert deficit["corrected_lo"] < deficit["corrected"] < deficit["corrected_hi"]
