"""Benchmark (not a test): what the fly-up protection costs, with its fast paths and without them.

Three parts, each printed as ratios measured in one run (so a loaded host shifts both sides alike):

``core``      Per control period of a sampled flight (100 Hz), the law's solve alone against the solve
              plus ``FlyUpMonitor.step`` (median and max, ms), with the monitor's fast paths
              (``FlyUpMonitor.fast_path``, the default) and with the generic path, on case 1 (never
              engages) and case 2 (one fly-up, paper gains). The two paths give the same commands.
``fly``       ``tf-fly --scenario case1`` in lock-step, ``--fly-up on`` against ``--fly-up off``,
              alternately (real-time factor and the controller's max solve time).
``batch``     One chunk of the shipped ``paper_dispersions`` campaign (``--flights`` flights cut at
              ``--seconds`` s of flight): cost per flight-step without the fly-up, with it (fast path),
              and with it on the generic path (every flight's recovery integrated until the batch's
              last one climbs away, as before the per-flight early end).

    python benchmarks/bench_fly_up.py [--part core fly batch] [--flights 25] [--seconds 3]

Run it in the environment of ``scripts/env.sh``; ``uptime`` is printed before and after.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import time


def _load():
    return os.getloadavg()


def part_core(max_time_s: float) -> None:
    from tf_core.config import load_aircraft, load_reference_problem, load_terrain
    from tf_core.protection import FlyUpMonitor
    from tf_core.reference import ReferenceGenerator
    from tf_core.scenarios import load_scenario
    from tf_core.simulation import simulate_sampled

    ac, tr = load_aircraft(), load_terrain()
    ref = ReferenceGenerator(ac, tr, load_reference_problem()).generate()
    for name in ("case1", "case2"):
        sc = load_scenario(name)
        rows = {}
        logs = {}
        for label, fast in (
            ("fly-up, fast path", True),
            ("fly-up, generic path", False),
            ("law alone", None),
        ):
            ctl = sc.controller(ac, ref)
            law_t, mon_t = [], []
            solve = ctl.solve

            def timed_solve(*a, _solve=solve, _t=law_t):
                t0 = time.perf_counter()
                r = _solve(*a)
                _t.append(time.perf_counter() - t0)
                return r

            ctl.solve = timed_solve
            mon = None
            if fast is not None:
                mon = FlyUpMonitor(ac, tr)
                mon.fast_path = fast
                step = mon.step

                def timed_step(*a, _step=step, _t=mon_t):
                    t0 = time.perf_counter()
                    r = _step(*a)
                    _t.append(time.perf_counter() - t0)
                    return r

                mon.step = timed_step
            log = simulate_sampled(
                sc.plant(ac), ctl, tr, sc.initial_state(ref), 100.0, 1, False, max_time_s, protection=mon
            )
            tot = [a + b for a, b in zip(law_t, mon_t, strict=False)] if mon_t else law_t
            rows[label] = (statistics.median(tot) * 1e3, max(tot) * 1e3, len(tot))
            logs[label] = log.arrays()
        same = all(
            (logs["fly-up, fast path"][k] == logs["fly-up, generic path"][k]).all()
            for k in ("eta", "alpha", "h")
        )
        print(f"core {name} ({max_time_s:g} s at 100 Hz), solve + monitor per period, ms (median / max):")
        for label, (med, mx, n) in rows.items():
            print(f"  {label:22s} {med:7.3f} / {mx:7.3f}  ({n} periods)")
        fast, generic, alone = (
            rows[k][0] for k in ("fly-up, fast path", "fly-up, generic path", "law alone")
        )
        print(
            f"  fast/generic median ratio {fast / generic:.2f}; "
            f"fast/law-alone median ratio {fast / alone:.2f}; "
            f"commands of the two paths identical: {same}"
        )


def part_fly(repeats: int) -> None:
    res = {"on": [], "off": []}
    for _ in range(repeats):
        for mode in ("on", "off"):
            out = subprocess.run(
                ["tf-fly", "--scenario", "case1", "--fly-up", mode, "--json"],
                capture_output=True,
                text=True,
                timeout=1200,
            )
            if out.returncode != 0:
                print(out.stderr[-2000:], file=sys.stderr)
                raise SystemExit(f"tf-fly --fly-up {mode} failed ({out.returncode})")
            s = json.loads(out.stdout.strip().splitlines()[-1])
            res[mode].append(s)
            print(
                f"fly case1 --fly-up {mode}: real-time factor {s.get('real_time_factor'):.2f}, "
                f"fly-ups {s.get('fly_ups')}, max rel diff vs core {s.get('max_rel_diff_vs_core')}",
                flush=True,
            )
    on = statistics.median(s["real_time_factor"] for s in res["on"])
    off = statistics.median(s["real_time_factor"] for s in res["off"])
    print(f"fly case1 lock-step real-time factor: on {on:.2f}x, off {off:.2f}x, on/off {on / off:.2f}")


def part_batch(flights: int, seconds: float) -> None:
    from tf_core.campaign.run import World, fly_chunk, with_options
    from tf_core.campaign.spec import load_campaign
    from tf_core.config import load_aircraft, load_reference_problem, load_terrain
    from tf_core.protection import FlyUpMonitor
    from tf_core.reference import ReferenceGenerator

    ac, tr = load_aircraft(), load_terrain()
    world = World(ac, tr, ReferenceGenerator(ac, tr, load_reference_problem()).generate())
    spec = dataclasses.replace(load_campaign("paper_dispersions"), max_flight_time_s=seconds)
    steps = flights * seconds * spec.scenario.simulation.rate_hz
    cost = {}
    for label, fly_up, fast in (
        ("law alone", False, True),
        ("fly-up, fast", True, True),
        ("fly-up, generic", True, False),
    ):
        FlyUpMonitor.fast_path = fast
        t0 = time.perf_counter()
        r = fly_chunk(with_options(spec, fly_up=fly_up), world, 0, flights)
        cost[label] = (time.perf_counter() - t0) / steps * 1e6
        print(
            f"batch {flights} flights x {seconds:g} s, {label:16s}: {cost[label]:8.1f} us per flight-step, "
            f"fly-ups {int(r['columns']['fly_ups'].sum())}",
            flush=True,
        )
    FlyUpMonitor.fast_path = True
    print(
        f"batch: fly-up fast / generic {cost['fly-up, fast'] / cost['fly-up, generic']:.2f}; "
        f"fly-up fast / law alone {cost['fly-up, fast'] / cost['law alone']:.2f}"
    )


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--part", nargs="+", choices=("core", "fly", "batch"), default=["core", "fly", "batch"])
    p.add_argument("--core-seconds", type=float, default=20.0, help="flight time of the core part, s")
    p.add_argument("--repeats", type=int, default=1, help="tf-fly pairs (on, off) of the fly part")
    p.add_argument("--flights", type=int, default=25)
    p.add_argument("--seconds", type=float, default=3.0)
    args = p.parse_args()
    print(f"load average before: {_load()}")
    if "core" in args.part:
        part_core(args.core_seconds)
    if "fly" in args.part:
        part_fly(args.repeats)
    if "batch" in args.part:
        part_batch(args.flights, args.seconds)
    print(f"load average after: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
