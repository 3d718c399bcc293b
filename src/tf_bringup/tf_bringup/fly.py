"""Launcher CLI ``tf-fly``: fly a scenario with the three nodes as separate processes.

``tf-fly --scenario NAME [--mode lockstep|realtime] [--rate HZ] [--out DIR] [--json] [--timeout S]``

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
from tf_ros.messages import LEVEL_ERROR
from tf_ros.runner import is_interrupted_take

from .monitor import FlightMonitor

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
NORMAL_ENDS = ("x_final", "time_limit", "ground_contact")
SIGINT_GRACE_S = 10.0
WATCH_PERIOD_S = 0.2
SIGTERM_GRACE_S = 3.0
RECORDER = "tf_bag_recorder"
RECORDER_DRAIN_S = 1.0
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
    parser.add_argument("--log-level", default="warn", help="log level of the nodes (default warn)")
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
    return parser


def node_commands(args: argparse.Namespace) -> list[Child]:
    """The child processes of a flight, in start order (the sim last: it starts the flight)."""
    params_file = config_dir() / "nodes.yaml"
    common = ["--ros-args", "--log-level", args.log_level]
    if params_file.is_file():
        common += ["--params-file", str(params_file)]
    # -p after --params-file: the later value wins.
    run = ["-p", f"scenario:={args.scenario}", "-p", f"mode:={args.mode}", "-p", f"rate_hz:={args.rate!r}"]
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
    # The flight starts once /tf/state has this many subscribers: the controller, the monitor, the recorder.
    subscribers = 2 + len(recorder)
    return [
        *recorder,
        Child("tf_reference_node", [*py, "tf_reference_node.reference_node", *common, *campaign_ref]),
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
                f"fly_up:={args.fly_up != 'off'}".lower(),
                *_overlay_params(args),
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
    if args.out and not args.no_record and (Path(args.out) / "bag").exists():
        # A bag is never overwritten; say so before any process starts rather than after the flight.
        raise TfCoreError(
            f"--out {args.out}: {Path(args.out) / 'bag'} exists; choose another --out or remove it"
        )
    interrupts = Interrupts()
    # Before rclpy.init: rclpy's own handlers chain to the ones they find.
    interrupts.install()
    context = Context()
    rclpy.init(context=context, args=[])
    monitor = FlightMonitor(context=context)
    record = monitor.record
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    children = node_commands(args)
    interrupted = False
    died: str | None = None
    wall0 = time.monotonic()
    try:
        for c in children:
            c.proc = subprocess.Popen(c.argv, stdout=sys.stderr, stderr=None)
        deadline = wall0 + args.timeout
        state = {"stop": False, "died": None}

        def watch() -> None:
            # A slow steady timer polls the children and the deadline, so that the loop below can
            # wait without a timeout (a timeout costs a new rcl timer per callback).
            dead = [c for c in children if c.proc.poll() is not None]
            if dead:
                state["died"] = (
                    f"{dead[0].name} exited with status {dead[0].proc.returncode} during the flight"
                )
            state["stop"] = bool(dead) or time.monotonic() > deadline

        monitor.create_timer(WATCH_PERIOD_S, watch, clock=Clock(clock_type=ClockType.STEADY_TIME))
        while record.final is None and not state["stop"] and not interrupts.received:
            executor.spin_once()
        died = state["died"]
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
    terrain = load_terrain()
    plant = scenario.plant_aircraft(load_aircraft())
    summary.update(flight_metrics(arrays, reference, terrain, ended, record.ground_contact, plant))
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
    summary["stale_events"] = int(final.get("stale_events", 0))
    summary["flight_wall_time_s"] = wall
    summary["max_rel_diff_vs_core"] = None
    if lockstep and getattr(args, "campaign", None):
        from .campaign_flight import compare_with_replay

        summary.update(compare_with_replay(args, reference, terrain, arrays))
    elif lockstep:
        summary.update(_compare_with_core(scenario, args, reference, terrain, arrays))
    summary["node_exit_codes"] = codes
    if died:
        summary["error"] = died
    summary["status_events"] = [s.get("event") for s in record.statuses]
    ok = ended in NORMAL_ENDS and final.get("level") != str(LEVEL_ERROR) and not died
    ok = ok and all(code == 0 for code in codes.values()) and not record.errors
    if record.errors:
        summary["monitor_errors"] = record.errors[:10]
    if args.out and not args.no_record:
        summary["bag"] = str(Path(args.out) / "bag")
    if args.out:
        _write_outputs(Path(args.out), summary, arrays, reference, terrain, scenario.name)
    return summary, EXIT_OK if ok else EXIT_FAILURE


def _compare_with_core(scenario, args, reference, terrain, arrays) -> dict:
    """Fly the core's sampled mode on the same reference and compare every sample."""
    aircraft = load_aircraft()
    core = simulate_sampled(
        scenario.plant(aircraft),
        scenario.controller(aircraft, reference),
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

    return load_overlay(args.overlay)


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
        "error",
    )
    for k in keys:
        if k in summary:
            v = summary[k]
            print(f"{k:26s} {v:.6g}" if isinstance(v, float) else f"{k:26s} {v}")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``tf-fly``; returns the process exit status."""
    args = build_parser().parse_args(argv)
    if not (math.isfinite(args.rate) and 0.0 < args.rate <= 10_000.0):
        print(f"tf-fly: --rate {args.rate!r}: allowed range (0, 10000] Hz", file=sys.stderr)
        return EXIT_USAGE
    if args.fly_up is None:
        args.fly_up = "off" if args.campaign else "on"
    try:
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
