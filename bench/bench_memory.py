"""Memory of ``isocorrect apply``: peak resident bytes per row, against the output table.

Run from the project root (any Python with isocorrect installed)::

    python bench/bench_memory.py              # 1,000,000 and 5,000,000 rows
    python bench/bench_memory.py --rows 200000

For each size, a simulated session is written, then ``isocorrect apply`` runs on it in a
fresh process writing the per-sample CSV with bounds; its peak resident set (``ru_maxrss``
of that process, from ``wait4``) is printed per row, beside the size of the per-sample
output table in memory (its columns × 8 bytes a row) and the ratio of the two. The same
run on a 1,000-row file gives the interpreter's own footprint, which is subtracted.
The sessions are made in processes of their own, and this one stays small: Linux
carries a process's peak resident set over to the programs it starts, so a large
parent would be measured instead of the command.

The library path is measured too: ``correct_file`` in a script, its result only (the
per-sample columns are made when asked for) and with every column made (as a caller
reading ``result.samples`` has them), each net of the same on the 1,000-row file.

Nothing here is a unit test: the numbers depend on the machine and the libraries.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_apply import APPLY_OPTS  # noqa: E402  (the standard library only, at import)

PY = sys.executable


def peak_rss_bytes(cmd: list[str]) -> int:
    """Peak resident set of ``cmd`` (a fresh process), bytes."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"failed: {' '.join(cmd[:6])}...\n{err[-2000:]}")
    return usage.ru_maxrss * 1024  # kilobytes on Linux


def output_columns(path: Path) -> int:
    with open(path, encoding="utf-8") as fh:
        return len(fh.readline().split(","))


MAKE = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from bench_apply import make_session
make_session(Path(sys.argv[2]), int(sys.argv[3]), fs_hz=1000.0)
"""


def make_input(src: Path, rows: int) -> None:
    """The simulated session, made in a process of its own.

    Not in this one: a process started from this one inherits its peak resident set
    (Linux carries the high-water mark across ``exec``), so this process must stay small.
    """
    subprocess.run([PY, "-c", MAKE, str(Path(__file__).resolve().parent), str(src), str(rows)],
                   check=True)


#: The library path: ``correct_file`` with the same settings, then (``whole``) every column
#: of the per-sample table, as a caller reading ``result.samples`` gets them.
LIBRARY = """
import sys
from isocorrect.correct import correct_file
from isocorrect.correct.settings import settings_from_values
settings = settings_from_values(offset_cm=3, arm_length_cm=40, phi_deg=100, offset_sd_cm=0.4,
                                phi_sd_deg=5, limb_mass_kg=4.5, limb_com_cm=20,
                                limb_mass_sd_kg=0.45)
res = correct_file(sys.argv[1], settings)
if sys.argv[2] == "whole":
    table = {k: res.columns[k] for k in res.columns}
"""


def measure(folder: Path, rows: int) -> dict:
    src = folder / f"session_{rows}.csv"
    out = folder / f"out_{rows}.csv"
    make_input(src, rows)
    peak = peak_rss_bytes([PY, "-m", "isocorrect", "-q", "apply", str(src), *APPLY_OPTS,
                           "--out", str(out)])
    ncols = output_columns(out)
    lib = {how: peak_rss_bytes([PY, "-c", LIBRARY, str(src), how]) for how in ("lazy", "whole")}
    return {"rows": rows, "peak": peak, "ncols": ncols, "library": lib}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, nargs="*", default=[1_000_000, 5_000_000])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        small = measure(folder, 1_000)
        base = small["peak"]
        print(f"interpreter and libraries (a 1,000-row file): {base / 1e6:.0f} MB")
        print(f"{'rows':>10} {'peak MB':>9} {'B/row':>7} {'B/row net':>10} "
              f"{'table B/row':>12} {'net/table':>10}")
        library = []
        for n in args.rows:
            m = measure(folder, n)
            table = 8 * m["ncols"]
            net = (m["peak"] - base) / n
            print(f"{n:>10,} {m['peak'] / 1e6:>9.0f} {m['peak'] / n:>7.0f} {net:>10.0f} "
                  f"{table:>12} {net / table:>9.2f}x")
            library.append((n, table, {k: (v - small["library"][k]) / n
                                       for k, v in m["library"].items()}))
            for p in folder.glob(f"*_{n}*"):
                p.unlink()
        print("\nlibrary (correct_file in a script, net B/row and against the table):")
        for n, table, lib in library:
            print(f"{n:>10,}  result only: {lib['lazy']:>5.0f} ({lib['lazy'] / table:.2f}x)  "
                  f"with every column made: {lib['whole']:>5.0f} ({lib['whole'] / table:.2f}x)")


if __name__ == "__main__":
    main()
