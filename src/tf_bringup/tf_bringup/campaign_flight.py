"""``tf-fly --campaign DIR --flight K``: one flight of a tf-campaign run through the three nodes.

The nodes fly the campaign's scenario (gains, rate), its reference table (``DIR/reference.csv``) and
flight K's plant (the sim node's ``campaign_dir``/``campaign_flight`` parameters); the lock-step flight
is then compared sample by sample with the core's scalar replay of flight K
(``max_rel_diff_vs_replay``, to 1e-9 like every lock-step flight), and its lowest height above the
reference and above the ground with the flight's row in ``DIR/flights.parquet`` (``campaign_row_*``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tf_core.campaign.run import CampaignRun, World, campaign_flight_plant, replay_flight
from tf_core.config import load_aircraft
from tf_core.errors import InputError
from tf_core.metrics import compare_logs
from tf_core.parameters import LAW, NMPC, Law, ground_contact_mode, to_node_parameters
from tf_core.reference import ReferenceTable
from tf_core.simulation import ground_clearance_ft
from tf_core.units import dimensionless_to_ft


def _terrain_world(reference: bool = False, terrain_file: Path | None = None) -> World:
    from tf_core.config import load_terrain

    return World(load_aircraft(), load_terrain(terrain_file), None)


def apply_campaign(args) -> None:
    """Set the flight's scenario, rate, time limit and ground-contact mode from the campaign (checked)."""
    args.campaign = str(Path(args.campaign).resolve())  # the nodes may start elsewhere
    run = CampaignRun(Path(args.campaign))
    spec = run.spec()
    if not 0 <= args.flight < spec.flights:
        raise InputError(f"--flight {args.flight}: allowed range [0, {spec.flights - 1}]")
    # refuses a flight with sensor errors (one line, exit 2) before any node starts
    campaign_flight_plant(
        args.campaign, args.flight, load_aircraft(), ReferenceTable.load(run.out / "reference.csv")
    )
    flown = run.options().get("terrain")  # tf-campaign run --terrain: every node flies over it
    if flown is not None:
        given = getattr(args, "terrain", None)
        if given is not None and Path(given).resolve() != Path(flown["file"]):
            raise InputError(
                f"--terrain {given}: the campaign flew over {flown['file']}, so its replay would not be "
                "this flight; leave --terrain out"
            )
        run.world(spec, _terrain_world)  # refuses a terrain file changed since the campaign
        args.terrain = flown["file"]
    args.scenario = spec.scenario.name
    args.rate = spec.scenario.simulation.rate_hz
    args.max_flight_time = spec.max_flight_time_s
    args.ground_contact = ground_contact_mode(spec.stop_on_ground_contact)
    args.params = [*args.params, *_as_flown(args, run, spec)]


def _as_flown(args, run: CampaignRun, spec) -> list[str]:
    """What the campaign's flights flew beyond the scenario, as tf-fly options and ``-p`` entries: the
    weights of its overlay (``tf-campaign run --overlay``), its law (the NMPC at its rate, the plant's
    RK4 step kept) and its fly-up (with the campaign's lags), so that the nodes fly the flight its
    replay flies. Returns the ``-p`` entries."""
    flew = "on" if spec.fly_up else "off"
    if args.fly_up is not None and args.fly_up != flew:
        raise InputError(
            f"--fly-up {args.fly_up}: the campaign flew its flights with fly-up {flew}, so its replay "
            "would not be this flight; leave --fly-up out"
        )
    args.fly_up = flew
    overlay = run.options().get("controller_overlay", {})
    params = [f"tf_controller_node:{k}:={v!r}" for k, v in to_node_parameters(LAW, overlay).items()]
    if spec.fly_up:
        from tf_core.protection import SI_FIELDS, FlyUpParameters
        from tf_core.protection_batch import campaign_fly_up_parameters

        flown, default = campaign_fly_up_parameters(spec), FlyUpParameters()
        for f in SI_FIELDS:  # what the campaign's monitor sets apart from the node's defaults
            value = getattr(flown, f.field)
            if value != getattr(default, f.field):
                params.append(f"tf_controller_node:{f.name}:={value * f.to_si!r}")
    if spec.law == Law.NMPC:
        args.law = Law.NMPC.value
        args.rate, substeps = spec.scenario.simulation.at_rate(spec.nmpc["rate_hz"])
        params.append(f"tf_sim_node:substeps:={substeps}")
        if spec.nmpc["clearance"]:
            margin = NMPC["clearance_margin_ft"]
            params += [
                "tf_controller_node:nmpc_clearance:=true",
                f"tf_controller_node:nmpc_{margin.si().name}:={margin.to_si(spec.nmpc['clearance_margin_ft'])!r}",
            ]
    return params


def compare_with_replay(args, reference, terrain, arrays) -> dict:
    run = CampaignRun(Path(args.campaign))
    spec = run.spec()
    world = World(load_aircraft(), terrain, reference)
    log, row = replay_flight(spec, world, args.flight)
    out: dict = {"campaign_flight": args.flight, "replay_samples": len(log.X), "replay_ended": log.ended}
    try:
        per_key = compare_logs(arrays, log.arrays())
        out["max_rel_diff_vs_replay"] = max(per_key.values())
        out["max_rel_diff_vs_core"] = out["max_rel_diff_vs_replay"]
    except ValueError as exc:
        out["replay_comparison_error"] = str(exc)
    X, h = np.asarray(arrays["X"], float), np.asarray(arrays["h"], float)
    node = {
        "min_dh_ft": float(dimensionless_to_ft(h - reference.at(X).h).min()),
        "min_clearance_ft": float(ground_clearance_ft(terrain, X, h).min()),
    }
    out["node_min_dh_ft"], out["node_min_clearance_ft"] = node["min_dh_ft"], node["min_clearance_ft"]
    table_path = run.out / "flights.parquet"
    if table_path.is_file():
        import pyarrow.parquet as pq

        t = pq.read_table(table_path)
        hit = np.nonzero(t.column("flight").to_numpy() == args.flight)[0]
        if hit.size:
            i = int(hit[0])
            out["campaign_row_diff_ft"] = {
                k: abs(node[k] - float(t.column(k)[i].as_py())) for k in ("min_dh_ft", "min_clearance_ft")
            }
    del row
    return out
