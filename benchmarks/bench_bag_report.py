"""Benchmark (not a test): ``tf-bag report`` of a 70 s, 100 Hz flight; target <= 2 s (issue 5).

Flies case 1 through the node suite at 100 Hz with ``tf-fly --out`` (which records the bag), then
times the report on that bag: the metrics alone (what ``tf-bag report --json`` computes) and with the
three PNG figures (``--out``). Prints each as a ratio to the target, median of 3.

    python benchmarks/bench_bag_report.py [--bag EXISTING_BAG]

Run it in the environment of ``scripts/env.sh`` (ROS_DOMAIN_ID and discovery range set).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 2.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bag", type=Path, help="use this bag instead of flying a new one")
    args = parser.parse_args()
    from tf_bag.flight import read_flight
    from tf_bag.report import flight_report
    from tf_core.config import load_terrain
    from tf_core.plots import plot_flight

    with tempfile.TemporaryDirectory() as tmp:
        bag = args.bag
        if bag is None:
            out = Path(tmp) / "flight"
            print("flying case 1 at 100 Hz with tf-fly --out (about 30 s) ...", file=sys.stderr)
            subprocess.run(
                ["tf-fly", "--scenario", "case1", "--rate", "100", "--out", str(out)],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            bag = out / "bag"
        terrain = load_terrain()
        metrics, full = [], []
        for i in range(3):
            t0 = time.perf_counter()
            flight = read_flight(bag)
            report = flight_report(flight, terrain)
            t1 = time.perf_counter()
            rec = flight.record
            plot_flight(rec.arrays(rec.lockstep()), rec.reference, terrain, Path(tmp), "bench")
            t2 = time.perf_counter()
            metrics.append(t1 - t0)
            full.append(t2 - t0)
            if i == 0:
                print(f"bag {bag}: {report['samples']} states over {report['flight_time_s']:.1f} s of flight")
    m, f = statistics.median(metrics), statistics.median(full)
    print(f"tf-bag report, metrics (--json): {m:.2f} s; target {TARGET_S} s -> ratio {m / TARGET_S:.2f}")
    print(f"tf-bag report, with figures (--out): {f:.2f} s; target {TARGET_S} s -> ratio {f / TARGET_S:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
