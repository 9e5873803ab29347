"""Speed of ``diagnose``, as a ratio to one evaluation of the model timed in the same run.

Run from the project root (any Python with isocorrect installed)::

    python bench/bench_diagnose.py             # a ~20,000-sample run
    python bench/bench_diagnose.py --quick     # a shorter run, to try it out
    python bench/bench_diagnose.py --thorough  # also the careful path, for comparison

It simulates a run with a hidden effect (friction), then times the whole
``diagnose_run(run, Model("offset"))`` call: every catalogue candidate in every
form, the ladder and the cross-validation, as ``isocorrect diagnose`` runs it.
It also times one forward evaluation of ``offset+friction`` on the same samples,
and prints both and their ratio, in wall-clock time and in this process's CPU
time, with the CPU/wall ratio and the load average: CPU above wall means
several threads (the BLAS library's), wall far above CPU a machine shared with
other work. The target is a diagnosis in at most ``TARGET_S`` seconds of wall
time on a quiet machine; on a shared one, compare the CPU time (and the ratio
to one model evaluation across machines). ``OPENBLAS_NUM_THREADS=1`` in the
environment keeps the BLAS library on one thread, which spares a shared machine
(on a quiet one it costs about half a second). Times are the best of ``--repeat``
calls (3 by default). Nothing here is a unit test: the numbers depend on the
machine.
"""

from __future__ import annotations

import argparse
import os
import time

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.diagnose import candidate_forms, diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.io.session import session_from_frame


#: The diagnosis of the ~20,000-sample run should take at most this long (wall, quiet machine).
TARGET_S = 3.0


def make_run(reps: int):
    truth = Model("offset+friction", E=0.1, phi_deg=90, friction_coef=0.4)
    df = simulate_session(truth, SimulationSpec(speeds_dps=[60, 180], torques_nm=[20, 60],
                                                reps=reps, noise_nm=0.2, lowpass_hz=15.0,
                                                seed=1))
    s = session_from_frame(df)
    s.provenance = {}
    s.extra["acceleration_deg_s2"] = df["acceleration_deg_s2"].to_numpy()
    return truth, run_from_session(s)


def best_of(fn, repeat: int) -> tuple[float, float]:
    """Shortest wall-clock and shortest CPU time of ``repeat`` calls, s."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a shorter run")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many diagnoses (default 3)")
    ap.add_argument("--thorough", action="store_true",
                    help="also time diagnose_run(..., thorough=True), the careful path")
    args = ap.parse_args()
    truth, run = make_run(4 if args.quick else 20)
    forms = candidate_forms(Model("offset"), run)
    one, one_cpu = best_of(lambda: truth.forward(run.kin, run.reference_nm), 50)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    diag, diag_cpu = best_of(lambda: diagnose_run(run, Model("offset")), args.repeat)
    print(f"samples: {len(run)}; candidates: {len({e.name for e, *_ in forms})} catalogue "
          f"effects in {len(forms)} forms; load average {load:.1f} on {os.cpu_count()} CPUs; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    print(f"one model evaluation: {one * 1e3:.3f} ms wall, {one_cpu * 1e3:.3f} ms CPU")
    print(f"diagnose:             {diag:.2f} s wall, {diag_cpu:.2f} s CPU "
          f"(CPU/wall {diag_cpu / diag:.2f})")
    print(f"ratio:                {diag / one:,.0f} model evaluations (wall), "
          f"{diag_cpu / one_cpu:,.0f} (CPU)")
    if not args.quick:
        verdict = "met" if diag <= TARGET_S else (
            "not met" + (" (the machine is busy: see the CPU time)" if load >= 1 else ""))
        print(f"target:               diagnose <= {TARGET_S:g} s wall on a quiet machine: "
              f"{verdict}")
    if args.thorough:
        slow, slow_cpu = best_of(lambda: diagnose_run(run, Model("offset"), thorough=True), 1)
        print(f"thorough:             {slow:.2f} s wall, {slow_cpu:.2f} s CPU "
              f"({slow_cpu / diag_cpu:.1f}× the default's CPU)")


if __name__ == "__main__":
    main()
