"""Speed of :func:`isocorrect.io.readers.read_session` on large plain tables in a foreign layout.

Run from the project root (any Python with isocorrect installed)::

    python bench/bench_read.py              # 1,000,000 rows, each layout
    python bench/bench_read.py --rows 200000 --repeat 1

For each layout a table of ``--rows`` rows whose columns do not use
isocorrect's own names is written to a temporary folder::

    comma       Time (ms),Angle [rad],Torque [ft-lb],Speed(deg/sec)        (LF)
    semicolon   the same names, ';' delimiter, decimal comma, BOM, CRLF,
                a comment line before the header

and timed (each a fresh process, best of ``--repeat`` runs) against a floor:
a separate Python process that reads the same file with ``pyarrow.csv``
(numbers as float64, the same delimiter and decimal point) and takes every
column as a numpy array. Target: ``read_session`` ≤ 1.5 × the floor.

Nothing here is a unit test: the numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = sys.executable

HEADER = ["Time (ms)", "Angle [rad]", "Torque [ft-lb]", "Speed(deg/sec)"]

READ = r"""
import sys
from isocorrect.io.readers import read_session
s = read_session(sys.argv[1])
assert len(s) == int(sys.argv[2]), len(s)
"""

FLOOR = r"""
import sys
import pyarrow as pa
import pyarrow.csv as pcsv
path, skip, delim, dec, n = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], int(sys.argv[5])
t = pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows=skip),
                  parse_options=pcsv.ParseOptions(delimiter=delim),
                  convert_options=pcsv.ConvertOptions(decimal_point=dec))
cols = [t.column(i).to_numpy() for i in range(t.num_columns)]
assert t.num_rows == n
"""


def write_table(path: Path, rows: int, layout: str) -> tuple[int, str, str]:
    """Write the foreign-layout table; returns (lines before the header, delimiter, decimal)."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.csv as pcsv

    fs = 1000.0
    t = np.arange(rows) / fs
    omega = 2 * np.pi / 3.0
    angle = np.radians(50 + 40 * np.sin(omega * t))
    speed = np.degrees(np.radians(40) * omega * np.cos(omega * t))
    rng = np.random.default_rng(1)
    torque = 80 * np.sin(omega * t + 0.4) + rng.normal(0, 0.5, rows)
    table = pa.table({"a": np.round(t * 1000.0, 3), "b": np.round(angle, 6),
                      "c": np.round(torque, 4), "d": np.round(speed, 4)})
    sink = pa.BufferOutputStream()
    pcsv.write_csv(table, sink, write_options=pcsv.WriteOptions(include_header=False))
    body = sink.getvalue().to_pybytes()
    if layout == "comma":
        head = (",".join(HEADER) + "\n").encode()
        path.write_bytes(head + body)
        return 0, ",", "."
    body = body.replace(b",", b";").replace(b".", b",").replace(b"\n", b"\r\n")
    head = ("# exported by a lab program\r\n" + ";".join(HEADER) + "\r\n").encode()
    path.write_bytes(b"\xef\xbb\xbf" + head + body)
    return 1, ";", ","


def timed(cmd: list[str], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True)
        dt = time.perf_counter() - t0
        if res.returncode != 0:
            sys.stderr.write(res.stderr.decode(errors="replace")[-2000:])
            raise SystemExit(f"failed: {' '.join(cmd[:4])}...")
        best = min(best, dt)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--layout", choices=["comma", "semicolon", "both"], default="both")
    a = ap.parse_args(argv)
    layouts = ["comma", "semicolon"] if a.layout == "both" else [a.layout]
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for layout in layouts:
            path = Path(tmp) / f"foreign_{layout}.csv"
            skip, delim, dec = write_table(path, a.rows, layout)
            mb = path.stat().st_size / 1e6
            t_read = timed([PY, "-c", READ, str(path), str(a.rows)], a.repeat)
            t_floor = timed([PY, "-c", FLOOR, str(path), str(skip), delim, dec, str(a.rows)],
                            a.repeat)
            ratio = t_read / t_floor
            worst = max(worst, ratio)
            print(f"{layout:10s} {a.rows:>9,d} rows {mb:6.1f} MB   read_session {t_read:6.2f} s"
                  f"   pyarrow floor {t_floor:6.2f} s   ratio {ratio:4.2f} (target <= 1.5)")
    print(f"worst ratio {worst:.2f}: {'OK' if worst <= 1.5 else 'above target'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
