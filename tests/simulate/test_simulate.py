"""The virtual ergometer: protocols, reproducibility, recorded truth."""

import hashlib
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import isocorrect as ic
from isocorrect import Kinematics, Model
from isocorrect.io.write import read_provenance
from isocorrect.physics.simulation import SimulationSpec, simulate_session

COLUMNS = ["time_s", "angle_deg", "velocity_deg_s", "torque_nm", "reference_torque_nm",
           "limb_angle_deg"]


def cli(args):
    return subprocess.run([sys.executable, "-m", "isocorrect", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.slow
def test_same_seed_same_file_and_parameters_recorded(tmp_path):
    args = ["simulate", "--effects", "offset,strap,friction", "--set", "E=0.1", "--set",
            "strap_k_n_per_m=500", "--set", "friction_coef=0.3", "--noise-nm", "0.5",
            "--lowpass-hz", "11", "--seed", "7", "--speed-dps", "60", "--speed-dps", "180"]
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for out, seed in ((a, "7"), (b, "7"), (c, "8")):
        res = cli([*args[:-6], "--seed", seed, *args[-4:], "-o", str(out)])
        assert res.returncode == 0, res.stderr
    digest = [hashlib.sha256(p.read_bytes()).hexdigest() for p in (a, b, c)]
    assert digest[0] == digest[1] != digest[2]
    prov = read_provenance(a)
    assert prov["model"]["effects"] == ["offset", "strap", "friction"]
    assert prov["model"]["params"]["strap_k_n_per_m"] == 500
    assert prov["simulation"]["seed"] == 7 and prov["simulation"]["speeds_dps"] == [60, 180]
    df = pd.read_csv(a, comment="#")
    assert set(COLUMNS) <= set(df.columns)
    assert set(df.speed_dps.unique()) >= {60.0, 180.0}


def test_parquet_output_carries_provenance(tmp_path):
    out = tmp_path / "s.parquet"
    res = cli(["simulate", "--set", "E=0.05", "-o", str(out)])
    assert res.returncode == 0, res.stderr
    df = pd.read_parquet(out)
    assert set(COLUMNS) <= set(df.columns)
    assert read_provenance(out)["model"]["params"]["E"] == 0.05


def test_reading_is_the_forward_model_of_the_recorded_truth():
    model = Model("offset+gravity+inertia", E=0.08, phi_deg=110, limb_mass_kg=4.0,
                  limb_inertia_kgm2=0.3)
    df = simulate_session(model, SimulationSpec(protocol="isokinetic", speeds_dps=[90],
                                                torques_nm=[40], reps=2))
    t = df.time_s.to_numpy()
    alpha = np.deg2rad(df.angle_deg.to_numpy())
    # the recorded velocity and acceleration are the derivatives of the recorded angle
    assert np.allclose(np.gradient(alpha, t), np.deg2rad(df.velocity_deg_s), atol=0.02)
    kin = Kinematics(alpha, np.deg2rad(df.velocity_deg_s), np.deg2rad(df.acceleration_deg_s2))
    assert np.allclose(model.forward(kin, df.reference_torque_nm.to_numpy()), df.torque_nm)
    beta = np.arctan2(np.sin(alpha) - 0.08 * np.sin(np.deg2rad(110)),
                      np.cos(alpha) - 0.08 * np.cos(np.deg2rad(110)))
    assert np.allclose(np.angle(np.exp(1j * (np.deg2rad(df.limb_angle_deg) - beta))), 0,
                       atol=1e-9)


def test_isokinetic_protocol_reaches_the_set_speed_and_range():
    df = ic.simulate("offset", params={"E": 0.1}, protocol="isokinetic", speeds_dps=[60, 240],
                     range_deg=(-100, -10), reps=3)
    assert df.angle_deg.min() == pytest.approx(-100, abs=1e-6)
    assert df.angle_deg.max() == pytest.approx(-10, abs=1e-6)
    for speed in (60, 240):
        v = df.velocity_deg_s[df.speed_dps == speed].abs()
        assert v.max() == pytest.approx(speed, rel=1e-9)
    assert df.rep.max() == 6
    # constant torque with fixed sign: concentric going up, eccentric coming down
    moving = df[df.velocity_deg_s.abs() > 1]
    assert set(moving.phase[moving.velocity_deg_s > 0]) == {"con"}
    assert set(moving.phase[moving.velocity_deg_s < 0]) == {"ecc"}


def test_isometric_protocol_holds_still_at_each_angle():
    df = ic.simulate("offset", params={"E": 0.08, "phi_deg": 110}, protocol="isometric",
                     n_angles=25, range_deg=(-100, 20), torques_nm=[20, 60, 100], reps=1,
                     hold_s=0.5, rise_s=0.2, rest_s=0.1)
    holds = df[df.phase == "iso"]
    assert holds.velocity_deg_s.abs().max() == 0
    assert holds.angle_deg.round(6).nunique() == 25
    assert sorted(holds.torque_level_nm.unique()) == [20, 60, 100]
    assert holds.reference_torque_nm.max() == pytest.approx(100, rel=1e-3)


def test_passive_sweep_has_no_muscle_torque():
    df = ic.simulate("offset+gravity", params={"E": 0.1, "limb_mass_kg": 4, "gravity_model": "none"},
                     protocol="passive", speeds_dps=[10], reps=1)
    assert np.all(df.reference_torque_nm == 0)
    assert df.torque_nm.abs().max() > 5  # the limb's weight is read


def test_noise_has_the_requested_sd_and_lowpass_colours_it():
    base = dict(protocol="isometric", n_angles=3, torques_nm=[50], reps=2, noise_nm=0.5, seed=3)
    white = ic.simulate("offset", params={"E": 0.1}, **base)
    pink = ic.simulate("offset", params={"E": 0.1}, lowpass_hz=5.0, **base)
    for df in (white, pink):
        e = (df.torque_nm - ic.simulate("offset", params={"E": 0.1},
                                        **{**base, "noise_nm": 0}).torque_nm).to_numpy()
        assert np.std(e) == pytest.approx(0.5, rel=0.05)
    def lag1(df):
        e = df.torque_nm - ic.simulate("offset", params={"E": 0.1}, **{**base, "noise_nm": 0}).torque_nm
        return np.corrcoef(e[:-1], e[1:])[0, 1]
    assert abs(lag1(white)) < 0.1 and lag1(pink) > 0.8


def test_physiological_profile_peaks_where_asked():
    df = ic.simulate("offset", params={"E": 0.0}, profile="physiological", torques_nm=[150],
                     peak_angle_deg=-30, speeds_dps=[30], reps=1, range_deg=(-90, 0))
    up = df[(df.velocity_deg_s > 29.9)]
    peak_angle = up.angle_deg[up.reference_torque_nm.idxmax()]
    assert peak_angle == pytest.approx(-30, abs=2)
    assert up.reference_torque_nm.max() == pytest.approx(150, rel=0.01)


def test_con_ecc_contraction_gives_both_modes_with_the_right_signs():
    df = ic.simulate("offset", contraction="con-ecc", torques_nm=[50], reps=1)
    moving = df[df.velocity_deg_s.abs() > 1]
    by_set = moving.groupby("set").phase.agg(lambda p: set(p))
    assert by_set.iloc[0] == {"con"} and by_set.iloc[1] == {"ecc"}


@pytest.mark.parametrize("name", ["s.xlsx", "s.tsv"])
def test_unknown_output_extension_is_refused_before_any_work(tmp_path, name):
    res = cli(["simulate", "-o", str(tmp_path / name)])
    assert res.returncode == 2 and "extension" in res.stderr
    assert not (tmp_path / name).exists()


def test_a_session_can_start_and_pause_at_rest(tmp_path):
    """--lead-s: the arm still at the start of the range with no muscle torque before the first
    movement; --rest-s: after each set. Both are rest in the phase column and in the duration."""
    spec = dict(protocol="isokinetic", speeds_dps=[180, 300], torques_nm=[100], reps=2)
    base = simulate_session(Model("offset", E=0.05), SimulationSpec(**spec))
    df = simulate_session(Model("offset", E=0.05), SimulationSpec(**spec, lead_s=2.0, rest_s=3.0))
    lead = df.iloc[:200]
    assert (lead.phase == "rest").all() and (lead.velocity_deg_s == 0).all()
    assert (lead.angle_deg == -90.0).all() and (lead.reference_torque_nm == 0).all()
    assert df.phase.iloc[200] != "rest"
    # the two sets' rests grow from 0.5 to 3 s each, and 2 s come first
    assert len(df) - len(base) == 200 + 2 * 250
    assert SimulationSpec(**spec, lead_s=2.0, rest_s=3.0).duration_s() == pytest.approx(
        len(df) / 100.0, abs=0.1)
    with pytest.raises(ic.ParameterError):
        SimulationSpec(**spec, lead_s=-1.0).check()
    out = tmp_path / "rests.csv"
    r = cli(["simulate", "--out", str(out), "--lead-s", "1.5", "--rest-s", "2", "--reps", "1"])
    assert r.returncode == 0, r.stderr
    sim = pd.read_csv(out)
    assert (sim.phase.iloc[:150] == "rest").all() and sim.phase.iloc[150] != "rest"
    assert (sim.phase.iloc[-200:] == "rest").all()
