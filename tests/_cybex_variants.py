"""Variants of the real Cybex/HUMAC exports as clinics hold them (blank, missing or garbage
auxiliary columns, shuffled columns, no closing row, CRLF/LF, trailing blank lines), shared by the
reader tests and the count/peak tests."""

from __future__ import annotations

import csv
import io

import numpy as np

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
