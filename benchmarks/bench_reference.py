"""Benchmark (not a test): reference generation time on the default data against the 2 s target.

    PYTHONPATH=src/tf_core .venv/bin/python benchmarks/bench_reference.py [--repeat N]

Times ``ReferenceGenerator(...).generate()`` on config/aircraft.yaml, terrain.yaml and reference.yaml
(issue 2: target <= 2 s on the 2-core machine). Loading the configuration and building the generator
are excluded, as in the CLI's ``generation_time_s``. Prints the median of N runs (default 3), each run
and the median / target ratio (<= 1 meets the target).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "tf_core"))

from tf_core.config import load_aircraft, load_reference_problem, load_terrain  # noqa: E402
from tf_core.reference import ReferenceGenerator  # noqa: E402

TARGET_S = 2.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="number of timed runs (default 3)")
    args = parser.parse_args(argv)
    config = REPO / "config"
    aircraft = load_aircraft(config / "aircraft.yaml")
    terrain = load_terrain(config / "terrain.yaml")
    problem = load_reference_problem(config / "reference.yaml")
    times = []
    table = None
    for _ in range(max(1, args.repeat)):
        generator = ReferenceGenerator(aircraft, terrain, problem)
        t0 = time.perf_counter()
        table = generator.generate()
        times.append(time.perf_counter() - t0)
    median = statistics.median(times)
    print(
        f"reference generation (default data, {len(table.X)} rows, flight time {table.flight_time_s:.3f} s)"
    )
    print(f"  runs      {', '.join(f'{t:.3f}' for t in times)} s")
    print(
        f"  median    {median:.3f} s   target {TARGET_S:.1f} s   ratio {median / TARGET_S:.2f} "
        f"({'meets' if median <= TARGET_S else 'misses'} the target)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
