"""Movements, phases and ratios on the real exports in ../shared/data/real (checked
against each file's own protocol and markers), and the Cybex unit error."""

from __future__ import annotations

import numpy as np
import pytest

from isocorrect.correct.apply import ApplySettings, correct_file, load_session
from isocorrect.correct.reps import segment
from isocorrect.errors import ParameterError

SETTINGS = ApplySettings(params={"E": 0.075, "phi_deg": 100.0, "arm_length_m": 0.40})

#: file → (movements, repetitions, programmed speeds) from its protocol and markers
PROTOCOLS = {
    "contrex/CTM380.CTM": (6, 3, {60.0}),      # con/con 60/60, 3 repetitions
    "contrex/CTM384.CTM": (4, 2, {30.0}),      # ecc/ecc 30/30, 2 repetitions
    "contrex/CTM387.CTM": (6, 3, {30.0, 300.0}),  # CPM/ecc 30/300, 3 repetitions
    "contrex/CTM388.CTM": (40, 20, {180.0}),   # con/con 180/180, 20 repetitions
    "contrex/CTM389.CTM": (20, 10, {60.0}),    # con/con 60/60, 10 repetitions
    "cybex/CRC 10_38_18 AM 60 4 Right 10.csv": (4, 4, {60.0}),  # 4 extensions, fast returns
    "cybex/Tim 10_59_09 AM 60 5 Left 1.csv": (10, 5, {60.0}),   # 5 extension/flexion cycles
}


@pytest.fixture(scope="module")
def results():
    from conftest import real_data_dir

    root = real_data_dir()
    return {name: correct_file(root / name, SETTINGS) for name in PROTOCOLS}


@pytest.mark.parametrize("name", list(PROTOCOLS))
def test_movement_count_matches_the_protocol(results, name):
    n_mov, n_rep, speeds = PROTOCOLS[name]
    res = results[name]
    every = res.reps
    reps = every[~every["after_set"]]  # the set's own movements
    assert len(reps) == n_mov, reps[["rep", "torque_direction", "phase", "speed_dps"]]
    # what follows the set is scored only as an effort: half the set's peak in its direction
    for _, r in every[every["after_set"]].iterrows():
        same = reps[reps["motion_direction"] == r["motion_direction"]]
        assert r["peak_torque_raw_nm"] >= 0.5 * same["peak_torque_raw_nm"].median()
        assert r["rep"] == n_rep + 1
    assert reps["rep"].nunique() == n_rep
    assert set(reps["kind"]) == {"dynamic"}  # no isometric contraction in a dynamic file
    # every movement runs at one of the programmed speeds (measured within 8 %)
    for v in reps["measured_speed_dps"]:
        assert min(abs(v - s) / s for s in speeds) < 0.08, v
    for r in res.summary["ratios"]:
        assert r["speed_dps"] in speeds and r["speed_dps"] > 0
        assert r["cw_phase"] == r["ccw_phase"]


def test_cpm_eccentric_protocol_sweeps_whole_and_no_made_up_ratio(results):
    reps = results["contrex/CTM387.CTM"].reps
    slow = reps[reps["measured_speed_dps"] < 100]
    fast = reps[reps["measured_speed_dps"] > 100]
    assert len(slow) == 3 and len(fast) == 3
    # one passive 30 °/s sweep over the whole range (≈ 81° in ≈ 2.7 s), not ~11 pieces
    np.testing.assert_allclose(slow["end_s"] - slow["start_s"], 81.0 / 30.0, rtol=0.1)
    assert (slow["motion_direction"] == "ccw").all() and (fast["motion_direction"] == "cw").all()
    # the 300 °/s flexions are eccentric: extensor (ccw) torque against cw motion
    assert (fast["phase"] == "ecc").all() and (fast["torque_direction"] == "ccw").all()
    # the passive sweeps pair with nothing: no flexor/extensor ratio in this protocol
    assert results["contrex/CTM387.CTM"].summary["ratios"] == []


def test_programmed_modes_from_the_file_mark_the_passive_sweeps(real_data):
    s = load_session(real_data / "contrex" / "CTM387.CTM")
    model = SETTINGS.model_for(s)
    c = model.inverse(s.kinematics(), s.torque_nm)
    seg = segment(s.time_s, s.alpha_dot_rad_s, c, s.extra, noise_nm=0.4, metadata=s.metadata)
    assert seg.n_movements == 6
    assert list(seg.mode) == ["passive", "ecc"] * 3
    assert list(seg.programmed_speed_dps) == [30.0, 300.0] * 3


def test_eccentric_protocol_directions(results):
    reps = results["contrex/CTM384.CTM"].reps
    assert (reps["phase"] == "ecc").all()
    assert (reps["torque_direction"] != reps["motion_direction"]).all()
    (r,) = results["contrex/CTM384.CTM"].summary["ratios"]
    assert r["speed_dps"] == 30.0 and r["cw_phase"] == "ecc"


def test_cybex_fast_returns_are_returns(results):
    res = results["cybex/CRC 10_38_18 AM 60 4 Right 10.csv"]
    reps = res.reps
    assert (reps["torque_direction"] == "ccw").all() and (reps["phase"] == "con").all()
    assert (reps["programmed_speed_dps"] == 60.0).all()
    phase = np.asarray(res.columns["phase"])
    vel = np.asarray(res.columns["velocity_deg_s"])
    ret = phase == "return"
    # the four returns at about 175 °/s, in the per-sample table only
    starts = np.flatnonzero(ret[1:] & ~ret[:-1]) + 1
    assert starts.size == 4
    assert np.all(vel[ret] < 0) and np.percentile(-vel[ret], 90) > 150
    assert np.all(np.asarray(res.columns["movement"])[ret] == 0)
    assert any("return" in n for n in res.summary["notes"])
    assert res.summary["ratios"] == []  # only extensions are test movements


def test_cybex_programmed_speed_from_the_file_name(real_data):
    s = load_session(real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv")
    assert s.metadata["speeds_dps"] == [60.0]
    iso = load_session(real_data / "cybex" / "CRC 10_38_18 AM 55 1 Right 1.csv")
    assert "speeds_dps" not in iso.metadata  # 55 is the angle of an isometric test
    res = correct_file(real_data / "cybex" / "CRC 10_38_18 AM 55 1 Right 1.csv", SETTINGS)
    assert list(res.reps["kind"]) == ["iso"]


def test_unknown_cybex_unit_names_the_accepted_ones(real_data):
    f = real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv"
    with pytest.raises(ParameterError) as e:
        load_session(f, units={"torque": "furlong"})
    msg = str(e.value)
    assert "\n" not in msg and "furlong" in msg and "N·m" in msg and "ft·lbf" in msg


_CRC_HEADER = '"Status","Time(Seconds)","Position(Degrees)","Torque(Newton-Meters)","Speed(deg/sec)"'


def _crc_file(path):
    t = np.arange(0, 3.0, 0.01)
    speed = 60.0 * np.sin(2 * np.pi * t / 3.0)
    pos = 90.0 - np.cumsum(speed) * 0.01
    rows = [_CRC_HEADER] + [f'"1","{a:.2f}","{p:.1f}","{abs(50 * s / 60):.1f}","{s:.1f}"'
                            for a, p, s in zip(t, pos, speed)] + ['"0","0","0","0","0"']
    path.write_text("\n".join(rows) + "\n")
    return path


def test_unknown_unit_is_one_line_and_exit_2(tmp_path, capsys):
    from isocorrect.cli.main import main

    f = _crc_file(tmp_path / "X 10_00_00 AM 60 1 Right 1.csv")
    with pytest.raises(ParameterError, match="accepted: N·m"):
        load_session(f, units={"torque": "furlong"})
    with pytest.raises(ParameterError, match="only the torque unit"):
        load_session(f, units={"time": "ms"})
    assert load_session(f, units={"torque": "ft-lb"}).units["torque"] == "ft·lbf"
    try:
        code = main(["apply", str(f), "--E", "0.05", "--arm-length-cm", "40", "--phi-deg", "90",
                     "--unit", "torque=furlong", "--out", str(tmp_path / "o") + "/"])
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "furlong" in err and "KeyError" not in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_passive_sweeps_report_no_work_rather_than_zero(results):
    # CTM387: the machine moves the limb one way (CPM 30 °/s): there is no muscle work to
    # report; a "0.0 J" would read as a measured zero
    reps = results["contrex/CTM387.CTM"].reps
    passive = reps["phase"] == "passive"
    assert passive.sum() == 3
    for col in ("work_raw_j", "work_j", "work_lo_j", "work_hi_j"):
        assert reps.loc[passive, col].isna().all(), col
        assert np.isfinite(reps.loc[~passive, col]).all(), col
