"""Isometric tables need no time column: read sample by sample without a sampling rate.

Isometric sessions of the project's simulator (holds at several angles, with and without
the moves between them, with and without a velocity column) are written without their time
column. Without a rate the table is read with sample indices: one warning says what a
sampling rate would give, and what is in seconds (time to peak, rates of torque
development, durations, the noise's corner) is left empty, while the corrected torque,
peaks, gravity and ``estimate-offset`` on the holds hold the simulator's truth. With a rate,
time is built from it. A table whose arm moves still needs a rate, and every command's
error names the option it has for it (or the time column, for apply).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from isocorrect.correct.pipeline import correct_session
from isocorrect.correct.uncertainty import Uncertainty
from isocorrect.errors import InputError
from isocorrect.io.readers import read_session
from isocorrect.io.session import angle_is_held
from isocorrect.physics.model import Model
from isocorrect.physics.simulation import SimulationSpec, simulate_session
from tests._cli import run

TRUTH = dict(E=0.07, phi_deg=95.0, arm_length_m=0.4)
GRAVITY = dict(limb_mass_kg=4.0, limb_com_m=0.2, gravity_model="none")


def _frame(seed, effects="offset", n_angles=4, **params):
    model = Model(effects, **TRUTH, **params)
    return model, simulate_session(model, SimulationSpec(
        protocol="isometric", n_angles=n_angles, hold_s=1.5, noise_nm=0.4, seed=seed))


def _write(df, path, keep=("angle_deg", "torque_nm")):
    df[list(keep)].to_csv(path, index=False)
    return path


@pytest.mark.parametrize("keep", [("angle_deg", "torque_nm"),
                                  ("angle_deg", "velocity_deg_s", "torque_nm"),
                                  ("angle_deg", "torque_nm", "reference_torque_nm")])
def test_an_isometric_table_is_read_sample_by_sample(tmp_path, keep):
    _, df = _frame(3)
    s = read_session(_write(df, tmp_path / "iso.csv", keep))
    assert not s.time_known and math.isnan(s.sampling_rate_hz)
    assert len(s) == len(df)
    timed = [w for w in s.warnings if "sampling rate" in w]
    assert len(timed) == 1 and "`fs_hz`" in timed[0] and "time to peak" in timed[0]
    # with a rate, time is built from it (as before)
    s2 = read_session(tmp_path / "iso.csv", fs_hz=100.0)
    assert s2.time_known
    np.testing.assert_allclose(s2.time_s, np.arange(len(df)) / 100.0)


def test_a_moving_table_without_time_still_needs_a_rate(tmp_path):
    df = simulate_session(Model("offset", **TRUTH), SimulationSpec(speeds_dps=[60, 180],
                                                                    reps=2, seed=4))
    with pytest.raises(InputError, match="`fs_hz`") as err:
        read_session(_write(df, tmp_path / "kin.csv"))
    assert err.value.param == "fs_hz" and "moves" in str(err.value)


@settings(max_examples=30, deadline=None)
@given(fs=st.sampled_from([100.0, 200.0, 1000.0]), speed=st.floats(1.0, 400.0),
       span=st.floats(10.0, 120.0), sweeps=st.integers(1, 6))
@example(fs=100.0, speed=200.0, span=10.0, sweeps=4)  # sweeps of 5 samples: shorter than a filter
def test_a_sweep_is_never_taken_for_holds(fs, speed, span, sweeps):
    """Back and forth sweeps at any speed and rate (the time unknown, so only the angle's
    shape tells): never held."""
    one = np.arange(0.0, span, speed / fs)
    angle = np.concatenate([one if k % 2 == 0 else one[::-1] for k in range(sweeps)])
    assert not angle_is_held(angle)


@settings(max_examples=30, deadline=None)
@given(n_holds=st.integers(1, 8), hold_n=st.integers(200, 3000), jitter=st.floats(0.0, 0.3),
       move_share=st.floats(0.0, 0.03), seed=st.integers(0, 1000))
# two holds 0.74° apart (closer than a hold's width), and holds whose jitter breaks them up
@example(n_holds=3, hold_n=200, jitter=0.0, move_share=0.0, seed=8)
@example(n_holds=8, hold_n=1550, jitter=0.234375, move_share=0.015625, seed=324)
def test_holds_with_jitter_and_short_moves_are_held(n_holds, hold_n, jitter, move_share, seed):
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(-90.0, 0.0, n_holds))
    parts = []
    for k, a in enumerate(angles):
        parts.append(a + jitter * rng.standard_normal(hold_n))
        if k + 1 < n_holds:  # the move to the next hold
            parts.append(np.linspace(a, angles[k + 1], int(move_share * hold_n) + 2)[1:-1])
    assert angle_is_held(np.concatenate(parts))


@pytest.mark.parametrize("seed", [5, 6])
def test_apply_corrects_holds_without_time(tmp_path, seed):
    """Corrected torque (offset and the limb's weight) holds the true muscle torque as with
    the rate; what is in seconds is empty."""
    model, df = _frame(seed, "offset+gravity", **GRAVITY)
    s = read_session(_write(df, tmp_path / "iso.csv"))
    res = correct_session(s, model, Uncertainty())
    truth = df["reference_torque_nm"].to_numpy()
    c = res.columns
    inside = np.mean((c["torque_lo_nm"] <= truth) & (truth <= c["torque_hi_nm"]))
    assert 0.93 <= inside <= 0.97, inside
    assert np.all(np.isnan(c["time_s"]))
    reps = res.reps
    assert len(reps) >= 4
    for key in ("time_to_peak_s", "rfd_0_100_nm_s", "start_s", "end_s", "power_w"):
        assert reps[key].isna().all(), key
    assert res.summary["uncertainty"]["noise_nm"] == pytest.approx(0.4, rel=0.15)
    # each hold's peak within its bounds of the true peak, and as found with the rate
    timed = correct_session(read_session(tmp_path / "iso.csv", fs_hz=100.0), model,
                            Uncertainty())
    np.testing.assert_allclose(c["torque_corrected_nm"], timed.columns["torque_corrected_nm"])
    np.testing.assert_allclose(reps["peak_torque_nm"], timed.reps["peak_torque_nm"], rtol=0.02)
    mov = c["movement"]
    hits = [row["peak_torque_lo_nm"] <= np.max(np.abs(truth[mov == row["movement"]]))
            <= row["peak_torque_hi_nm"] for _, row in reps.iterrows()]
    assert np.mean(hits) >= 0.75


def test_the_commands_read_holds_without_time(tmp_path, capsys):
    model, df = _frame(7, n_angles=5)
    f = _write(df, tmp_path / "cal.csv", ("angle_deg", "torque_nm", "reference_torque_nm"))
    code, out, err = run(["inspect", f], capsys)
    assert code == 0 and "sample by sample" in out, err
    code, out, err = run(["apply", f, "--E", "0.07", "--phi-deg", "95", "--arm-length-cm", "40",
                          "-o", tmp_path / "o.csv"], capsys)
    assert code == 0, err
    reps = pd.read_csv(tmp_path / "o_reps.csv")
    assert reps["peak_torque_nm"].notna().all() and reps["time_to_peak_s"].isna().all()
    code, out, err = run(["estimate-offset", f, "--arm-length-cm", "40", "--json",
                          "-o", tmp_path / "cal.toml"], capsys)
    assert code == 0, err
    cal = json.loads(out)
    assert abs(cal["E"] - TRUTH["E"]) <= 3 * cal["E_se"], cal
    assert abs(cal["phi_deg"] - TRUTH["phi_deg"]) <= 3 * cal["phi_se_deg"], cal
    code, out, err = run(["compare", f, "--arm-length-cm", "40"], capsys)
    assert code == 0, err


@pytest.mark.parametrize("command, option", [
    (["inspect"], "--fs"), (["compare", "--arm-length-cm", "40"], "--fs"),
    (["diagnose", "--arm-length-cm", "40"], "--fs"),
    (["estimate-offset", "--arm-length-cm", "40"], "--fs"),
    (["apply", "--E", "0.07", "--phi-deg", "95", "--arm-length-cm", "40"], "--column time=NAME")])
def test_a_moving_table_names_each_commands_option(tmp_path, capsys, command, option):
    df = simulate_session(Model("offset", **TRUTH), SimulationSpec(speeds_dps=[60], reps=2,
                                                                    seed=8))
    f = _write(df, tmp_path / "kin.csv", ("angle_deg", "torque_nm", "reference_torque_nm"))
    code, out, err = run([command[0], f, *command[1:], *(["-o", tmp_path / "o.csv"]
                                                          if command[0] == "apply" else [])],
                         capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 1 and len(lines) == 1, err
    assert option in lines[0] and "fs_hz" not in lines[0], lines[0]
