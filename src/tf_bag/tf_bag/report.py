"""``tf-bag report BAG [--json] [--out DIR]``: the tracking metrics of a recorded flight.

The same metrics as ``tf-paper`` (:func:`tf_core.metrics.flight_metrics`), computed from the bag alone
(states, commands, diagnostics and the latched reference), plus the controller's deadline misses and
solve times, and the flight figures as PNG. Clearance and contact are measured over the raw ground the
reference node published (``/tf/terrain_path``), not over a terrain file in ``config/``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tf_bag.errors import BagError
from tf_bag.flight import RecordedFlight, read_flight
from tf_bag.reader import Reader


def flight_report(flight: RecordedFlight, terrain) -> dict:
    """Metrics of a recorded flight (:func:`tf_core.metrics.flight_metrics`) plus controller timing."""
    from tf_core.metrics import flight_metrics
    from tf_core.parameters import TimeMode

    rec = flight.record
    if rec.reference is None:
        raise BagError(f"{flight.path}: no /tf/reference message: the report needs the latched reference")
    if not rec.states:
        raise BagError(f"{flight.path}: no usable /tf/state message")
    lockstep = rec.lockstep()
    from tf_core.config import load_aircraft

    arrays = rec.arrays(lockstep)
    if len(arrays["X"]) == 0:
        raise BagError(f"{flight.path}: no /tf/state with the /tf/command that answered it")
    metrics = flight_metrics(arrays, rec.reference, terrain, rec.ended, rec.ground_contact, load_aircraft())
    solve_us = rec.solve_times_us()
    solve_us = solve_us[np.isfinite(solve_us)]
    last = rec.last_diagnostics()
    metrics.update(
        {
            "bag": str(flight.path),
            "mode": (TimeMode.LOCKSTEP if lockstep else TimeMode.REALTIME).value,
            "deadline_misses": int(last["deadline_misses"]) if "deadline_misses" in last else None,
            "rejected_messages": int(last["rejected_messages"]) if "rejected_messages" in last else None,
            "solve_time_us_median": float(np.median(solve_us)) if solve_us.size else None,
            "solve_time_us_p99": float(np.percentile(solve_us, 99)) if solve_us.size else None,
            "solve_time_us_max": float(np.max(solve_us)) if solve_us.size else None,
            "unusable_messages": len(rec.errors),
            "rejected_by_kind": dict(rec.rejected),
            "damage": [d.message() for d in flight.damage],
            # What the flight's final status counts and the bag does not hold (a truncated bag, a
            # recorder that matched late or stopped early).
            "incomplete": rec.missing(),
            "metadata_disagreements": list(flight.disagreements),
            "compromised": (rec.final or {}).get("compromised") == "true",
            "writer_alarms": [a for a in (rec.final or {}).get("writer_alarms", "").split(" | ") if a],
            "rejected_commands_by_sim": {
                k.removeprefix("rejected_commands_"): int(v)
                for k, v in (rec.final or {}).items()
                if k.startswith("rejected_commands_") and v != "0"
            },
        }
    )
    return metrics


def terrain_from_bag(flight: RecordedFlight):
    """The terrain the flight was flown over, as the bag records it.

    The recorded reference names its terrain file and content hash: if that file is here with the same
    content it is used (exact). Otherwise the bag alone: the raw ground of the reference node's
    ``/tf/terrain_path`` (every sample of a sampled ground) and F = the published reference, with the
    clearance it carries (inferred as min(F - ground) for recordings made before it was carried).

    Raises
    ------
    BagError
        If the bag holds no terrain path.
    """
    from rosbags.typesys import Stores, get_typestore

    from tf_core.config import load_terrain
    from tf_core.errors import TfCoreError
    from tf_core.flight_files import decode_label
    from tf_core.interface import TOPIC_REFERENCE, TOPIC_TERRAIN_PATH
    from tf_core.terrain import PublishedTerrain, RawGround
    from tf_core.units import dimensionless_to_ft, ft_to_dimensionless, m_to_ft

    store = get_typestore(Stores.ROS2_JAZZY)
    path_msg = ref_msg = None
    with Reader(flight.path) as reader:
        topics = [t for t in (TOPIC_TERRAIN_PATH, TOPIC_REFERENCE) if t in reader.topics]
        for m in reader.messages(topics, recover=True):
            msgtype = m.type if "/msg/" in m.type else m.type.replace("/", "/msg/", 1)
            if m.topic == TOPIC_TERRAIN_PATH:
                path_msg = store.deserialize_cdr(m.data, msgtype)
            elif ref_msg is None:
                ref_msg = store.deserialize_cdr(m.data, msgtype)
    if path_msg is None or len(path_msg.poses) < 5:
        raise BagError(f"{flight.path}: no {TOPIC_TERRAIN_PATH} with a ground profile; give --terrain")
    prov = decode_label(ref_msg.layout.dim[0].label) if ref_msg is not None and ref_msg.layout.dim else None
    if prov and prov.get("terrain_sha256"):
        # The terrain file the reference names, if it is still here with the same content: exact.
        try:
            named = load_terrain(prov.get("terrain_file") or None)
        except (TfCoreError, OSError):
            named = None
        if named is not None and named.content_hash() == prov["terrain_sha256"]:
            return named
    x_ft = m_to_ft(np.array([p.pose.position.x for p in path_msg.poses]))
    z_ft = m_to_ft(np.array([p.pose.position.z for p in path_msg.poses]))
    if prov and "clearance_ft" in prov:
        clearance = float(prov["clearance_ft"])
    else:
        # Recorded before references carried their clearance, when the terrain path was F - clearance.
        clearance = float(
            np.min(dimensionless_to_ft(flight.record.reference.at(ft_to_dimensionless(x_ft)).h) - z_ft)
        )
    ground = RawGround(
        x_ft,
        z_ft,
        source=f"{flight.path} {TOPIC_TERRAIN_PATH} ({(prov or {}).get('terrain_file') or 'config/'})",
    )
    return PublishedTerrain(ground, flight.record.reference, clearance)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="bag directory or .mcap file of a flight")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.add_argument("--out", type=Path, help="directory for report.json and the PNG figures")
    p.add_argument(
        "--terrain",
        type=Path,
        help="terrain YAML to score against (default: the raw ground and reference recorded in the bag)",
    )


def run(args: argparse.Namespace) -> int:
    from tf_core.config import load_terrain

    t0 = time.perf_counter()
    if args.out:
        from tf_core.outdir import prepare_out_dir

        prepare_out_dir(args.out)
    flight = read_flight(args.bag)
    if args.terrain is not None:
        terrain = load_terrain(args.terrain)
    elif flight.record.reference is None:
        terrain = None  # flight_report says what is missing
    else:
        terrain = terrain_from_bag(flight)
    report = flight_report(flight, terrain)
    if terrain is not None:
        from tf_core.terrain import describe_terrain

        report["terrain"] = describe_terrain(terrain)
    if args.out:
        from tf_core.plots import plot_flight

        args.out.mkdir(parents=True, exist_ok=True)
        rec = flight.record
        arrays = rec.arrays(rec.lockstep())
        figures = plot_flight(arrays, rec.reference, terrain, args.out, f"recorded flight {args.bag}")
        report["figures"] = [str(p) for p in figures]
        (args.out / "report.json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    report["report_time_s"] = time.perf_counter() - t0
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"flight {args.bag}: {report['samples']} states, ended: {report['ended']}")
    for key, unit in (
        ("dy_f_ft", "ft"),
        ("dv_f_fps", "ft/s"),
        ("dgamma_f_deg", "deg"),
        ("min_dh_ft", "ft"),
        ("min_ground_clearance_ft", "ft"),
        ("fp_one_iteration_share", ""),
        ("fp_max_iterations", ""),
        ("deadline_misses", ""),
        ("solve_time_us_median", "us"),
        ("solve_time_us_p99", "us"),
    ):
        value = report.get(key)
        text = "n/a" if value is None else (f"{value:.6g}" if isinstance(value, float) else str(value))
        print(f"  {key:26s} {text} {unit}")
    if report["crashed"]:
        print(f"  GROUND CONTACT: {report['ground_contact']}")
    if report["compromised"]:
        print(f"  COMPROMISED: {'; '.join(report['writer_alarms'])}")
    if report["rejected_by_kind"] or report["rejected_commands_by_sim"]:
        print(f"  refused messages: {report['rejected_by_kind']} sim: {report['rejected_commands_by_sim']}")
    for text in report["damage"] + report["metadata_disagreements"]:
        print(f"  DAMAGE: {text}")
    if report["incomplete"]:
        print(f"  INCOMPLETE: the bag lacks {'; '.join(report['incomplete'])}")
    return 0


def main_report(argv: list[str] | None = None) -> int:
    """Run the report on its own (``python -m tf_bag.report BAG``)."""
    parser = argparse.ArgumentParser(prog="tf-bag report", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except (BagError, ValueError) as exc:
        print(f"tf-bag report: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main_report())
