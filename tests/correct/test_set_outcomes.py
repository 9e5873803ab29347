"""The vendor sheet's outcomes against numbers known by construction.

Time to peak, acceleration time, work per repetition and per set, the work fatigue index and
peak torque per body mass: first the pure functions on arrays whose answers are written down,
then a synthetic knee series built here (linear speed ramps, half-sine torque, a known decline
of the torque from one repetition to the next) through the whole correction, and a real
20-repetition CON-TREX set whose fatigue index the test computes itself from the per-repetition
work.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from isocorrect.correct import correct_file
from isocorrect.correct.outcomes import time_to_peak
from isocorrect.correct.sets import (acceleration_times, per_body_mass, set_outcomes,
                                     work_fatigue_index)
from isocorrect.correct.settings import settings_from_values


def test_time_to_peak_is_peak_time_minus_start():
    t = np.arange(0, 3.0, 0.01)
    assert time_to_peak(t, np.array([10, 150]), np.array([40, 200])) == pytest.approx(
        [0.30, 0.50])


def test_acceleration_time_of_a_linear_ramp():
    # speed rises at 300 °/s² to 60 °/s: 95 % of it (57 °/s) is reached 0.19 s after the start
    fs = 1000.0
    t = np.arange(0, 1.0, 1 / fs)
    w = np.minimum(300.0 * t, 60.0)
    got = acceleration_times(t, -w, np.array([0]), np.array([t.size]), np.array([60.0]))
    assert got[0] == pytest.approx(0.19, abs=1.5 / fs)
    # exactly the programmed speed: the ramp's end, 0.2 s
    got = acceleration_times(t, w, np.array([0]), np.array([t.size]), np.array([60.0]),
                             share=1.0)
    assert got[0] == pytest.approx(0.20, abs=1.5 / fs)


def test_acceleration_time_unknown_or_never_reached():
    t = np.arange(0, 1.0, 0.01)
    w = np.full(t.size, 30.0)
    got = acceleration_times(t, w, np.array([0, 0]), np.array([t.size, t.size]),
                             np.array([0.0, 60.0]))
    assert np.isnan(got).all()


def test_work_fatigue_thirds():
    w = 100.0 - 3.0 * np.arange(12)  # 12 repetitions: thirds of 4
    first, last = sum(100.0 - 3.0 * i for i in range(4)), sum(100.0 - 3.0 * i
                                                             for i in range(8, 12))
    assert work_fatigue_index(w) == pytest.approx((first - last) / first * 100.0)
    # 10 repetitions: the first 3 against the last 3, the middle third takes the rest
    w10 = np.array([50, 48, 46, 60, 60, 60, 60, 30, 31, 29], float)
    assert work_fatigue_index(w10) == pytest.approx((144 - 90) / 144 * 100)
    assert math.isnan(work_fatigue_index(w10[:8]))  # fewer than 9
    assert math.isnan(work_fatigue_index(np.r_[w10[:9], np.nan]))
    assert work_fatigue_index(np.full(9, 7.0)) == pytest.approx(0.0)


def test_set_outcomes_group_and_best():
    # two sets at 60 °/s (extension ccw, flexion cw) and one passive movement left out
    speed = np.array([60, 60, 61, 59, 60, 60, 60], float)
    direction = np.array([1, -1, 1, -1, 1, -1, 1])
    phase = np.array(["con", "con", "con", "con", "con", "con", "passive"])
    rep = np.array([1, 1, 2, 2, 3, 3, 4])
    peak = np.array([100, 50, 120, 55, 110, 40, 999], float)
    work = np.array([90, 40, 100, 45, 95, 35, 0], float)
    rows = set_outcomes(speed, direction, phase, rep, peak * 0.9, peak, work * 0.9, work,
                        body_mass_kg=80.0)
    assert [(r["torque_direction"], r["n_repetitions"]) for r in rows] == [("ccw", 3),
                                                                         ("cw", 3)]
    ext, flex = rows
    assert ext["best_rep"] == 2 and ext["best_peak_torque_nm"] == 120.0
    assert ext["mean_peak_torque_nm"] == pytest.approx(110.0)
    assert ext["total_work_j"] == pytest.approx(285.0)
    assert ext["total_work_raw_j"] == pytest.approx(0.9 * 285.0)
    assert flex["best_rep"] == 2 and flex["best_peak_torque_raw_nm"] == pytest.approx(49.5)
    assert ext["best_peak_torque_per_kg_nm_kg"] == pytest.approx(1.5)
    assert ext["best_peak_torque_bw_pct"] == pytest.approx(150.0)
    assert ext["work_fatigue_pct"] is None  # 3 repetitions: no endurance set


def test_eccentric_work_fatigue_on_magnitudes():
    n = 9
    rows = set_outcomes(np.full(n, 30.0), np.full(n, -1), np.full(n, "ecc"),
                        np.arange(1, n + 1), np.full(n, 80.0), np.full(n, 80.0),
                        -np.linspace(90, 60, n), -np.linspace(90, 60, n))
    w = np.linspace(90, 60, n)
    assert rows[0]["work_fatigue_pct"] == pytest.approx(
        (w[:3].sum() - w[-3:].sum()) / w[:3].sum() * 100)


def test_per_body_mass():
    assert per_body_mass(np.array([150.0]), 75.0)[0] == pytest.approx(2.0)
    assert np.isnan(per_body_mass(np.array([150.0]), None)).all()


# -- a synthetic series through the whole correction ------------------------------------

FS = 200.0
SPEED = 60.0          # °/s
RAMP_S = 0.2          # linear ramp to and from the speed
ARC_DEG = 90.0
N_REPS = 12
DECLINE = 0.03        # each repetition's torque 3 % (of the first) below the one before
REST_S = 0.6
NOISE_NM = 0.005


def _speed(tt: np.ndarray, dur: float) -> np.ndarray:
    """The arm's speed (°/s, ≥ 0) at times ``tt`` of a movement of ``dur`` s: linear ramps of
    RAMP_S to and from SPEED."""
    return SPEED * np.clip(np.minimum.reduce([tt / RAMP_S, np.ones_like(tt),
                                              (dur - tt) / RAMP_S]), 0.0, None)


def _series(tmp_path):
    """A CSV of N_REPS extension/flexion pairs and what is known of each movement."""
    rng = np.random.default_rng(7)
    dur = 2 * RAMP_S + (ARC_DEG - SPEED * RAMP_S) / SPEED  # the ramps cover v·T_a together
    n_rest, n_move = int(round(REST_S * FS)), int(round(dur * FS))
    w_all, c_all, rep_all, phase_all, truth = [], [], [], [], []
    k0 = 0  # the sample index where the next part starts
    for i in range(N_REPS):
        for direction, amp in ((1, 150.0), (-1, 90.0)):
            w_all.append(np.zeros(n_rest)), c_all.append(np.zeros(n_rest))
            rep_all.append(np.full(n_rest, i + 1)), phase_all.append(["rest"] * n_rest)
            k0 += n_rest
            tt = np.arange(n_move) / FS
            a = amp * (1.0 - DECLINE * i)
            # work ∫ C dθ by a fine integral of the same curves, independent of the code
            fine = np.linspace(0.0, dur, 20001)
            work = float(np.trapezoid(a * np.sin(np.pi * fine / dur) * _speed(fine, dur),
                                      fine) * np.pi / 180.0)
            t0 = k0 / FS
            # near its top the sine is flat: noise moves the largest sample by up to the time
            # the curve takes to fall 5 noise SDs, plus a sample
            flat = dur / np.pi * math.acos(1.0 - 5.0 * NOISE_NM / a) + 1.0 / FS
            truth.append({"direction": direction, "rep": i + 1, "t_peak": t0 + dur / 2,
                          "t_peak_tol": flat,
                          "t_reach": t0 + 0.95 * RAMP_S, "peak": a, "work": work})
            w_all.append(direction * _speed(tt, dur))
            c_all.append(direction * a * np.sin(np.pi * tt / dur))
            rep_all.append(np.full(n_move, i + 1)), phase_all.append(["con"] * n_move)
            k0 += n_move
    w = np.concatenate(w_all)
    t = np.arange(w.size) / FS
    c = np.concatenate(c_all) + rng.normal(0.0, NOISE_NM, t.size)
    angle = -90.0 + np.concatenate(([0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))))
    path = tmp_path / "series_60dps.csv"
    rows = ["time_s,angle_deg,velocity_deg_s,torque_nm,set,rep,phase,speed_dps"]
    rows += [f"{a:.5f},{b:.6f},{v:.6f},{x:.6f},1,{r},{p},{SPEED:g}" for a, b, v, x, r, p in
             zip(t, angle, w, c, np.concatenate(rep_all), sum(phase_all, []))]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path, truth


@pytest.fixture(scope="module")
def series(tmp_path_factory):
    path, truth = _series(tmp_path_factory.mktemp("series"))
    settings = settings_from_values(E=0.0, phi_deg=0.0, arm_length_cm=40, body_mass_kg=None)
    return correct_file(path, settings), truth


def test_series_per_repetition_timing(series):
    res, truth = series
    reps = res.reps
    assert len(reps) == 2 * N_REPS
    for (_, r), tr in zip(reps.iterrows(), truth):
        assert (1 if r["torque_direction"] == "ccw" else -1) == tr["direction"]
        # the times are the truth's, wherever the segmentation put the movement's start
        tol = tr["t_peak_tol"]
        assert r["start_s"] + r["time_to_peak_s"] == pytest.approx(tr["t_peak"], abs=tol)
        assert r["start_s"] + r["time_to_peak_raw_s"] == pytest.approx(tr["t_peak"], abs=tol)
        assert r["start_s"] + r["acceleration_time_s"] == pytest.approx(tr["t_reach"],
                                                                        abs=2.5 / FS)
        assert abs(r["work_j"]) == pytest.approx(tr["work"], rel=0.01)


def test_series_per_set(series):
    res, truth = series
    sets = res.summary["sets"]
    assert [(s["torque_direction"], s["n_repetitions"]) for s in sets] == [("ccw", N_REPS),
                                                                         ("cw", N_REPS)]
    for s in sets:
        d = 1 if s["torque_direction"] == "ccw" else -1
        tr = [x for x in truth if x["direction"] == d]
        w = np.array([x["work"] for x in tr])
        k = N_REPS // 3
        fatigue = (w[:k].sum() - w[-k:].sum()) / w[:k].sum() * 100.0
        # the work falls by the torque's decline: (Σ first 4 − Σ last 4) / Σ first 4
        a = 1.0 - DECLINE * np.arange(N_REPS)
        assert fatigue == pytest.approx((a[:k].sum() - a[-k:].sum()) / a[:k].sum() * 100)
        for sfx in ("", "_raw"):
            assert s[f"work_fatigue{sfx}_pct"] == pytest.approx(fatigue, abs=0.3)
            assert abs(s[f"total_work{sfx}_j"]) == pytest.approx(w.sum(), rel=0.01)
            assert s[f"best_rep{sfx}"] == 1
            assert s[f"best_peak_torque{sfx}_nm"] == pytest.approx(tr[0]["peak"], abs=0.3)
            assert s[f"mean_peak_torque{sfx}_nm"] == pytest.approx(
                np.mean([x["peak"] for x in tr]), abs=0.3)
    assert res.provenance["sets"] == sets


def test_series_body_mass(tmp_path):
    path, truth = _series(tmp_path)
    settings = settings_from_values(E=0.0, phi_deg=0.0, arm_length_cm=40, body_mass_kg=75.0,
                                    height_cm=180, limb_mass_kg=4.0, limb_com_cm=20)
    res = correct_file(path, settings)
    ext = res.summary["sets"][0]
    assert ext["best_peak_torque_bw_raw_pct"] == pytest.approx(150.0 / 75.0 * 100, abs=0.5)
    per = res.reps["peak_torque_raw_per_kg_nm_kg"].to_numpy()
    assert per[0] == pytest.approx(150.0 / 75.0, abs=0.01)
    # personal: the fingerprint says a body mass was given, not which
    assert res.provenance["settings"]["body_mass"] == "given"
    assert "75" not in str(res.provenance["settings"])


# -- a real endurance set ----------------------------------------------------------------

def test_real_20_rep_set_fatigue(real_data):
    settings = settings_from_values(offset_cm=3, arm_length_cm=40, phi_deg=100)
    res = correct_file(real_data / "contrex" / "CTM388.CTM", settings)
    reps = res.reps
    for s in res.summary["sets"]:
        sel = reps[(reps["torque_direction"] == s["torque_direction"])
                   & (reps["phase"] == s["phase"]) & (reps["kind"] == "dynamic")
                   & ~reps["after_set"]]  # an effort after the set is not one of its reps
        sel = sel.sort_values("rep")
        assert len(sel) == 20 and s["n_repetitions"] == 20
        for col, key in (("work_j", "work_fatigue_pct"), ("work_raw_j", "work_fatigue_raw_pct")):
            w = np.abs(sel[col].to_numpy())
            first, last = w[:6].sum(), w[-6:].sum()  # thirds of 20: 6, 8, 6
            assert s[key] == pytest.approx((first - last) / first * 100, rel=1e-9)
        assert s["total_work_j"] == pytest.approx(sel["work_j"].sum())
        best = sel.loc[sel["peak_torque_nm"].idxmax()]
        assert s["best_rep"] == best["rep"]
        assert s["best_peak_torque_nm"] == pytest.approx(best["peak_torque_nm"])
    # a 180 °/s set fatigues: the work of its last third is below its first's
    assert all(s["work_fatigue_pct"] > 5 for s in res.summary["sets"])
    # every repetition reaches 180 °/s after a start, within its movement
    acc = reps.loc[~reps["after_set"], "acceleration_time_s"].to_numpy()
    assert np.all(np.isfinite(acc)) and np.all(acc >= 0)
    in_set = reps[~reps["after_set"]]
    assert np.all(acc < (in_set["end_s"] - in_set["start_s"]).to_numpy())


def test_sets_on_the_command_line(tmp_path, capsys):
    from _cli import run

    path, truth = _series(tmp_path)
    code, out, err = run(["apply", path, "--E", "0", "--phi-deg", "0", "--arm-length-cm", "40",
                          "--out", f"{tmp_path}/out/", "--json"], capsys)
    assert code == 0, err

    def no_nan(x):
        raise AssertionError(f"{x} in the JSON")

    doc = json.loads(out, parse_constant=no_nan)
    assert [s["n_repetitions"] for s in doc["sets"]] == [N_REPS, N_REPS]
    a = 1.0 - DECLINE * np.arange(N_REPS)
    k = N_REPS // 3
    assert doc["sets"][0]["work_fatigue_pct"] == pytest.approx(
        (a[:k].sum() - a[-k:].sum()) / a[:k].sum() * 100, abs=0.3)
    code, out, err = run(["apply", path, "--E", "0", "--phi-deg", "0", "--arm-length-cm", "40",
                          "--out", f"{tmp_path}/out2/"], capsys)
    assert code == 0, err
    lines = [ln for ln in out.splitlines() if ln.startswith("set ")]
    assert len(lines) == 2 and all(f"{N_REPS} rep(s)" in ln and "work fatigue" in ln
                                   for ln in lines)
    # the sidecar of the repetition table holds the sets too
    side = json.loads((tmp_path / "out2" / "series_60dps_corrected_reps.csv.provenance.json")
                      .read_text(encoding="utf-8"))
    prov = side.get("provenance", side)
    assert [s["n_repetitions"] for s in prov["sets"]] == [N_REPS, N_REPS]
