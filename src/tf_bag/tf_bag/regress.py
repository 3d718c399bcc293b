"""``tf-bag regress BAG``: replay a recorded flight's plant states into a fresh controller node.

A regression check of the controller: the recorded ``/tf/reference`` and then every recorded
``/tf/state`` message, in order, go to a new controller node, the installed ``tf_controller_node``
executable started in lock-step mode in a process of its own, as ``tf-fly`` starts it (found as
``ros2 run`` finds it: ``lib/tf_controller_node/`` under its ament prefix, else on ``PATH``). The
states go out as their recorded CDR bytes, at most :data:`IN_FLIGHT` ahead of their commands (fewer
than the controller's state reader keeps), so the controller sees exactly the recorded sequence, every
state once and in order, and its warm starts evolve as they did in flight, while the round trips
overlap. Its commands are compared with the recorded
``/tf/command`` stamp by stamp. With the same code and parameters they are identical, bit for bit;
otherwise the report says where they first differ and by how much.

The controller is a black box here, reached only through its executable, its parameters (a
``--params-file``) and its topics: tf_bag imports no node package. Parameter names given with ``-p``
are checked against the ones the started node declares (its ``list_parameters`` service), so a
misspelt name is refused instead of being silently ignored. Without ``tf_controller_node`` installed
this subcommand says so (the rest of tf-bag does not need it).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

import yaml

from tf_bag.errors import BagError
from tf_bag.reader import Reader

COMMAND_TIMEOUT_S = 10.0


def _parse_overrides(items: list[str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for item in items:
        name, sep, text = item.partition(":=")
        if not sep or not name:
            raise BagError(f"-p {item!r}: expected NAME:=VALUE")
        value: object = text
        for conv in (int, float):
            try:
                value = conv(text)
                break
            except ValueError:
                continue
        out[name] = value
    return out


CONTROLLER_PACKAGE = "tf_controller_node"
CONTROLLER_EXECUTABLE = "tf_controller_node"
NODE_NAME = "tf_regress_controller"
START_TIMEOUT_S = 120.0
"""Longest wait for the started controller's parameter services, s (imports and a core's build)."""
STOP_TIMEOUT_S = 10.0
IN_FLIGHT = 4
"""States sent ahead of their commands; below the controller's state reader history
(tf_ros.qos.LATEST_HISTORY), so that the controller receives every one."""


def controller_command() -> list[str]:
    """The command line that starts the controller node, found as ``ros2 run`` finds an executable.

    Raises
    ------
    BagError
        When ``tf_controller_node`` is not installed.
    """
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(CONTROLLER_PACKAGE))
        exe = prefix / "lib" / CONTROLLER_PACKAGE / CONTROLLER_EXECUTABLE
        if exe.is_file():
            return [str(exe)]
    except PackageNotFoundError:
        pass
    # A pip (editable) install puts the console script beside the interpreter, on PATH.
    beside = Path(sys.executable).parent / CONTROLLER_EXECUTABLE
    found = str(beside) if beside.is_file() else shutil.which(CONTROLLER_EXECUTABLE)
    if found is None:
        raise BagError(
            f"tf-bag regress replays into the {CONTROLLER_EXECUTABLE} executable, which is not installed "
            f"(no {CONTROLLER_PACKAGE} in the ament index and none on PATH): install {CONTROLLER_PACKAGE}"
        )
    return [found]


def _read_flight(bag: Path) -> tuple[list[tuple[int, bytes]], dict[int, tuple[float, float]], object, int]:
    """The usable recorded states (stamp, CDR as recorded), the recorded commands by stamp, the reference
    and the states skipped.

    States and commands are read with :mod:`tf_ros.wire` (the lock-step loop's CDR reader: the same
    checks as ``state_from_msg`` / ``command_from_msg``) and the states are sent on as the recorded
    bytes: building rclpy message objects for them cost about 0.5 ms a state to decode and 0.1 ms to
    publish again, most of a replay's time.
    """
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray

    from tf_core.errors import TfCoreError
    from tf_core.interface import TOPIC_COMMAND, TOPIC_REFERENCE, TOPIC_STATE
    from tf_ros import wire
    from tf_ros.guards import StampGuard
    from tf_ros.messages import StateError

    states, recorded, reference = [], {}, None
    with Reader(bag) as reader:
        # The same recovery as tf-bag report: damaged chunks are skipped.
        for m in reader.messages([TOPIC_STATE, TOPIC_COMMAND, TOPIC_REFERENCE], recover=True):
            if m.topic == TOPIC_STATE:
                states.append(bytes(m.data))
            elif m.topic == TOPIC_COMMAND:
                try:
                    ns, c = wire.decode_command(m.data)
                except TfCoreError:
                    continue
                recorded.setdefault(ns, (c.eta, c.alpha_rad))
            elif reference is None:
                try:
                    reference = deserialize_message(bytes(m.data), Float64MultiArray)
                except Exception:  # noqa: BLE001, S112 - rclpy raises bare exceptions on bad CDR: skipped
                    continue
    # The states a controller node rejects (non-finite, impossible, malformed, not newer: see
    # ControllerNode.on_state) get no command in flight either; skip them here the same way instead of
    # waiting for an answer.
    usable, skipped, stamps = [], 0, StampGuard(now=lambda: 0.0)
    for data in states:
        try:
            ns, _ = wire.decode_state(data)
            stamps.check(ns)
        except StateError:
            skipped += 1
            continue
        stamps.accept(ns)
        usable.append((ns, data))
    return usable, recorded, reference, skipped


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when tf-bag dies, even by SIGKILL (Linux prctl PDEATHSIG)."""
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1: PR_SET_PDEATHSIG


class _Controller:
    """The controller node in a process of its own, with its output kept for an error message."""

    def __init__(self, params: dict[str, object], workdir: Path) -> None:
        params_file = workdir / "regress_params.yaml"
        # A parameters file keeps each value's type as given (a string "true" stays a string).
        params_file.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}), encoding="utf-8")
        args = ["--ros-args", "-r", f"__node:={NODE_NAME}", "--params-file", str(params_file)]
        command = [*controller_command(), *args]
        self.log_path = workdir / "controller.log"
        self._log = self.log_path.open("wb")
        self.proc = subprocess.Popen(
            command,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent if sys.platform == "linux" else None,
        )

    def failure(self) -> str | None:
        """Why the process ended early (its last output line), or None while it runs."""
        if self.proc.poll() is None:
            return None
        self._log.flush()
        lines = [ln for ln in self.log_path.read_text(encoding="utf-8", errors="replace").splitlines() if ln]
        return f"exited with status {self.proc.returncode}: {lines[-1] if lines else '(no output)'}"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


def regress(
    bag: Path, scenario: str, overrides: dict[str, object] | None = None, max_states: int | None = None
) -> dict:
    """Replay ``bag``'s states into a fresh controller node and compare the commands (module docstring).

    ``max_states`` replays only the first states of the flight (a quicker check of its start).

    Returns a dict: ``states``, ``compared``, ``identical`` (bool), ``mismatches``,
    ``max_abs_diff_eta``, ``max_abs_diff_alpha_rad``, ``first_mismatch`` (stamp, x, recorded and
    replayed commands) and ``wall_time_s``.

    Raises
    ------
    BagError
        When the bag has no reference or states, the controller is not installed, refuses its
        parameters (an unknown name, a bad scenario or value), or does not answer a state.
    """
    import rclpy
    from nav_msgs.msg import Odometry
    from rcl_interfaces.srv import ListParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from tf_core.interface import TOPIC_COMMAND, TOPIC_REFERENCE, TOPIC_STATE
    from tf_core.parameters import TimeMode
    from tf_ros import qos, wire

    # The controller waits this long for the reference; it starts before the bag is read (its imports
    # and set-up overlap the reading), so it must not give up while a long bag is decoded.
    params = {
        "scenario": scenario,
        "mode": TimeMode.LOCKSTEP.value,
        "reference_timeout_s": START_TIMEOUT_S,
        **(overrides or {}),
    }
    t0 = time.monotonic()
    replayed: dict[int, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory(prefix="tf-regress-") as tmp:
        controller = _Controller(params, Path(tmp))
        context = None
        try:
            states, recorded, reference, skipped = _read_flight(bag)
            if max_states is not None:
                states = states[:max_states]
            if reference is None or not states:
                raise BagError(f"{bag}: needs {TOPIC_REFERENCE} and {TOPIC_STATE} messages to replay")
            context = Context()
            rclpy.init(context=context, args=[])
            feeder = Node("tf_regress_feeder", context=context)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(feeder)

            def spin_until(done, timeout_s: float) -> bool:
                end = time.monotonic() + timeout_s
                while not done():
                    if time.monotonic() > end or controller.failure() is not None:
                        return False
                    executor.spin_once(timeout_sec=0.01)
                return True

            lister = feeder.create_client(ListParameters, f"/{NODE_NAME}/list_parameters")
            if not spin_until(lister.service_is_ready, START_TIMEOUT_S):
                why = controller.failure() or f"no parameter service after {START_TIMEOUT_S:g} s"
                raise BagError(f"--scenario {scenario!r}, -p: the fresh controller did not start: {why}")
            answer = lister.call_async(ListParameters.Request())
            if not spin_until(answer.done, COMMAND_TIMEOUT_S):
                raise BagError(f"the fresh controller did not list its parameters: {controller.failure()}")
            known = set(answer.result().result.names)
            unknown = sorted(set(overrides or {}) - known)
            if unknown:
                listed = ", ".join(sorted(known))
                raise BagError(f"-p {', '.join(unknown)}: no such controller parameter (known: {listed})")
            ref_pub = feeder.create_publisher(type(reference), TOPIC_REFERENCE, qos.LATCHED)
            state_pub = feeder.create_publisher(Odometry, TOPIC_STATE, qos.STREAM_PUB)

            def on_command(data: bytes) -> None:
                ns, c = wire.decode_command(data)
                replayed[ns] = (c.eta, c.alpha_rad)

            feeder.create_subscription(JointState, TOPIC_COMMAND, on_command, qos.STREAM_RECORD_SUB, raw=True)
            ref_pub.publish(reference)
            if not spin_until(lambda: state_pub.get_subscription_count() > 0, START_TIMEOUT_S):
                raise BagError(
                    "the fresh controller did not subscribe to /tf/state (reference refused?): "
                    f"{controller.failure() or 'still running'}"
                )
            # Up to IN_FLIGHT states are sent ahead of their commands: the controller takes them in
            # order and solves each in turn (its warm starts as in flight), and its state reader keeps
            # more than that, so none is dropped; the round trips overlap instead of adding up.
            waiting: deque[int] = deque()

            def await_oldest() -> None:
                ns = waiting[0]
                if not spin_until(lambda: ns in replayed, COMMAND_TIMEOUT_S):
                    raise BagError(
                        f"no command from the fresh controller for the state stamped {ns} ns"
                        + (f" (it {why})" if (why := controller.failure()) else "")
                    )
                waiting.popleft()

            for ns, data in states:
                while len(waiting) >= IN_FLIGHT:
                    await_oldest()
                state_pub.publish(data)
                waiting.append(ns)
                while waiting and waiting[0] in replayed:
                    waiting.popleft()
            while waiting:
                await_oldest()
            executor.remove_node(feeder)
            feeder.destroy_node()
        finally:
            controller.stop()
            if context is not None:
                rclpy.try_shutdown(context=context)
    compared = sorted(set(recorded) & set(replayed))
    diffs = [
        (ns, abs(recorded[ns][0] - replayed[ns][0]), abs(recorded[ns][1] - replayed[ns][1]))
        for ns in compared
    ]
    bad = [d for d in diffs if d[1] != 0.0 or d[2] != 0.0]
    first = None
    if bad:
        ns = bad[0][0]
        data = next(d for s, d in states if s == ns)
        x_m = deserialize_message(data, Odometry).pose.pose.position.x
        first = {
            "stamp_ns": ns,
            "t_s": ns / 1e9,
            "x_m": x_m,
            "recorded": recorded[ns],
            "replayed": replayed[ns],
        }
    return {
        "bag": str(bag),
        "scenario": scenario,
        "overrides": overrides or {},
        "states": len(states),
        "skipped_states": skipped,
        "compared": len(compared),
        "identical": not bad and len(compared) == len(states),
        "mismatches": len(bad),
        "max_abs_diff_eta": max((d[1] for d in diffs), default=math.nan),
        "max_abs_diff_alpha_rad": max((d[2] for d in diffs), default=math.nan),
        "first_mismatch": first,
        "wall_time_s": time.monotonic() - t0,
    }


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=Path, help="bag of a flight (tf-fly --out DIR records DIR/bag)")
    p.add_argument("--scenario", default="case1", help="scenario whose controller weights the flight used")
    p.add_argument(
        "-p",
        dest="params",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="controller parameter override (repeatable), e.g. -p q_h:=31000.0",
    )
    p.add_argument("--max-states", type=int, default=None, help="replay only the first N states")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")


def run(args: argparse.Namespace) -> int:
    """Exit status 0 if the replayed commands equal the recorded ones, 1 if they differ."""
    if args.max_states is not None and args.max_states < 1:
        raise BagError(f"--max-states {args.max_states}: allowed range [1, inf)")
    result = regress(args.bag, args.scenario, _parse_overrides(args.params), args.max_states)
    if args.json:
        print(json.dumps(result))
    else:
        verdict = "identical" if result["identical"] else "DIFFERENT"
        print(f"{args.bag}: {result['compared']}/{result['states']} commands compared: {verdict}")
        if not result["identical"]:
            print(
                f"  {result['mismatches']} differ; max |d eta| = {result['max_abs_diff_eta']:.3g}, "
                f"max |d alpha| = {result['max_abs_diff_alpha_rad']:.3g} rad"
            )
            print(f"  first difference: {result['first_mismatch']}")
    return 0 if result["identical"] else 1


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="tf-bag regress", description=__doc__.splitlines()[0])
    add_arguments(parser)
    sys.exit(run(parser.parse_args()))
