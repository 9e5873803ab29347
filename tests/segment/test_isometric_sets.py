"""An isometric set the file delimits with its markers is scored whole: every contraction the
markers delimit is one, whether or not the torque returns to rest between them, and none is
called a return. Checked on the real isometric Cybex set (five 5-s contractions, "End Pnt 0"
steps 0, 2, 4, 6, 8) and on variants made from it: a held contraction joined to the next,
markers moved, rests added between contractions, a set cut short. Each contraction's raw peak
is the file's own largest |torque| inside its marker window (read with the csv module)."""

from __future__ import annotations

import json
import random

import pytest

from isocorrect.cli.main import main
from _cybex_variants import _table, _write

FT_LBF_NM = 0.3048 * 4.4482216152605
APPLY = ["--E", "0.05", "--phi-deg", "90", "--gravity", "perfect", "--json"]
NAME = "Tim 10_59_09 AM 70 5 Left 0.csv"


def _cols(header):
    low = [h.lower() for h in header]
    return (low.index("time(seconds)"), next(j for j, h in enumerate(low) if h.startswith("torque(")),
            low.index("end pnt 0"))


def _windows(header, rows):
    """Per marker window (the value // 2): the largest |torque| in it, N·m. The export steps
    the marker on a contraction's closing row (status 11), which is still that contraction's
    last sample: it counts in the window before."""
    jt, jq, jm = _cols(header)
    best: dict[int, float] = {}
    k = None
    for r in rows:
        if not r[jm].strip() or not r[jt].strip():
            continue
        if k is None or r[0] not in ("11", "15"):
            k = int(float(r[jm])) // 2
        best[k] = max(best.get(k, 0.0), abs(float(r[jq])) * FT_LBF_NM)
    return best


def _apply(path, capsys, tmp_path):
    with pytest.raises(SystemExit) as ex:
        tmp_path.mkdir(parents=True, exist_ok=True)
        main(["apply", str(path), "-o", str(tmp_path / "o.csv"), *APPLY])
    out, err = capsys.readouterr()
    assert ex.value.code == 0, err
    return json.loads(out)


def _scored(doc):
    """Raw peak per repetition (the largest of its movements)."""
    peaks: dict[int, float] = {}
    for r in doc["repetitions"]:
        assert r["kind"] == "iso"
        peaks[r["rep"]] = max(peaks.get(r["rep"], 0.0), r["peak_torque_raw_nm"])
    return peaks


def _check(header, rows, path, capsys, tmp_path, count):
    doc = _apply(path, capsys, tmp_path)
    peaks = _scored(doc)
    assert len(peaks) == count, (path.name, sorted(peaks))
    assert not any("return to the end position" in n for n in doc["notes"])
    windows = _windows(header, rows)
    # the closing row carries the last window's odd index: a window is one with samples
    for k, rep in zip(sorted(windows)[:count], sorted(peaks)):
        # a contraction's peak: the window's largest torque (a piece cut off by a moved
        # marker may fall into the next window; its peak is still that window's torque)
        assert peaks[rep] <= windows[k] + 0.01
        assert peaks[rep] >= 0.5 * windows[k]
    return doc, peaks, windows


def test_the_real_set_is_scored_whole(real_data, capsys, tmp_path):
    path = real_data / "cybex" / NAME
    header, rows = _table(path)
    doc, peaks, windows = _check(header, rows, path, capsys, tmp_path, 5)
    for k, rep in zip(sorted(windows), sorted(peaks)):
        assert abs(peaks[rep] - windows[k]) <= 0.01
    # the last two (about 153 and 238 N·m) are contractions like the others
    assert sorted(round(v) for v in peaks.values())[:2] == sorted(
        round(v) for v in list(windows.values())[3:5])[:2]
    assert not any("states" in w and "found" in w for w in doc["warnings"])


def _boundaries(header, rows):
    """Row index where each marker window starts (after the first)."""
    jm = _cols(header)[2]
    return [i for i in range(1, len(rows))
            if rows[i][jm].strip() and rows[i][jm] != rows[i - 1][jm]]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_variants_of_the_set(real_data, capsys, tmp_path, seed):
    rng = random.Random(seed)
    path = real_data / "cybex" / NAME
    header, rows = _table(path)
    jt, jq, jm = _cols(header)
    cuts = _boundaries(header, rows)[:4]  # the starts of windows 2..5 (not the closing row)

    # a held contraction joined to the next: the torque between windows k and k+1 held at
    # the level it had at the end of window k, for 0.3–1 s either side of the boundary
    joined = [list(r) for r in rows]
    b = rng.choice(cuts)
    hold = joined[b - 1][jq]
    for i in range(b - rng.randint(5, 30), min(len(rows) - 1, b + rng.randint(30, 100))):
        joined[i][jq] = hold
    p = _write(tmp_path, f"J{seed} 10_59_09 AM 70 5 Left 0.csv", header, joined)
    _check(header, joined, p, capsys, tmp_path / "j", 5)

    # markers moved by up to ±0.3 s
    moved = [list(r) for r in rows]
    for b in cuts:
        shift = rng.randint(-30, 30)
        lo, hi = sorted((b, b + shift))
        for i in range(lo, hi):
            moved[i][jm] = rows[b][jm] if shift < 0 else rows[b - 1][jm]
    p = _write(tmp_path, f"M{seed} 10_59_09 AM 70 5 Left 0.csv", header, moved)
    _check(header, moved, p, capsys, tmp_path / "m", 5)

    # rests of 1–3 s inserted before each window: torque 0, the arm still, the window's marker
    rested, dt = [], 0.01
    t_shift = 0.0
    for i, r in enumerate(rows):
        if i in cuts:
            n = rng.randint(100, 300)
            for k in range(n):
                z = list(r)
                z[jq], z[4] = "0", "0"
                z[jt] = f"{float(r[jt]) + t_shift + k * dt:.2f}"
                rested.append(z)
            t_shift += n * dt
        z = list(r)
        if z[jt].strip():
            z[jt] = f"{float(r[jt]) + t_shift:.2f}"
        rested.append(z)
    p = _write(tmp_path, f"R{seed} 10_59_09 AM 70 5 Left 0.csv", header, rested)
    _check(header, rested, p, capsys, tmp_path / "r", 5)


def test_a_set_cut_short_counts_what_it_holds(real_data, capsys, tmp_path):
    path = real_data / "cybex" / NAME
    header, rows = _table(path)
    cut = _boundaries(header, rows)[3]  # the start of the 5th window
    short = rows[:cut]
    p = _write(tmp_path, "S 10_59_09 AM 70 4 Left 0.csv", header, short)
    _check(header, short, p, capsys, tmp_path, 4)


def test_a_contraction_cut_by_its_window_is_said(real_data, capsys, tmp_path):
    """The 4th contraction of the real set rises until the device ends its window (its
    largest torque is its last sample, then 0): a warning names it; on a copy whose torque
    falls on its own before the window ends, no warning."""
    path = real_data / "cybex" / NAME
    doc = _apply(path, capsys, tmp_path / "a")
    cut = [w for w, c in zip(doc["warnings"], doc["warning_codes"]) if c == "segment.contraction_cut"]
    assert len(cut) == 1 and "contraction 4 " in cut[0]
    header, rows = _table(path)
    jt, jq, jm = _cols(header)
    b = _boundaries(header, rows)[3]  # the start of the 5th window
    eased = [list(r) for r in rows]
    top = max(float(r[jq]) for r in rows[b - 60:b])
    for k, i in enumerate(range(b - 40, b)):  # the torque eases off over its last 0.4 s
        eased[i][jq] = f"{top * (1 - (k + 1) / 40) ** 2:.4f}"
    p = _write(tmp_path, "E 10_59_09 AM 70 5 Left 0.csv", header, eased)
    doc = _apply(p, capsys, tmp_path / "b")
    assert "segment.contraction_cut" not in doc["warning_codes"]
