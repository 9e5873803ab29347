"""C3D: the real Biodex-through-Vicon recording with its documented channel map, and
self-written files with markers whose limb angle is known."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np
import pytest

ezc3d = pytest.importorskip("ezc3d", reason="ezc3d (the 'c3d' extra) is not installed")

from _cli import run  # noqa: E402
from isocorrect.errors import InputError, ParameterError  # noqa: E402
from isocorrect.io.readers import detect_dialect, read_session  # noqa: E402
from isocorrect.io.readers.c3d import c3d_map_from_dict, load_c3d_map  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def doc_map(tmp_path: Path) -> Path:
    """The channel map docs/c3d.md gives for the shared file, written to a TOML file."""
    text = (ROOT / "docs" / "c3d.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n# 5-20a\.c3d\n(.*?)```", text, re.S)
    assert block, "docs/c3d.md lost the shared file's map"
    p = tmp_path / "c3d-map.toml"
    p.write_text(block.group(1), encoding="utf-8")
    return p


def test_real_file_with_the_documented_map(real_data, tmp_path):
    src = real_data / "c3d" / "5-20a.c3d"
    assert detect_dialect(src) == "c3d"
    with pytest.raises(InputError, match="holds volts"):
        read_session(src)
    s = read_session(src, c3d_map=load_c3d_map(doc_map(tmp_path)))
    assert s.dialect == "c3d" and len(s) == 17390
    assert s.sampling_rate_hz == pytest.approx(1000.0)
    assert s.columns == {"angle": "Angle.1", "velocity": "Angular Velocity.1",
                         "torque": "Torque.1"}
    assert s.frame["name"] == "ankle"
    # the velocity channel with its documented scale is the angle's time derivative
    k = np.ones(101) / 101
    a = np.convolve(s.alpha_rad, k, "same")
    v = np.convolve(s.alpha_dot_rad_s, k, "same")
    sl = slice(200, -200)
    slope = np.polyfit(v[sl], np.gradient(a, s.time_s)[sl], 1)[0]
    assert slope == pytest.approx(1.0, abs=0.05)
    # an ankle plantar-flexion contraction: torque of tens of N·m, angle within a few tens of °
    assert 50 < np.ptp(s.torque_nm) < 300
    assert np.ptp(s.alpha_rad) / np.pi * 180 < 40
    # the same map beside a copy of the file is found without being named
    copy = tmp_path / "5-20a.c3d"
    shutil.copy(src, copy)
    s2 = read_session(copy)
    np.testing.assert_array_equal(s2.torque_nm, s.torque_nm)


def test_real_file_through_the_cli(real_data, tmp_path, capsys):
    doc_map(tmp_path)
    shutil.copy(real_data / "c3d" / "5-20a.c3d", tmp_path / "5-20a.c3d")
    code, out, err = run(["inspect", tmp_path / "5-20a.c3d"], capsys)
    assert code == 0, err
    assert "c3d" in out + err


def write_c3d(path: Path, beta_deg: np.ndarray, *, rate=100, ratio=10, forward=(0, 1.0),
              up=(2, 1.0), gaps=()) -> None:
    """A C3D with two markers (thigh-end KNEE, ANKLE) at ``beta_deg`` in the sagittal plane,
    and three analog channels in volts: angle 0.02 V/°, velocity 0.01 V/(°/s), torque
    0.005 V/N·m."""
    c = ezc3d.c3d()
    n = beta_deg.size
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("KNEE", "ANKLE")
    c["parameters"]["ANALOG"]["RATE"]["value"] = [rate * ratio]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ("Angle.1", "Angular Velocity.1", "Torque.1",
                                                    "EMG.1")
    c["parameters"]["ANALOG"]["UNITS"]["value"] = ("V", "V", "V", "V")
    b = np.deg2rad(beta_deg)
    pts = np.zeros((4, 2, n))
    pts[3] = 1.0
    knee = np.array([120.0, -40.0, 510.0])
    pts[:3, 0, :] = knee[:, None]
    seg = np.zeros((3, n))
    seg[forward[0]] = forward[1] * 420.0 * np.cos(b)
    seg[up[0]] = up[1] * 420.0 * np.sin(b)
    pts[:3, 1, :] = knee[:, None] + seg
    for g in gaps:
        pts[:3, 1, g] = np.nan
    c["data"]["points"] = pts
    ta = np.arange(n * ratio) / (rate * ratio)
    alpha_deg = np.interp(ta, np.arange(n) / rate, beta_deg)  # the arm follows the limb here
    an = np.zeros((1, 4, ta.size))
    an[0, 0] = 0.02 * alpha_deg
    an[0, 1] = 0.01 * np.gradient(alpha_deg, ta)
    an[0, 2] = 0.005 * (50 + 100 * np.sin(ta))
    an[0, 3] = 1e-4 * np.sin(300 * ta)
    c["data"]["analogs"] = an
    c.write(str(path))


MAP = {"angle_frame": "model",
       "channels": {"angle": {"label": "Angle.1", "scale": 50.0, "unit": "deg"},
                    "velocity": {"label": "Angular Velocity.1", "scale": 100.0, "unit": "deg/s"},
                    "torque": {"label": "Torque.1", "scale": 200.0, "unit": "N·m"}},
       "markers": {"proximal": "KNEE", "distal": "ANKLE", "forward": "+x", "up": "+z"}}


@pytest.mark.parametrize("forward,up", [("+x", "+z"), ("-y", "+z"), ("+y", "-x")])
def test_limb_angle_from_markers(tmp_path, forward, up):
    axes = {"x": 0, "y": 1, "z": 2}
    t = np.arange(300) / 100
    beta = -90 + 45 * (1 - np.cos(2 * np.pi * 0.5 * t))  # hanging shank, extending to -0°
    f, u = (axes[forward[1]], -1.0 if forward[0] == "-" else 1.0), \
        (axes[up[1]], -1.0 if up[0] == "-" else 1.0)
    path = tmp_path / "trial.c3d"
    write_c3d(path, beta, forward=f, up=u)
    assert detect_dialect(path) == "c3d"
    cmap = MAP | {"markers": MAP["markers"] | {"forward": forward, "up": up}}
    s = read_session(path, c3d_map=cmap)
    assert s.limb_angle_rad is not None and s.limb_angle_rad.size == len(s) == 3000
    truth = np.interp(s.time_s, t, beta)
    # C3D stores single precision: about 1e-6° on a 42 cm segment
    np.testing.assert_allclose(s.limb_angle_rad / np.pi * 180, truth, atol=1e-4)
    np.testing.assert_allclose(s.alpha_rad / np.pi * 180, truth, atol=1e-4)
    np.testing.assert_allclose(s.torque_nm, 50 + 100 * np.sin(s.time_s), atol=1e-4)
    assert s.columns["limb_angle"] == "markers KNEE → ANKLE"


def test_marker_gaps_are_interpolated_and_said(tmp_path):
    t = np.arange(200) / 100
    beta = -60 + 20 * np.sin(t)
    path = tmp_path / "gaps.c3d"
    write_c3d(path, beta, gaps=[50, 51, 52])
    s = read_session(path, c3d_map=MAP)
    assert any("missing in 3 of 200 frames" in w for w in s.warnings)
    (m,) = [w for w in s.warnings if w.code == "read.markers_missing"]
    assert m.kind == "warning" and m.value == 3
    np.testing.assert_allclose(s.limb_angle_rad / np.pi * 180, np.interp(s.time_s, t, beta),
                               atol=0.01)


def test_bad_maps_and_files(tmp_path):
    path = tmp_path / "a.c3d"
    write_c3d(path, np.full(50, -45.0))
    with pytest.raises(InputError, match="no marker 'HIP'"):
        read_session(path, c3d_map=MAP | {"markers": {"proximal": "HIP", "distal": "ANKLE"}})
    with pytest.raises(InputError, match="no analog channel 'Force'"):
        read_session(path, columns={"torque": "Force"}, c3d_map=MAP)
    with pytest.raises(ParameterError, match="unknown channel role"):
        c3d_map_from_dict({"channels": {"force": "Torque.1"}})
    with pytest.raises(ParameterError, match="axis"):
        c3d_map_from_dict({"markers": {"proximal": "A", "distal": "B", "up": "w"}})
    bad = tmp_path / "b.c3d"
    data = bytearray(path.read_bytes())
    bad.write_bytes(bytes(data[:600]))  # a header and the start of the parameters only
    with pytest.raises(InputError) as exc:
        read_session(bad, c3d_map=MAP)
    assert "b.c3d" in str(exc.value)
    toml = tmp_path / "m.toml"
    toml.write_text("channels = [")
    with pytest.raises(InputError, match="not TOML"):
        load_c3d_map(toml)
