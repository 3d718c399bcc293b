"""Launcher CLI ``tf-fly``: fly a scenario with the three nodes as separate processes.

``tf-fly --scenario NAME [--mode lockstep|realtime] [--rate HZ] [--out DIR] [--json] [--timeout S]``
``[--aircraft FILE] [--terrain FILE] [--reference FILE] [--flight-file FILE] [-p [NODE:]NAME:=VALUE ...]``

1. starts an in-process monitor (:class:`~tf_bringup.monitor.FlightMonitor`), then the reference,
   controller and sim nodes as child processes (``python -m <module> --ros-args --params-file
   config/nodes.yaml -p ...``; :func:`tf_bringup.launch.node_commands` lists them, so another process
   such as a bag recorder is one more entry);
2. waits for the final ``/tf/flight_status`` (or ``--timeout`` s, or a child that dies);
3. stops the children: SIGINT, then SIGTERM and SIGKILL after grace periods (also on Ctrl-C)
   (:func:`tf_bringup.launch.run_nodes`);
4. scores the flight with :func:`tf_core.metrics.flight_metrics`, and in lock-step flies the core's
   sampled mode in-process on the same reference and compares every sample
   (``max_rel_diff_vs_core``, :func:`tf_core.metrics.compare_logs`) (:func:`tf_bringup.summary.summarise`);
5. prints the summary (one JSON object with ``--json``) and with ``--out`` writes ``summary.json``,
   ``flight.csv``, the figure ``flight.png``, and records the flight
   as a rosbag2-compatible bag ``DIR/bag`` (a ``tf-bag record`` child process started before the
   nodes, stopped after them; ``--no-record`` leaves it out). ``tf-bag report DIR/bag`` scores the
   bag with the same code as this summary.

Exit status: 0 for a flight that ended normally (x_final, time_limit, or ground_contact when stopping
on it) with every node exiting cleanly; 1 otherwise; 2 for a bad command line; 130 on Ctrl-C (SIGINT)
and 143 on SIGTERM, after the nodes have been stopped either way.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path

from tf_core.config import load_aircraft, load_terrain
from tf_core.errors import TfCoreError
from tf_core.scenarios import load_scenario

from .fly_args import build_parser, check_arguments
from .launch import EXIT_INTERRUPTED, flight_files, node_commands, overlay_controller, run_nodes
from .summary import EXIT_OK, print_summary, summarise

EXIT_USAGE = 2
__all__ = ["build_parser", "fly", "main", "node_commands"]


def fly(args: argparse.Namespace) -> tuple[dict, int]:
    """Run one flight; returns (summary, exit status)."""
    from tf_core.overlay import apply_overlay

    scenario = apply_overlay(load_scenario(args.scenario), overlay_controller(args))
    args.files = flight_files(args, scenario)
    # Loaded before any node starts: a bad file is a usage error (exit 2), not a failed flight.
    aircraft, terrain = load_aircraft(args.files.aircraft), load_terrain(args.files.terrain)
    if args.out and not args.no_record and (Path(args.out) / "bag").exists():
        # A bag is never overwritten; say so before any process starts rather than after the flight.
        raise TfCoreError(
            f"--out {args.out}: {Path(args.out) / 'bag'} exists; choose another --out or remove it"
        )
    return summarise(args, scenario, aircraft, terrain, run_nodes(args))


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tf-fly``; returns the process exit status.

    Run as the command (``argv`` None), once the status is known SIGINT and SIGTERM are ignored for
    the little that is left (a caller's own process keeps its handlers): Python restores their
    default actions while it shuts down, so a Ctrl-C pressed again just then (the nodes stopped and
    the summary written within a fraction of a second) would kill the process instead of letting it
    exit with the status it reports (130 after a Ctrl-C).
    """
    status = fly_command(argv)
    if argv is None and threading.current_thread() is threading.main_thread():  # the command, not a caller
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    return status


def fly_command(argv: list[str] | None = None) -> int:
    """``tf-fly`` with the arguments ``argv`` (default: the command line); returns the exit status."""
    args = build_parser().parse_args(argv)
    if args.fly_up is None and not args.campaign:  # a campaign's flight flies as the campaign flew
        args.fly_up = "on"
    try:
        check_arguments(args)
        if args.campaign:
            from .campaign_flight import apply_campaign

            apply_campaign(args)
        summary, status = fly(args)
    except TfCoreError as exc:
        print(f"tf-fly: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # while scoring, after the nodes were stopped
        print("tf-fly: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if args.json:
        print(json.dumps(summary))
    else:
        print_summary(summary)
    if status != EXIT_OK:
        print(
            f"tf-fly: flight failed: ended {summary.get('ended')!r} {summary.get('error', '')}".rstrip(),
            file=sys.stderr,
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
