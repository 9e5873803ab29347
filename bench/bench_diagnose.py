"""Speed of ``diagnose``, as a ratio to one evaluation of the model timed in the same run.

Run from the project root (any Python with isocorrect installed)::

    python bench/bench_diagnose.py            # a ~20,000-sample run
    python bench/bench_diagnose.py --quick    # a shorter run, to try it out

It simulates a run with a hidden effect (friction), then times
``diagnose_run(run, Model("offset"))`` (every catalogue candidate, the ladder
and the cross-validation) and one forward evaluation of ``offset+friction`` on
the same samples, and prints both and their ratio, in wall-clock time and in
this process's CPU time (on a shared machine the CPU time is the steadier of
the two; the ratio is what to compare across machines). Nothing here is a unit
test: the numbers depend on the machine.
"""

from __future__ import annotations

import argparse
import time

from isocorrect import Model, SimulationSpec, simulate_session
from isocorrect.diagnose.diagnose import diagnose_run
from isocorrect.diagnose.run import run_from_session
from isocorrect.effects.registry import CATALOGUE
from isocorrect.io.session import session_from_frame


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
    ap.add_argument("--repeat", type=int, default=1, help="best of this many diagnoses")
    args = ap.parse_args()
    truth, run = make_run(4 if args.quick else 20)
    one, one_cpu = best_of(lambda: truth.forward(run.kin, run.reference_nm), 50)
    diag, diag_cpu = best_of(lambda: diagnose_run(run, Model("offset")), args.repeat)
    print(f"samples: {len(run)}; candidates: {len(CATALOGUE) - 1} catalogue effects")
    print(f"one model evaluation: {one * 1e3:.3f} ms wall, {one_cpu * 1e3:.3f} ms CPU")
    print(f"diagnose:             {diag:.2f} s wall, {diag_cpu:.2f} s CPU")
    print(f"ratio:                {diag / one:,.0f} model evaluations (wall), "
          f"{diag_cpu / one_cpu:,.0f} (CPU)")


if __name__ == "__main__":
    main()
