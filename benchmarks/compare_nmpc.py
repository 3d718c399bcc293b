"""The paper's law beside the NMPC peer on the same flights: safety, tracking, effort and solve time.

Flies the six paper scenarios in full (:func:`tf_core.simulation.simulate_sampled`, the nodes' sampled
loop) and the campaign ``config/campaigns/nmpc_comparison.yaml`` (``--campaign``; through
:func:`tf_core.campaign.run.fly_chunk`, as ``tf-campaign run`` flies it) with:

* ``law/paper``: the paper's law with the scenario's (paper) gains, at 100 Hz;
* ``law/tuned``: the same with the weights of a ``tf-overlay/1`` file (``--overlay``, the output of
  #14's tf-tune; each scenario takes its own entry; left out without one);
* ``nmpc``: :mod:`tf_core.nmpc` without, and ``nmpc+clr`` with, the clearance constraint, at
  ``--nmpc-rate`` (``--campaign-nmpc-rate`` in the campaign).

In the campaign the law flies each chunk as one batch (the campaigns' path) and the NMPC flight by
flight (it cannot batch); the flights, their plants and their initial states are the campaign file's
(per-flight seeds), so every controller flies the same ones, and ``tf-campaign replay`` can fly any
of them alone. Then real time at 100 Hz through the nodes (tf-fly --mode realtime) for both laws:
deadline misses.

Solve times are wall time around each controller call, timed by the sampled loop itself
(:class:`tf_core.stepper.SolveTimes`, the same for both laws), on whatever the host is doing: the
ratio printed is of the same run. A batch's call solves every flight still flying, so the law's
campaign figure is per flight and period (the call's time over its flights); its per-solve latency
is the paper scenarios' (scalar) and the real-time run's.

    python benchmarks/compare_nmpc.py [--overlay config/overlays/tuned.yaml] [--out out/compare_nmpc]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tf_core.campaign.run import World, fly_chunk, with_options
from tf_core.campaign.spec import CampaignSpec, load_campaign
from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.metrics import flight_metrics
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.overlay import apply_overlay, load_overlay
from tf_core.parameters import CAMPAIGN, FLIGHT, Law
from tf_core.reference import ReferenceGenerator, ReferenceTable
from tf_core.scenarios import list_scenarios, load_scenario
from tf_core.simulation import ControllerCore, simulate_sampled
from tf_core.stepper import SolveTimes

MARGIN_FT = 100.0  # NMPC clearance margin over the ground (the reference flies 200 ft above it)
CAMPAIGN_FILE = Path(__file__).resolve().parents[1] / "config" / "campaigns" / "nmpc_comparison.yaml"

_W: dict = {}  # per-process (per dask worker): the world and the campaign specs


def _init(reference_csv: str) -> World:
    if _W.get("key") != reference_csv:
        _W.clear()
        _W["key"] = reference_csv
        _W["world"] = World(load_aircraft(), load_terrain(), ReferenceTable.load(reference_csv))
    return _W["world"]


def substeps_for(rate_hz: float, plant_step_ms: float) -> int:
    """RK4 sub-steps per control period for a plant step of about ``plant_step_ms``."""
    return max(1, round(1000.0 / (plant_step_ms * rate_hz)))


def fly(job: tuple, init: tuple) -> dict:
    """One paper scenario in full: (controller kind, scenario, rate Hz, plant RK4 step ms); ``init``
    (reference CSV, overlay path or None)."""
    world = _init(init[0])
    kind, name, rate_hz, plant_step_ms = job
    sc = load_scenario(name)
    ac, ref, terrain = world.aircraft, world.reference, world.terrain
    if kind == "law/paper":
        ctl = ControllerCore(sc.controller_law(ac), ref)
    elif kind == "law/tuned":
        ctl = ControllerCore(apply_overlay(sc, load_overlay(init[1], name)).controller_law(ac), ref)
    else:
        params = NmpcParameters(clearance=kind == "nmpc+clr", clearance_margin_ft=MARGIN_FT)
        ctl = NmpcController(NmpcProblem(ac, params, terrain), ref)
    times = SolveTimes()
    log = simulate_sampled(
        sc.plant(ac),
        ctl,
        terrain,
        sc.initial_state(ref),
        rate_hz,
        substeps_for(rate_hz, plant_step_ms),
        sc.stop_on_ground_contact,
        600.0,
        solve_times=times,
    )
    a = log.arrays()
    m = flight_metrics(a, ref, terrain, log.ended, log.ground_contact)
    r = ref.at(a["X"])
    row = {
        "ended": log.ended,
        "crashed": m["crashed"],
        "min_dh_ft": m["min_dh_ft"],
        "min_clearance_ft": m["min_ground_clearance_ft"],
        "dy_f_ft": m["dy_f_ft"],
        "dv_f_fps": m["dv_f_fps"],
        "dgamma_f_deg": m["dgamma_f_deg"],
        "eta_rms": float(np.sqrt(np.mean((a["eta"] - r.eta) ** 2))),
        "alpha_rms_deg": float(np.degrees(np.sqrt(np.mean((a["alpha"] - r.alpha) ** 2)))),
        "failures": getattr(ctl, "failures", int(np.sum(~a["solve_converged"]))),
        "held": getattr(ctl, "held", 0),
    }
    return _record(kind, name, [row], times.times_s)


def campaign_spec(args_or_dict, kind: str) -> CampaignSpec:
    """The comparison campaign as ``kind`` flies it: the file with the run's flights, flight time and
    plant step, and the kind's controller (the tuned overlay's entry for the file's scenario, or the
    NMPC at its rate with or without the clearance constraint)."""
    o = args_or_dict
    spec = load_campaign(o["campaign"])
    sc = spec.scenario
    sim = dataclasses.replace(sc.simulation, substeps=substeps_for(sc.simulation.rate_hz, o["plant_step_ms"]))
    spec = dataclasses.replace(
        spec,
        flights=CAMPAIGN["flights"].check_option("--flights", o["flights"] or spec.flights),
        max_flight_time_s=FLIGHT["max_flight_time_s"].check_option(
            "--campaign-time", o["campaign_time"] or spec.max_flight_time_s
        ),
        scenario=dataclasses.replace(sc, simulation=sim),
    )
    if kind == "law/paper":
        return with_options(spec)
    if kind == "law/tuned":
        return with_options(spec, controller=load_overlay(o["overlay"], sc.name))
    nmpc = {"rate_hz": o["nmpc_rate"], "clearance": kind == "nmpc+clr", "clearance_margin_ft": MARGIN_FT}
    return with_options(spec, law=Law.NMPC, nmpc=nmpc)


def fly_campaign_chunk(job: tuple, init: tuple) -> dict:
    """Campaign flights first .. first + count - 1 of ``kind``: (kind, first, count, options)."""
    world = _init(init[0])
    kind, first, count, options = job
    spec = campaign_spec(options, kind)
    times = SolveTimes()
    cols = fly_chunk(spec, world, first, count, solve_times=times)["columns"]
    nmpc = spec.law == Law.NMPC
    rows = []
    for i in range(count):

        def col(key, i=i):
            v = cols[key][i]
            return v if isinstance(v, str) else v.item()

        rows.append(
            {
                "flight": col("flight"),
                "ended": col("ended"),
                "crashed": bool(col("contact")),
                "min_dh_ft": col("min_dh_ft"),
                "min_clearance_ft": col("min_clearance_ft"),
                **{k: _none_if_nan(col(k)) for k in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg")},
                "eta_rms": col("eta_rms"),
                "alpha_rms_deg": col("alpha_rms_deg"),
                "failures": col("nmpc_failures") if nmpc else col("fp_not_converged"),
                "held": col("nmpc_held") if nmpc else 0,
            }
        )
    # one flight per NMPC call; a batch's call solves all flights still flying: its cost per flight
    return _record(kind, "campaign", rows, times.per_flight_s().tolist(), first=first, batched=not nmpc)


def _none_if_nan(v):
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def _record(kind: str, scenario: str, rows: list[dict], times_s: list[float], **extra) -> dict:
    return {
        "kind": kind,
        "scenario": scenario,
        "rows": rows,
        "times_s": times_s,
        **extra,
        # The flying process and its resident memory after the job: a worker's memory per flight
        # (test_nmpc_memory; README, NMPC section).
        "worker_pid": os.getpid(),
        "worker_rss_mib": _rss_mib(),
    }


def _rss_mib() -> float:
    """This process's resident set size, MiB (psutil, a dask dependency)."""
    import psutil

    return psutil.Process().memory_info().rss / 2**20


def _fmt(v, spec=".1f"):
    return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, spec)


def summarise(records: list[dict]) -> dict:
    """One controller's figures over its records (flights and their solve times)."""
    rows = [r for rec in records for r in rec["rows"]]
    t = np.concatenate([np.asarray(rec["times_s"], float) for rec in records]) * 1e6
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
        "batched": any(rec.get("batched", False) for rec in records),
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
        batched = " (batched: per flight and period)" if s["batched"] else ""
        lines.append(
            f"| {k} | {s['flights']} | {_fmt(s['worst_undershoot_ft'])} | {_fmt(s['min_clearance_ft'])} | "
            f"{s['contacts']} | {_fmt(s['max_abs_dy_f_ft'], '.2g')} | {_fmt(s['max_abs_dv_f_fps'], '.2g')} | "
            f"{_fmt(s['max_abs_dgamma_f_deg'], '.2g')} | {_fmt(s['eta_rms'], '.3f')} | "
            f"{_fmt(s['alpha_rms_deg'], '.2f')} | {_fmt(s['solve_median_us'], '.1f')} / "
            f"{_fmt(s['solve_p99_us'], '.0f')} / {_fmt(s['solve_max_us'], '.0f')}{batched} | "
            f"{_fmt(ratio, '.0f')}× | {s['failures']} ({s['held']}) |"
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
    a1.boxplot([np.concatenate([rec["times_s"] for rec in per_kind[k]]) * 1e6 for k in kinds], whis=(1, 99))
    labels = [k + ("\n(batched)" if k.startswith("law") else "") for k in kinds]
    a1.set_xticks(range(1, len(kinds) + 1), labels)
    a1.set_yscale("log")
    a1.set_ylabel("solve time per flight and period, µs (whiskers p1-p99)")
    a1.set_title("solve time (campaign)")
    for k in kinds:
        a2.plot(sorted(r["min_clearance_ft"] for rec in per_kind[k] for r in rec["rows"]), label=k)
    a2.axhline(0.0, color="k", lw=0.8)
    a2.axhline(MARGIN_FT, color="grey", ls=":", lw=0.8, label=f"NMPC margin {MARGIN_FT:g} ft")
    a2.set_xlabel("flight (sorted)")
    a2.set_ylabel("lowest height over the ground, ft")
    a2.set_title("minimum clearance per campaign flight")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fly_all(args, out: Path, jobs, order, results, init: tuple, tqdm) -> None:
    """Fly ``jobs`` (in ``order``) on a dask LocalCluster into ``results``, each record also to
    flights.jsonl as it arrives (``--from-rows`` tabulates an interrupted run's)."""
    # The campaign's workers: a dask LocalCluster of single-threaded processes (as tf-campaign run).
    from dask.distributed import Client, LocalCluster, as_completed

    with (
        LocalCluster(
            n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        # The functions by reference: this file imported as the module compare_nmpc on the workers
        # (its directory is on their sys.path), not pickled by value as __main__'s. A by-value
        # function brings its own copy of the module's globals with every task, so _W was empty on
        # every flight (two NMPC problems, the terrain and the reference built per flight), and each
        # finished task's copy stayed on the worker while its future was held: ~28 MB per flight,
        # both workers at 9.4-9.9 GiB after 690 flights (README, NMPC section).
        import compare_nmpc as worker

        futures = {}
        for rank, i in enumerate(order):
            fn = worker.fly if jobs[i][0] == "paper" else worker.fly_campaign_chunk
            f = client.submit(fn, jobs[i][1], init, pure=False, priority=len(order) - rank)
            futures[f] = i
        with (out / "flights.jsonl").open("w") as rows_file:
            for f in tqdm(as_completed(futures), total=len(futures), desc="jobs", unit="job"):
                i = futures.pop(f)  # released: the worker forgets the task once its record is here
                results[i] = f.result()
                rows_file.write(json.dumps({"job": i, **results[i]}) + "\n")
                rows_file.flush()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--campaign", default=str(CAMPAIGN_FILE), help="the campaign file of dispersed flights")
    ap.add_argument("--flights", type=int, default=None, help="campaign flights (default: the file's)")
    ap.add_argument(
        "--campaign-time", type=float, default=None, help="simulated seconds per campaign flight (the file's)"
    )
    ap.add_argument("--nmpc-rate", type=float, default=20.0, help="NMPC control rate, paper scenarios, Hz")
    ap.add_argument("--campaign-nmpc-rate", type=float, default=10.0, help="NMPC rate in the campaign, Hz")
    ap.add_argument(
        "--plant-step-ms",
        type=float,
        default=10.0,
        help="the plant's RK4 step, ms, for every controller (1: the scenarios' 10 sub-steps at 100 Hz; 10 "
        "changes a paper flight's lowest point by at most 1.5e-7 ft, README); the scalar plant is most of an "
        "NMPC flight's cost besides its solves",
    )
    ap.add_argument("--workers", type=int, default=2, help="dask LocalCluster worker processes")
    ap.add_argument("--overlay", default=None, help="tf-overlay/1 YAML with tuned gains (law/tuned)")
    ap.add_argument("--nmpc-chunk", type=int, default=5, help="NMPC campaign flights per task")
    ap.add_argument("--realtime-s", type=float, default=10.0, help="real-time node flights, s (0: skip)")
    ap.add_argument("--out", default="out/compare_nmpc")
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
    options = {
        "campaign": args.campaign,
        "flights": args.flights,
        "campaign_time": args.campaign_time,
        "plant_step_ms": args.plant_step_ms,
        "overlay": args.overlay,
        "nmpc_rate": args.campaign_nmpc_rate,
    }
    kinds = ["law/paper", *(["law/tuned"] if args.overlay else []), "nmpc", "nmpc+clr"]
    specs = {k: campaign_spec(options, k) for k in kinds}  # checked here, before any worker starts
    spec = specs["law/paper"]
    ac, terrain = load_aircraft(), load_terrain()
    reference = ReferenceGenerator(ac, terrain, load_reference_problem()).generate()
    ref_csv = out / "reference.csv"
    reference.save(ref_csv)
    scen = [s for s in args.scenarios if s in list_scenarios()]
    jobs = [
        ("paper", (k, s, 100.0 if k.startswith("law") else args.nmpc_rate, args.plant_step_ms))
        for s in scen
        for k in kinds
    ]
    n_paper = len(jobs)
    for k in kinds:
        step = spec.batch_size if k.startswith("law") else args.nmpc_chunk
        for c in range(0, spec.flights, step):
            jobs.append(("campaign", (k, c, min(step, spec.flights - c), options)))

    # The NMPC's paper flights first (the longest), then the campaign by flight index with every
    # controller (so an interrupted run compares the same flights), then the law's paper flights.
    def rank(i):
        kind, job = jobs[i]
        if kind == "paper":
            return (0 if not job[0].startswith("law") else 2, i)
        return (1, job[1], i)

    order = sorted(range(len(jobs)), key=rank)
    results: list = [None] * len(jobs)
    if args.from_rows:
        for line in Path(args.from_rows).read_text().splitlines():
            r = json.loads(line)
            results[r.pop("job")] = r
    else:
        init = (str(ref_csv.resolve()), args.overlay)
        fly_all(args, out, jobs, order, results, init, tqdm)
    t_flights = time.perf_counter() - t_start
    missing = sum(r is None for r in results)
    paper_rows: dict = {}
    for r in results[:n_paper]:
        if r is not None:
            paper_rows.setdefault(r["scenario"], {})[r["kind"]] = r
    # With --from-rows of an interrupted run: the scenarios every controller finished,
    scen = [s for s in scen if len(paper_rows.get(s, {})) == len(kinds)]
    # and the campaign flights every controller finished.
    flown: dict[str, dict[int, tuple]] = {k: {} for k in kinds}
    for rec in results[n_paper:]:
        if rec is not None:
            for j, row in enumerate(rec["rows"]):
                flown[rec["kind"]][row["flight"]] = (rec, j)
    complete = sorted(set.intersection(*(set(v) for v in flown.values())))
    camp = {k: _records_of(flown[k], complete) for k in kinds}
    md = [f"Run: `python benchmarks/compare_nmpc.py {' '.join(sys.argv[1:])}`", ""]
    if missing:
        md += [f"**Incomplete: {missing} of {len(results)} jobs missing.**", ""]
    if args.overlay:
        md += [f"Tuned gains (law/tuned): `{args.overlay}`, each scenario its own entry", ""]
    md += [
        f"Paper scenarios: `simulate_sampled`, the law at 100 Hz, the NMPC at {args.nmpc_rate:g} Hz. "
        f"Campaign `{Path(args.campaign).name}` (seed {spec.seed}): `fly_chunk`, the law in batches of "
        f"{spec.batch_size}, the NMPC at {args.campaign_nmpc_rate:g} Hz flight by flight, the first "
        f"{spec.max_flight_time_s:g} s of each flight. Interpreted CasADi functions; the plant's RK4 "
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
            r = paper_rows[s][k]["rows"][0]
            c = _fmt(r["min_clearance_ft"])
            cells.append(f"**{c}**" if r["crashed"] else c)
        md.append(f"| {s} | " + " | ".join(cells) + " |")
    md.append("")
    md.append("Per scenario: dy_f ft / dv_f ft/s at x_f (– : the flight ended before x_f)")
    md.append("")
    md.append("| scenario | " + " | ".join(kinds) + " |")
    md.append("|" + " --- |" * (len(kinds) + 1))
    for s in scen:
        cells = []
        for k in kinds:
            r = paper_rows[s][k]["rows"][0]
            cells.append(f"{_fmt(r['dy_f_ft'], '.2g')} / {_fmt(r['dv_f_fps'], '.2g')}")
        md.append(f"| {s} | " + " | ".join(cells) + " |")
    md.append("")
    camp_stats = {k: summarise(v) for k, v in camp.items()} if complete else {}
    if camp_stats:
        md.append(
            table(
                f"Campaign: {len(complete)}{'' if len(complete) == spec.flights else f' of {spec.flights}'} "
                f"dispersed flights (flown by every controller), the first {spec.max_flight_time_s:g} s of "
                "each (the dispersion's transient; a contact later in the flight is not counted)",
                camp_stats,
            )
        )
    rt = {}
    t_rt = time.perf_counter()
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
    if complete:
        figure(out / "compare_nmpc.png", camp)
    elapsed = time.perf_counter() - t_start
    md.append("")
    md.append(
        f"Wall time of the run: {elapsed:.0f} s ({t_flights:.0f} s set-up and flights, "
        f"{time.perf_counter() - t_rt:.0f} s the real-time node flights) on {os.cpu_count()} cores, "
        f"{args.workers} dask workers; "
        f"load average (1/5/15 min) {'/'.join(f'{v:.1f}' for v in load_start)} at the start, "
        f"{'/'.join(f'{v:.1f}' for v in os.getloadavg())} at the end."
    )
    text = "\n".join(md)
    (out / "compare_nmpc.md").write_text(text + "\n")
    dump = {
        "paper": {s: {k: r["rows"][0] for k, r in d.items()} for s, d in paper_rows.items()},
        "campaign": camp_stats,
        "realtime": rt,
        "elapsed_s": elapsed,
        "flights_s": t_flights,
    }
    (out / "compare_nmpc.json").write_text(json.dumps(dump, indent=1))
    print(text)


def _records_of(flown: dict[int, tuple], flights: list[int]) -> list[dict]:
    """The records holding ``flights``, their rows cut to those (an interrupted run: the flights every
    controller finished); a record's solve times are its whole chunk's (a batch's cannot be split)."""
    out, wanted = [], set(flights)
    for rec in {id(rec): rec for rec, _j in flown.values()}.values():
        rows = [r for r in rec["rows"] if r["flight"] in wanted]
        if rows:
            out.append({**rec, "rows": rows})
    return out


if __name__ == "__main__":
    sys.exit(main())
