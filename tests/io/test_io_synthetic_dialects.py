"""Biodex, IsoMed and CON-TREX layouts from small synthetic files written here; frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isocorrect.errors import InputError, ParameterError
from isocorrect.io.frames import PRESETS, AngleFrame, get_frame
from isocorrect.io.readers import detect_dialect, read_session


def _biodex_text(n=60):
    t = np.arange(n) * 10  # ms
    flex = np.linspace(90, 10, n)
    vel = np.full(n, 80.0)  # positive velocity while POS_ANAT falls (extension)
    trq = 50 + 10 * np.sin(np.linspace(0, 3, n))
    lines = ["Patient Name: Jane Example", "Joint: Knee", "Torque units: N-M", "",
             "Set Rep mSec TORQUE POSITION POS_ANAT VELOCITY"]
    for i in range(n):
        lines.append(f"1 {1 + i // 30} {t[i]:.0f} {trq[i]:.3f} {flex[i]:.2f} {flex[i]:.2f} "
                     f"{vel[i]:.1f}")
    return "\n".join(lines) + "\n", flex, trq


def test_biodex_synthetic(tmp_path):
    text, flex, trq = _biodex_text()
    p = tmp_path / "b.txt"
    p.write_text(text)
    assert detect_dialect(p) == "biodex"
    s = read_session(p)
    assert s.dialect == "biodex"
    assert any("not verified" in w for w in s.warnings)
    assert s.frame["name"] == "knee"
    np.testing.assert_allclose(np.degrees(s.alpha_rad), -flex, atol=0.006)  # printed to 0.01
    # velocity written as +80 while flexion falls: extension, positive in the model frame
    np.testing.assert_allclose(np.degrees(s.alpha_dot_rad_s), 80)
    np.testing.assert_allclose(s.torque_nm, trq, atol=6e-4)
    assert s.metadata["repetitions"] == 2
    assert "Jane" not in repr(s.metadata)


def test_isomed_synthetic(tmp_path):
    n = 40
    rows = []
    for i in range(n):
        rows.append(" ".join(str(v) for v in (i * 5, -900 + 10 * i, 500 + i, 200, 1 + i // 20,
                                              0, 0, 0, 0, 7)))
    p = tmp_path / "iso.txt"
    p.write_text("IsoMed 2000 export\n" + "\n".join(rows) + "\n")
    assert detect_dialect(p) == "isomed"
    s = read_session(p)
    assert any("not verified" in w for w in s.warnings)
    np.testing.assert_allclose(np.degrees(s.alpha_rad), (-900 + 10 * np.arange(n)) * 0.1)
    np.testing.assert_allclose(s.torque_nm, (500 + np.arange(n)) * 0.1)
    np.testing.assert_allclose(np.degrees(s.alpha_dot_rad_s), 20.0)
    np.testing.assert_allclose(s.time_s, np.arange(n) * 0.005)
    assert set(np.unique(s.extra["phase"])) == {1, 2}
    bad = tmp_path / "iso_bad.txt"
    bad.write_text("IsoMed 2000 export\n" + "\n".join(rows[:5]) + "\n1 2 3\n")
    with pytest.raises(InputError) as e:
        read_session(bad)
    assert e.value.line == 7


def _ctm(n=300, side="right", zero=260, cut=None, with_data=True):
    fs = 256
    ang = np.linspace(-85, -10, n)
    spd = np.full(n, 60.0)
    trq = 20 * np.cos(np.radians(ang))
    head = ["[Measurement]", "name\tpolven oj/kouk kons/kons 60/60", f"samplingrate\t{fs}\tHz",
            f"samples\t{n}", "parameter names\tvääntö\tnopeus\tkulma", "[session]",
            "subject name first\tMatti", "subject weight\t80", "[Configuration]",
            f"side\t{0 if side == 'right' else 1}\t{side}", "speed\t60\t60", "gravity\t0\toff",
            "[SetUp]", f"anatomical zero\t {zero}", "[markers by index]",
            f"move 1\t0\t{n // 2}\t", "move 2\t100\t", "[system strings]"]
    table = np.zeros(360, dtype=int)
    for k in range(360):
        a = (k - zero) if side == "right" else (zero - k)
        a = (a + 180) % 360 - 180
        if -90 <= a <= 0:
            v = round(100 * math.cos(math.radians(a)))
            table[k] = v if side == "right" else -v
    for r in range(18):
        head.append(f"gravity {r}\t" + "\t".join(f" {v}" for v in table[20 * r:20 * r + 20]))
    body = [f"{trq[i]:.3f}\t{spd[i]:.3f}\t{ang[i]:.3f}" for i in range(n)] + ["0.000\t0.000\t0.000"]
    text = "\r\n".join(head) + "\r\n"
    if with_data:
        text += "[data]\r\n\r\n" + "\r\n".join(body) + "\r\n"
    if cut is not None:
        text = text[:cut]
    return text.encode("cp1252"), ang, trq


@pytest.mark.parametrize("side,zero", [("right", 260), ("left", 100)])
def test_ctm_synthetic_gravity_table_in_model_frame(tmp_path, side, zero):
    data, ang, trq = _ctm(side=side, zero=zero)
    p = tmp_path / "x.CTM"
    p.write_bytes(data)
    assert detect_dialect(p) == "contrex-ctm"
    s = read_session(p)
    np.testing.assert_allclose(np.degrees(s.alpha_rad), ang, atol=1e-3)
    np.testing.assert_allclose(s.torque_nm, trq, atol=1e-3)
    a, g = s.gravity_table
    # G_erg = −(10 N·m)·cos α on both sides (a limb pulling into flexion)
    sel = (a >= -90) & (a <= 0)
    np.testing.assert_allclose(g[sel], -0.1 * np.round(100 * np.cos(np.radians(a[sel]))),
                               atol=1e-9)
    assert "Matti" not in repr(s.metadata)
    assert s.metadata["side"] == side


@pytest.mark.parametrize("variant,needle", [("nodata", "[data]"), ("midrow", "truncated"),
                                            ("rows", "truncated")])
def test_ctm_truncated(tmp_path, variant, needle):
    full, _, _ = _ctm()
    if variant == "nodata":
        data, _, _ = _ctm(with_data=False)
    elif variant == "midrow":
        data = full[:full.rindex(b"\t", 0, len(full) - 200)]
    else:
        data = full[:full.index(b"[data]") + 2000]
        data = data[:data.rindex(b"\r\n") + 2]
    p = tmp_path / "t.CTM"
    p.write_bytes(data)
    with pytest.raises(InputError) as e:
        read_session(p)
    assert needle in str(e.value) and str(p) in str(e.value)


def test_frames_presets_and_inverse():
    knee = get_frame("knee")
    assert math.degrees(knee.to_model_rad(90.0)) == pytest.approx(-90)  # shank hanging
    assert math.degrees(knee.to_model_rad(0.0)) == pytest.approx(0)     # full extension
    elbow = get_frame("elbow")
    assert math.degrees(elbow.to_model_rad(0.0)) == pytest.approx(-90)  # forearm hanging
    for f in PRESETS.values():
        x = np.array([-30.0, 0.0, 45.0, 120.0])
        np.testing.assert_allclose(f.from_model_deg(f.to_model_rad(x)), x, atol=1e-12)
    c = get_frame("-1, 10")
    assert c.name == "custom" and c.sign == -1 and c.zero_deg == 10
    assert math.degrees(c.to_model_rad(100.0)) == pytest.approx(-90)
    with pytest.raises(ParameterError):
        get_frame("2,0")
    with pytest.raises(ParameterError):
        get_frame("shoulder")
    with pytest.raises(ParameterError):
        AngleFrame("x", 0.5, 0)
    assert knee.as_dict()["formula"] == "α = −angle"
