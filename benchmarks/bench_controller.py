"""Benchmark (not a test): one paper-mode scenario and one control solve, against the issue's targets.

    .venv/bin/python benchmarks/bench_controller.py [--repeat N]

* wall time of case 1 in paper mode (RK4 in X, step 1e-4: about 16,800 steps and 67,000 solves of
  the fixed-point law); target <= 2 s on this machine;
* median time of one control solve (``TerrainFollowingLaw.solve``, scalar path) over the states of that
  flight, warm-started as in the flight; target <= 20 us.

Both are printed with their ratio to the target (< 1 meets it). The best of ``--repeat`` runs is taken
for the flight, since the machine is shared.
"""

from __future__ import annotations

import argparse
import statistics
import time

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_paper

FLIGHT_TARGET_S = 2.0
SOLVE_TARGET_US = 20.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="flights to time (best is reported)")
    args = parser.parse_args()
    aircraft, terrain = load_aircraft(), load_terrain()
    reference = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()
    sc = load_scenario("case1")
    law = sc.controller_law(aircraft)
    times, log = [], None
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        log = simulate_paper(
            sc.plant_aircraft(aircraft),
            law,
            reference,
            terrain,
            sc.initial_state(reference),
            sc.wind,
            sc.simulation.step,
            False,
        )
        times.append(time.perf_counter() - t0)
    best = min(times)
    steps, solves = len(log.X) - 1, len(log.solve_X)
    print(
        f"paper-mode case 1: {best:.3f} s for {steps} RK4 steps and {solves} solves "
        f"(best of {len(times)}); target {FLIGHT_TARGET_S:.1f} s -> ratio {best / FLIGHT_TARGET_S:.2f}"
    )

    # One solve at each node of the flight, warm-started from the control applied there (as in flight).
    refs = reference.at  # scalar look-up, outside the timed region
    cases = [
        (h, V, g, refs(X), (e, a))
        for X, h, V, g, e, a in zip(log.X, log.h, log.V, log.gamma, log.eta, log.alpha, strict=True)
    ]
    per = []
    solve = law.solve
    for _ in range(3):
        for h, V, g, r, w in cases:
            t0 = time.perf_counter_ns()
            solve(h, V, g, r, w)
            per.append(time.perf_counter_ns() - t0)
    med_us = statistics.median(per) / 1000.0
    print(
        f"one control solve: median {med_us:.2f} us over {len(per)} solves; "
        f"target {SOLVE_TARGET_US:.0f} us -> ratio {med_us / SOLVE_TARGET_US:.2f}"
    )


if __name__ == "__main__":
    main()
