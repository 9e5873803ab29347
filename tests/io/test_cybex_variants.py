"""Cybex/HUMAC exports as clinics hold them: auxiliary columns blank, partly blank, missing or
garbage, columns in another order, no closing row, trailing blank lines, CRLF or LF, the
subject's name at the end of the file name. Each variant is generated from the real exports
and must read to the same samples as an independent reading with the csv module."""

from __future__ import annotations

import csv
import io
import random

import numpy as np
import pytest

from isocorrect.io.readers import read_session

CORE = ("Time(Seconds)", "Position(Degrees)", "Torque(", "Speed(")


def _real_cybex(real_data):
    files = sorted((real_data / "cybex").glob("*.csv"))
    assert files
    return files


def _table(path):
    rows = list(csv.reader(path.read_text(encoding="utf-8-sig").splitlines()))
    return rows[0], [r for r in rows[1:] if r]


def _write(tmp_path, name, header, rows, *, crlf=False, trailing=0):
    eol = "\r\n" if crlf else "\n"
    buf = io.StringIO()
    w = csv.writer(buf, quoting=csv.QUOTE_ALL, lineterminator=eol)
    w.writerow(header)
    w.writerows(rows)
    p = tmp_path / name
    p.write_bytes((buf.getvalue() + eol * trailing).encode())
    return p


def _core_index(header):
    return [next(j for j, h in enumerate(header) if h.startswith(c)) for c in CORE]


def _expected_samples(header, rows):
    """Rows that are samples: all but a closing row of zero position, torque and speed."""
    jt, jp, jq, jv = _core_index(header)
    last = rows[-1]
    if all(float(last[j] or "nan") == 0 for j in (jp, jq, jv)):
        rows = rows[:-1]
    return np.array([[float(r[j]) for j in (jt, jp, jq, jv)] for r in rows])


def _aux(header):
    core = set(_core_index(header))
    return [j for j in range(len(header)) if j not in core]


def _variants(header, rows, rng):
    """(label, header, rows, write options) for every kind of damage a clinic's file shows."""
    out = []
    for j in _aux(header):
        h = header[j]
        n_blank = rng.randint(1, max(2, len(rows) // 3))
        out.append((f"blank first {n_blank} of {h}", header,
                    [r[:j] + [""] + r[j + 1:] if i < n_blank else r for i, r in enumerate(rows)], {}))
        out.append((f"{h} blank throughout", header, [r[:j] + [""] + r[j + 1:] for r in rows], {}))
        out.append((f"without {h}", header[:j] + header[j + 1:], [r[:j] + r[j + 1:] for r in rows], {}))
        k = rng.randrange(len(rows))
        out.append((f"garbage in {h}", header,
                    [r[:j] + ["x?"] + r[j + 1:] if i == k else r for i, r in enumerate(rows)], {}))
    order = list(range(len(header)))
    rng.shuffle(order)
    out.append(("shuffled columns", [header[j] for j in order], [[r[j] for j in order] for r in rows], {}))
    out.append(("no closing zero row", header, rows[:-1], {}))
    out.append(("trailing blank lines, CRLF", header, rows, {"crlf": True, "trailing": 3}))
    out.append(("LF", header, rows, {"crlf": False}))
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_every_variant_reads_to_the_same_samples(real_data, tmp_path, seed):
    rng = random.Random(seed)
    for path in _real_cybex(real_data):
        header, rows = _table(path)
        for k, (label, h, r, opts) in enumerate(_variants(header, rows, rng)):
            # the subject's name moved to the end of the file name, as renamed exports have it
            stem = path.stem.split(" ", 1)[1] + " Doe"
            p = _write(tmp_path, f"{k} {stem}.csv", h, r, **opts)
            s = read_session(p)
            want = _expected_samples(h, r)
            assert s.time_s.size == want.shape[0], (path.name, label)
            np.testing.assert_allclose(s.time_s, want[:, 0], err_msg=f"{path.name}: {label}")
            torque_unit = 0.3048 * 4.4482216152605 if "Foot" in h[_core_index(h)[2]] else 1.0
            np.testing.assert_allclose(np.abs(s.torque_nm), np.abs(want[:, 2]) * torque_unit,
                                       rtol=1e-12, err_msg=f"{path.name}: {label}")
            if label.startswith("garbage"):
                assert any("ignored" in w for w in s.warnings), (path.name, label, s.warnings)


def test_blank_half_repetition_cells_before_the_first_movement(real_data):
    """The 180 °/s export leaves End Pnt 0 blank in its first rows: those samples belong to no
    movement (-1), and the movement count is the number of marker values the file uses."""
    path = real_data / "cybex" / "Tim 10_59_09 AM 180 5 Right 2.csv"
    header, rows = _table(path)
    j = header.index("End Pnt 0")
    cells = [r[j] for r in rows[:-1]]
    s = read_session(path)
    marker = s.extra["rep_marker"]
    assert marker.size == len(cells)
    assert all(m == -1 for m, c in zip(marker, cells) if c == "")
    assert all(m == int(c) for m, c in zip(marker, cells) if c != "")
    assert s.metadata["movements"] == len({c for c in cells if c != ""})
