"""Repetition and phase segmentation, with and without the file's markers."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.pipeline import correct_session
from isocorrect.segment import segment
from isocorrect.signal.smooth import peak_smooth
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.io.session import session_from_frame
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session
from isocorrect.units import DEG

M = Model("offset", E=0.08, phi_deg=95, arm_length_m=0.4)


def _df(**kw):
    base = dict(speeds_dps=[90.0], torques_nm=[100.0], profile="physiological",
                contraction="con-ecc", reps=3, noise_nm=0.8, seed=4)
    base.update(kw)
    return simulate_session(M, SimulationSpec(**base))


def test_without_markers_movements_reps_and_phases_match_the_truth():
    df = _df()
    c = df["reference_torque_nm"].to_numpy() + 0.8 * np.random.default_rng(0).standard_normal(len(df))
    seg = segment(df["time_s"], df["velocity_deg_s"].to_numpy() * DEG, c, {}, noise_nm=0.8)
    # con-ecc, 3 reps: two sets of 3 cycles, each cycle two movements
    assert seg.n_movements == 12
    assert seg.method == "velocity and torque"
    assert sorted(set(seg.movement_rep)) == list(range(1, 7))
    true_phase = df["phase"].to_numpy()
    active = np.isin(true_phase, ["con", "ecc"]) & (np.abs(df["reference_torque_nm"]) > 10)
    agree = np.mean(seg.phase[active] == true_phase[active])
    assert agree > 0.99
    # directions alternate with the motion
    move_sign = np.sign(df["velocity_deg_s"].to_numpy()[seg.starts + 5])
    assert set(move_sign) == {-1.0, 1.0}


def test_markers_from_the_file_are_used():
    df = _df(noise_nm=0.0)
    s = session_from_frame(df)
    res = correct_session(s, M, Uncertainty(noise_nm=0.0))
    assert res.summary["segmentation"].startswith("file markers")
    assert sorted(set(res.reps["rep"])) == sorted(set(df.loc[df["rep"] > 0, "rep"]))
    # movement-index markers (0-based, −1 before the first): two movements per repetition
    s2 = session_from_frame(df.drop(columns=["rep", "phase"]))
    moving = np.abs(df["velocity_deg_s"].to_numpy()) > 1e-9
    idx = np.cumsum(np.r_[moving[0], moving[1:] & ~moving[:-1]]) - 1
    s2.extra = {"rep_marker": idx}
    seg = segment(s2.time_s, s2.alpha_dot_rad_s, df["reference_torque_nm"].to_numpy(), s2.extra)
    assert seg.method == "file markers"
    assert sorted(set(seg.movement_rep)) == list(range(1, 7))


def test_isometric_holds_are_contractions():
    df = simulate_session(M, SimulationSpec(protocol="isometric", n_angles=4, torques_nm=[80.0],
                                            reps=1, noise_nm=0.3, seed=1))
    s = session_from_frame(df.drop(columns=["rep", "phase"]))
    res = correct_session(s, M, Uncertainty(noise_nm=0.3))
    reps = res.reps
    assert len(reps) == 4 and set(reps["kind"]) == {"iso"} and set(reps["phase"]) == {"iso"}
    assert reps["work_j"].isna().all()
    # true peak: 80 N·m times the profile at each angle (constant profile: 80); the peak
    # reported is the largest recorded sample, raised by the noise (0.3 N·m) on a plateau
    assert np.all(reps["peak_torque_nm"] > 80.0) and np.all(reps["peak_torque_nm"] < 80.0 + 6 * 0.3)
    c = res.samples["torque_corrected_nm"].to_numpy()
    for _, row in reps.iterrows():  # the largest sample of the corrected curve in the hold
        sel = (res.samples["time_s"] >= row["start_s"]) & (res.samples["time_s"] <= row["end_s"])
        assert row["peak_torque_nm"] == pytest.approx(np.max(c[sel.to_numpy()]), abs=1e-6)


def test_no_movement_gives_a_warning_not_an_error():
    df = _df(noise_nm=0.0)
    df = df.assign(torque_nm=0.0, reference_torque_nm=0.0, velocity_deg_s=0.0,
                   angle_deg=-45.0).drop(columns=["rep", "phase"])
    res = correct_session(session_from_frame(df), M, Uncertainty(noise_nm=0.0))
    assert len(res.reps) == 0
    assert any("no repetition" in w for w in res.summary["warnings"])


def test_peak_smooth_keeps_a_cubic_exactly():
    x = np.linspace(-1, 1, 201)
    y = 3 - 2 * x ** 2 + 0.5 * x ** 3
    np.testing.assert_allclose(peak_smooth(y, 11)[10:-10], y[10:-10], atol=1e-12)
