"""``tf-bag regress BAG``: replay a recorded flight's plant states into a fresh controller node.

A regression check of the controller: the recorded ``/tf/reference`` and then every recorded
``/tf/state`` message, in order, go to a new :class:`tf_controller_node.controller_node.ControllerNode`
(lock-step, in this process, on a private rclpy context); each state's command is awaited before the
next state is sent, so the controller sees exactly the recorded sequence and its warm starts evolve as
they did in flight. Its commands are compared with the recorded ``/tf/command`` stamp by stamp. With the
same code and parameters they are identical, bit for bit; otherwise the report says where they first
differ and by how much.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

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


def regress(
    bag: Path, scenario: str, overrides: dict[str, object] | None = None, max_states: int | None = None
) -> dict:
    """Replay ``bag``'s states into a fresh controller node and compare the commands (module docstring).

    ``max_states`` replays only the first states of the flight (a quicker check of its start).

    Returns a dict: ``states``, ``compared``, ``identical`` (bool), ``mismatches``,
    ``max_abs_diff_eta``, ``max_abs_diff_alpha_rad``, ``first_mismatch`` (stamp, x, recorded and
    replayed commands) and ``wall_time_s``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from tf_controller_node.controller_node import ControllerNode, parameter_specs
    from tf_core.errors import TfCoreError
    from tf_core.interface import TOPIC_COMMAND, TOPIC_REFERENCE, TOPIC_STATE
    from tf_ros import qos
    from tf_ros.guards import StampGuard
    from tf_ros.messages import StateError, command_from_msg, state_from_msg

    try:
        known = {spec.name for spec in parameter_specs(scenario)} | {"scenario", "use_sim_time"}
    except TfCoreError as exc:
        raise BagError(f"--scenario {scenario!r}: {exc}") from None
    unknown = sorted(set(overrides or {}) - known)
    if unknown:
        raise BagError(
            f"-p {', '.join(unknown)}: no such controller parameter (known: {', '.join(sorted(known))})"
        )
    states, recorded, reference = [], {}, None
    with Reader(bag) as reader:
        # The same recovery as tf-bag report: damaged chunks and undecodable messages are skipped.
        for m in reader.decoded([TOPIC_STATE, TOPIC_COMMAND, TOPIC_REFERENCE], recover=True):
            if m.topic == TOPIC_STATE:
                states.append(m.message)
            elif m.topic == TOPIC_COMMAND:
                try:
                    ns, c = command_from_msg(m.message)
                except TfCoreError:
                    continue
                recorded.setdefault(ns, (c.eta, c.alpha_rad))
            elif reference is None:
                reference = m.message
    # The states a controller node rejects (non-finite, impossible, not newer: see ControllerNode.on_state)
    # get no command in flight either; skip them here the same way instead of waiting for an answer.
    usable, skipped, stamps = [], 0, StampGuard(now=lambda: 0.0)
    for msg in states:
        try:
            ns, _ = state_from_msg(msg)
            stamps.check(ns)
        except StateError:
            skipped += 1
            continue
        stamps.accept(ns)
        usable.append(msg)
    states = usable
    if max_states is not None:
        states = states[:max_states]
    if reference is None or not states:
        raise BagError(f"{bag}: needs {TOPIC_REFERENCE} and {TOPIC_STATE} messages to replay")
    params = {"scenario": scenario, "mode": "lockstep", **(overrides or {})}
    context = Context()
    rclpy.init(context=context, args=[])
    t0 = time.monotonic()
    replayed: dict[int, tuple[float, float]] = {}
    try:
        controller = ControllerNode(
            "tf_regress_controller",
            context=context,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        feeder = Node("tf_regress_feeder", context=context)
        ref_pub = feeder.create_publisher(type(reference), TOPIC_REFERENCE, qos.LATCHED)
        state_pub = feeder.create_publisher(type(states[0]), TOPIC_STATE, qos.STREAM_PUB)

        def on_command(msg: JointState) -> None:
            ns, c = command_from_msg(msg)
            replayed[ns] = (c.eta, c.alpha_rad)

        feeder.create_subscription(JointState, TOPIC_COMMAND, on_command, qos.STREAM_RECORD_SUB)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(controller)
        executor.add_node(feeder)

        def spin_until(done, timeout_s: float) -> bool:
            end = time.monotonic() + timeout_s
            while not done():
                if time.monotonic() > end:
                    return False
                executor.spin_once(timeout_sec=0.01)
            return True

        ref_pub.publish(reference)
        if not spin_until(lambda: state_pub.get_subscription_count() > 0, COMMAND_TIMEOUT_S):
            raise BagError("the fresh controller did not subscribe to /tf/state (reference refused?)")
        for msg in states:
            ns, _ = state_from_msg(msg)
            state_pub.publish(msg)
            if not spin_until(lambda ns=ns: ns in replayed, COMMAND_TIMEOUT_S):
                raise BagError(f"no command from the fresh controller for the state stamped {ns} ns")
        executor.remove_node(controller)
        executor.remove_node(feeder)
        controller.destroy_node()
        feeder.destroy_node()
    finally:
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
        x_m = next(m.pose.pose.position.x for m in states if state_from_msg(m)[0] == ns)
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
