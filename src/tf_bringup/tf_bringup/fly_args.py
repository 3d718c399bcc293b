"""The command line of ``tf-fly``: the parser and the checks of its values (ranges, --out)."""

from __future__ import annotations

import argparse

from tf_core.parameters import FLIGHT, RUN, SIMULATION, Field
from tf_live_view.address import DEFAULT_PORT as LIVE_VIEW_PORT
from tf_live_view.address import HOST as LIVE_VIEW_HOST


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of ``tf-fly``."""
    parser = argparse.ArgumentParser(
        prog="tf-fly",
        description="Fly a terrain-following scenario with the reference, simulation and controller "
        "nodes as separate processes, and print the tracking summary.",
    )
    parser.add_argument("--scenario", default="case1", help="scenario name under config/scenarios/ or a path")
    parser.add_argument("--mode", choices=MODE.choices, default=MODE.default, help="time mode")
    parser.add_argument(
        "--rate",
        type=float,
        default=RATE.default,
        help=f"control rate, {RATE.unit} (default {RATE.default:g})",
    )
    parser.add_argument(
        "--out",
        default=None,
        help="output directory: summary.json, flight.csv, figures, and the bag in DIR/bag",
    )
    parser.add_argument("--no-record", action="store_true", help="with --out, do not record the bag")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    parser.add_argument("--timeout", type=float, default=TIMEOUT.default, help=TIMEOUT.text)
    parser.add_argument(
        "--max-flight-time", type=float, default=MAX_FLIGHT_TIME.default, help=MAX_FLIGHT_TIME.text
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
        help=f"serve the flight live to Foxglove on ws://{LIVE_VIEW_HOST}:PORT (default {LIVE_VIEW_PORT})",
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
        help="the controller's automatic fly-up protection (default on; with --campaign as the campaign "
        "flew, so the replay comparison holds; off: the paper's law alone)",
    )
    parser.add_argument(
        "--campaign", help="a tf-campaign run directory: fly its flight --flight K (its scenario and plant)"
    )
    parser.add_argument("--flight", type=int, default=0, help="with --campaign: the flight index K")
    parser.add_argument(
        "--dds-transport",
        choices=DDS_TRANSPORTS,
        default="default",
        help="FASTDDS_BUILTIN_TRANSPORTS of the monitor and every node: default (unset; the recorder and "
        "the live view then talk UDP loopback only, tf_ros.transport), shm or udp. Under "
        "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST rmw_fastrtps sets the nodes' transports itself (UDPv4 "
        "loopback and shared memory) and the variable reaches only the observers: shm puts them on "
        "shared memory again",
    )
    parser.add_argument(
        "--law",
        choices=LAW.choices,
        default=LAW.default,
        help="controller: the paper's law (default) or the NMPC peer (its defaults, tf_core.nmpc)",
    )
    return parser


LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")
DDS_TRANSPORTS = ("default", "shm", "udp")
MODE, LAW = RUN["mode"], RUN["law"]
"""--mode and --law: the nodes' mode and law (tf_core.parameters)."""
RATE = SIMULATION["rate_hz"]
"""--rate: the nodes' rate_hz (tf_core.parameters)."""
MAX_FLIGHT_TIME = FLIGHT["max_flight_time_s"]
"""--max-flight-time: the sim's max_flight_time_s (tf_core.parameters)."""
TIMEOUT = Field("timeout_s", 600.0, "s", "wall-clock limit of the flight, {unit}", lo=1.0, hi=86_400.0)
"""--timeout: at least the nodes' start-up (imports alone take 1-8 s), at most a day."""
OUT_FILES = ("summary.json", "flight.csv", "flight.png", "bag")
"""What a flight writes into --out: an --out that holds any of them is another flight's."""


def check_arguments(args: argparse.Namespace) -> None:
    """Refuse a bad command line before anything starts (InputError naming the option and range)."""
    from tf_core.errors import InputError
    from tf_core.outdir import prepare_out_dir

    RATE.check_option("--rate", args.rate)
    TIMEOUT.check_option("--timeout", args.timeout)
    MAX_FLIGHT_TIME.check_option("--max-flight-time", args.max_flight_time)
    # The node also takes 0 (any free port); tf-fly prints the port it asked for, so it must name one.
    if args.foxglove is not None and not 1 <= args.foxglove <= 65535:
        raise InputError(f"--foxglove {args.foxglove}: allowed range [1, 65535]")
    if args.out:
        prepare_out_dir(args.out, keep=OUT_FILES)
