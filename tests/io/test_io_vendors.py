"""Real Cybex/HUMAC and CON-TREX exports, checked against an independent reading in the test.

The files sit in ../shared/data/real (never copied into the project); the tests skip when the
folder is absent unless ISOCORRECT_REQUIRE_REAL_DATA=1.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from isocorrect.io.readers import detect_dialect, read_session

FT_LBF_NM = 0.3048 * 0.45359237 * 9.80665  # from the definitions of ft, lb and g


def _cybex_rows(path):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], rows[1:]
    assert all(float(data[-1][k] or 0) == 0 for k in (0, 2, 3, 4))  # the all-zero end row
    return header, data[:-1]


@pytest.mark.parametrize("fname,dialect,reps", [
    ("CRC 10_38_18 AM 60 4 Right 10.csv", "cybex-5col", 4),
    ("Tim 10_59_09 AM 60 5 Left 1.csv", "cybex-16col", 5),
])
def test_cybex_peak_per_movement_matches_independent_reading(real_data, fname, dialect, reps):
    path = real_data / "cybex" / fname
    before = path.read_bytes()
    header, data = _cybex_rows(path)
    s = read_session(path)
    assert path.read_bytes() == before
    assert detect_dialect(path) == dialect and s.dialect == dialect
    assert len(s) == len(data)
    assert s.sampling_rate_hz == pytest.approx(100.0, rel=1e-6)
    factor = FT_LBF_NM if "Foot-Pounds" in header[3] else 1.0
    status = np.array([int(r[0]) for r in data])
    pos = np.array([float(r[2]) for r in data])
    trq = np.array([float(r[3]) for r in data]) * factor
    spd = np.array([float(r[4]) for r in data])
    # movements: End Pnt 0 where present, else runs of one speed sign with |speed| > 10 deg/s
    if "End Pnt 0" in header:
        move = np.array([int(r[5]) for r in data])
    else:
        sgn = np.where(np.abs(spd) > 10, np.sign(spd), 0)
        move = np.full(len(data), -1)
        k, last = -1, 0
        for i, g in enumerate(sgn):
            if g != 0 and g != last:
                k += 1
                last = g
            move[i] = k
    n_checked = 0
    for m in np.unique(move[move >= 0]):
        rows = np.flatnonzero((move == m) & (status == 1))
        if rows.size < 20:
            continue
        i = rows[np.argmax(trq[rows])]
        # same peak, at the same sample, in the reader's output (model frame, knee)
        j = rows[np.argmax(np.abs(s.torque_nm[rows]))]
        assert j == i
        assert abs(s.torque_nm[i]) == pytest.approx(trq[i], rel=1e-12, abs=1e-12)
        assert math.degrees(s.alpha_rad[i]) == pytest.approx(-pos[i], abs=1e-9)
        assert abs(math.degrees(s.alpha_dot_rad_s[i])) == pytest.approx(abs(spd[i]), abs=1e-9)
        # direction: extension (position falling) is positive velocity and positive torque
        dpos = pos[min(i + 2, len(pos) - 1)] - pos[max(i - 2, 0)]
        if abs(dpos) > 0.5:
            assert np.sign(s.alpha_dot_rad_s[i]) == -np.sign(dpos)
            assert np.sign(s.torque_nm[i]) == -np.sign(dpos)
        n_checked += 1
    assert n_checked >= 2 * reps - 1
    assert s.frame["name"] == "knee"
    if dialect == "cybex-16col":
        assert s.metadata["repetitions"] == reps
        np.testing.assert_array_equal(s.extra["half_rep"], move)


def test_cybex_isometric_and_ft_lb_vs_nm(real_data):
    s = read_session(real_data / "cybex" / "CRC 10_38_18 AM 55 1 Right 1.csv")
    assert any("direction unknown" in w for w in s.warnings)
    assert s.torque_nm.max() > 100 and s.torque_nm.min() >= 0  # extension, positive
    assert np.degrees(s.alpha_rad).mean() == pytest.approx(-56, abs=1)
    # the same file with the torque unit overridden to ft-lb scales exactly
    s2 = read_session(real_data / "cybex" / "CRC 10_38_18 AM 55 1 Right 1.csv",
                      units={"torque": "ft-lb"})
    np.testing.assert_allclose(s2.torque_nm, s.torque_nm * FT_LBF_NM, rtol=1e-12)
    assert "Tim" not in repr(read_session(
        real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv").metadata)


def _ctm_independent(path):
    raw = path.read_bytes().decode("cp1252")
    head, data = raw.split("[data]")
    vals = np.array([[float(x) for x in ln.split("\t")] for ln in data.strip().splitlines()
                     if ln.strip()])
    assert np.all(vals[-1] == 0)
    vals = vals[:-1]
    marks = {}
    for ln in head.splitlines():
        for key in ("move 1", "move 2"):
            if ln.startswith(key + "\t"):
                marks[key] = [int(x) for x in ln.split("\t")[1:] if x.strip()]
    fs = next(float(ln.split("\t")[1]) for ln in head.splitlines()
              if ln.startswith("samplingrate"))
    return vals, marks, fs, head


@pytest.mark.parametrize("fname", ["CTM380.CTM", "CTM384.CTM", "CTM387.CTM", "CTM388.CTM",
                                   "CTM389.CTM"])
def test_contrex_peak_per_movement_matches_independent_reading(real_data, fname):
    path = real_data / "contrex" / fname
    before = path.read_bytes()
    vals, marks, fs, head = _ctm_independent(path)
    s = read_session(path)
    assert path.read_bytes() == before
    assert s.dialect == "contrex-ctm" and fs == 256
    idx = np.rint(s.time_s * fs).astype(int)  # original sample index of each session sample
    np.testing.assert_allclose(s.torque_nm, vals[idx, 0], atol=1e-12)
    starts = sorted(marks["move 1"] + marks["move 2"])
    assert s.metadata["repetitions"] == min(len(marks["move 1"]), len(marks["move 2"]))
    for a, b in zip(starts[:-1], starts[1:]):
        seg = np.arange(a, b)
        i = seg[np.argmax(np.abs(vals[seg, 0]))]
        sel = (idx >= a) & (idx < b)
        j = np.flatnonzero(sel)[np.argmax(np.abs(s.torque_nm[sel]))]
        assert idx[j] == i
        assert s.torque_nm[j] == pytest.approx(vals[i, 0], abs=1e-12)
        assert math.degrees(s.alpha_rad[j]) == pytest.approx(vals[i, 2], abs=1e-9)
        assert math.degrees(s.alpha_dot_rad_s[j]) == pytest.approx(vals[i, 1], abs=1e-9)
    assert s.gravity_corrected is False
    assert s.gravity_table is not None and len(s.gravity_table[0]) == 360
    assert "subject" not in repr(s.metadata).lower()


def test_contrex_gravity_table_flattens_the_passive_phase(real_data):
    """CTM387: a passive (CPM) extension at 30 deg/s. Removing G_erg must flatten it."""
    from isocorrect.physics.effects.gravity import table_torque

    s = read_session(real_data / "contrex" / "CTM387.CTM")
    passive = (s.extra["move"] == 1) & (np.abs(np.degrees(s.alpha_dot_rad_s) - 30) < 3)
    assert passive.sum() > 1000
    r = s.torque_nm[passive]
    g = table_torque(s.gravity_table, s.alpha_rad[passive])
    rms_raw = np.sqrt(np.mean(r ** 2))
    rms_corr = np.sqrt(np.mean((r - g) ** 2))
    rms_wrong = np.sqrt(np.mean((r + g) ** 2))
    assert rms_corr < 0.6 * rms_raw < rms_wrong
    # the limb weight pulls into flexion: G_erg negative near extension for both sides
    for f in ("CTM387.CTM", "CTM389.CTM"):
        t = read_session(real_data / "contrex" / f).gravity_table
        assert table_torque(t, np.radians([-10.0]))[0] < -10


def test_contrex_personal_only_when_asked(real_data):
    path = real_data / "contrex" / "CTM380.CTM"
    _, _, _, head = _ctm_independent(path)
    first = next(ln.split("\t")[1].strip() for ln in head.splitlines()
                 if ln.startswith("subject name first"))
    assert first
    s = read_session(path)
    assert first not in repr(s.metadata) and "personal" not in s.metadata
    s2 = read_session(path, include_personal=True)
    assert first in repr(s2.metadata["personal"])
