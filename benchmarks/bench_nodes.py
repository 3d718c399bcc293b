"""Benchmark of the node suite (not a test): prints the two figures issue 4 asks for.

1. Lock-step case 1 at 100 Hz across three processes (``tf-fly``): the real-time factor, simulated
   flight time over the wall time from the first state to the final status (target >= 10x).
2. Real-time mode at 100 Hz for ``--realtime-s`` seconds: deadline misses and p99 loop jitter of the
   controller's timer and of the sim's timer (target 0 misses, p99 jitter <= 2 ms).

Run from a shell with the environment set (``. scripts/env.sh``)::

    python benchmarks/bench_nodes.py [--realtime-s 20] [--json]

The machine's other load matters for both figures: the lock-step loop is two DDS hops per step between
Python processes, and real-time jitter is the scheduling latency of a Python timer. On a virtual
machine the host's load matters too: the script reports the share of CPU time stolen by the
hypervisor during each lock-step flight (``steal`` in /proc/stat), and the median of several flights.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys

from hostload import cpu_times, steal_share  # benchmarks/hostload.py, beside this script


def fly(*args: str) -> dict:
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("bench_nodes: tf-fly is not on PATH; source scripts/env.sh first")
    proc = subprocess.run([exe, "--json", *args], capture_output=True, text=True, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        sys.exit(f"bench_nodes: tf-fly {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return json.loads(lines[0])


def plant_step_us(steps: int = 300) -> float:
    """Wall time of one 10 ms plant step of case 1 (10 RK4 sub-steps) in this process, us.

    The sim's share of every lock-step control step, timed here so that the real-time factor can be
    read against how fast the machine is running Python at the moment.
    """
    import time

    from tf_core.config import load_aircraft, load_reference_problem, load_terrain
    from tf_core.reference import ReferenceGenerator
    from tf_core.scenarios import load_scenario
    from tf_sim_node.flight import Flight

    aircraft, terrain = load_aircraft(), load_terrain()
    table = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()
    flight = Flight(load_scenario("case1"), aircraft, terrain, table, 100.0, 10, False, 600.0)
    t0 = time.perf_counter()
    for _ in range(steps):
        flight.step(0.7, 0.02)
    return (time.perf_counter() - t0) / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realtime-s", type=float, default=20.0, help="length of the real-time flight, s")
    ap.add_argument("--lockstep-runs", type=int, default=3, help="lock-step flights (median reported)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    step_us = plant_step_us()
    runs = []
    for _ in range(max(args.lockstep_runs, 1)):
        before = cpu_times()
        lock = fly("--scenario", "case1", "--mode", "lockstep", "--rate", "100")
        runs.append((lock, steal_share(before, cpu_times())))
    runs.sort(key=lambda r: r[0]["real_time_factor"])
    lock, steal = runs[len(runs) // 2]
    rt = fly("--scenario", "case1", "--mode", "realtime", "--rate", "100",
             "--max-flight-time", repr(args.realtime_s))  # fmt: skip
    result = {
        "lockstep_case1_100hz": {
            "real_time_factor": lock["real_time_factor"],
            "real_time_factors": [r[0]["real_time_factor"] for r in runs],
            "cpu_steal_shares": [r[1] for r in runs],
            "flight_time_s": lock["flight_time_s"],
            "wall_time_s": lock["flight_wall_time_s"],
            "max_rel_diff_vs_core": lock["max_rel_diff_vs_core"],
            "cpu_steal_share": steal,
            "plant_step_us": step_us,
            "target_real_time_factor": 10.0,
        },
        "realtime_100hz": {
            "flight_time_s": rt["flight_time_s"],
            "controller_deadline_misses": rt["deadline_misses"],
            "controller_jitter_p99_ms": _ms(rt["controller_jitter_p99_us"]),
            "controller_latency_p99_ms": _ms(rt["controller_latency_p99_us"]),
            "sim_deadline_misses": rt["sim_loop_deadline_misses"],
            "sim_jitter_p99_ms": _ms(rt["sim_loop_jitter_p99_us"]),
            "target_deadline_misses": 0,
            "target_jitter_p99_ms": 2.0,
        },
    }
    if args.json:
        print(json.dumps(result))
        return
    a, b = result["lockstep_case1_100hz"], result["realtime_100hz"]
    each = ", ".join(
        f"{f:.1f}x" + ("" if st is None else f" ({100 * st:.0f} % stolen)")
        for f, st in zip(a["real_time_factors"], a["cpu_steal_shares"], strict=True)
    )
    print(f"lock-step case 1 @ 100 Hz, 3 processes: real-time factor {a['real_time_factor']:.1f}x, "
          f"median of {len(runs)} ({a['flight_time_s']:.1f} s flown in {a['wall_time_s']:.1f} s; "
          f"target >= 10x); max rel. diff vs core {a['max_rel_diff_vs_core']:.1e}")  # fmt: skip
    print(f"  each run, sorted: {each}; CPU time taken by the hypervisor for other guests (steal)")
    print(f"  one 10 ms plant step (10 RK4 sub-steps) takes {a['plant_step_us']:.0f} us in Python here now")
    print(f"real time @ 100 Hz, {b['flight_time_s']:.1f} s: controller deadline misses "
          f"{b['controller_deadline_misses']}, p99 jitter {b['controller_jitter_p99_ms']:.3f} ms "
          f"(p99 latency {b['controller_latency_p99_ms']:.3f} ms); sim deadline misses "
          f"{b['sim_deadline_misses']:.0f}, p99 jitter {b['sim_jitter_p99_ms']:.3f} ms "
          f"(targets 0 and <= 2 ms)")  # fmt: skip


def _ms(us: float | None) -> float | None:
    return None if us is None else us / 1000.0


if __name__ == "__main__":
    main()
