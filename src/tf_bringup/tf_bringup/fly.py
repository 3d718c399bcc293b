"""Launcher CLI ``tf-fly``: fly a scenario with the three nodes as separate processes.

``tf-fly --scenario NAME [--mode lockstep|realtime] [--rate HZ] [--out DIR] [--json] [--timeout S]``
``[--aircraft FILE] [--terrain FILE] [--reference FILE] [--flight-file FILE] [-p [NODE:]NAME:=VALUE ...]``

1. starts an in-process monitor (:class:`~tf_bringup.monitor.FlightMonitor`), then the reference,
   controller and sim nodes as child processes (``python -m <module> --ros-args --params-file
   config/nodes.yaml -p ...``; :func:`node_commands` lists them, so another process such as a bag
   recorder is one more entry);
2. waits for the final ``/tf/flight_status`` (or ``--timeout`` s, or a child that dies);
3. stops the children: SIGINT, then SIGTERM and SIGKILL after grace periods (also on Ctrl-C);
4. scores the flight with :func:`tf_core.metrics.flight_metrics`, and in lock-step flies the core's
   sampled mode in-process on the same reference and compares every sample
   (``max_rel_diff_vs_core``, :func:`tf_core.metrics.compare_logs`);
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
import math
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from tf_core.config import config_dir, load_aircraft, load_terrain
from tf_core.errors import TfCoreError
from tf_core.events import FlightEvent as Ev
from tf_core.interface import (
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_REFERENCE_PATH,
    TOPIC_STATE,
    TOPIC_TERRAIN_PATH,
)
from tf_core.metrics import compare_logs, flight_metrics
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.terrain import terrain_summary
from tf_ros.messages import LEVEL_ERROR
from tf_ros.runner import is_interrupted_take

from .monitor import FlightMonitor

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
NORMAL_ENDS = (Ev.X_FINAL, Ev.TIME_LIMIT, Ev.GROUND_CONTACT)
SIGINT_GRACE_S = 10.0
WATCH_PERIOD_S = 0.2
SIGTERM_GRACE_S = 3.0
RECORDER = "tf_bag_recorder"
RECORDER_DRAIN_S = 1.0
LIVE_VIEW = "tf_live_view"
LIVE_VIEW_PORT = 8765
BAG_TOPICS = (
    TOPIC_STATE,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_REFERENCE_PATH,
    TOPIC_TERRAIN_PATH,
    TOPIC_CLOCK,
)
LOG_COLUMNS = ("t_s", "X", "h", "V", "gamma", "eta", "alpha", "eta_saturated", "alpha_saturated")
"""Columns of flight.csv (with fly-up protection also ``fly_up``, after them)."""


@dataclass
class Child:
    """One node process of the flight."""

    name: str
    argv: list[str]
    proc: subprocess.Popen | None = None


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
_TRANSPORT_ENV = {"shm": "SHM", "udp": "UDPv4"}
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


NODE_NAMES = ("tf_reference_node", "tf_controller_node", "tf_sim_node")
FILE_PARAMETERS = {
    "aircraft_file": "aircraft",
    "terrain_file": "terrain",
    "reference_problem_file": "reference",
}


def parse_params(values: list[str]) -> dict[str | None, list[str]]:
    """``-p [NODE:]NAME:=VALUE`` arguments by node (None: every node); raises TfCoreError on a bad one."""
    out: dict[str | None, list[str]] = {}
    for value in values:
        head, sep, _ = value.partition(":=")
        if not sep or not head:
            raise TfCoreError(f"-p {value!r}: expected [NODE:]NAME:=VALUE")
        node, _, name = head.rpartition(":")
        if node and node not in NODE_NAMES:
            raise TfCoreError(f"-p {value!r}: node {node!r} is not one of {', '.join(NODE_NAMES)}")
        if not name:
            raise TfCoreError(f"-p {value!r}: expected [NODE:]NAME:=VALUE")
        out.setdefault(node or None, []).append(value[len(node) + 1 :] if node else value)
    return out


def flight_files(args: argparse.Namespace, scenario):
    """The files of this flight: --aircraft/--terrain/--reference (or -p NAME_file:= for every node)
    over --flight-file over the scenario's flight: entry over config/ (tf_core.flight_files)."""
    from tf_core.flight_files import resolve

    explicit = {k: getattr(args, k, None) for k in ("aircraft", "terrain", "reference")}
    for entry in parse_params(getattr(args, "params", [])).get(None, []):
        name, _, value = entry.partition(":=")
        if name in FILE_PARAMETERS and value:
            explicit[FILE_PARAMETERS[name]] = explicit[FILE_PARAMETERS[name]] or value
    return resolve(scenario.files, getattr(args, "flight_file", None), **explicit)


def node_commands(args: argparse.Namespace) -> list[Child]:
    """The child processes of a flight, in start order (the sim last: it starts the flight)."""
    params_file = config_dir() / "nodes.yaml"
    common = ["--ros-args", "--log-level", args.log_level]
    if params_file.is_file():
        common += ["--params-file", str(params_file)]
    # -p after --params-file: the later value wins.
    run = ["-p", f"scenario:={args.scenario}", "-p", f"mode:={args.mode}", "-p", f"rate_hz:={args.rate!r}"]
    # One set of files for every node; then the pass-through -p (later values win).
    files = getattr(args, "files", None)
    for name, value in (files.as_node_parameters() if files else {}).items():
        if value:
            common += ["-p", f"{name}:={value}"]
    passed = parse_params(getattr(args, "params", []))
    extra = {n: [a for v in passed.get(None, []) + passed.get(n, []) for a in ("-p", v)] for n in NODE_NAMES}
    campaign = []
    if getattr(args, "campaign", None):
        campaign = ["-p", f"campaign_dir:={args.campaign}", "-p", f"campaign_flight:={args.flight}"]
        campaign += ["-p", f"ground_contact:={args.ground_contact}"]
        campaign_ref = ["-p", f"reference_file:={Path(args.campaign) / 'reference.csv'}"]
    else:
        campaign_ref = []
    py = [sys.executable, "-m"]
    lockstep = args.mode == "lockstep"
    recorder = []
    if args.out and not args.no_record:
        bag = Path(args.out) / "bag"
        recorder = [
            Child(RECORDER, [*py, "tf_bag.cli", "record", "--out", str(bag), "--topics", *BAG_TOPICS])
        ]
    live_view = []
    if getattr(args, "foxglove", None) is not None:
        port = ["-p", f"port:={args.foxglove}"]
        live_view = [Child(LIVE_VIEW, [*py, "tf_live_view.live_view_node", *common, *port])]
    # The flight starts once /tf/state has this many subscribers: the controller, the monitor, the
    # recorder and the live view (so that neither misses the start).
    subscribers = 2 + len(recorder) + len(live_view)
    return [
        *recorder,
        *live_view,
        Child(
            "tf_reference_node",
            [*py, "tf_reference_node.reference_node", *common, *campaign_ref, *extra["tf_reference_node"]],
        ),
        Child(
            "tf_controller_node",
            [
                *py,
                "tf_controller_node.controller_node",
                *common,
                *run,
                "-p",
                f"use_sim_time:={lockstep}".lower(),
                "-p",
                f"law:={getattr(args, 'law', 'predictive')}",
                "-p",
                f"fly_up:={args.fly_up != 'off'}".lower(),
                *_overlay_params(args),
                *extra["tf_controller_node"],
            ],
        ),
        Child(
            "tf_sim_node",
            [
                *py,
                "tf_sim_node.sim_node",
                *common,
                *run,
                "-p",
                f"wait_for_subscribers:={subscribers}",
                "-p",
                f"max_flight_time_s:={args.max_flight_time!r}",
                *campaign,
                *extra["tf_sim_node"],
            ],
        ),
    ]


class Interrupts:
    """SIGINT and SIGTERM stop the flight the way Ctrl-C does, and never leave orphaned nodes.

    Installed explicitly because a parent may hand them down ignored (a non-interactive shell starts
    background jobs with SIGINT ignored) or fatal (SIGTERM's default kills tf-fly before it can stop
    its children). A signal is only recorded: the flight loop sees it at its next wake-up (rclpy's
    own handler wakes the executor at once). Raising KeyboardInterrupt from here instead would land
    anywhere, half-way through building an rclpy task, or in the middle of stopping the children.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, object] = {}

    def __call__(self, signum: int, frame) -> None:
        self.received.append(signum)

    def install(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self) for sig in (signal.SIGINT, signal.SIGTERM)}

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def exit_status(self) -> int:
        """128 + the first signal's number (130 for a KeyboardInterrupt that came without one)."""
        return 128 + self.received[0] if self.received else EXIT_INTERRUPTED


def stop(children: list[Child]) -> dict[str, int | None]:
    """Stop the nodes, then the recorder (so it sees their last messages); returns the exit codes."""
    nodes = [c for c in children if c.name != RECORDER]
    codes = _stop(nodes)
    recorder = [c for c in children if c.name == RECORDER]
    if recorder:
        time.sleep(RECORDER_DRAIN_S)
        codes.update(_stop(recorder))
    return codes


def _stop(children: list[Child]) -> dict[str, int | None]:
    """SIGINT every child, then SIGTERM and SIGKILL the ones still running; returns the exit codes."""
    for sig, grace in (
        (signal.SIGINT, SIGINT_GRACE_S),
        (signal.SIGTERM, SIGTERM_GRACE_S),
        (signal.SIGKILL, 5.0),
    ):
        running = [c for c in children if c.proc is not None and c.proc.poll() is None]
        if not running:
            break
        for c in running:
            c.proc.send_signal(sig)
        deadline = time.monotonic() + grace
        for c in running:
            try:
                c.proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                pass
    return {c.name: (c.proc.returncode if c.proc is not None else None) for c in children}


def fly(args: argparse.Namespace) -> tuple[dict, int]:
    """Run one flight; returns (summary, exit status)."""
    from tf_core.overlay import apply_overlay

    scenario = apply_overlay(load_scenario(args.scenario), _overlay_controller(args))
    args.files = flight_files(args, scenario)
    # Loaded before any node starts: a bad file is a usage error (exit 2), not a failed flight.
    aircraft, terrain = load_aircraft(args.files.aircraft), load_terrain(args.files.terrain)
    if args.out and not args.no_record and (Path(args.out) / "bag").exists():
        # A bag is never overwritten; say so before any process starts rather than after the flight.
        raise TfCoreError(
            f"--out {args.out}: {Path(args.out) / 'bag'} exists; choose another --out or remove it"
        )
    interrupts = Interrupts()
    # Before rclpy.init: rclpy's own handlers chain to the ones they find.
    interrupts.install()
    transport = _TRANSPORT_ENV.get(getattr(args, "dds_transport", "default"))
    saved_transport = os.environ.get("FASTDDS_BUILTIN_TRANSPORTS")
    if transport:
        # Read when a participant is created: the monitor's below and every child's inherit it.
        os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = transport
    context = Context()
    rclpy.init(context=context, args=[])
    monitor = FlightMonitor(context=context)
    record = monitor.record
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    children = node_commands(args)
    interrupted = False
    died: str | None = None
    lost: dict[str, str] = {}
    wall0 = time.monotonic()
    try:
        for c in children:
            c.proc = subprocess.Popen(c.argv, stdout=sys.stderr, stderr=None)
        if getattr(args, "foxglove", None) is not None:
            print(f"tf-fly: live view for Foxglove on ws://127.0.0.1:{args.foxglove}", file=sys.stderr)
        deadline = wall0 + args.timeout
        state = {"stop": False, "died": None, "lost": {}}

        def watch() -> None:
            # A slow steady timer polls the children and the deadline, so that the loop below can
            # wait without a timeout (a timeout costs a new rcl timer per callback).
            dead = [c for c in children if c.proc.poll() is not None]
            for c in [c for c in dead if c.name == RECORDER and RECORDER not in state["lost"]]:
                # The flight itself is unharmed: it goes on, and the summary says the bag is incomplete.
                state["lost"][RECORDER] = (
                    f"{RECORDER} exited with status {c.proc.returncode} during the flight; the bag is "
                    f"incomplete (tf-bag reindex {Path(args.out) / 'bag'})"
                )
                print(f"tf-fly: {state['lost'][RECORDER]}", file=sys.stderr)
            dead = [c for c in dead if c.name != RECORDER]
            if dead:
                state["died"] = (
                    f"{dead[0].name} exited with status {dead[0].proc.returncode} during the flight"
                )
            state["stop"] = bool(dead) or time.monotonic() > deadline

        monitor.create_timer(WATCH_PERIOD_S, watch, clock=Clock(clock_type=ClockType.STEADY_TIME))
        while record.final is None and not state["stop"] and not interrupts.received:
            executor.spin_once()
        died = state["died"]
        lost = state["lost"]
        # Let the last samples in flight reach the monitor (not when told to stop: that is at once).
        end = time.monotonic() + (0.0 if interrupts.received else 0.3)
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    except RuntimeError as exc:
        # A Ctrl-C inside a message take surfaces as this RuntimeError (see tf_ros.runner).
        if not is_interrupted_take(exc):
            raise
        interrupted = True
    finally:
        codes = stop(children)
        record = monitor.record  # takes and decodes what the last polls left
        monitor.destroy_node()
        rclpy.try_shutdown(context=context)
        interrupts.restore()
        if transport:
            if saved_transport is None:
                os.environ.pop("FASTDDS_BUILTIN_TRANSPORTS", None)
            else:
                os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = saved_transport
    interrupted = interrupted or bool(interrupts.received)
    final = record.final or {}
    unfinished = "interrupted" if interrupted else "timeout" if died is None else "node_failure"
    ended = final.get("event", unfinished)
    summary: dict = {"scenario": scenario.name, "mode": args.mode, "rate_hz": args.rate, "ended": ended}
    if interrupted:
        summary["error"] = "interrupted"
        return summary, interrupts.exit_status()
    if record.reference is None or not record.states:
        summary["error"] = died or "no reference or no state received"
        summary["node_exit_codes"] = codes
        return summary, EXIT_FAILURE
    lockstep = args.mode == "lockstep"
    arrays = record.arrays(lockstep)
    reference = record.reference
    plant = scenario.plant_aircraft(aircraft)
    summary.update(flight_metrics(arrays, reference, terrain, ended, record.ground_contact, plant))
    summary["terrain"] = terrain_summary(terrain)
    summary["flight_files"] = {k: str(v) if v else None for k, v in vars(args.files).items()}
    summary["ended"] = ended
    diag = record.last_diagnostics()
    # The sim's own wall time from the start of the flight to its final status; the monitor's view
    # (first poll with a state to the final status) only if the sim gave none.
    wall = _num(final.get("wall_time_s")) or (
        (monitor.final_wall or time.monotonic()) - (monitor.first_state_wall or wall0)
    )
    summary["real_time_factor"] = _num(final.get("real_time_factor")) or (
        float(arrays["t_s"][-1] - arrays["t_s"][0]) / wall if wall > 0 else None
    )
    summary["deadline_misses"] = int(diag.get("deadline_misses", 0))
    summary["rejected_messages"] = int(diag.get("rejected_messages", 0))
    summary["solve_time_max_us"] = _num(diag.get("solve_time_max_us"))
    for key in ("latency_p99_us", "latency_max_us", "jitter_p99_us", "jitter_max_us"):
        summary[f"controller_{key}"] = _num(diag.get(key))
    for key in ("loop_deadline_misses", "loop_latency_p99_us", "loop_jitter_p99_us"):
        summary[f"sim_{key}"] = _num(final.get(key))
    summary.update(_loop_timing(diag, final))
    summary["stale_events"] = int(final.get("stale_events", 0))
    summary.update(_input_guards(record, diag, final, monitor.writer_alarms))
    summary["flight_wall_time_s"] = wall
    summary["max_rel_diff_vs_core"] = None
    if lockstep and getattr(args, "campaign", None):
        from .campaign_flight import compare_with_replay

        summary.update(compare_with_replay(args, reference, terrain, arrays))
    elif lockstep:
        summary.update(_compare_with_core(scenario, args, reference, terrain, arrays, aircraft))
    summary["node_exit_codes"] = codes
    if died:
        summary["error"] = died
    elif summary["compromised"]:
        summary["error"] = "compromised: " + "; ".join(summary["writer_alarms"])
    elif summary["rejected_total"]:
        summary["error"] = f"input refused: {summary['rejected_by_kind']}"
    summary["status_events"] = [s.get("event") for s in record.statuses]
    reasons = _failure_reasons(summary, ended, final, died, codes, lost, record.errors)
    ok = not reasons
    if reasons:
        # Every failed flight says why (a flight that reached x_final can still fail: a node that did
        # not exit cleanly, a monitor that could not read a message, a bag left incomplete).
        summary["failure_reasons"] = reasons
        summary.setdefault("error", "; ".join(reasons))
    if lost:
        summary["recorder_error"] = lost[RECORDER]
    if record.errors:
        summary["monitor_errors"] = record.errors[:10]
    if args.out and not args.no_record:
        summary["bag"] = str(Path(args.out) / "bag")
    if args.out:
        _write_outputs(Path(args.out), summary, arrays, reference, terrain, scenario.name)
    return summary, EXIT_OK if ok else EXIT_FAILURE


def _failure_reasons(summary, ended, final, died, codes, lost, monitor_errors) -> list[str]:
    """Why a flight failed, one line per reason (empty: it did not)."""
    reasons = []
    if ended not in NORMAL_ENDS:
        reasons.append(f"the flight ended {ended!r}, not one of {', '.join(NORMAL_ENDS)}")
    elif final.get("level") == str(LEVEL_ERROR):
        reasons.append(f"the final status {ended!r} has level ERROR: {final.get('message', '')}")
    if died:
        reasons.append(died)
    for name, code in codes.items():
        if name not in lost and code != 0:
            how = "was still running" if code is None else f"exited with status {code}"
            if code is not None and code < 0:
                how = f"was killed by signal {-code}"
            reasons.append(f"{name} {how} after the flight (expected 0 after SIGINT)")
    if monitor_errors:
        reasons.append(f"the monitor could not read {len(monitor_errors)} message(s): {monitor_errors[0]}")
    if summary.get("compromised"):
        reasons.append("compromised: " + "; ".join(summary.get("writer_alarms", [])))
    if summary.get("rejected_total"):
        reasons.append(f"input refused: {summary['rejected_by_kind']}")
    if lost:
        reasons.extend(lost.values())
    return reasons


LOOP_TIMING_PREFIXES = ("latency_p", "jitter_p", "stalls", "gc_", "os_scheduling", "ticks", "skipped_periods")


def _loop_timing(diag: dict, final: dict) -> dict:
    """Real time: both loops' percentiles, stalls and collector figures (controller_*, sim_loop_*)."""
    out = {}
    for key, value in diag.items():
        if key.startswith(LOOP_TIMING_PREFIXES):
            out[f"controller_{key}"] = (
                value if key in ("stalls_worst", "os_scheduling", "gc_mode") else _num(value)
            )
    for key, value in final.items():
        if key.startswith("loop_") or key == "os_scheduling":
            text = key.endswith(("stalls_worst", "gc_mode")) or key == "os_scheduling"
            out[f"sim_{key}"] = value if text else _num(value)
    return out


def _input_guards(record, diag: dict, final: dict, writer_alarms: list[str]) -> dict:
    """What the input guards refused, by node and kind, and whether a second writer appeared."""
    rejected = {
        f"controller_state_{k.removeprefix('rejected_')}": int(v)
        for k, v in diag.items()
        if k.startswith("rejected_") and k not in ("rejected_messages", "rejected_references")
    }
    rejected["controller_reference"] = int(diag.get("rejected_references", 0))
    rejected.update(
        {
            f"sim_command_{k.removeprefix('rejected_commands_')}": int(v)
            for k, v in final.items()
            if k.startswith("rejected_commands_")
        }
    )
    rejected["sim_reference"] = int(final.get("rejected_references", 0))
    rejected.update({f"monitor_{k}": v for k, v in record.rejected.items()})
    alarms = list(writer_alarms)
    alarms += [a for a in final.get("writer_alarms", "").split(" | ") if a and a not in alarms]
    return {
        "rejected_by_kind": {k: v for k, v in rejected.items() if v},
        "rejected_total": sum(rejected.values()),
        "ignored_commands": int(final.get("ignored_commands", 0)),
        "compromised": bool(alarms) or final.get("compromised") == "true",
        "writer_alarms": alarms,
    }


def _compare_with_core(scenario, args, reference, terrain, arrays, aircraft=None) -> dict:
    """Fly the core's sampled mode on the same reference and compare every sample."""
    aircraft = aircraft or load_aircraft()
    if getattr(args, "law", "predictive") == "nmpc":
        from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem

        controller = NmpcController(NmpcProblem(aircraft, NmpcParameters(), terrain), reference)
    else:
        controller = scenario.controller(aircraft, reference)
    core = simulate_sampled(
        scenario.plant(aircraft),
        controller,
        terrain,
        scenario.initial_state(reference),
        args.rate,
        scenario.simulation.substeps,
        scenario.stop_on_ground_contact,
        max_time_s=args.max_flight_time,
        protection=_core_fly_up(args, aircraft, terrain),
    )
    core_arrays = core.arrays()
    out = {"core_samples": len(core_arrays["X"]), "core_ended": core.ended}
    try:
        per_key = compare_logs(arrays, core_arrays)
    except ValueError as exc:
        out["core_comparison_error"] = str(exc)
        return out
    out["max_rel_diff_vs_core"] = max(per_key.values())
    out["rel_diff_vs_core"] = per_key
    return out


def _overlay_controller(args) -> dict:
    if not getattr(args, "overlay", None):
        return {}
    from tf_core.overlay import load_overlay
    from tf_core.scenarios import load_scenario

    # A per-scenario overlay (its scenarios: entries) gives this scenario's own weights.
    return load_overlay(args.overlay, load_scenario(args.scenario).name)


def _overlay_params(args) -> list[str]:
    """The overlay's weights as the controller's -p arguments (they override the scenario's)."""
    out = []
    for k, v in _overlay_controller(args).items():
        out += ["-p", f"{k}:={v!r}"]
    return out


def _core_fly_up(args, aircraft, terrain):
    """The controller node's fly-up monitor as the core runs it (its parameter defaults, in SI)."""
    if getattr(args, "fly_up", "on") == "off":
        return None
    from tf_controller_node.controller_node import fly_up_specs
    from tf_core.protection import FlyUpMonitor, parameters_from_si

    return FlyUpMonitor(aircraft, terrain, parameters_from_si({s.name: s.default for s in fly_up_specs()}))


def _num(value: str | None) -> float | None:
    if value is None or value == "None":
        return None
    v = float(value)
    return v if math.isfinite(v) else None


def _write_outputs(out: Path, summary: dict, arrays, reference, terrain, name: str) -> None:
    from tf_core.plots import plot_flight

    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    columns = LOG_COLUMNS + (("fly_up",) if "fly_up" in arrays else ())
    table = np.column_stack([np.asarray(arrays[k], dtype=float) for k in columns])
    np.savetxt(out / "flight.csv", table, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    plot_flight(arrays, reference, terrain, out, f"tf-fly {name} ({summary['mode']})")


def _print_summary(summary: dict) -> None:
    keys = (
        "scenario",
        "mode",
        "ended",
        "dy_f_ft",
        "dv_f_fps",
        "dgamma_f_deg",
        "min_dh_ft",
        "min_ground_clearance_ft",
        "crashed",
        "fly_ups",
        "min_predicted_clearance_ft",
        "fp_one_iteration_share",
        "fp_max_iterations",
        "samples",
        "real_time_factor",
        "deadline_misses",
        "max_rel_diff_vs_core",
        "rejected_total",
        "ignored_commands",
        "compromised",
        "recorder_error",
        "error",
    )
    for k in keys:
        if k in summary:
            v = summary[k]
            print(f"{k:26s} {v:.6g}" if isinstance(v, float) else f"{k:26s} {v}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tf-fly``; returns the process exit status."""
    args = build_parser().parse_args(argv)
    if args.fly_up is None:
        args.fly_up = "off" if args.campaign else "on"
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
        _print_summary(summary)
    if status != EXIT_OK:
        print(
            f"tf-fly: flight failed: ended {summary.get('ended')!r} {summary.get('error', '')}".rstrip(),
            file=sys.stderr,
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
