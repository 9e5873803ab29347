"""Speed of ``isocorrect apply``, as ratios against baselines timed in the same run.

Run from the project root (any Python with isocorrect installed)::

    python bench/bench_apply.py            # full run (1,000,000 rows; 1,000 files)
    python bench/bench_apply.py --quick    # smaller sizes, to try it out
    python bench/bench_apply.py --only 2b  # one case (1, 1b, 2, 2b, 3)

What it measures (each a fresh process, best of ``--repeat`` runs):

1. ``isocorrect apply`` on a 1,000,000-row CSV, writing the per-sample CSV with
   bounds, against a floor: a separate Python process that reads the same file
   with pyarrow and writes a table of the output's shape (its rows, and as many
   float, integer, text and bool columns as the output has) with pyarrow.
   Target: ≤ 1.5 × the floor. Then the same for a file of short movements (thousands
   of repetitions), with the terminal report printed (not --quiet): printing the
   per-repetition table must not dominate. Target: ≤ 1.5 × its floor too.
2. A batch of 1,000 files of 6,000 rows: files per second with 1 and with 2
   workers. Target: ≥ 1.7 × faster with 2 (on a machine with ≥ 2 cores).
2b. Many small files: a batch of 500 files of 2,500 rows with 1 worker, against a
   floor timed in the same run: a separate Python process that reads each file with
   pyarrow and writes two tables of the outputs' shapes (per sample and per movement)
   with pyarrow. Target: ≥ 35 files/s on a quiet 2-core machine, and ≤ 4 × the floor's
   time per file (the same target where the floor does 140 files/s; the ratio can be
   compared between machines).
3. ``isocorrect --help`` against ``python -c "import typer"``. Target ≤ 2 ×.

Nothing here is a unit test: the numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PY = sys.executable
APPLY_OPTS = ["--offset-cm", "3", "--arm-length-cm", "40", "--phi-deg", "100",
              "--offset-sd-cm", "0.4", "--phi-sd-deg", "5", "--limb-mass-kg", "4.5",
              "--limb-com-cm", "20", "--limb-mass-sd-kg", "0.45"]

FLOOR_TABLE = r"""
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pcsv


def table(t, n, shape):  # n rows of the output's columns, kind by kind, from the input t
    num = [c for c in t.column_names if pa.types.is_floating(t.schema.field(c).type)]
    cols = []
    for i, kind in enumerate(shape.split(",")):
        if kind == "f":
            cols.append(t.column(num[i % len(num)]).slice(0, n))
        elif kind == "i":
            cols.append(pa.array(np.arange(n, dtype=np.int64) // 1000))
        elif kind == "b":
            cols.append(pa.array(np.arange(n) % 3 == 0))
        else:
            cols.append(pa.array(np.where(np.arange(n) % 3 == 0, "con", "rest")))
    return pa.Table.from_arrays(cols, names=[f"c{i}" for i in range(len(cols))])
"""

# one file: read it, write a table of the output's shape
FLOOR = FLOOR_TABLE + r"""
src, dst, shape = sys.argv[1], sys.argv[2], sys.argv[3]
t = pcsv.read_csv(src)
with open(dst, "wb") as fh:
    pcsv.write_csv(table(t, t.num_rows, shape), fh)
"""

# every file of a folder: read it, write its two tables (per sample, per movement)
FLOOR_FILES = FLOOR_TABLE + r"""
src, dst = Path(sys.argv[1]), Path(sys.argv[2])
shapes, reps_rows = sys.argv[3:5], int(sys.argv[5])
for f in sorted(src.rglob("*.csv")):
    t = pcsv.read_csv(f)
    out = dst / f.relative_to(src)
    out.parent.mkdir(parents=True, exist_ok=True)
    for suffix, shape, n in (("", shapes[0], t.num_rows), ("_reps", shapes[1], reps_rows)):
        with open(out.with_name(out.stem + suffix + ".csv"), "wb") as fh:
            pcsv.write_csv(table(t, n, shape), fh)
"""


def output_shape(path: Path) -> str:
    """The kinds of an output CSV's columns, e.g. ``f,f,i,s,b`` (float, int, text, bool)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    t = pcsv.read_csv(path)  # (the provenance is in a sidecar)
    kinds = []
    for f in t.schema:
        kinds.append("f" if pa.types.is_floating(f.type) else
                     "i" if pa.types.is_integer(f.type) else
                     "b" if pa.types.is_boolean(f.type) else "s")
    return ",".join(kinds)


def timed(cmd: list[str], repeat: int, env=None) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, env=env)
        dt = time.perf_counter() - t0
        if res.returncode not in (0,):
            sys.stderr.write(res.stderr.decode(errors="replace")[-2000:])
            raise SystemExit(f"failed: {' '.join(cmd[:6])}...")
        best = min(best, dt)
    return best


def make_session(path: Path, rows: int, fs_hz: float, seed: int = 1,
                 short: bool = False) -> None:
    """A simulated knee session of about ``rows`` rows (offset+gravity, noise); ``short``:
    movements of 10° at 300 °/s (thousands of repetitions in a long file)."""
    from isocorrect.io.write import write_columns
    from isocorrect.physics.model import Model
    from isocorrect.physics.simulation import SimulationSpec, simulate_session

    per_rep = 2 * (90 / 60 + 0.3) * fs_hz + 2 * (90 / 180 + 0.3) * fs_hz
    if short:
        per_rep = 2 * (10 / 300 + 0.04) * fs_hz
    reps = max(1, int(rows / per_rep) + 1)
    model = Model("offset+gravity", E=0.075, phi_deg=100, limb_mass_kg=4.5, limb_com_m=0.2)
    extra = dict(range_deg=(-10.0, 0.0), ramp_s=0.02) if short else {}
    spec = SimulationSpec(speeds_dps=[300.0] if short else [60.0, 180.0], torques_nm=[150.0],
                          reps=reps, profile="physiological", contraction="concentric",
                          fs_hz=fs_hz, noise_nm=0.5, lowpass_hz=min(20.0, fs_hz / 4),
                          seed=seed, **extra)
    df = simulate_session(model, spec).iloc[:rows]
    cols = {k: df[k].to_numpy() for k in df.columns}
    write_columns(cols, path, {"tool": "isocorrect", "command": "simulate"})


def clinic(folder: Path, n_files: int, rows: int, seed: int) -> Path:
    """A folder of ``n_files`` copies of one simulated session (100 Hz), 50 per sub-folder."""
    one = folder.with_name(folder.name + ".csv")
    make_session(one, rows, fs_hz=100.0, seed=seed)
    for i in range(n_files):
        sub = folder / f"patient {i // 50:02d}"
        sub.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(one, sub / f"session {i:04d}.csv")
    return folder


def small_batch(tmp: Path, n_files: int, env, repeat: int) -> None:
    """[2b]: files per second of a batch of small files (1 worker) against its I/O floor."""
    folder = clinic(tmp / "small clinic", n_files, 2500, seed=3)
    print(f"\n[2b] batch of {n_files} files of 2,500 rows, 1 worker")
    out = tmp / "small out"
    app = timed([PY, "-m", "isocorrect", "--quiet", "apply", str(folder), *APPLY_OPTS,
                 "--out", str(out), "--workers", "1", "--force"], repeat, env)
    first = out / "patient 00" / "session 0000_corrected.csv"
    reps = first.with_name(first.stem + "_reps.csv")
    n_reps = sum(1 for _ in open(reps)) - 1
    floor = timed([PY, "-c", FLOOR_FILES, str(folder), str(tmp / "small floor"),
                   output_shape(first), output_shape(reps), str(n_reps)], repeat)
    print(f"    floor (pyarrow read + write of both tables, one process): {floor:6.2f} s, "
          f"{n_files / floor:6.1f} files/s")
    print(f"    isocorrect apply --workers 1:                             {app:6.2f} s, "
          f"{n_files / app:6.1f} files/s  (target ≥ 35)")
    print(f"    ratio apply / floor: {app / floor:.2f}  (target ≤ 4)")


def one_file(tmp: Path, rows: int, env, repeat: int) -> None:
    """[1]: a long file, output CSV with bounds, against its I/O floor."""
    big = tmp / "big.csv"
    make_session(big, rows, fs_hz=1000.0)
    print(f"\n[1] apply on {rows:,} rows ({big.stat().st_size / 1e6:.0f} MB CSV)")
    app = timed([PY, "-m", "isocorrect", "--quiet", "apply", str(big), *APPLY_OPTS,
                 "--out", str(tmp / "big_out.csv"), "--force"], repeat, env)
    shape = output_shape(tmp / "big_out.csv")
    floor = timed([PY, "-c", FLOOR, str(big), str(tmp / "floor.csv"), shape], repeat)
    print(f"    output: {len(shape.split(','))} columns ({shape.count('f')} float, "
          f"{shape.count('i')} integer, {shape.count('s')} text, {shape.count('b')} bool)")
    print(f"    floor (pyarrow read + write, separate process): {floor:6.2f} s")
    print(f"    isocorrect apply (samples + bounds + reps):     {app:6.2f} s")
    print(f"    ratio apply / floor: {app / floor:.2f}  (target ≤ 1.5)")


def short_movements(tmp: Path, rows: int, env, repeat: int) -> None:
    """[1b]: a long file of short movements, its terminal report printed."""
    short = tmp / "short.csv"
    make_session(short, rows, fs_hz=1000.0, short=True)
    print(f"\n[1b] apply on {rows:,} rows of short movements, report printed")
    app = timed([PY, "-m", "isocorrect", "apply", str(short), *APPLY_OPTS,
                 "--out", str(tmp / "short_out.csv"), "--force"], repeat, env)
    reps = sum(1 for _ in open(tmp / "short_out_reps.csv")) - 2
    shape = output_shape(tmp / "short_out.csv")
    floor = timed([PY, "-c", FLOOR, str(short), str(tmp / "floor.csv"), shape], repeat)
    print(f"    {reps:,} movements; floor {floor:6.2f} s, apply {app:6.2f} s, "
          f"ratio {app / floor:.2f}  (target ≤ 1.5)")


def batch(tmp: Path, n_files: int, env) -> None:
    """[2]: files per second of a batch with 1 and with 2 workers."""
    folder = clinic(tmp / "clinic", n_files, 6000, seed=2)
    print(f"\n[2] batch of {n_files} files of 6,000 rows")
    rates = {}
    for w in (1, 2):
        out = tmp / f"out{w}"
        dt = timed([PY, "-m", "isocorrect", "--quiet", "apply", str(folder), *APPLY_OPTS,
                    "--out", str(out), "--workers", str(w), "--force"], 1, env)
        rates[w] = n_files / dt
        print(f"    {w} worker{'s' if w > 1 else ' '}: {dt:6.2f} s, {rates[w]:6.1f} files/s")
    print(f"    speed-up with 2 workers: {rates[2] / rates[1]:.2f}×  (target ≥ 1.7)")


def startup(env, repeat: int) -> None:
    """[3]: ``isocorrect --help`` against importing typer."""
    base = timed([PY, "-c", "import typer"], max(repeat, 5))
    helpt = timed([PY, "-m", "isocorrect", "--help"], max(repeat, 5), env)
    print(f"\n[3] start-up: python -c 'import typer' {base:.3f} s, "
          f"isocorrect --help {helpt:.3f} s, ratio {helpt / base:.2f}  (target ≤ 2)")


CASES = ("1", "1b", "2", "2b", "3")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--only", default=",".join(CASES),
                    help=f"the cases to run, comma-separated (default: all of {','.join(CASES)})")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    only = set(args.only.split(","))
    if only - set(CASES):
        ap.error(f"--only: unknown case(s) {','.join(sorted(only - set(CASES)))}")
    rows = 200_000 if args.quick else 1_000_000
    tmp = Path(tempfile.mkdtemp(prefix="isocorrect-bench-"))
    env = dict(os.environ, NO_COLOR="1")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    try:
        print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average "
              f"{load:.2f}, folder {tmp}")
        if "1" in only:
            one_file(tmp, rows, env, args.repeat)
        if "1b" in only:
            short_movements(tmp, rows, env, args.repeat)
        if "2" in only:
            batch(tmp, 100 if args.quick else 1000, env)
        if "2b" in only:
            small_batch(tmp, 100 if args.quick else 500, env, args.repeat)
        if "3" in only:
            startup(env, args.repeat)
        if hasattr(os, "getloadavg"):
            print(f"\nload average at the end: {os.getloadavg()[0]:.2f}")
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
