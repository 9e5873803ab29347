"""Every real export is read by `inspect` and `apply`; both count the same repetitions, the
count agrees with what the file states or a warning gives both numbers, and each raw peak is
the file's own largest |torque| in that repetition (read here with the csv module), to
0.01 N·m. The same on variants generated from the Cybex exports."""

from __future__ import annotations

import csv
import json
import random
import re

import pytest

from isocorrect.cli.main import main
from _cybex_variants import _table, _variants, _write

FT_LBF_NM = 0.3048 * 4.4482216152605  # 1 ft·lbf in N·m, from the definitions of ft and lbf
APPLY = ["--E", "0.05", "--phi-deg", "90", "--gravity", "perfect", "--json"]


def _run(argv, capsys):
    with pytest.raises(SystemExit) as ex:
        main(argv)
    out, err = capsys.readouterr()
    return ex.value.code, out, err


def _cybex_rows(path):
    """(time, |torque| N·m) per row, from the csv module."""
    rows = list(csv.reader(path.read_text(encoding="utf-8-sig").splitlines()))
    head = rows[0]
    jt = next(j for j, h in enumerate(head) if h.startswith("Time("))
    jq = next(j for j, h in enumerate(head) if h.startswith("Torque("))
    unit = FT_LBF_NM if "Foot" in head[jq] else 1.0
    return [(float(r[jt]), float(r[jq]) * unit) for r in rows[1:] if r and r[jt].strip()]


def _contrex_rows(path):
    """(time, torque N·m) per [data] row: tab-separated torque, speed, angle at 256 Hz."""
    lines = path.read_text(encoding="cp1252").splitlines()
    fs = next(float(ln.split("\t")[1]) for ln in lines if ln.lower().startswith("samplingrate"))
    data = lines[lines.index("[data]") + 1:]
    rows = [r for r in csv.reader(data, delimiter="\t") if r and any(c.strip() for c in r)]
    return [(i / fs, float(r[0])) for i, r in enumerate(rows)]


def _check(path, rows, capsys, tmp_path):
    code, out, err = _run(["inspect", str(path), "--json"], capsys)
    assert code == 0, err
    info = json.loads(out)
    code, out, err = _run(["apply", str(path), "-o", str(tmp_path / "out.csv"), *APPLY], capsys)
    assert code == 0, err
    assert "Traceback" not in err and not re.search(r"\b[A-Z]\w*Error\b", err)
    doc = json.loads(out)
    reps = doc["repetitions"]
    # efforts after the set are scored but are not the set's repetitions
    found = len({r["rep"] for r in reps if not r.get("after_set")})
    assert info["repetitions"] == found, (path.name, info["repetitions"], found)
    for source, count in info["repetitions_stated"].items():
        if count != found:  # said out loud, with both numbers, by both commands
            for warnings in (doc["warnings"], info["warnings"]):
                assert any(f"{found} " in w and f"states {count}" in w for w in warnings), \
                    (path.name, source, warnings)
    for r in reps:
        inside = [q for t, q in rows if r["start_s"] - 1e-6 <= t <= r["end_s"] + 1e-6]
        want = (max(inside), -min(inside))  # the largest in either sign of the file
        assert min(abs(r["peak_torque_raw_nm"] - w) for w in want) <= 0.01, (path.name, r)
        # the corrected peak is its curve's recorded maximum, inside its own bounds
        assert r["peak_torque_lo_nm"] <= r["peak_torque_nm"] <= r["peak_torque_hi_nm"]
        assert r["peak_torque_smoothed_nm"] <= r["peak_torque_nm"] + 1e-9
    return found, info


def test_every_cybex_export(real_data, capsys, tmp_path):
    counts = {}
    for path in sorted((real_data / "cybex").glob("*.csv")):
        counts[path.name.split(" AM ")[1]], _ = _check(path, _cybex_rows(path), capsys, tmp_path)
    # the counts the file names state: 24, five and one isometric contractions, 4 and 5
    # repetitions
    assert counts == {"55 1 Right 1.csv": 1, "60 4 Right 10.csv": 4, "70 1 Right 6.csv": 1,
                      "70 24 Right 11.csv": 24, "180 5 Right 2.csv": 5, "60 5 Left 1.csv": 5,
                      "70 5 Left 0.csv": 5}


@pytest.mark.slow
def test_every_contrex_export(real_data, capsys, tmp_path):
    for path in sorted((real_data / "contrex").glob("*.CTM")):
        found, info = _check(path, _contrex_rows(path), capsys, tmp_path)
        assert info["repetitions_stated"]["the protocol's termination value"] == found


@pytest.mark.slow
def test_the_largest_torque_of_every_file_is_scored_or_said(real_data, capsys, tmp_path):
    """The file's largest |torque| lies inside a scored movement, or a warning says where."""
    paths = sorted((real_data / "contrex").glob("*.CTM")) + sorted((real_data / "cybex").glob("*.csv"))
    for path in paths:
        rows = _contrex_rows(path) if path.suffix == ".CTM" else _cybex_rows(path)
        big = max(abs(q) for _, q in rows)
        code, out, err = _run(["apply", str(path), "-o", str(tmp_path / "o.csv"), *APPLY], capsys)
        doc = json.loads(out)
        scored = any(r["peak_torque_raw_nm"] >= big - 0.01 for r in doc["repetitions"])
        said = any(f"{big:.1f} N·m" in w and "outside every scored movement" in w
                   for w in doc["warnings"])
        assert scored or said, (path.name, big)


def test_the_best_effort_after_the_set_is_scored_apart(real_data, capsys, tmp_path):
    """CTM907: a 4th extension follows the 3rd flexion, the set's largest torque; it is scored
    as repetition 4, flagged after the set at its measured speed, and said in a warning."""
    path = real_data / "contrex" / "CTM907.CTM"
    big = max(abs(q) for _, q in _contrex_rows(path))
    code, out, err = _run(["apply", str(path), "-o", str(tmp_path / "o.csv"), *APPLY], capsys)
    doc = json.loads(out)
    after = [r for r in doc["repetitions"] if r["after_set"]]
    assert len(after) == 1 and after[0]["rep"] == 4
    assert abs(after[0]["peak_torque_raw_nm"] - big) <= 0.01
    assert 150 < after[0]["speed_dps"] < 220  # its own speed, not the programmed 240 °/s
    assert any("effort" in w and f"{big:.1f} N·m" in w for w in doc["warnings"])
    # the set's ratio is at 240 °/s, from the set's own repetitions only
    assert {round(r["speed_dps"]) for r in doc["ratios"]} == {240}


def test_a_practice_trial_is_refused_as_one(real_data, capsys, tmp_path):
    path = real_data / "contrex" / "CTM379.CTA"
    for argv in (["inspect", str(path)], ["apply", str(path), "-o", str(tmp_path / "o.csv"),
                                          *APPLY]):
        code, out, err = _run(argv, capsys)
        assert code == 1 and "practice trial without samples" in err and "truncated" not in err
        assert str(path) in err and "Traceback" not in err


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0])
def test_generated_cybex_variants(real_data, capsys, tmp_path, seed):
    rng = random.Random(seed)
    for path in sorted((real_data / "cybex").glob("*.csv")):
        header, rows = _table(path)
        variants = _variants(header, rows, rng)
        for k, (label, h, r, opts) in enumerate(rng.sample(variants, 3)):
            p = _write(tmp_path, f"{k} {path.stem.split(' ', 1)[1]} Doe.csv", h, r, **opts)
            _check(p, _cybex_rows(p), capsys, tmp_path)


def test_an_isometric_file_gets_one_sign_warning(real_data):
    from isocorrect.io.readers import read_session

    s = read_session(real_data / "cybex" / "CRC 10_38_18 AM 70 24 Right 11.csv")
    sign = [w for w in s.warnings if "unsigned" in w]
    assert len(sign) == 1 and "direction of motion" not in sign[0]
