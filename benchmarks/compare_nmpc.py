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
(:class:`tf_core.stepper.SolveTimes`, the same for both laws, the law's reference look-up included),
on whatever the host is doing: the ratio printed is of the same run. A batch's call solves every
flight still flying, so the law's campaign figure is per flight and period (the call's time over its
flights) and the campaign table gives no ratio; the law's per-solve latency is the paper scenarios'
(scalar) and the real-time run's.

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

from tf_core.campaign.run import World, fly_chunk, local_cluster, with_options
from tf_core.campaign.spec import CampaignSpec, load_campaign
from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.errors import InputError
from tf_core.metrics import flight_metrics
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.overlay import apply_overlay, load_overlay
from tf_core.parameters import CAMPAIGN, FLIGHT, NMPC, SIMULATION, Law
from tf_core.reference import ReferenceGenerator, ReferenceTable
from tf_core.scenarios import list_scenarios, load_scenario
from tf_core.simulation import ControllerCore, simulate_sampled
from tf_core.stepper import SolveTimes

CAMPAIGN_FILE = Path(__file__).resolve().parents[1] / "config" / "campaigns" / "nmpc_comparison.yaml"

_W: dict = {}  # per-process (per dask worker): the aircraft, terrain and reference


def _init(reference_csv: str) -> World:
    if _W.get("key") != reference_csv:
        _W.clear()
        _W["key"] = reference_csv
        _W["world"] = World(load_aircraft(), load_terrain(), ReferenceTable.load(reference_csv))
    return _W["world"]


def fly(job: tuple, init: tuple) -> dict:
    """One paper scenario in full: (controller kind, scenario, rate Hz, plant RK4 step s, NMPC clearance
    margin ft); ``init`` (reference CSV, overlay path or None)."""
    world = _init(init[0])
    kind, name, rate_hz, plant_step_s, margin_ft = job
    sc = load_scenario(name)
    ac, ref, terrain = world.aircraft, world.reference, world.terrain
    if kind == "law/paper":
        ctl = ControllerCore(sc.controller_law(ac), ref)
    elif kind == "law/tuned":
        ctl = ControllerCore(apply_overlay(sc, load_overlay(init[1], name)).controller_law(ac), ref)
    else:
        params = NmpcParameters(clearance=kind == "nmpc+clr", clearance_margin_ft=margin_ft)
        ctl = NmpcController(NmpcProblem(ac, params, terrain), ref)
    rate, substeps = sc.simulation.with_plant_step(plant_step_s).at_rate(rate_hz)
    times = SolveTimes()
    log = simulate_sampled(
        sc.plant(ac),
        ctl,
        terrain,
        sc.initial_state(ref),
        rate,
        substeps,
        sc.stop_on_ground_contact,
        FLIGHT["max_flight_time_s"].default,
        solve_times=times,
    )
    m = flight_metrics(log.arrays(), ref, terrain, log.ended, log.ground_contact)
    row = {
        "ended": log.ended,
        "crashed": m["crashed"],
        "min_dh_ft": m["min_dh_ft"],
        "min_clearance_ft": m["min_ground_clearance_ft"],
        **{k: m[k] for k in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg", "eta_rms", "alpha_rms_deg")},
        "failures": getattr(ctl, "failures", m["fp_not_converged"]),
        "held": getattr(ctl, "held", 0),
    }
    return _record(kind, name, [row], times.times_s, batched=False)


def campaign_spec(options: dict, kind: str) -> CampaignSpec:
    """The comparison campaign as ``kind`` flies it: the file with the run's flights, flight time and
    plant step, and the kind's controller (the tuned overlay's entry for the file's scenario, or the
    NMPC at its rate with or without the clearance constraint)."""
    o = options
    spec = load_campaign(o["campaign"])
    sc = spec.scenario
    spec = dataclasses.replace(
        spec,
        flights=spec.flights if o["flights"] is None else o["flights"],
        max_flight_time_s=spec.max_flight_time_s if o["campaign_time"] is None else o["campaign_time"],
        scenario=dataclasses.replace(sc, simulation=sc.simulation.with_plant_step(o["plant_step_s"])),
    )
    if kind == "law/paper":
        return with_options(spec)
    if kind == "law/tuned":
        return with_options(spec, controller=load_overlay(o["overlay"], sc.name))
    nmpc = {"rate_hz": o["nmpc_rate"], "clearance": kind == "nmpc+clr", "clearance_margin_ft": o["margin_ft"]}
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
            return v.item() if isinstance(v, np.generic) else v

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
    # one flight per NMPC call; a batch's call solves all flights still flying: its cost per flight,
    # with the flights of each call (summarise weights by them)
    extra = {} if nmpc else {"flights": times.flights}
    return _record(
        kind, "campaign", rows, times.per_flight_s().tolist(), first=first, batched=not nmpc, **extra
    )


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


def weighted_times_s(record: dict) -> np.ndarray:
    """A record's solve times, s, each repeated once per flight of its call (a batch's call solved
    ``flights`` flights at the stored time per flight; a scalar call one)."""
    return np.repeat(np.asarray(record["times_s"], float), record.get("flights", 1))


def summarise(records: list[dict]) -> dict:
    """One controller's figures over its records (flights and their solve times).

    A batch's record holds one time per call, already divided by its flights; the median and
    percentiles weight each call by its flights (every flight-period counts once).
    """
    rows = [r for rec in records for r in rec["rows"]]
    t = (
        np.concatenate(
            [
                np.repeat(np.asarray(rec["times_s"], float), rec.get("flights", [1] * len(rec["times_s"])))
                for rec in records
            ]
        )
        * 1e6
    )
    done = [r for r in rows if r["dy_f_ft"] is not None]
    effort = np.array([[r["eta_rms"], r["alpha_rms_deg"]] for r in rows], float)
    return {
        "flights": len(rows),
        "worst_undershoot_ft": float(min(r["min_dh_ft"] for r in rows)),
        "min_clearance_ft": float(min(r["min_clearance_ft"] for r in rows)),
        "contacts": int(sum(r["crashed"] for r in rows)),
        "max_abs_dy_f_ft": float(max(abs(r["dy_f_ft"]) for r in done)) if done else None,
        "max_abs_dv_f_fps": float(max(abs(r["dv_f_fps"]) for r in done)) if done else None,
        "max_abs_dgamma_f_deg": float(max(abs(r["dgamma_f_deg"]) for r in done)) if done else None,
        # a flight that diverged has a non-finite command in its last sample: left out, and counted
        "eta_rms": float(np.nanmean(effort[:, 0])),
        "alpha_rms_deg": float(np.nanmean(effort[:, 1])),
        "effort_nonfinite": int(np.sum(~np.isfinite(effort).all(axis=1))),
        "solve_median_us": float(np.median(t)),
        "solve_p99_us": float(np.percentile(t, 99)),
        "solve_max_us": float(t.max()),
        "solves": int(t.size),
        "batched": any(rec["batched"] for rec in records),
        "failures": int(sum(r["failures"] for r in rows)),
        "held": int(sum(r["held"] for r in rows)),
    }


def table(title: str, stats: dict[str, dict], base: str = "law/paper") -> str:
    """The side-by-side table; the solve-time ratio is against ``base``'s median, and only between
    per-solve figures (a batched law's cost per flight and period is not a solve's latency)."""
    head = (
        "| controller | flights | worst undershoot: lowest dh ft | min clearance over ground ft | contacts "
        "| max abs dy_f ft | max abs dv_f ft/s | max abs dgamma_f deg | rms eta - eta* "
        "| rms alpha - alpha* deg | solve median / p99 / max us | solve ratio (median) | not solved (held) |"
    )
    lines = [f"**{title}**", "", head, "|" + " --- |" * 13]
    b = stats.get(base)
    for k, s in stats.items():
        ratio = (
            s["solve_median_us"] / b["solve_median_us"] if b and not (b["batched"] or s["batched"]) else None
        )
        batched = " (batched: per flight and period)" if s["batched"] else ""
        nonfinite = f" ({s['effort_nonfinite']} non-finite left out)" if s["effort_nonfinite"] else ""
        lines.append(
            f"| {k} | {s['flights']} | {_fmt(s['worst_undershoot_ft'])} | {_fmt(s['min_clearance_ft'])} | "
            f"{s['contacts']} | {_fmt(s['max_abs_dy_f_ft'], '.2g')} | {_fmt(s['max_abs_dv_f_fps'], '.2g')} | "
            f"{_fmt(s['max_abs_dgamma_f_deg'], '.2g')} | {_fmt(s['eta_rms'], '.3f')} | "
            f"{_fmt(s['alpha_rms_deg'], '.2f')}{nonfinite} | {_fmt(s['solve_median_us'], '.1f')} / "
            f"{_fmt(s['solve_p99_us'], '.0f')} / {_fmt(s['solve_max_us'], '.0f')}{batched} | "
            f"{_fmt(ratio, '.0f') + '×' if ratio is not None else '–'} | {s['failures']} ({s['held']}) |"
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


def figure(path: Path, per_kind: dict[str, list[dict]], margin_ft: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    kinds = list(per_kind)
    a1.boxplot(
        [np.concatenate([weighted_times_s(r) for r in per_kind[k]]) * 1e6 for k in kinds],
        whis=(1, 99),
    )
    labels = [k + ("\n(batched)" if any(r["batched"] for r in per_kind[k]) else "") for k in kinds]
    a1.set_xticks(range(1, len(kinds) + 1), labels)
    a1.set_yscale("log")
    a1.set_ylabel("solve time per solve or per flight and period, µs\n(whiskers p1-p99)")
    a1.set_title("solve time (campaign)")
    for k in kinds:
        a2.plot(sorted(r["min_clearance_ft"] for rec in per_kind[k] for r in rec["rows"]), label=k)
    a2.axhline(0.0, color="k", lw=0.8)
    a2.axhline(margin_ft, color="grey", ls=":", lw=0.8, label=f"NMPC margin {margin_ft:g} ft")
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
    from dask.distributed import Client, as_completed

    with local_cluster(args.workers) as cluster, Client(cluster) as client:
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


def _job_key(kind: str, job: tuple) -> tuple:
    """What identifies a job's record across runs: (paper, controller, scenario) or (campaign,
    controller, first flight)."""
    return ("paper", job[0], job[1]) if kind == "paper" else ("campaign", job[0], job[1])


def _record_key(rec: dict) -> tuple:
    if rec["scenario"] == "campaign":
        return ("campaign", rec["kind"], rec["rows"][0]["flight"])
    return ("paper", rec["kind"], rec["scenario"])


def _checked_options(ap, args) -> dict:
    """The run's options, each checked against its range (exit 2 naming the option otherwise)."""
    try:
        if args.flights is not None:
            CAMPAIGN["flights"].check_option("--flights", args.flights)
        if args.campaign_time is not None:
            FLIGHT["max_flight_time_s"].check_option("--campaign-time", args.campaign_time)
        SIMULATION["rate_hz"].check_option("--nmpc-rate", args.nmpc_rate)
        SIMULATION["rate_hz"].check_option("--campaign-nmpc-rate", args.campaign_nmpc_rate)
        NMPC["clearance_margin_ft"].check_option("--nmpc-margin-ft", args.nmpc_margin_ft)
        if not (math.isfinite(args.plant_step_ms) and 0.0 < args.plant_step_ms <= 1000.0):
            raise InputError(f"--plant-step-ms {args.plant_step_ms!r}: allowed range (0, 1000] ms")
        if args.nmpc_chunk < 1:
            raise InputError(f"--nmpc-chunk {args.nmpc_chunk!r}: allowed range [1, inf) flights")
        if args.workers < 1:
            raise InputError(f"--workers {args.workers!r}: allowed range [1, inf)")
        unknown = [s for s in args.scenarios if s not in list_scenarios()]
        if unknown:
            raise InputError(
                f"--scenarios {' '.join(unknown)}: not a scenario ({', '.join(list_scenarios())})"
            )
    except InputError as exc:
        ap.error(str(exc))
    return {
        "campaign": args.campaign,
        "flights": args.flights,
        "campaign_time": args.campaign_time,
        "plant_step_s": args.plant_step_ms / 1000.0,
        "overlay": args.overlay,
        "nmpc_rate": args.campaign_nmpc_rate,
        "margin_ft": args.nmpc_margin_ft,
    }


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
        "--nmpc-margin-ft", type=float, default=100.0, help="nmpc+clr: clearance margin over the ground, ft"
    )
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
    ap.add_argument(
        "--from-rows",
        default=None,
        help="tabulate a run's flights.jsonl (and its realtime.json) instead of flying; the run's options",
    )
    ap.add_argument(
        "--scenarios",
        nargs="*",
        default=["nominal", "case1", "case2", "model_error", "wind0", "wind600"],
        help="paper scenarios to fly in full",
    )
    args = ap.parse_args()
    options = _checked_options(ap, args)
    from tqdm import tqdm

    t_start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()
    kinds = ["law/paper", *(["law/tuned"] if args.overlay else []), "nmpc", "nmpc+clr"]
    try:
        specs = {k: campaign_spec(options, k) for k in kinds}  # checked here, before any worker starts
    except InputError as exc:
        ap.error(str(exc))
    spec = specs["law/paper"]
    scen = list(args.scenarios)
    plant_step_s, margin = options["plant_step_s"], options["margin_ft"]
    jobs = [
        ("paper", (k, s, 100.0 if k.startswith("law") else args.nmpc_rate, plant_step_s, margin))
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
    rt: dict = {}
    if args.from_rows:
        index = {_job_key(*job): i for i, job in enumerate(jobs)}
        rows_path = Path(args.from_rows)
        for line in rows_path.read_text().splitlines():
            rec = json.loads(line)
            rec.pop("job", None)
            key = _record_key(rec)
            if key not in index:
                ap.error(
                    f"--from-rows {rows_path}: record {key} is not a job of this run; use the run's options"
                )
            results[index[key]] = rec
        if (rows_path.parent / "realtime.json").is_file():
            rt = json.loads((rows_path.parent / "realtime.json").read_text())
    else:
        ac, terrain = load_aircraft(), load_terrain()
        reference = ReferenceGenerator(ac, terrain, load_reference_problem()).generate()
        ref_csv = out / "reference.csv"
        reference.save(ref_csv)
        fly_all(args, out, jobs, order, results, (str(ref_csv.resolve()), args.overlay), tqdm)
    t_flights = time.perf_counter() - t_start
    missing = sum(r is None for r in results)
    paper_rows: dict = {}
    for r in results[:n_paper]:
        if r is not None:
            paper_rows.setdefault(r["scenario"], {})[r["kind"]] = r
    # With --from-rows of an interrupted run: the scenarios every controller finished,
    scen = [s for s in scen if len(paper_rows.get(s, {})) == len(kinds)]
    # and the campaign flights every controller finished.
    flown: dict[str, dict[int, dict]] = {k: {} for k in kinds}
    for rec in results[n_paper:]:
        if rec is not None:
            for row in rec["rows"]:
                flown[rec["kind"]][row["flight"]] = rec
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
        f"{spec.max_flight_time_s:g} s of each flight. NMPC clearance margin {margin:g} ft. Interpreted "
        f"CasADi functions; the plant's RK4 step {args.plant_step_ms:g} ms for every controller.",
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
    t_rt = time.perf_counter()
    if args.realtime_s > 0 and not args.from_rows:
        for law in ("predictive", "nmpc"):
            rt[law] = realtime(law, args.realtime_s)
        (out / "realtime.json").write_text(json.dumps(rt, indent=1))
    if rt:
        md.append("")
        md.append(
            "Real time at 100 Hz through the nodes (tf-fly --mode realtime, case 1, its defaults: the "
            "fly-up monitor on for both laws):"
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
        figure(out / "compare_nmpc.png", camp, margin)
    elapsed = time.perf_counter() - t_start
    md.append("")
    if args.from_rows:
        md.append(f"Tabulated from `{args.from_rows}` (the run's wall time is in its own compare_nmpc.md).")
    else:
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


def _records_of(flown: dict[int, dict], flights: list[int]) -> list[dict]:
    """The records holding ``flights``, their rows cut to those (an interrupted run: the flights every
    controller finished); a record's solve times are its whole chunk's (a batch's cannot be split)."""
    out, wanted = [], set(flights)
    for rec in {id(rec): rec for rec in flown.values()}.values():
        rows = [r for r in rec["rows"] if r["flight"] in wanted]
        if rows:
            out.append({**rec, "rows": rows})
    return out


if __name__ == "__main__":
    sys.exit(main())
