"""The processes of a ``tf-fly`` flight: the node commands, starting and stopping them, signals.

:func:`node_commands` lists the child processes (``python -m <module> --ros-args --params-file
config/nodes.yaml -p ...``; a bag recorder or the live view is one more entry); :func:`run_nodes`
starts them beside an in-process :class:`~tf_bringup.monitor.FlightMonitor`, waits for the final
``/tf/flight_status`` (or ``--timeout`` s, or a child that dies, or a signal), and stops them: SIGINT,
then SIGTERM and SIGKILL after grace periods; the recorder last, so that it sees their last messages.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from tf_core.config import config_dir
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
from tf_core.parameters import TimeMode
from tf_live_view.address import HOST as LIVE_VIEW_HOST
from tf_ros.flight_record import FlightRecord
from tf_ros.realtime import yield_to_loops
from tf_ros.runner import STACKS_SIGNAL, is_interrupted_take
from tf_ros.transport import TRANSPORT_VARIABLE

from .monitor import FlightMonitor

EXIT_INTERRUPTED = 130
SIGINT_GRACE_S = 10.0
WATCH_PERIOD_S = 0.2
SIGTERM_GRACE_S = 3.0
STACKS_WAIT_S = 0.5
"""Time a hung child gets to print its stacks (tf_ros.runner.STACKS_SIGNAL) before SIGKILL, s."""
RECORDER = "tf_bag_recorder"
RECORDER_DRAIN_S = 1.0
DRAIN_S = 0.3
"""After the final status: the monitor takes messages this long in any case, s."""
DRAIN_MAX_S = 15.0
"""... and on, until its record is complete, at most this long, s (:func:`_drain`)."""
LIVE_VIEW = "tf_live_view"
_TRANSPORT_ENV = {"shm": "SHM", "udp": "UDPv4"}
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


@dataclass
class Child:
    """One node process of the flight; it inherits tf-fly's environment.

    The recorder and the live view choose their DDS transport themselves (UDP loopback, no shared
    memory, unless FASTDDS_BUILTIN_TRANSPORTS is set, e.g. by ``--dds-transport shm``:
    :mod:`tf_ros.transport`), so a recorder or live view started by hand is as safe to SIGKILL as one
    started here.
    """

    name: str
    argv: list[str]
    proc: subprocess.Popen | None = None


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
    lockstep = args.mode == TimeMode.LOCKSTEP
    recorder = []
    if args.out and not args.no_record:
        bag = Path(args.out) / "bag"
        recorder = [
            Child(
                RECORDER,
                [*py, "tf_bag.cli", "record", "--out", str(bag), "--topics", *BAG_TOPICS],
            )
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


def overlay_controller(args) -> dict:
    """The controller weights of --overlay for this scenario (empty without --overlay)."""
    if not getattr(args, "overlay", None):
        return {}
    from tf_core.overlay import load_overlay
    from tf_core.scenarios import load_scenario

    # A per-scenario overlay (its scenarios: entries) gives this scenario's own weights.
    return load_overlay(args.overlay, load_scenario(args.scenario).name)


def _overlay_params(args) -> list[str]:
    """The overlay's weights as the controller's -p arguments (they override the scenario's)."""
    from tf_core.parameters import LAW, to_node_parameters

    out = []
    for k, v in to_node_parameters(LAW, overlay_controller(args)).items():
        out += ["-p", f"{k}:={v!r}"]
    return out


@dataclass
class NodeRun:
    """What a flight's processes left: the monitor's record, how the nodes ended, why it stopped."""

    record: FlightRecord
    codes: dict[str, int | None]
    """Exit code of each child (None: still running after SIGKILL)."""
    interrupted: bool
    exit_status: int
    """With ``interrupted``: 128 + the first signal's number (130 for a Ctrl-C without one)."""
    died: str | None = None
    """Which node exited during the flight, with its status."""
    lost: dict[str, str] = field(default_factory=dict)
    """The recorder, if it exited during the flight: why the bag is incomplete."""
    wall0: float = 0.0
    first_state_wall: float | None = None
    final_wall: float | None = None
    writer_alarms: list[str] = field(default_factory=list)

    def monitor_wall_s(self) -> float:
        """The monitor's view of the flight's wall time (first poll with a state to the final status), s."""
        return (self.final_wall or time.monotonic()) - (self.first_state_wall or self.wall0)


def run_nodes(args: argparse.Namespace) -> NodeRun:
    """Fly: start the children beside the monitor, wait for the end, stop them (module docstring)."""
    interrupts = Interrupts()
    # Before rclpy.init: rclpy's own handlers chain to the ones they find.
    interrupts.install()
    try:
        with dds_transport(getattr(args, "dds_transport", "default")):
            return _run_nodes(args, interrupts)
    finally:
        interrupts.restore()


def _run_nodes(args: argparse.Namespace, interrupts: Interrupts) -> NodeRun:
    context = Context()
    rclpy.init(context=context, args=[])
    monitor = FlightMonitor(context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(monitor)
    children = node_commands(args)
    interrupted = False
    wall0 = time.monotonic()
    watch = _Watch(children, wall0 + args.timeout, args.out)
    try:
        for c in children:
            c.proc = subprocess.Popen(c.argv, stdout=sys.stderr, stderr=None)
        yield_to_loops("tf-fly: monitor")  # after the children: they keep their own niceness
        if getattr(args, "foxglove", None) is not None:
            print(f"tf-fly: live view for Foxglove on ws://{LIVE_VIEW_HOST}:{args.foxglove}", file=sys.stderr)
        monitor.create_timer(WATCH_PERIOD_S, watch, clock=Clock(clock_type=ClockType.STEADY_TIME))
        record = monitor.record
        while record.final is None and not watch.stop and not interrupts.received:
            executor.spin_once()
        _drain(executor, monitor, watch, interrupts)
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
    return NodeRun(
        record,
        codes,
        interrupted or bool(interrupts.received),
        interrupts.exit_status(),
        None if interrupted else watch.died,
        {} if interrupted else watch.lost,
        wall0,
        monitor.first_state_wall,
        monitor.final_wall,
        monitor.writer_alarms,
    )


def _drain(executor, monitor: FlightMonitor, watch: _Watch, interrupts: Interrupts) -> None:
    """Let the flight's last messages reach the monitor: for :data:`DRAIN_S`, and on until the record
    holds everything the final status describes (:meth:`FlightRecord.missing`), for at most
    :data:`DRAIN_MAX_S`, while the nodes (and so their writers' history) live.

    A short flight can end before discovery has matched every writer with the monitor's readers;
    those messages arrive on matching, seconds later on a slow host. A signal ends it at once."""
    now = time.monotonic()
    end, give_up = now + DRAIN_S, now + DRAIN_MAX_S

    def waiting() -> bool:
        record = monitor.record
        return not watch.stop and record.final is not None and bool(record.missing())

    while not interrupts.received and ((now := time.monotonic()) < end or (now < give_up and waiting())):
        executor.spin_once(timeout_sec=0.05)


class _Watch:
    """The timer that polls the children and the deadline, slowly, so that the flight loop can wait
    without a timeout (a timeout costs a new rcl timer per callback)."""

    def __init__(self, children: list[Child], deadline: float, out: str | None) -> None:
        self.children = children
        self.deadline = deadline
        self.out = out
        self.stop = False
        self.died: str | None = None
        self.lost: dict[str, str] = {}

    def __call__(self) -> None:
        dead = [c for c in self.children if c.proc.poll() is not None]
        for c in [c for c in dead if c.name == RECORDER and RECORDER not in self.lost]:
            # The flight itself is unharmed: it goes on, and the summary says the bag is incomplete.
            self.lost[RECORDER] = (
                f"{RECORDER} exited with status {c.proc.returncode} during the flight; the bag is "
                f"incomplete (tf-bag reindex {Path(self.out) / 'bag'})"
            )
            print(f"tf-fly: {self.lost[RECORDER]}", file=sys.stderr)
        dead = [c for c in dead if c.name != RECORDER]
        if dead:
            self.died = f"{dead[0].name} exited with status {dead[0].proc.returncode} during the flight"
        self.stop = bool(dead) or time.monotonic() > self.deadline


@contextmanager
def dds_transport(choice: str) -> Iterator[None]:
    """``--dds-transport``: FASTDDS_BUILTIN_TRANSPORTS for the monitor and every child, then as it was."""
    transport = _TRANSPORT_ENV.get(choice)
    saved = os.environ.get(TRANSPORT_VARIABLE)
    if transport:
        # Read when a participant is created: the monitor's and every child's inherit it (the
        # observers keep a transport that is set, tf_ros.transport).
        os.environ[TRANSPORT_VARIABLE] = transport
    try:
        yield
    finally:
        if transport:
            if saved is None:
                os.environ.pop(TRANSPORT_VARIABLE, None)
            else:
                os.environ[TRANSPORT_VARIABLE] = saved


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
        if sig == signal.SIGKILL:
            # One child at a time: the children share tf-fly's stderr, and dumps written at once
            # interleave line by line (seen with three hung nodes), which no one can read.
            for c in running:
                print(f"tf-fly: {c.name} did not stop on SIGINT and SIGTERM; its stacks:", file=sys.stderr)
                sys.stderr.flush()
                c.proc.send_signal(STACKS_SIGNAL)
                time.sleep(STACKS_WAIT_S)
        for c in running:
            c.proc.send_signal(sig)
        deadline = time.monotonic() + grace
        for c in running:
            try:
                c.proc.wait(timeout=max(deadline - time.monotonic(), 0.01))
            except subprocess.TimeoutExpired:
                pass
    return {c.name: (c.proc.returncode if c.proc is not None else None) for c in children}
