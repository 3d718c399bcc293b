"""Campaign throughput: batched flights against the scalar ``simulate_sampled``, and a local cluster.

    python benchmarks/bench_campaign.py [--flights 1000] [--batch 1000] [--scalar-flights 3] [--workers 2]
        [--max-time S]

Case-1 dispersions (the paper's gains, 100 Hz, 10 RK4 sub-steps): initial altitude, speed and
flight-path errors around case 1's. Prints, in one run, the cost of one flight-step (one control
period of one flight) on each path, flights per second per core, the CPU time of the batch's tail
(its periods with under 98 % of its ``--batch`` flights still flying), their ratio against the target
(>= 30x), and the wall time of ``--flights`` flights on a local dask cluster of ``--workers`` workers
against the target (1,000 flights <= 30 s on 2 cores). ``--max-time`` cuts every flight at S s of
simulated time (the per-step costs stay comparable; the flight counts then are of shortened flights).
Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from tf_core.campaign.run import World, fly_chunk
from tf_core.campaign.spec import BatchSetup, campaign_from_section
from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.parameters import MODEL_CODES
from tf_core.reference import ReferenceGenerator
from tf_core.schema import Section
from tf_core.simulation import ControllerCore, simulate_sampled


def case1_doc(flights: int, batch: int, max_time: float, model_code: str = "auto") -> dict:
    return {
        "name": "bench_case1",
        "scenario": "case1",
        "flights": flights,
        "seed": 1,
        "batch_size": batch,
        "max_flight_time_s": max_time,
        "initial": {
            "altitude_ft": {
                "dist": "truncated_normal",
                "mean": 600.0,
                "std": 200.0,
                "low": 0.0,
                "high": 1400.0,
            },
            "speed_fps": {"dist": "uniform", "low": 0.0, "high": 557.5},
            "gamma_deg": {"dist": "normal", "mean": 10.0, "std": 2.0},
        },
        "model_code": model_code,
    }


def case1_spec(flights: int, batch: int, max_time: float, model_code: str = "auto"):
    return campaign_from_section(
        Section(case1_doc(flights, batch, max_time, model_code), "bench_campaign.py")
    )


def case1_world() -> World:
    """The shipped aircraft and terrain, and the reference generated on them: what every flight shares."""
    aircraft, terrain = load_aircraft(), load_terrain()
    reference = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate()
    return World(aircraft, terrain, reference)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", type=int, default=1000)
    ap.add_argument("--batch", type=int, default=1000, help="flights in the one-process batch")
    ap.add_argument("--scalar-flights", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-time", type=float, default=600.0)
    ap.add_argument(
        "--model-code", default="auto", choices=MODEL_CODES, help="the batches' plant periods (default auto)"
    )
    args = ap.parse_args()
    world = case1_world()
    aircraft, terrain, reference = world.aircraft, world.terrain, world.reference
    spec = case1_spec(args.flights, args.batch, args.max_time, args.model_code)
    sc = spec.scenario
    print(f"host: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")

    # scalar path, one flight at a time
    t_scalar, steps_scalar = 0.0, 0
    for k in range(args.scalar_flights):
        setup = BatchSetup(aircraft, reference, [spec.flight(k)], scalar=True)
        t0 = time.process_time()
        log = simulate_sampled(
            setup.plant,
            ControllerCore(sc.controller_law(aircraft), reference),
            terrain,
            setup.initial,
            100.0,
            10,
            spec.stop_on_ground_contact,
            spec.max_flight_time_s,
        )
        t_scalar += time.process_time() - t0
        steps_scalar += len(log.X)
    per_step_scalar = t_scalar / steps_scalar
    # batched path, one batch in this process
    n = min(args.batch, args.flights)
    thinned = [0.0, None]  # CPU time in periods with under 98 % of the batch still flying; last stamp

    def tick(batch):
        now = time.process_time()
        if thinned[1] is not None and len(batch.active) < 0.98 * n:
            thinned[0] += now - thinned[1]
        thinned[1] = now

    t0 = time.process_time()
    res = fly_chunk(spec, world, 0, n, tick)
    t_batch = time.process_time() - t0
    ran = ", ".join(sorted(set(res["columns"]["plant_code"])))
    print(f"batch plant: {ran} (model_code {args.model_code})")
    steps_batch = int(np.sum(res["columns"]["samples"]))
    per_step_batch = t_batch / steps_batch
    mean_steps = steps_batch / n
    ratio = per_step_scalar / per_step_batch
    print(
        f"scalar simulate_sampled: {per_step_scalar * 1e6:8.1f} us per flight-step "
        f"({args.scalar_flights} flights, {steps_scalar} steps, {t_scalar:.1f} s CPU) -> "
        f"{1.0 / (per_step_scalar * mean_steps):.3f} flights/s/core"
    )
    print(
        f"batched ({n} flights):    {per_step_batch * 1e6:8.1f} us per flight-step "
        f"({steps_batch} steps, {t_batch:.1f} s CPU) -> "
        f"{1.0 / (per_step_batch * mean_steps):.3f} flights/s/core"
    )
    print(
        f"  the batch's tail (under 98 % of its flights still flying): {thinned[0]:.1f} s, "
        f"{100.0 * thinned[0] / t_batch:.0f} % of its CPU time"
    )
    print(f"batched / scalar: {ratio:.1f}x (target >= 30x: {ratio / 30:.2f} of it)")
    print(f"load average now {os.getloadavg()[0]:.1f}")

    if args.workers:
        from tf_core.campaign.run import CampaignRun, execute

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "bench_case1.yaml"
            import yaml

            # one chunk per worker: large batches amortise numpy's per-call cost
            doc = case1_doc(
                args.flights, max(1, -(-args.flights // args.workers)), args.max_time, args.model_code
            )
            path.write_text(yaml.safe_dump(doc))
            run, spec2, _ = CampaignRun.prepare(path, Path(tmp) / "run", lambda reference=True: world)
            load0 = os.getloadavg()[0]
            t0 = time.perf_counter()
            execute(run, spec2, world, workers=args.workers, progress=False)
            wall = time.perf_counter() - t0
            table, _ = run.assemble()
            steps = int(np.sum(table.column("samples").to_numpy()))
        per = wall * args.workers / steps
        print(
            f"{args.flights} flights on a local cluster of {args.workers} workers: {wall:.1f} s wall, "
            f"{steps} flight-steps, {per * 1e6:.1f} us wall x workers per flight-step "
            f"(load average {load0:.1f} -> {os.getloadavg()[0]:.1f})"
        )
        full = 1000 * 7000 * per / args.workers if args.max_time < 600.0 else wall * 1000 / args.flights
        print(
            f"  1,000 full case-1 flights (~7,000 steps each) at this rate: {full:.0f} s "
            f"(target <= 30 s: {30.0 / full:.2f} of the speed needed)"
        )


if __name__ == "__main__":
    main()
