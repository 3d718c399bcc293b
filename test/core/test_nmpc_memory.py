"""The NMPC's memory over many flights in one process: the NLP is built once, not per flight.

The README's NMPC comparison stopped with both dask workers at 9.4-9.9 GiB after 690 flights. Measured
(README, NMPC section): ``benchmarks/compare_nmpc.py`` pickled its worker function by value from
``__main__``, so every task came with its own copy of the module's globals: the per-worker cache was
empty on every flight, two NMPC problems (about 15 MB each, interpreted CasADi) were built per flight,
and each finished task's copy stayed on the worker while the client held its future (all of them, to
the end): about 28 MB per flight and worker. ``tf-campaign run --law nmpc`` built one problem per
flight and freed it (0.37 MiB per flight of growth in one process, 0.01 after the fix).

Fixed at the source: :func:`tf_core.nmpc.shared_nlp` builds each (model, settings) once per process
(a bounded number of them),
and the benchmark submits its function by reference and releases each future once its row is in.
No wall time is asserted.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import OrderedDict
from pathlib import Path

import casadi
import numpy as np
import pytest

import tf_core.nmpc as nmpc_module
from tf_core.campaign.run import World, fly_chunk
from tf_core.campaign.spec import BatchSetup, campaign_from_section
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.schema import Section
from tf_core.simulation import simulate_sampled

REPO = Path(__file__).resolve().parents[2]

# A margin no other test uses: this module's problem is not in the process's cache yet.
MARGIN_FT = 123.0


def _spec(flights: int):
    doc = {
        "name": "tmem",
        "scenario": "case1",
        "flights": flights,
        "seed": 11,
        "batch_size": 1,
        "max_flight_time_s": 0.5,
        "law": "nmpc",
        "nmpc": {"rate_hz": 20.0, "clearance": True, "clearance_margin_ft": MARGIN_FT},
        "initial": {"altitude_ft": {"dist": "uniform", "low": 0.0, "high": 1400.0}},
        "plant": {"cd0_factor": {"dist": "uniform", "low": 1.0, "high": 1.5}},
    }
    return campaign_from_section(Section(doc, "tmem.yaml"))


def test_campaign_flights_in_one_process_build_the_nlp_once(monkeypatch, aircraft, terrain, reference_table):
    """Five ``law: nmpc`` campaign flights, flown as a worker flies them (``fly_chunk``), call
    ``casadi.nlpsol`` once; before the fix once per flight (5)."""
    calls = []
    real = casadi.nlpsol

    def counting(*args, **kwargs):
        calls.append(args[1])
        return real(*args, **kwargs)

    monkeypatch.setattr(casadi, "nlpsol", counting)
    world = World(aircraft, terrain, reference_table)
    spec = _spec(5)
    builds = nmpc_module.NLP_BUILDS
    rows = [fly_chunk(spec, world, k, 1)["columns"] for k in range(5)]
    assert calls == ["sqpmethod"], calls
    assert nmpc_module.NLP_BUILDS == builds + 1
    assert all(r["nmpc_solves"][0] == r["samples"][0] >= 10 for r in rows)  # 0.5 s at 20 Hz: all flew
    # Equal settings give the same solver; other settings (or another model) their own.
    p = NmpcParameters(clearance=True, clearance_margin_ft=MARGIN_FT)
    a, b = NmpcProblem(aircraft, p, terrain), NmpcProblem(aircraft, NmpcParameters(**p.as_dict()), terrain)
    assert a._solver is b._solver and len(calls) == 1
    wider = NmpcParameters(clearance=True, clearance_margin_ft=MARGIN_FT + 1.0)
    other = NmpcProblem(aircraft, wider, terrain)
    assert other._solver is not a._solver and len(calls) == 2


def test_the_process_keeps_a_bounded_number_of_nlps(monkeypatch, aircraft, terrain):
    """A sweep over NMPC settings does not keep every solver: beyond ``NLP_CACHE_SIZE`` the least
    recently used is dropped (and built again when asked for)."""
    monkeypatch.setattr(nmpc_module, "_NLPS", OrderedDict())
    monkeypatch.setattr(nmpc_module, "NLP_CACHE_SIZE", 2)
    p = [NmpcParameters(horizon_steps=4, clearance=True, clearance_margin_ft=m) for m in (10.0, 20.0, 30.0)]
    builds = nmpc_module.NLP_BUILDS
    first = NmpcProblem(aircraft, p[0], terrain)._solver
    NmpcProblem(aircraft, p[1], terrain)
    assert NmpcProblem(aircraft, p[0], terrain)._solver is first  # used again: now the most recent
    NmpcProblem(aircraft, p[2], terrain)  # drops p[1], the least recently used
    assert len(nmpc_module._NLPS) == 2 and nmpc_module.NLP_BUILDS == builds + 3
    assert NmpcProblem(aircraft, p[0], terrain)._solver is first
    NmpcProblem(aircraft, p[1], terrain)
    assert nmpc_module.NLP_BUILDS == builds + 4


def test_a_shared_solver_flies_what_a_private_one_flies(aircraft, terrain, reference_table):
    """A flight on the process's shared solver, after other flights used it, equals the same flight on
    a solver built for it alone (``_build_nlp``, outside the cache), sample for sample."""
    spec = _spec(3)
    p = NmpcParameters(clearance=True, clearance_margin_ft=MARGIN_FT)
    logs = []
    for private in (False, True):
        problem = NmpcProblem(aircraft, p, terrain)
        if private:
            problem._solver = nmpc_module._build_nlp(aircraft, p).solver
        # Flight 2 is compared: the shared solver has flown flights 0 and 1 before it, the private none.
        for k in (2,) if private else (0, 1, 2):
            setup = BatchSetup(aircraft, reference_table, [spec.flight(k)], scalar=True)
            ctl = NmpcController(problem, reference_table)
            log = simulate_sampled(setup.plant, ctl, terrain, setup.initial, 20.0, 50, True, 0.5)
        logs.append(log.arrays())
    shared, private = logs
    for name in ("X", "h", "V", "gamma", "eta", "alpha", "solve_iterations", "solve_converged"):
        assert np.array_equal(shared[name], private[name]), name


@pytest.mark.slow
def test_compare_nmpc_workers_memory_stays_flat(tmp_path):
    """``benchmarks/compare_nmpc.py`` run as a script (its function from ``__main__``) on two dask
    workers: 16 short NMPC flights, one per task (and the law's 8 as one batch); each record holds its
    worker's RSS after the task. From a worker's 3rd NMPC flight to its last the RSS may grow by less
    than 40 MiB.

    Measured with this test's command as it was then (12 flights per worker, one row each): before
    the fix each worker grew by 250 MiB from its 3rd flight to its 12th (27.8 MiB per flight,
    223 -> 474 MiB), after it by 0.2 MiB (160.1 -> 160.3 MiB). With 5-s flights (60 per worker):
    before 24 -> 1824 MiB per worker, after 160 -> 166 MiB.
    """
    out = tmp_path / "cmp"
    cmd = [
        sys.executable,
        str(REPO / "benchmarks" / "compare_nmpc.py"),
        "--flights",
        "8",
        "--campaign-time",
        "0.5",
        "--campaign-nmpc-rate",
        "10",
        "--plant-step-ms",
        "5",
        "--nmpc-chunk",
        "1",
        "--workers",
        "2",
        "--realtime-s",
        "0",
        "--scenarios",
        "--out",
        str(out),
    ]
    subprocess.run(cmd, check=True, cwd=tmp_path, capture_output=True, timeout=900)
    records = [json.loads(line) for line in (out / "flights.jsonl").read_text().splitlines()]
    # law/paper: the 8 flights as one batch; nmpc and nmpc+clr: one flight per task (--nmpc-chunk 1)
    assert (
        sorted((r["kind"], len(r["rows"])) for r in records)
        == [("law/paper", 8)] + [("nmpc", 1)] * 8 + [("nmpc+clr", 1)] * 8
    )
    by_worker: dict[int, list[float]] = {}
    for r in records:  # in the order they arrived; a worker runs one task at a time
        if r["kind"].startswith("nmpc"):
            by_worker.setdefault(r["worker_pid"], []).append(r["worker_rss_mib"])
    assert len(by_worker) == 2
    # dask spreads the 16 tasks as it likes (12 and 4 seen): one worker has run 8 or more, and every
    # worker that ran 4 or more is measured from its 3rd flight on (a leak of 28 MiB per flight, as
    # before the fix, grows a worker of 8 flights by 140 MiB)
    assert max(len(rss) for rss in by_worker.values()) >= 8
    for pid, rss in by_worker.items():
        print(f"worker {pid}: {len(rss)} flights, RSS {rss[0]:.1f} .. {rss[-1]:.1f} MiB")
        if len(rss) >= 4:
            assert rss[-1] - rss[2] < 40.0, (pid, rss)
