"""Every warning a reader gives is a structured message (isocorrect.messages).

Each real export, each bundled sample and mutated copies of them that trigger the readers'
warnings (no unit in a header, no time or velocity column, an angle in radians, a unit or
frame given against the file's, unsigned Cybex torque, a missing or garbage Status column,
a file name's speed the data do not run at, a CON-TREX file with invalid angles, a cut
gravity table or a pattern that does not name the knee, Biodex and IsoMed layouts) is read;
every ``Session.warnings`` entry, and the warnings and notes of the file's segmentation and
gravity-table check, must be a Message with a code of the documented form and the right
kind, keep its fields through pickling (batch reads files in worker processes), and carry
the value its text names (the unit assumed, the column ignored, the rate, the count).
"""

from __future__ import annotations

import csv
import math
import pickle
import re
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from isocorrect.errors import InputError
from isocorrect.io.gravity_table import session_table_evidence
from isocorrect.io.readers import read_session
from isocorrect.io.readers.summary import segmentation
from isocorrect.messages import Message

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "sample_data"
CODE = re.compile(r"^[a-z0-9_]+(\.[a-z0-9_]+)+$")
DEG = math.pi / 180.0


def _same_fields(m: Message, kind: str, prefix: str) -> None:
    assert isinstance(m, Message), f"a bare string: {m!r}"
    assert CODE.match(m.code) and m.code.startswith(prefix), m.code
    assert m.kind == kind, (m.code, m.kind)
    back = pickle.loads(pickle.dumps(m))
    assert isinstance(back, Message) and str(back) == str(m)
    assert (back.kind, back.code, back.params, back.value) == \
        (m.kind, m.code, m.params, m.value)


def messages_of(session) -> dict[str, list]:
    """The session's warnings, and its segmentation's and gravity-table check's."""
    seg = segmentation(session)
    ev = session_table_evidence(session, seg)
    return {"read": list(session.warnings), "seg_warnings": list(seg.warnings),
            "seg_notes": list(seg.notes),
            "table": [] if ev is None else list(ev.warnings())}


def check_all(session) -> dict[str, list]:
    """Every message of ``session`` checked; code → the messages with it."""
    got = messages_of(session)
    for m in got["read"]:
        _same_fields(m, "warning", "read.")
    for m in got["table"]:
        _same_fields(m, "warning", "read.")
    for m in got["seg_warnings"]:
        _same_fields(m, "warning", "segment.")
    for m in got["seg_notes"]:
        _same_fields(m, "note", "segment.")
    by_code: dict[str, list] = {}
    for ms in got.values():
        for m in ms:
            by_code.setdefault(m.code, []).append(m)
    return by_code


# -- the variants ------------------------------------------------------------------------

def _own_sample() -> pd.DataFrame:
    return pd.read_csv(SAMPLES / "knee_60dps.csv")


def _plain(tmp_path: Path, name: str, df: pd.DataFrame) -> Path:
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def _cybex_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    rows = list(csv.reader(path.read_text(encoding="utf-8-sig").splitlines()))
    return rows[0], [r for r in rows[1:] if r]


def _cybex_write(path: Path, header, rows) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        csv.writer(f, quoting=csv.QUOTE_ALL).writerows([header, *rows])
    return path


def _biodex(tmp_path: Path) -> Path:
    """A Biodex layout whose header names neither the joint nor the torque unit."""
    n = 80
    flex = np.linspace(90.0, 10.0, n)
    body = [f"1 {1 + i // 40} {10 * i} {40 + i % 7:.1f} {flex[i]:.2f} {flex[i]:.2f} 80.0"
            for i in range(n)]
    p = tmp_path / "biodex.txt"
    p.write_text("Test date: today\n\nSet Rep mSec TORQUE POSITION POS_ANAT VELOCITY\n"
                 + "\n".join(body) + "\n")
    return p


def _isomed(tmp_path: Path) -> Path:
    rows = [" ".join(str(v) for v in (5 * i, -900 + 10 * i, 500 + i, 200, 1, 0, 0, 0, 0, 0))
            for i in range(40)]
    p = tmp_path / "isomed.txt"
    p.write_text("IsoMed 2000 export\n" + "\n".join(rows) + "\n")
    return p


def plain_variants(tmp_path: Path) -> dict[str, tuple[Path, dict]]:
    """Mutated copies of the bundled own-layout sample (label → (path, read options))."""
    df = _own_sample()
    core = df[["time_s", "angle_deg", "velocity_deg_s", "torque_nm"]]
    iso = pd.read_csv(SAMPLES / "clinic" / "Patient 02" / "knee isometric right.csv",
                      comment="#")
    big = core.assign(angle_deg=np.linspace(0.0, 500.0, len(core)))
    return {
        "no units": (_plain(tmp_path, "nounits.csv", core.set_axis(
            ["time", "angle", "velocity", "torque"], axis=1)), {}),
        "no time": (_plain(tmp_path, "notime.csv", core.drop(columns="time_s")),
                    {"fs_hz": 100.0}),
        "no velocity": (_plain(tmp_path, "novel.csv", core.drop(columns="velocity_deg_s")), {}),
        "radians": (_plain(tmp_path, "rad.csv", core.assign(angle_deg=core.angle_deg * DEG)
                           .rename(columns={"angle_deg": "angle"})), {}),
        "unit given": (SAMPLES / "knee_60dps.csv", {"units": {"angle": "rad"}}),
        "frame given": (SAMPLES / "knee_60dps.csv", {"angle_frame": "knee"}),
        "isometric, no time": (_plain(tmp_path, "iso_notime.csv", iso[
            ["angle_deg", "velocity_deg_s", "torque_nm"]]), {}),
        "own layout, angle beyond a turn": (_plain(tmp_path, "own_big.csv", big),
                                            {"own_layout": True}),
        "plain, angle beyond a turn": (_plain(tmp_path, "plain_big.csv", big), {}),
        "biodex": (_biodex(tmp_path), {}),
        "isomed": (_isomed(tmp_path), {}),
    }


def cybex_variants(real: Path, tmp_path: Path) -> dict[str, tuple[Path, dict]]:
    """Mutated copies of a real Cybex/HUMAC export."""
    src = real / "cybex" / "CRC 10_38_18 AM 60 4 Right 10.csv"
    header, rows = _cybex_rows(src)
    garbage = [r[:] for r in rows]
    garbage[5][0] = "x"
    d = tmp_path / "cybex"
    d.mkdir()
    return {
        "no Status": (_cybex_write(d / "A 10_38_18 AM 60 4 Right 10.csv", header[1:],
                                   [r[1:] for r in rows]), {}),
        "garbage Status": (_cybex_write(d / "B 10_38_18 AM 60 4 Right 10.csv", header,
                                        garbage), {}),
        "name speed not run": (_cybex_write(d / "C 10_38_18 AM 300 4 Right 10.csv", header,
                                            rows), {}),
        "name count not found": (_cybex_write(d / "D 10_38_18 AM 60 7 Right 10.csv", header,
                                              rows), {}),
        "torque unit given": (src, {"units": {"torque": "ft-lb"}}),
    }


def _ctm_variant(src: Path, path: Path, edit) -> Path:
    lines = src.read_bytes().decode("cp1252").split("\r\n")
    path.write_bytes("\r\n".join(edit(lines)).encode("cp1252"))
    return path


def _first_data_angle(lines: list[str], value: str) -> list[str]:
    k = next(i for i in range(lines.index("[data]") + 1, len(lines)) if lines[i].strip())
    cells = lines[k].split("\t")
    cells[2] = value
    lines[k] = "\t".join(cells)
    return lines


def _cut_gravity_row(lines: list[str]) -> list[str]:
    k = next(i for i, ln in enumerate(lines) if ln.startswith("gravity 0\t"))
    lines[k] = "\t".join(lines[k].split("\t")[:-5])
    return lines


def contrex_variants(real: Path, tmp_path: Path) -> dict[str, tuple[Path, dict]]:
    src = real / "contrex" / "CTM380.CTM"
    return {
        "options not used": (src, {"columns": {"torque": "x"}, "units": {"torque": "ft-lb"}}),
        "CON-TREX frame given": (src, {"angle_frame": "knee"}),
        "pattern not knee": (_ctm_variant(src, tmp_path / "hip.CTM", lambda ls: [
            ln.replace("polven", "lonkan") for ln in ls]), {}),
        "invalid angle": (_ctm_variant(src, tmp_path / "bad.CTM", lambda ls: _first_data_angle(
            ls, "-400")), {}),
        "gravity table cut": (_ctm_variant(src, tmp_path / "cut.CTM", _cut_gravity_row), {}),
    }


def _c3d_map_without_frame() -> dict:
    text = (ROOT / "docs" / "c3d.md").read_text(encoding="utf-8")
    block = re.search(r"```toml\n# 5-20a\.c3d\n(.*?)```", text, re.S)
    assert block, "docs/c3d.md lost the shared file's map"
    cmap = tomllib.loads(block.group(1))
    cmap.pop("angle_frame", None)
    return cmap


def real_files(real: Path) -> dict[str, tuple[Path, dict]]:
    out = {p.name: (p, {}) for p in sorted((real / "cybex").glob("*.csv"))}
    out |= {p.name: (p, {}) for p in sorted((real / "contrex").glob("*.CTM"))}
    out["5-20a.c3d, map without a frame"] = (real / "c3d" / "5-20a.c3d",
                                              {"c3d_map": _c3d_map_without_frame()})
    return out


def sample_files() -> dict[str, tuple[Path, dict]]:
    return {str(p.relative_to(SAMPLES)): (p, {}) for p in sorted(SAMPLES.rglob("*.csv"))}


def all_cases(real: Path | None, tmp_path: Path) -> dict[str, tuple[Path, dict]]:
    """Every case this file reads (the real ones only when ``real`` is given)."""
    cases = {**sample_files(), **plain_variants(tmp_path)}
    if real is not None:
        cases |= {**real_files(real), **cybex_variants(real, tmp_path),
                  **contrex_variants(real, tmp_path)}
    return cases


def _read(path: Path, opts: dict):
    return read_session(path, **opts)


# -- the tests ---------------------------------------------------------------------------

def test_bundled_samples_and_their_variants_warn_with_messages(tmp_path):
    codes = {}
    for label, (path, opts) in {**sample_files(), **plain_variants(tmp_path)}.items():
        codes[label] = check_all(_read(path, opts))
    assert [m.value for m in codes["no units"]["read.unit_assumed"]] == ["s", "deg", "deg/s",
                                                                         "N·m"]
    assert all(m.params == ("units",) for m in codes["no units"]["read.unit_assumed"])
    (m,) = codes["no time"]["read.time_from_rate"]
    assert m.value == 100.0 and "100 Hz" in m
    assert "read.velocity_derived" in codes["no velocity"]
    (m,) = codes["radians"]["read.angle_radians_suspected"]
    assert m.value == "angle" and "'angle'" in m
    assert [m.value for m in codes["radians"]["read.unit_assumed"]] == ["deg"]
    (m,) = codes["unit given"]["read.unit_overridden"]
    assert m.value == "rad" and "`units` angle=rad overrides" in m
    (m,) = codes["frame given"]["read.frame_overridden"]
    assert m.value == "knee" and m.params == ("angle_frame",)
    (m,) = codes["isometric, no time"]["read.time_from_sample_index"]
    assert m.params == ("fs_hz",)
    for label in ("own layout, angle beyond a turn", "plain, angle beyond a turn"):
        (m,) = codes[label]["read.angle_range"]
        lo, hi = m.value
        assert lo == pytest.approx(0.0) and hi == pytest.approx(500.0 * DEG)
        assert "0…500°" in m
    assert [m.value for m in codes["biodex"]["read.not_verified"]] == ["biodex"]
    assert [m.value for m in codes["biodex"]["read.unit_assumed"]] == ["N·m"]
    assert [m.value for m in codes["biodex"]["read.frame_assumed"]] == ["model"]
    assert [m.value for m in codes["isomed"]["read.not_verified"]] == ["isomed"]


def test_real_exports_warn_with_messages(real_data):
    seen = set()
    for label, (path, opts) in real_files(real_data).items():
        codes = check_all(_read(path, opts))
        seen |= set(codes)
        if path.suffix == ".csv":  # Cybex: the joint is never named, torque never signed
            assert [m.value for m in codes["read.frame_assumed"]] == ["knee"], label
            assert len(codes.get("read.torque_sign_from_motion", [])
                       + codes.get("read.torque_sign_assumed", [])) == 1, label
    assert {"read.torque_sign_from_motion", "read.torque_sign_assumed",
            "read.gravity_table_fits_none", "read.frame_assumed",
            "segment.returns_left_out"} <= seen


def test_mutated_real_exports_warn_with_messages(real_data, tmp_path):
    codes = {label: check_all(_read(path, opts)) for label, (path, opts) in
             {**cybex_variants(real_data, tmp_path),
              **contrex_variants(real_data, tmp_path)}.items()}
    assert "read.no_status_column" in codes["no Status"]
    (m,) = codes["garbage Status"]["read.column_ignored"]
    assert m.value == "Status" and "'Status'" in m
    (m,) = codes["name speed not run"]["read.name_speed_not_taken"]
    assert m.value == pytest.approx(300 * DEG) and "300 °/s" in m
    (m,) = codes["name count not found"]["segment.count_differs"]
    assert m.value == 4 and m.startswith("4 repetitions found") and "states 7" in m
    (m,) = codes["torque unit given"]["read.unit_overridden"]
    assert m.value == "ft·lbf"
    (m,) = codes["options not used"]["read.options_ignored"]
    assert m.params == ("columns", "units")
    (m,) = codes["CON-TREX frame given"]["read.frame_overridden"]
    assert m.value == "knee"
    assert [m.value for m in codes["pattern not knee"]["read.frame_assumed"]] == ["contrex-knee"]
    (m,) = codes["invalid angle"]["read.samples_dropped"]
    assert m.value == 1 and m.startswith("dropped 1 samples whose angle (-400°)")
    (m,) = codes["gravity table cut"]["read.gravity_table_ignored"]
    assert m.value == 355 and "355 values" in m


def test_a_practice_trial_is_an_error_not_a_warning(real_data):
    with pytest.raises(InputError):
        read_session(real_data / "contrex" / "CTM379.CTA")


def test_a_session_keeps_its_messages_through_pickling(real_data):
    s = read_session(real_data / "cybex" / "Tim 10_59_09 AM 60 5 Left 1.csv")
    back = pickle.loads(pickle.dumps(s))
    assert back.warnings == s.warnings
    assert [(m.kind, m.code, m.value) for m in back.warnings] == \
        [(m.kind, m.code, m.value) for m in s.warnings]
