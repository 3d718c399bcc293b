"""Benchmark of the node suite (not a test): prints the two figures issue 4 asks for.

1. Lock-step case 1 at 100 Hz across three processes (``tf-fly``): the real-time factor, simulated
   flight time over the wall time from the first state to the final status (target >= 10x).
2. Real-time mode at 100 Hz for ``--realtime-s`` seconds: deadline misses and p99 loop jitter of the
   controller's timer and of the sim's timer (target 0 misses, p99 jitter <= 2 ms).

Run from a shell with the environment set (``. scripts/env.sh``)::

    python benchmarks/bench_nodes.py [--realtime-s 20] [--json]

The machine's other load matters for both figures: the lock-step loop is two DDS hops per step between
Python processes, and real-time jitter is the scheduling latency of a Python timer.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys


def fly(*args: str) -> dict:
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("bench_nodes: tf-fly is not on PATH; source scripts/env.sh first")
    proc = subprocess.run([exe, "--json", *args], capture_output=True, text=True, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        sys.exit(f"bench_nodes: tf-fly {' '.join(args)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return json.loads(lines[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realtime-s", type=float, default=20.0, help="length of the real-time flight, s")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    lock = fly("--scenario", "case1", "--mode", "lockstep", "--rate", "100")
    rt = fly("--scenario", "case1", "--mode", "realtime", "--rate", "100",
             "--max-flight-time", repr(args.realtime_s))  # fmt: skip
    result = {
        "lockstep_case1_100hz": {
            "real_time_factor": lock["real_time_factor"],
            "flight_time_s": lock["flight_time_s"],
            "wall_time_s": lock["flight_wall_time_s"],
            "max_rel_diff_vs_core": lock["max_rel_diff_vs_core"],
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
    print(f"lock-step case 1 @ 100 Hz, 3 processes: real-time factor {a['real_time_factor']:.1f}x "
          f"({a['flight_time_s']:.1f} s flown in {a['wall_time_s']:.1f} s; target >= 10x); "
          f"max rel. diff vs core {a['max_rel_diff_vs_core']:.1e}")  # fmt: skip
    print(f"real time @ 100 Hz, {b['flight_time_s']:.1f} s: controller deadline misses "
          f"{b['controller_deadline_misses']}, p99 jitter {b['controller_jitter_p99_ms']:.3f} ms "
          f"(p99 latency {b['controller_latency_p99_ms']:.3f} ms); sim deadline misses "
          f"{b['sim_deadline_misses']:.0f}, p99 jitter {b['sim_jitter_p99_ms']:.3f} ms "
          f"(targets 0 and <= 2 ms)")  # fmt: skip


def _ms(us: float | None) -> float | None:
    return None if us is None else us / 1000.0


if __name__ == "__main__":
    main()
