"""The command line of ``tf-fly``: the parser and the checks of its values (ranges, --out)."""

from __future__ import annotations

import argparse
import math

LIVE_VIEW_PORT = 8765


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``tf-fly``."""
    parser = argparse.ArgumentParser(
        prog="tf-fly",
        description="Fly a terrain-following scenario with the reference, simulation and controller "
        "nodes as separate processes, and print the tracking summary.",
    )
    parser.add_argument("--scenario", default="case1", help="scenario name under config/scenarios/ or a path")
    parser.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="time mode")
    parser.add_argument("--rate", type=float, default=100.0, help="control rate, Hz (default 100)")
    parser.add_argument(
        "--out",
        default=None,
        help="output directory: summary.json, flight.csv, figures, and the bag in DIR/bag",
    )
    parser.add_argument("--no-record", action="store_true", help="with --out, do not record the bag")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit of the flight, s")
    parser.add_argument(
        "--max-flight-time", type=float, default=600.0, help="simulated time after which the flight ends, s"
    )
    parser.add_argument(
        "--log-level",
        default="warn",
        type=str.lower,
        choices=LOG_LEVELS,
        help="log level of the nodes (default warn)",
    )
    files = parser.add_argument_group("flight files (default: the scenario's flight: entry, then config/)")
    files.add_argument("--aircraft", help="aircraft YAML for every node")
    files.add_argument("--terrain", help="terrain YAML for every node (e.g. from tf-terrain profile)")
    files.add_argument("--reference", help="reference problem YAML")
    files.add_argument(
        "--flight-file",
        dest="flight_file",
        help="flight file naming the aircraft, terrain and reference problem",
    )
    parser.add_argument(
        "-p",
        dest="params",
        action="append",
        default=[],
        metavar="[NODE:]NAME:=VALUE",
        help="node parameter passed through (every node, or only NODE, e.g. tf_controller_node:q_h:=1e4)",
    )
    parser.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=LIVE_VIEW_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the flight live to Foxglove on ws://127.0.0.1:PORT (default {LIVE_VIEW_PORT})",
    )
    parser.add_argument(
        "--overlay",
        default=None,
        help="scenario overlay YAML (e.g. tf-tune's tuned.yaml): the controller's weights",
    )
    parser.add_argument(
        "--fly-up",
        choices=("on", "off"),
        default=None,
        help="the controller's automatic fly-up protection (default on; with --campaign off, as the "
        "campaign's own flights, so the replay comparison holds; off: the paper's law alone)",
    )
    parser.add_argument(
        "--campaign", help="a tf-campaign run directory: fly its flight --flight K (its scenario and plant)"
    )
    parser.add_argument("--flight", type=int, default=0, help="with --campaign: the flight index K")
    parser.add_argument(
        "--dds-transport",
        choices=DDS_TRANSPORTS,
        default="default",
        help="Fast DDS transports of the monitor and every node (FASTDDS_BUILTIN_TRANSPORTS): default "
        "(UDPv4 and shared memory), shm (shared memory only: the cheapest publish measured here) or udp",
    )
    parser.add_argument(
        "--law",
        choices=("predictive", "nmpc"),
        default="predictive",
        help="controller: the paper's law (default) or the NMPC peer (its defaults, tf_core.nmpc)",
    )
    return parser


LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")
DDS_TRANSPORTS = ("default", "shm", "udp")
TIMEOUT_RANGE_S = (1.0, 86_400.0)
"""--timeout: at least the nodes' start-up (imports alone take 1-8 s), at most a day, s."""
MAX_FLIGHT_TIME_RANGE_S = (0.0, 3600.0)
"""--max-flight-time: the sim's max_flight_time_s range, (0, 3600] s."""
OUT_FILES = ("summary.json", "flight.csv", "flight.png", "bag")
"""What a flight writes into --out: an --out that holds any of them is another flight's."""


def check_arguments(args: argparse.Namespace) -> None:
    """Refuse a bad command line before anything starts (InputError naming the option and range)."""
    from tf_core.errors import InputError
    from tf_core.outdir import prepare_out_dir

    if not (math.isfinite(args.rate) and 0.0 < args.rate <= 10_000.0):
        raise InputError(f"--rate {args.rate!r}: allowed range (0, 10000] Hz")
    lo, hi = TIMEOUT_RANGE_S
    if not (math.isfinite(args.timeout) and lo <= args.timeout <= hi):
        raise InputError(f"--timeout {args.timeout!r}: allowed range [{lo:g}, {hi:g}] s")
    lo, hi = MAX_FLIGHT_TIME_RANGE_S
    if not (math.isfinite(args.max_flight_time) and lo < args.max_flight_time <= hi):
        raise InputError(f"--max-flight-time {args.max_flight_time!r}: allowed range ({lo:g}, {hi:g}] s")
    if args.foxglove is not None and not 1 <= args.foxglove <= 65535:
        raise InputError(f"--foxglove {args.foxglove}: allowed range [1, 65535]")
    if args.out:
        prepare_out_dir(args.out, keep=OUT_FILES)
