"""``tf-campaign``: Monte Carlo campaigns of dispersed flights (batched; in-process or on dask).

    tf-campaign run FILE --out DIR [--workers N | --scheduler ADDRESS] [--fly-up on|off] [--overlay FILE]
                    [--terrain FILE]
                    [--law predictive|nmpc [--nmpc-rate HZ] [--nmpc-clearance]]
                    [--model-code auto|compiled|python] [--no-progress] [--json]
    tf-campaign replay DIR --flight K [--json]

``run`` flies the campaign file's flights in batches (default: in this process; ``--workers N`` starts a
local dask cluster of N single-threaded worker processes; ``--scheduler`` uses a running
dask.distributed scheduler) with a progress bar, and writes into DIR the per-flight table
``flights.parquet``, ``profiles.npy``, ``summary.json``, ``summary.md`` and the figures ``fan_chart.png``,
``min_clearance_hist.png``, ``min_clearance_vs_params.png``. Ctrl-C keeps the finished chunks (and
writes the summary of those, exit 130); running again on DIR resumes. ``--fly-up on`` flies every flight
with the fly-up monitor (default: the file's ``fly_up`` field, else off) and ``--overlay`` lays an
overlay's weights (tf-tune's, the entry of the campaign's scenario) over the law's, and ``--terrain``
flies over another terrain (with a reference generated over it; a replay and a resume use it, checked
by its content hash); with the fly-up the table has
``fly_ups``, ``fly_up_samples`` and ``min_predicted_clearance_ft`` per flight. ``--law nmpc`` flies
every flight with the NMPC peer instead (flight by flight, the NMPC cannot batch; default: the file's
``law``), with its solve counts and times per flight; ``--nmpc-rate`` and ``--nmpc-clearance`` set
what the file's ``nmpc:`` section would. ``--model-code`` sets what runs the batches' plant periods
(the file's ``model_code``; C or numpy, the same rows; a resume may change it). ``replay`` reruns flight
K alone on the scalar path and compares it with its row. Exit code 2 on bad input, with one line.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..config import load_aircraft, load_reference_problem, load_terrain
from ..errors import TfCoreError
from ..parameters import MODEL_CODES, NMPC, RUN, SIMULATION, Law
from ..reference import ReferenceGenerator


def _world_factory(reference: bool = True, terrain_file: Path | None = None):
    from ..campaign.run import World

    aircraft = load_aircraft()
    terrain = load_terrain(terrain_file)
    ref = ReferenceGenerator(aircraft, terrain, load_reference_problem()).generate() if reference else None
    return World(aircraft, terrain, ref)


def finish(run, spec, world) -> dict | None:
    """Assemble the finished chunks: table, summary and figures."""
    from ..campaign import figures
    from ..campaign.results import summarize, summary_markdown

    table, profiles = run.assemble()
    if table is None:
        return None
    s = summarize(table, spec, spec.flights)
    s["terrain"] = run.options().get("terrain", {}).get("file", "")  # "": the default terrain
    (run.out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    (run.out / "summary.md").write_text(summary_markdown(s))
    cols = {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}
    title = f"{spec.name}: {s['flights_done']} flights"
    figures.fan_chart(run.out / "fan_chart.png", profiles, world.reference, world.terrain, title)
    figures.clearance_histogram(run.out / "min_clearance_hist.png", cols["min_clearance_ft"], title)
    figures.clearance_scatter(run.out / "min_clearance_vs_params.png", cols, spec.dispersed, title)
    return s


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def cmd_run(args) -> int:
    from ..campaign.run import CampaignRun, execute
    from ..campaign.spec import load_campaign

    if args.workers is not None and args.scheduler is not None:
        raise TfCoreError("--workers and --scheduler: give one of them")
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise TfCoreError(f"--workers {args.workers}: allowed range [1, 256]")
    path = Path(args.file)
    controller = None
    if args.overlay:
        from ..overlay import load_overlay

        controller = load_overlay(args.overlay, load_campaign(path).scenario.name)
    fly_up = None if args.fly_up is None else args.fly_up == "on"
    nmpc = {}
    if args.nmpc_rate is not None:
        nmpc["rate_hz"] = SIMULATION["rate_hz"].check_option("--nmpc-rate", args.nmpc_rate)
    if args.nmpc_clearance:
        nmpc["clearance"] = True
    if nmpc and (args.law or load_campaign(path).law) != Law.NMPC:
        raise TfCoreError("--nmpc-rate / --nmpc-clearance: only with --law nmpc (or a file's law: nmpc)")
    run, spec, world = CampaignRun.prepare(
        path, Path(args.out), _world_factory, fly_up, controller, args.law, nmpc or None, args.terrain
    )
    if args.model_code is not None:  # how, not what: a resume may change it (the rows are the same)
        spec = replace(spec, model_code=args.model_code)
    status = 0
    # Ctrl-C, and SIGTERM from a supervisor, stop the run the same way, also when started as a
    # background job (which inherits SIGINT ignored): the finished batches are kept.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        execute(run, spec, world, args.workers, args.scheduler, progress=not args.no_progress)
    except KeyboardInterrupt:
        print("tf-campaign: interrupted; the finished chunks are kept (run again to resume)", file=sys.stderr)
        status = 130
    s = finish(run, spec, world)
    if s is not None:
        if args.json:
            print(json.dumps(s))
        else:
            lo, hi = s["p_ground_contact_95ci"]
            print(
                f"{s['flights_done']}/{s['flights_total']} flights; P(ground contact) = "
                f"{s['p_ground_contact']:.4f} [95 % CI {lo:.4f}, {hi:.4f}]; "
                f"min clearance p0.1/p1/p5/p50 = "
                + "/".join(f"{v:.1f}" for v in s["min_clearance_ft"].values())
                + (f"; fly-ups {s['fly_ups']} in {s['flights_with_fly_up']} flights" if spec.fly_up else "")
                + f"; summary: {run.out / 'summary.md'}"
            )
    return status


def cmd_replay(args) -> int:
    import pyarrow.parquet as pq

    from ..campaign.run import CampaignRun, replay_flight

    run = CampaignRun(Path(args.dir))
    spec = run.spec()
    world = run.world(spec, _world_factory)
    log, row = replay_flight(spec, world, args.flight)
    out = {"flight": args.flight, "ended": log.ended, "samples": len(log.X), "row": _plain(row)}
    table_path = run.out / "flights.parquet"
    if table_path.is_file():
        t = pq.read_table(table_path)
        flights = t.column("flight").to_numpy()
        hit = np.nonzero(flights == args.flight)[0]
        if hit.size:
            rec = {n: t.column(n)[int(hit[0])].as_py() for n in t.column_names}
            diffs = {}
            for key, value in row.items():
                if isinstance(value, (float, np.floating)) and rec.get(key) is not None:
                    a, b = float(value), float(rec[key])
                    if not (math.isnan(a) and math.isnan(b)):
                        diffs[key] = abs(a - b)
            out["campaign_row_max_abs_diff"] = max(diffs.values()) if diffs else 0.0
            out["campaign_row_diffs"] = diffs
            out["campaign_ended"] = rec["ended"]
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        a = log.arrays()
        cols = ("t_s", "X", "h", "V", "gamma", "eta", "alpha")
        np.savetxt(
            d / "flight.csv",
            np.column_stack([a[c] for c in cols]),
            delimiter=",",
            header=",".join(cols),
            comments="",
        )
        out["csv"] = str(d / "flight.csv")
    if args.json:
        print(json.dumps(out))
    else:
        r = out["row"]
        print(
            f"flight {args.flight}: {log.ended}, min clearance {r['min_clearance_ft']:.2f} ft at x = "
            f"{r['min_clearance_x_ft']:.0f} ft, min dh {r['min_dh_ft']:.2f} ft"
            + (
                f"; largest difference from its campaign row {out['campaign_row_max_abs_diff']:.3g}"
                if "campaign_row_max_abs_diff" in out
                else ""
            )
        )
    return 0


def _plain(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        if isinstance(v, (np.floating, float)):
            out[k] = None if math.isnan(float(v)) else float(v)
        elif isinstance(v, (np.integer, int, np.bool_, bool)):
            out[k] = v.item() if hasattr(v, "item") else v
        else:
            out[k] = v
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tf-campaign", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="fly a campaign file's flights")
    r.add_argument("file", help="campaign YAML (e.g. config/campaigns/paper_dispersions.yaml)")
    r.add_argument("--out", required=True, help="run directory (created; an existing one resumes)")
    r.add_argument("--workers", type=int, help="start a local dask cluster of N worker processes")
    r.add_argument("--scheduler", help="address of a running dask.distributed scheduler")
    r.add_argument(
        "--fly-up",
        choices=("on", "off"),
        default=None,
        help="fly-up protection on every flight (default: the campaign file's fly_up, else off)",
    )
    r.add_argument("--overlay", help="scenario overlay YAML (tf-tune's tuned.yaml): the law's weights")
    r.add_argument(
        "--terrain",
        help="terrain YAML to fly over (e.g. from tf-terrain profile; default config/terrain.yaml), with "
        "a reference generated over it",
    )
    r.add_argument(
        "--law",
        choices=RUN["law"].choices,
        default=None,
        help="the paper's law in batches, or the NMPC peer flight by flight (default: the file's law)",
    )
    r.add_argument(
        "--nmpc-rate",
        type=float,
        default=None,
        metavar="HZ",
        help=f"--law nmpc: control rate, {SIMULATION['rate_hz'].range()} Hz (default the scenario's; "
        "the plant step stays)",
    )
    r.add_argument(
        "--nmpc-clearance",
        action="store_true",
        help=f"--law nmpc: impose h >= ground + {NMPC['clearance_margin_ft'].default:g} ft over the horizon",
    )
    r.add_argument(
        "--model-code",
        choices=MODEL_CODES,
        help="what runs the batches' plant periods (default: the file's model_code, else auto; "
        "tf_core.compiled_batch)",
    )
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p = sub.add_parser("replay", help="rerun one flight of a campaign alone (scalar path)")
    p.add_argument("dir", help="campaign run directory")
    p.add_argument("--flight", type=int, required=True, help="flight index K")
    p.add_argument("--out", help="write the flight's samples to OUT/flight.csv")
    p.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    try:
        return cmd_run(args) if args.command == "run" else cmd_replay(args)
    except (TfCoreError, ValueError, OSError) as exc:
        print(f"tf-campaign: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
