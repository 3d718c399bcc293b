"""The paper's law beside the NMPC peer on the same flights: safety, tracking, effort and solve time.

Flies, through :func:`tf_core.simulation.simulate_sampled` (the nodes' sampled loop, same plant, same
initial states), the six paper scenarios and a campaign of dispersed flights with:

* ``law/paper``: the paper's law with the scenario's (paper) gains, at 100 Hz;
* ``law/tuned``: the same with the weights of a ``tf-overlay/1`` file (``--overlay``, the output of
  #14's tf-tune; left out without one);
* ``nmpc``: :mod:`tf_core.nmpc` without, and ``nmpc+clr`` with, the clearance constraint, at
  ``--nmpc-rate`` (a solve costs milliseconds here, against microseconds for the law).

The campaign's initial states are drawn with numpy's SeedSequence (seed ``--seed``): dy(0) uniform in
[-100, 1500] ft, dv(0) normal with 60 ft/s sd, dgamma(0) uniform in [-5, 10] deg, and the plant's
C_Lalpha and C_D0 factors (Eq. 55) uniform in [0.85, 1] and [1, 1.6]; each flight lasts
``--campaign-time`` s (the dispersion's transient) and stops at a ground contact. Then real time at
100 Hz through the nodes (tf-fly --mode realtime) for both laws: deadline misses.

Solve times are wall time around each controller call in this process (the same wrapper for both
laws), on whatever the host is doing: the ratio printed is of the same run.

    python benchmarks/compare_nmpc.py [--flights 200] [--workers 2] [--out out/compare_nmpc]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.metrics import flight_metrics
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.overlay import load_overlay
from tf_core.reference import ReferenceGenerator, ReferenceTable
from tf_core.scenarios import Scenario, list_scenarios, load_scenario
from tf_core.simulation import ControllerCore, Dispersion, simulate_sampled
from tf_core.tf_law import LawParameters, TerrainFollowingLaw

MARGIN_FT = 100.0  # NMPC clearance margin over the ground (the reference flies 200 ft above it)


class Timed:
    """Any sampled controller, each solve timed (the same wrapper for the law and the NMPC)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.reference = inner.reference
        self.times: list[float] = []

    def reset(self) -> None:
        self.inner.reset()
        self.times = []

    def solve(self, X, h, V, gamma):
        t0 = time.perf_counter()
        res = self.inner.solve(X, h, V, gamma)
        self.times.append(time.perf_counter() - t0)
        return res


_W: dict = {}  # per-process (per dask worker): aircraft, terrain, reference, NMPC problems


def _init(reference_csv: str, overlay: dict | None, nmpc_kw: dict) -> None:
    key = (reference_csv, repr(overlay), repr(sorted(nmpc_kw.items())))
    if _W.get("key") == key:
        return
    _W["key"] = key
    _W["aircraft"] = load_aircraft()
    _W["terrain"] = load_terrain()
    _W["reference"] = ReferenceTable.load(reference_csv)
    _W["overlay"] = overlay
    _W["nmpc"] = {
        clr: NmpcProblem(
            _W["aircraft"],
            NmpcParameters(clearance=clr, clearance_margin_ft=MARGIN_FT, **nmpc_kw),
            _W["terrain"],
        )
        for clr in (False, True)
    }


def _controller(kind: str, scenario: Scenario):
    ac, ref = _W["aircraft"], _W["reference"]
    if kind == "law/paper":
        return ControllerCore(TerrainFollowingLaw(ac, scenario.law), ref)
    if kind == "law/tuned":
        params = LawParameters(**{**scenario.law.as_dict(), **_W["overlay"]})
        return ControllerCore(TerrainFollowingLaw(ac, params), ref)
    return NmpcController(_W["nmpc"][kind == "nmpc+clr"], ref)


def fly(job: tuple, init: tuple) -> dict:
    """One flight: (controller kind, scenario, dispersion or None, plant factors or None, rate, time,
    plant RK4 step in ms); ``init`` the arguments of :func:`_init` (done once per worker process)."""
    _init(*init)
    kind, scenario_name, dispersion, factors, rate_hz, max_time_s, plant_step_ms = job
    sc = load_scenario(scenario_name)
    if dispersion is not None:
        sc = Scenario(
            sc.name,
            sc.description,
            Dispersion(*dispersion),
            factors[0],
            factors[1],
            None,
            sc.law,
            sc.simulation,
        )
    ac, ref, terrain = _W["aircraft"], _W["reference"], _W["terrain"]
    ctl = Timed(_controller(kind, sc))
    stop = True if dispersion is not None else sc.stop_on_ground_contact
    log = simulate_sampled(
        sc.plant(ac),
        ctl,
        terrain,
        sc.initial_state(ref),
        rate_hz,
        max(1, round(1000.0 / (plant_step_ms * rate_hz))),
        stop,
        max_time_s,
    )
    a = log.arrays()
    m = flight_metrics(a, ref, terrain, log.ended, log.ground_contact)
    r = ref.at(a["X"])
    out = {
        "kind": kind,
        "scenario": scenario_name,
        "ended": log.ended,
        "crashed": m["crashed"],
        "min_dh_ft": m["min_dh_ft"],
        "min_clearance_ft": m["min_ground_clearance_ft"],
        "dy_f_ft": m["dy_f_ft"],
        "dv_f_fps": m["dv_f_fps"],
        "dgamma_f_deg": m["dgamma_f_deg"],
        "eta_rms": float(np.sqrt(np.mean((a["eta"] - r.eta) ** 2))),
        "alpha_rms_deg": float(np.degrees(np.sqrt(np.mean((a["alpha"] - r.alpha) ** 2)))),
        "times_s": ctl.times,
        "failures": getattr(ctl.inner, "failures", int(np.sum(~a["solve_converged"]))),
        "held": getattr(ctl.inner, "held", 0),
        # The flying process and its resident memory after the flight: a worker's memory per flight
        # (test_compare_nmpc_memory; README, NMPC section).
        "worker_pid": os.getpid(),
        "worker_rss_mib": _rss_mib(),
    }
    return out


def _rss_mib() -> float:
    """This process's resident set size, MiB (psutil, a dask dependency)."""
    import psutil

    return psutil.Process().memory_info().rss / 2**20


def campaign_jobs(kinds, n: int, seed: int, time_s: float, nmpc_rate: float, plant_ms: float) -> list[tuple]:
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    dy = rng.uniform(-100.0, 1500.0, n)
    dv = rng.normal(0.0, 60.0, n)
    dg = rng.uniform(-5.0, 10.0, n)
    cla = rng.uniform(0.85, 1.0, n)
    cd0 = rng.uniform(1.0, 1.6, n)
    jobs = []
    for k in kinds:
        rate = 100.0 if k.startswith("law") else nmpc_rate
        for i in range(n):
            jobs.append((k, "nominal", (dy[i], dv[i], dg[i]), (cla[i], cd0[i]), rate, time_s, plant_ms))
    return jobs


def _fmt(v, spec=".1f"):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def summarise(rows: list[dict]) -> dict:
    t = np.concatenate([r["times_s"] for r in rows]) * 1e6
    done = [r for r in rows if r["dy_f_ft"] is not None]
    return {
        "flights": len(rows),
        "worst_undershoot_ft": float(min(r["min_dh_ft"] for r in rows)),
        "min_clearance_ft": float(min(r["min_clearance_ft"] for r in rows)),
        "contacts": int(sum(r["crashed"] for r in rows)),
        "max_abs_dy_f_ft": float(max(abs(r["dy_f_ft"]) for r in done)) if done else None,
        "max_abs_dv_f_fps": float(max(abs(r["dv_f_fps"]) for r in done)) if done else None,
        "max_abs_dgamma_f_deg": float(max(abs(r["dgamma_f_deg"]) for r in done)) if done else None,
        "eta_rms": float(np.mean([r["eta_rms"] for r in rows])),
        "alpha_rms_deg": float(np.mean([r["alpha_rms_deg"] for r in rows])),
        "solve_median_us": float(np.median(t)),
        "solve_p99_us": float(np.percentile(t, 99)),
        "solve_max_us": float(t.max()),
        "solves": int(t.size),
        "failures": int(sum(r["failures"] for r in rows)),
        "held": int(sum(r["held"] for r in rows)),
    }


def table(title: str, stats: dict[str, dict], base: str = "law/paper") -> str:
    head = (
        "| controller | flights | worst undershoot: lowest dh ft | min clearance over ground ft | contacts "
        "| max abs dy_f ft | max abs dv_f ft/s | max abs dgamma_f deg | rms eta - eta* "
        "| rms alpha - alpha* deg | solve median / p99 / max us | solve ratio (median) | not solved (held) |"
    )
    lines = [f"**{title}**", "", head, "|" + " --- |" * 13]
    for k, s in stats.items():
        ratio = s["solve_median_us"] / stats[base]["solve_median_us"] if base in stats else None
        lines.append(
            f"| {k} | {s['flights']} | {_fmt(s['worst_undershoot_ft'])} | {_fmt(s['min_clearance_ft'])} | "
            f"{s['contacts']} | {_fmt(s['max_abs_dy_f_ft'], '.2g')} | {_fmt(s['max_abs_dv_f_fps'], '.2g')} | "
            f"{_fmt(s['max_abs_dgamma_f_deg'], '.2g')} | {_fmt(s['eta_rms'], '.3f')} | "
            f"{_fmt(s['alpha_rms_deg'], '.2f')} | {_fmt(s['solve_median_us'], '.0f')} / "
            f"{_fmt(s['solve_p99_us'], '.0f')} / {_fmt(s['solve_max_us'], '.0f')} | {_fmt(ratio, '.0f')}× | "
            f"{s['failures']} ({s['held']}) |"
        )
    return "\n".join(lines)


def realtime(law: str, seconds: float) -> dict:
    exe = shutil.which("tf-fly")
    if exe is None:
        return {"error": "tf-fly not on PATH (source scripts/env.sh)"}
    args = [exe, "--json", "--scenario", "case1", "--mode", "realtime", "--law", law]
    args += ["--max-flight-time", str(seconds)]
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        return {"error": f"tf-fly exited {proc.returncode}: {proc.stderr[-300:]}"}
    s = json.loads(lines[0])
    keys = (
        "ended",
        "deadline_misses",
        "solve_time_max_us",
        "controller_latency_p99_us",
        "stale_events",
        "samples",
    )
    return {k: s.get(k) for k in keys}


def figure(path: Path, per_kind: dict[str, list[dict]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    kinds = list(per_kind)
    a1.boxplot([np.concatenate([r["times_s"] for r in per_kind[k]]) * 1e6 for k in kinds], whis=(1, 99))
    a1.set_xticks(range(1, len(kinds) + 1), kinds)
    a1.set_yscale("log")
    a1.set_ylabel("solve time per sample, µs (whiskers p1-p99)")
    a1.set_title("solve time (campaign)")
    for k in kinds:
        a2.plot(sorted(r["min_clearance_ft"] for r in per_kind[k]), label=k)
    a2.axhline(0.0, color="k", lw=0.8)
    a2.axhline(MARGIN_FT, color="grey", ls=":", lw=0.8, label=f"NMPC margin {MARGIN_FT:g} ft")
    a2.set_xlabel("flight (sorted)")
    a2.set_ylabel("lowest height over the ground, ft")
    a2.set_title("minimum clearance per campaign flight")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fly_all(args, out: Path, jobs, order, results, ref_csv: Path, overlay, tqdm) -> None:
    """Fly ``jobs`` (in ``order``) on a dask LocalCluster into ``results``, each row also to flights.jsonl."""
    init = (str(ref_csv.resolve()), overlay, {"jit": True} if args.nmpc_jit else {})
    # The campaign's workers: a dask LocalCluster of single-threaded processes (as tf-campaign run).
    from dask.distributed import Client, LocalCluster, as_completed

    with (
        LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        # ``fly`` by reference: this file imported as the module compare_nmpc on the workers (its
        # directory is on their sys.path), not pickled by value as __main__'s. A by-value function
        # brings its own copy of the module's globals with every task, so _W was empty on every
        # flight (two NMPC problems, the terrain and the reference built per flight), and each
        # finished task's copy stayed on the worker while its future was held: ~28 MB per flight,
        # both workers at 9.4-9.9 GiB after 690 flights (README, NMPC section).
        import compare_nmpc as worker

        futures = {
            client.submit(worker.fly, jobs[i], init, pure=False, priority=len(order) - rank): i
            for rank, i in enumerate(order)
        }
        # Each flight's row as it arrives, so an interrupted run leaves them (--from-rows tabulates them).
        with (out / "flights.jsonl").open("w") as rows_file:
            for i, r in enumerate(results):
                if r is not None:
                    rows_file.write(json.dumps({"job": i, **r}) + "\n")
            for f in tqdm(as_completed(futures), total=len(futures), desc="flights", unit="flight"):
                i = futures.pop(f)  # released: the worker forgets the task once its row is here
                results[i] = f.result()
                rows_file.write(json.dumps({"job": i, **results[i]}) + "\n")
                rows_file.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=200, help="campaign flights per controller")
    ap.add_argument("--campaign-time", type=float, default=12.0, help="simulated seconds per campaign flight")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--nmpc-rate", type=float, default=20.0, help="NMPC control rate in the simulations, Hz")
    ap.add_argument(
        "--plant-step-ms",
        type=float,
        default=1.0,
        help="the plant's RK4 step, ms, for every controller (1: the scenarios' 10 sub-steps at 100 Hz); "
        "the scalar plant is most of a flight's cost",
    )
    ap.add_argument("--workers", type=int, default=2, help="dask LocalCluster worker processes")
    ap.add_argument("--overlay", default=None, help="tf-overlay/1 YAML with tuned gains (law/tuned)")
    ap.add_argument(
        "--nmpc-jit",
        action="store_true",
        help="compile the NMPC's NLP with CasADi's JIT (needs a C compiler; falls back interpreted)",
    )
    ap.add_argument("--realtime-s", type=float, default=10.0, help="real-time node flights, s (0: skip)")
    ap.add_argument("--out", default="out/compare_nmpc")
    ap.add_argument(
        "--campaign-nmpc-rate",
        type=float,
        default=None,
        help="NMPC rate in the campaign, Hz (default --nmpc-rate)",
    )
    ap.add_argument(
        "--reuse-paper-rows", default=None, help="an earlier run's flights.jsonl: its paper flights"
    )
    ap.add_argument("--from-rows", default=None, help="tabulate a run's flights.jsonl instead of flying")
    ap.add_argument(
        "--scenarios",
        nargs="*",
        default=["nominal", "case1", "case2", "model_error", "wind0", "wind600"],
        help="paper scenarios to fly in full",
    )
    args = ap.parse_args()
    from tqdm import tqdm

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()
    overlay = load_overlay(args.overlay) if args.overlay else None
    ac, terrain = load_aircraft(), load_terrain()
    reference = ReferenceGenerator(ac, terrain, load_reference_problem()).generate()
    ref_csv = out / "reference.csv"
    reference.save(ref_csv)
    kinds = ["law/paper", *(["law/tuned"] if overlay else []), "nmpc", "nmpc+clr"]
    scen = [s for s in args.scenarios if s in list_scenarios()]
    jobs = [
        (k, s, None, None, 100.0 if k.startswith("law") else args.nmpc_rate, 600.0, args.plant_step_ms)
        for s in scen
        for k in kinds
    ]
    camp_rate = args.campaign_nmpc_rate or args.nmpc_rate
    jobs += campaign_jobs(kinds, args.flights, args.seed, args.campaign_time, camp_rate, args.plant_step_ms)
    # The paper scenarios first (the NMPC's, the longest flights, before the law's), then campaign
    # flight by flight with every controller, so an interrupted run compares the same flights.
    n_paper_jobs = len(scen) * len(kinds)

    def rank(i):
        if i < n_paper_jobs:
            return (0, jobs[i][0].startswith("law"), i)
        return (1, (i - n_paper_jobs) % args.flights, i)

    order = sorted(range(len(jobs)), key=rank)
    results: list = [None] * len(jobs)
    if args.from_rows:
        for line in Path(args.from_rows).read_text().splitlines():
            r = json.loads(line)
            results[r.pop("job")] = r
    else:
        if args.reuse_paper_rows:
            # The paper-scenario flights of an earlier run with the same settings (they come first
            # in the job list and do not depend on the campaign's options).
            for line in Path(args.reuse_paper_rows).read_text().splitlines():
                r = json.loads(line)
                i = r.pop("job")
                if i < n_paper_jobs and (r["kind"], r["scenario"]) == jobs[i][:2]:
                    results[i] = r
            print(f"reused {sum(r is not None for r in results)} paper-scenario flights", file=sys.stderr)
        fly_all(args, out, jobs, [i for i in order if results[i] is None], results, ref_csv, overlay, tqdm)
    n_paper = len(scen) * len(kinds)
    missing = sum(r is None for r in results)
    paper_rows = {}
    for r in results[:n_paper]:
        if r is not None:
            paper_rows.setdefault(r["scenario"], {})[r["kind"]] = r
    # With --from-rows of an interrupted run: the scenarios every controller finished.
    scen = [s for s in scen if len(paper_rows.get(s, {})) == len(kinds)]
    # Campaign flights that every controller finished (all of them unless the run was interrupted).
    camp_rows = results[n_paper:]
    complete = [
        i
        for i in range(args.flights)
        if all(camp_rows[j * args.flights + i] is not None for j in range(len(kinds)))
    ]
    camp = {k: [camp_rows[j * args.flights + i] for i in complete] for j, k in enumerate(kinds)}
    md = [f"Run: `python benchmarks/compare_nmpc.py {' '.join(sys.argv[1:])}`", ""]
    if missing:
        md += [f"**Incomplete: {missing} of {len(results)} flights missing.**", ""]
    if args.overlay:
        md += [f"Tuned gains (law/tuned): `{args.overlay}` = {overlay}", ""]
    md += [
        f"Every flight: `simulate_sampled`, the law at 100 Hz, the NMPC at {args.nmpc_rate:g} Hz "
        f"(in the campaign {camp_rate:g} Hz) "
        f"({'JIT-compiled' if args.nmpc_jit else 'interpreted'} CasADi functions), the plant's RK4 "
        f"step {args.plant_step_ms:g} ms for every controller.",
        "",
    ]
    if scen:
        md.append(
            table(
                f"The {len(scen)} paper scenarios (full flights)",
                {k: summarise([paper_rows[s][k] for s in scen]) for k in kinds},
            )
        )
        md.append("")
    md.append("Per scenario: lowest height over the ground, ft (contacts in bold)")
    md.append("")
    md.append("| scenario | " + " | ".join(kinds) + " |")
    md.append("|" + " --- |" * (len(kinds) + 1))
    for s in scen:
        cells = []
        for k in kinds:
            r = paper_rows[s][k]
            c = _fmt(r["min_clearance_ft"])
            cells.append(f"**{c}**" if r["crashed"] else c)
        md.append(f"| {s} | " + " | ".join(cells) + " |")
    md.append("")
    md.append("Per scenario: dy_f ft / dv_f ft/s at x_f (– : the flight ended before x_f)")
    md.append("")
    md.append("| scenario | " + " | ".join(kinds) + " |")
    md.append("|" + " --- |" * (len(kinds) + 1))
    for s in scen:
        cells = [
            f"{_fmt(paper_rows[s][k]['dy_f_ft'], '.2g')} / {_fmt(paper_rows[s][k]['dv_f_fps'], '.2g')}"
            for k in kinds
        ]
        md.append(f"| {s} | " + " | ".join(cells) + " |")
    md.append("")
    camp_stats = {k: summarise(v) for k, v in camp.items()}
    md.append(
        table(
            f"Campaign: {len(complete)}{'' if len(complete) == args.flights else f' of {args.flights}'} "
            f"dispersed flights (flown by every controller), only the first {args.campaign_time:g} s of each "
            "(the dispersion's transient; a contact later in the flight is not counted)",
            camp_stats,
        )
    )
    rt = {}
    if args.realtime_s > 0:
        for law in ("predictive", "nmpc"):
            rt[law] = realtime(law, args.realtime_s)
        md.append("")
        md.append(
            f"Real time at 100 Hz through the nodes (tf-fly --mode realtime, case 1, {args.realtime_s:g} s):"
        )
        md.append("")
        md.append(
            "| law | ended | samples | deadline misses | solve max us | latency p99 us | stale commands |"
        )
        md.append("| --- | --- | --- | --- | --- | --- | --- |")
        for law, s in rt.items():
            if "error" in s:
                md.append(f"| {law} | {s['error']} | | | | | |")
                continue
            md.append(
                f"| {law} | {s['ended']} | {s['samples']} | {s['deadline_misses']} | "
                f"{_fmt(s['solve_time_max_us'], '.0f')} | "
                f"{_fmt(s['controller_latency_p99_us'], '.0f')} | {s['stale_events']} |"
            )
    figure(out / "compare_nmpc.png", camp)
    elapsed = time.perf_counter() - t_start
    md.append("")
    md.append(
        f"Wall time of the run: {elapsed:.0f} s on {os.cpu_count()} cores, {args.workers} dask workers; "
        f"load average (1/5/15 min) {'/'.join(f'{v:.1f}' for v in load_start)} at the start, "
        f"{'/'.join(f'{v:.1f}' for v in os.getloadavg())} at the end."
    )
    text = "\n".join(md)
    (out / "compare_nmpc.md").write_text(text + "\n")
    dump = {
        "paper": {
            s: {k: {kk: vv for kk, vv in r.items() if kk != "times_s"} for k, r in d.items()}
            for s, d in paper_rows.items()
        },
        "campaign": camp_stats,
        "realtime": rt,
        "elapsed_s": elapsed,
    }
    (out / "compare_nmpc.json").write_text(json.dumps(dump, indent=1))
    print(text)


if __name__ == "__main__":
    sys.exit(main())
