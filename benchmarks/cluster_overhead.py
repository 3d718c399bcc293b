"""Where a local dask cluster's time goes against plain processes, for the same chunks of flights.

    python benchmarks/cluster_overhead.py [--flights 1000] [--max-time 10] [--workers 2] [--rounds 3]

Case-1 dispersions as in ``bench_campaign.py``, one chunk per worker (2 by default). Each round flies the
chunks on a cluster from :func:`tf_core.campaign.run.local_cluster` (dask's statistical profiler off),
on the same cluster with the profiler on (dask's default), and in plain processes side by side
(``multiprocessing``, no dask), in an order that rotates from round to round. Prints for each: the
cluster's start, each chunk's wall and CPU time in its process, the CPU the calling process spent
meanwhile (scheduler and nannies), the wall time x workers and the chunks' CPU per flight-step, and the
hypervisor's steal. Not a test: nothing is asserted.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time

import numpy as np
from bench_campaign import case1_spec, case1_world

from tf_core.campaign.run import fly_chunk, local_cluster


def cpu_steal() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs so far (/proc/stat; zeros where it does not exist)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except OSError:
        return 0, 0
    return fields[7], sum(fields)


def steal_since(before: tuple[int, int]) -> str:
    now = cpu_steal()
    total = now[1] - before[1]
    return f", CPU steal {100.0 * (now[0] - before[0]) / total:.1f} %" if total > 0 else ""


def timed_chunk(spec, world, first: int, count: int):
    """One chunk with its own wall and CPU time: (flight-steps, wall s, CPU s)."""
    t0, c0 = time.perf_counter(), time.process_time()
    result = fly_chunk(spec, world, first, count)
    return int(np.sum(result["columns"]["samples"])), time.perf_counter() - t0, time.process_time() - c0


def _plain(job):
    return timed_chunk(*job)


def report(label: str, chunks, wall: float, extra: str = "") -> None:
    """One line: each chunk's wall/CPU, and per flight-step the wall x workers and the chunks' CPU
    (the CPU figure is the steadier one where the hypervisor steals time)."""
    steps = sum(c[0] for c in chunks)
    each = ", ".join(f"{w:.1f}/{c:.1f}" for _, w, c in chunks)
    cpu = sum(c for _, _, c in chunks)
    print(
        f"{label}: chunks wall/CPU {each} s; {wall:.1f} s wall, per flight-step "
        f"{wall * len(chunks) / steps * 1e6:.1f} us wall x workers, {cpu / steps * 1e6:.1f} us CPU{extra}"
    )


def on_cluster(profiler: bool, spec, world, jobs) -> None:
    from dask.distributed import Client

    t0 = time.perf_counter()
    cluster = local_cluster(len(jobs), profiler=profiler)
    with cluster, Client(cluster) as client:
        started = time.perf_counter() - t0
        s, w = client.scatter(spec, broadcast=True), client.scatter(world, broadcast=True)
        c0, t1, st = time.process_time(), time.perf_counter(), cpu_steal()
        chunks = client.gather([client.submit(timed_chunk, s, w, f, n, pure=False) for f, n in jobs])
        wall, mine = time.perf_counter() - t1, time.process_time() - c0
        stolen = steal_since(st)
    report(
        f"cluster, profiler {'on ' if profiler else 'off'}",
        chunks,
        wall,
        f"; start {started:.1f} s, calling process {mine:.1f} s CPU meanwhile{stolen}",
    )


def plain(spec, world, jobs) -> None:
    t0, st = time.perf_counter(), cpu_steal()
    with multiprocessing.get_context("spawn").Pool(len(jobs)) as pool:
        chunks = pool.map(_plain, [(spec, world, f, n) for f, n in jobs])
    wall = time.perf_counter() - t0
    report("plain processes side by side", chunks, wall, f" (pool start included){steal_since(st)}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--flights", type=int, default=1000)
    ap.add_argument("--max-time", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    world = case1_world()
    per = -(-args.flights // args.workers)
    spec = case1_spec(args.flights, per, args.max_time)
    jobs = [(f, min(per, args.flights - f)) for f in range(0, args.flights, per)]
    print(f"host: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; chunks {jobs}")
    for k in range(args.rounds):
        # the host's speed drifts within minutes: each round flies all three, in a rotating order
        runs = [
            lambda: on_cluster(False, spec, world, jobs),
            lambda: on_cluster(True, spec, world, jobs),
            lambda: plain(spec, world, jobs),
        ]
        for i in range(3):
            runs[(i + k) % 3]()
    print(f"load average now {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
