"""Plain CSV/TSV/Parquet reading: roles, units, delimiters, encodings, round trips, bad input."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pandas as pd
import pytest

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.readers import detect_dialect, read_session

FT_LBF = 0.3048 * 0.45359237 * 9.80665  # ft·lbf in N·m, from the definitions


def _write(tmp_path, name, text, encoding="utf-8", newline="\n"):
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode(encoding))
    return p


def _simulate(tmp_path, suffix, **kw):
    from isocorrect.cli.main import main

    out = tmp_path / f"sim{suffix}"
    args = ["simulate", "-o", str(out), "--reps", "2", "--effects", "offset+gravity",
            "--set", "E=0.08", "--set", "phi_deg=80", "--noise-nm", "0.5", "--seed", "3",
            "--contraction", "con-ecc"]
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 0
    return out


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_simulate_round_trip(tmp_path, suffix):
    path = _simulate(tmp_path, suffix)
    if suffix == ".csv":
        df = pd.read_csv(path, comment="#")
    else:
        df = pd.read_parquet(path)
    s = read_session(path)
    assert s.dialect == "simulated"
    assert s.provenance["command"] == "simulate"
    assert s.provenance["model"]["params"]["E"] == pytest.approx(0.08)
    assert s.frame["name"] == "model" and s.frame["sign"] == 1.0
    assert s.warnings == []
    rtol = 1e-9
    np.testing.assert_allclose(s.time_s, df["time_s"], rtol=rtol, atol=1e-12)
    np.testing.assert_allclose(s.alpha_rad, np.radians(df["angle_deg"]), rtol=rtol, atol=1e-12)
    np.testing.assert_allclose(s.alpha_dot_rad_s, np.radians(df["velocity_deg_s"]), rtol=rtol,
                               atol=1e-12)
    np.testing.assert_allclose(s.torque_nm, df["torque_nm"], rtol=rtol, atol=1e-12)
    np.testing.assert_allclose(s.reference_torque_nm, df["reference_torque_nm"], rtol=rtol)
    np.testing.assert_allclose(s.limb_angle_rad, np.radians(df["limb_angle_deg"]), rtol=rtol,
                               atol=1e-12)
    assert set(s.extra) >= {"set", "rep", "phase"}
    assert list(s.extra["phase"]) == list(df["phase"])
    assert s.gravity_corrected is True


def test_simulate_matches_model_in_memory(tmp_path):
    """The CSV file reproduces the simulator's frame to its 10 printed digits."""
    import isocorrect
    from isocorrect.io.write import provenance, write_table

    df = isocorrect.simulate("offset", params={"E": 0.1, "phi_deg": 90}, reps=1)
    p = tmp_path / "a.csv"
    write_table(df, p, provenance(command="simulate"), float_format="%.10g")
    s = read_session(p)
    np.testing.assert_allclose(s.torque_nm, df["torque_nm"], rtol=1e-9)
    np.testing.assert_allclose(s.alpha_rad, np.radians(df["angle_deg"]), rtol=1e-9, atol=1e-12)


def test_units_in_headers_and_ft_lb_equals_nm(tmp_path):
    t = np.arange(50) * 0.01
    ang = np.linspace(90, 10, 50)
    trq_nm = 100 * np.sin(np.linspace(0, np.pi, 50))
    vel = np.full(50, -80.0)
    a = pd.DataFrame({"Time (ms)": t * 1000, "Position(Degrees)": ang,
                      "Speed(deg/sec)": vel, "Torque [ft-lb]": trq_nm / FT_LBF})
    b = pd.DataFrame({"time_s": t, "Angle (rad)": np.radians(ang),
                      "Velocity [rad/s]": np.radians(vel), "Torque (N·m)": trq_nm})
    pa, pb = tmp_path / "a.csv", tmp_path / "b.csv"
    a.to_csv(pa, index=False, float_format="%.12g")
    b.to_csv(pb, index=False, float_format="%.12g")
    sa, sb = read_session(pa), read_session(pb)
    assert sa.units == {"time": "ms", "angle": "deg", "velocity": "deg/s", "torque": "ft·lbf"}
    assert sb.units["angle"] == "rad" and sb.units["torque"] == "N·m"
    for s in (sa, sb):
        np.testing.assert_allclose(s.torque_nm, trq_nm, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(s.time_s, t, atol=1e-12)
        np.testing.assert_allclose(s.alpha_rad, ang * math.pi / 180, rtol=1e-10)
        np.testing.assert_allclose(s.alpha_dot_rad_s, -80 * math.pi / 180, rtol=1e-10)
        assert not any("radians" in w for w in s.warnings)


def test_semicolon_decimal_comma_cp1252_crlf_bom(tmp_path):
    text = ("# lab export\n"
            "Zeit [s];Winkel [°];Drehmoment [N·m]\n"
            "0,00;-90,0;1,5\n0,01;-89,5;2,5\n0,02;-89,0;3,25\n")
    for enc, bom in (("cp1252", b""), ("utf-8", b"\xef\xbb\xbf"), ("utf-8", b"")):
        p = tmp_path / f"x_{enc}_{len(bom)}.csv"
        p.write_bytes(bom + text.replace("\n", "\r\n").encode(enc))
        s = read_session(p)
        np.testing.assert_allclose(s.torque_nm, [1.5, 2.5, 3.25])
        np.testing.assert_allclose(np.degrees(s.alpha_rad), [-90, -89.5, -89])
        # no velocity: differentiated angle, 0.5 deg per 0.01 s = 50 deg/s
        np.testing.assert_allclose(np.degrees(s.alpha_dot_rad_s), 50.0)
        assert any("velocity derived" in w for w in s.warnings)


@pytest.mark.parametrize("sep", ["\t", " ", "|"])
def test_other_delimiters(tmp_path, sep):
    lines = ["time_s angle_deg torque_nm".replace(" ", sep)]
    lines += [sep.join(f"{v:g}" for v in (i * 0.1, -i, 2 * i)) for i in range(5)]
    p = _write(tmp_path, "d.txt", "\n".join(lines) + "\n")
    s = read_session(p)
    np.testing.assert_allclose(s.torque_nm, 2 * np.arange(5))
    assert detect_dialect(p) == "plain"


def test_column_and_unit_overrides(tmp_path):
    p = _write(tmp_path, "o.csv", "t,Mz,Pos\n0,1,10\n1,2,20\n2,3,30\n")
    with pytest.raises(InputError, match="no torque column"):
        read_session(p)
    s = read_session(p, columns={"torque": "Mz", "angle": "Pos"},
                     units={"torque": "ft-lb"})
    np.testing.assert_allclose(s.torque_nm, np.array([1, 2, 3]) * FT_LBF)
    assert s.columns["torque"] == "Mz"
    with pytest.raises(ParameterError):
        read_session(p, columns={"torq": "Mz"})
    with pytest.raises(ParameterError):
        read_session(p, columns={"torque": "Mz"}, units={"torque": "deg"})
    with pytest.raises(InputError, match="not in the header"):
        read_session(p, columns={"torque": "Nope"})


def test_angle_frame_knee_maps_sign_and_torque(tmp_path):
    # knee flexion 90 -> 0 (extending) at 90 deg/s with extension torque written positive
    # in the flexion sense (i.e. as -|T|: pushes flexion down)
    p = _write(tmp_path, "k.csv", "time_s,flexion_deg,velocity_deg_s,torque_nm\n"
               "0,90,-90,-40\n0.5,45,-90,-50\n1,0,-90,-30\n")
    s = read_session(p, columns={"angle": "flexion_deg"}, angle_frame="knee")
    np.testing.assert_allclose(np.degrees(s.alpha_rad), [-90, -45, 0])
    np.testing.assert_allclose(np.degrees(s.alpha_dot_rad_s), 90)
    np.testing.assert_allclose(s.torque_nm, [40, 50, 30])
    assert s.frame["name"] == "knee" and s.frame["sign"] == -1.0
    s2 = read_session(p, columns={"angle": "flexion_deg"}, angle_frame="-1,0")
    np.testing.assert_allclose(s2.alpha_rad, s.alpha_rad)
    assert s2.frame["name"] == "custom"


def test_time_missing_needs_fs(tmp_path):
    p = _write(tmp_path, "n.csv", "angle_deg,torque_nm\n1,2\n2,3\n3,4\n")
    with pytest.raises(InputError, match="`fs_hz`"):
        read_session(p)
    s = read_session(p, fs_hz=200)
    np.testing.assert_allclose(s.time_s, [0, 0.005, 0.01])


def test_radians_in_degree_column_warns(tmp_path):
    ang = np.linspace(-1.5, 0, 20)
    df = pd.DataFrame({"time_s": np.arange(20) * 0.01, "angle_deg": ang,
                       "torque_nm": np.ones(20)})
    p = tmp_path / "r.csv"
    df.to_csv(p, index=False)
    s = read_session(p)
    assert any("radians" in w for w in s.warnings)


BAD = {
    "empty.csv": ("", "empty"),
    "blank.csv": ("\n\n  \n", "empty"),
    "header_only.csv": ("time_s,angle_deg,torque_nm\n", "no data rows"),
    "no_torque.csv": ("time_s,angle_deg,foo\n0,1,2\n1,2,3\n", "no torque column"),
    "dup_time.csv": ("time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n0.1,3,4\n", "duplicated"),
    "dec_time.csv": ("time_s,angle_deg,torque_nm\n0,1,2\n0.2,2,3\n0.1,3,4\n", "decreasing"),
    "nan_run.csv": ("time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,nan\n0.2,3,nan\n0.3,3,1\n",
                    "not finite"),
    "inf.csv": ("time_s,angle_deg,torque_nm\n0,1,2\n0.1,inf,3\n", "not finite"),
    "numbers_only.csv": ("0,1,2\n1,2,3\n", "no header"),
    "truncated.csv": ("time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n0.2,3\n", "truncated"),
}


@pytest.mark.parametrize("fname", sorted(BAD))
def test_bad_inputs_raise_one_line_naming_file(tmp_path, fname):
    text, needle = BAD[fname]
    p = _write(tmp_path, fname, text)
    before = p.read_bytes()
    with pytest.raises(InputError) as e:
        read_session(p)
    msg = str(e.value)
    assert "\n" not in msg
    assert str(p) in msg
    assert needle in msg
    assert p.read_bytes() == before


def test_non_numeric_cell_names_line_and_column(tmp_path):
    p = _write(tmp_path, "c.csv", "# comment\ntime_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n"
               "0.2,abc,4\n0.3,3,4\n")
    with pytest.raises(InputError) as e:
        read_session(p)
    assert e.value.line == 5 and e.value.column == 2
    assert f"{p}:5:2:" in str(e.value)
    # the cell's shape, not its text (which may be a personal word)
    assert "abc" not in str(e.value) and "3 characters, with letters" in str(e.value)


def test_binary_garbage(tmp_path):
    p = tmp_path / "g.csv"
    p.write_bytes(bytes(range(256)) * 20)
    with pytest.raises(InputError, match="binary"):
        read_session(p)
    p2 = tmp_path / "g2.csv"
    p2.write_bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(InputError):
        read_session(p2)


def test_unknown_unit_in_header_is_refused(tmp_path):
    p = _write(tmp_path, "u.csv", "time_s,angle_deg,Torque [kgm]\n0,1,2\n1,2,3\n")
    with pytest.raises(InputError, match="unknown unit in the header of column"):
        read_session(p)
    s = read_session(p, units={"torque": "N·m"})
    np.testing.assert_allclose(s.torque_nm, [2, 3])


def test_stdin_and_hash(tmp_path, monkeypatch):
    import io
    import sys

    data = b"time_s,angle_deg,torque_nm\n0,1,2\n1,2,3\n"
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))
    s = read_session("-")
    assert s.sha256 == hashlib.sha256(data).hexdigest()
    np.testing.assert_allclose(s.torque_nm, [2, 3])


def test_preamble_is_skipped_and_not_kept(tmp_path):
    p = _write(tmp_path, "pre.csv", "Subject: Jane Example\nDate: 2024-01-01\n"
               "time_s,angle_deg,torque_nm\n0,1,2\n1,2,3\n")
    s = read_session(p)
    np.testing.assert_allclose(s.torque_nm, [2, 3])
    assert "Jane" not in repr(s.metadata) and "Jane" not in repr(s.extra)


_TABLE = "time_s,angle_deg,torque_nm\n0,1,2\n0.1,2,3\n0.2,3,4\n0.3,4,5\n0.4,5,6\n"


@pytest.mark.parametrize("preamble", [
    "Name: Jane Doe\nWeight: 72 kg\n",          # whitespace-split lines of equal length
    "Session 2 of 3\nWeight: 72 kg\n",
    "Session 2 of 3\n",
    "Name: Jane Doe\nWeight: 72 kg\nHeight: 180 cm\nAge: 40 years\n",
    "Name:\tJane Doe\nWeight:\t72\n",            # key<TAB>value lines
    "Name; Jane Doe\nWeight; 72\n",
])
def test_preamble_of_words_and_numbers_is_not_the_header(tmp_path, preamble):
    p = _write(tmp_path, "pre.csv", preamble + _TABLE)
    s = read_session(p)
    np.testing.assert_allclose(s.time_s, [0, 0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(s.torque_nm, [2, 3, 4, 5, 6])
    assert s.columns["torque"] == "torque_nm"
    text = repr(s.metadata) + repr(s.extra) + repr(s.warnings) + repr(s.provenance)
    assert "Jane" not in text and "72" not in text and "Session" not in text


def test_whitespace_table_after_a_preamble(tmp_path):
    p = _write(tmp_path, "ws.txt", "Name: Jane Doe\nWeight: 72 kg\n"
               "time_s  angle_deg  torque_nm\n0 1 2\n0.1 2 3\n0.2 3 4\n")
    s = read_session(p)
    np.testing.assert_allclose(s.torque_nm, [2, 3, 4])
    assert "Jane" not in repr(s.metadata) + repr(s.extra)


def test_whitespace_header_with_spaced_names_still_read(tmp_path):
    p = _write(tmp_path, "ws2.txt", "Time (s)   Angle (deg)   Torque (Nm)\n0 1 2\n0.1 2 3\n"
               "0.2 3 4\n")
    s = read_session(p)
    np.testing.assert_allclose(s.torque_nm, [2, 3, 4])
    assert s.columns["angle"] == "Angle (deg)"


@pytest.mark.parametrize("text", [
    "Dear colleague,\nplease find the session attached.\n",
    "Dear colleague,\nplease find the session attached.\nBest regards,\nthe lab\n",
])
def test_text_without_numbers_is_not_a_table(tmp_path, text):
    p = _write(tmp_path, "letter.txt", text)
    with pytest.raises(InputError) as e:
        read_session(p)
    msg = str(e.value)
    assert "no table of numbers found" in msg and "not a dynamometer export" in msg
    assert msg.startswith(f"{p}:") and "\n" not in msg
    assert "Dear" not in msg and "colleague" not in msg


def test_overlong_cell_is_one_line_error_not_a_crash(tmp_path):
    big = "a" * 200_000  # over the csv module's field size limit
    rows = "".join(f"0.{i},1,2\n" for i in range(1, 8))
    p = _write(tmp_path, "long.csv", f"time_s,angle_deg,torque_nm\n{rows}0.8,\"{big},2\n0.9,1,2\n")
    with pytest.raises(InputError) as e:
        read_session(p)
    assert e.value.line == 9 and "cannot split this line" in str(e.value)
    assert big not in str(e.value)
