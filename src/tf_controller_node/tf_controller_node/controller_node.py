"""Predictive terrain-following controller node: the fixed-point law of Eqs. 47-52 on the latest state.

``law: nmpc`` flies the NMPC peer (:mod:`tf_core.nmpc`, not in the paper) instead, with the same
topics: warm starts between solves; a failed solve, or in real time one over the period, holds the
previous plan's command and is counted (``nmpc_failures``, ``nmpc_late``, ``nmpc_held`` on the
diagnostics topic).

Topics (layout and units in :mod:`tf_core.interface`, QoS in :mod:`tf_ros.qos`):

* subscribes ``/tf/reference`` (latched) and, once the reference is in, ``/tf/state``;
* publishes ``/tf/command`` (stamped with the state it answers) and ``/tf/controller/diagnostics``.

Modes: ``lockstep`` solves on every new state (the sim waits for the answer; run with
``use_sim_time:=true``): with its executor to itself (its own process) the node then waits for the
next state on the subscription directly (:class:`tf_ros.polling.DirectWait`), taking ``/clock`` on
the way, until one of its timers is due or for up to :data:`tf_ros.polling.DIRECT_BUDGET_S` before
letting the executor run. ``realtime`` solves on the
latest state from a steady wall-clock timer at ``rate_hz`` and counts deadline misses, loop latency
and jitter.

States that are not finite, impossible (v <= 0, |gamma| >= pi/2), malformed (bad CDR, wrong frame),
not newer than the last accepted one, or implausible (far ahead of it or of /clock:
:class:`tf_ros.guards.StampGuard`) are rejected, counted by reason and never used. The first reference
is the flight's: a later, different one is refused and counted (``rejected_references``). No reference within
``reference_timeout_s``: the node logs an error and exits with status 1.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.compiled_plant import PlantCompileError, select_recovery
from tf_core.config import load_aircraft, load_terrain
from tf_core.errors import TfCoreError
from tf_core.flight_files import content_hash, mismatch
from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.parameters import LAW, NMPC, Law, from_node_parameters
from tf_core.protection import FlyUpMonitor, parameters_from_si
from tf_core.scenarios import load_scenario
from tf_core.simulation import ControllerCore
from tf_core.tf_law import LawParameters, TerrainFollowingLaw
from tf_ros import qos
from tf_ros.guards import STATE_REJECT_KINDS, StampGuard, same_reference
from tf_ros.loop import FlightNode, NodeLoop, declare_for_scenario
from tf_ros.messages import StateError, reference_from_msg, reference_provenance, status_msg
from tf_ros.params import ParameterError
from tf_ros.runner import EXIT_FAILURE, run
from tf_ros.wire import decode_state, encode_command, encode_diagnostics

from . import parameters
from .diagnostics import fly_up_status, solve_diagnostics
from .drivers import DRIVERS
from .parameters import specs as parameter_specs  # the name tf_bag.regress imports

NODE_NAME = "tf_controller_node"
"""Default node name, also the executable name."""
REJECT_REASONS = STATE_REJECT_KINDS
TRACE_COLUMNS = ("release", "start", "solved", "published", "gc")
"""Stamps of one solve in the ``TF_LOOP_TRACE`` file (:class:`tf_ros.realtime.PeriodTrace`)."""


class ControllerNode(FlightNode):
    """Predictive terrain-following controller node (see the module docstring).

    The mode's loop is a driver object (:mod:`tf_controller_node.drivers`); the node wires the topics,
    the input guards, and the solve with its diagnostics (:mod:`tf_controller_node.diagnostics`).
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        scenario_name, p = declare_for_scenario(self, parameters.SCENARIO, parameter_specs, self.on_weights)
        self.p = p
        self.mode = p["mode"]
        self.period_s = 1.0 / p["rate_hz"]
        self.loop = NodeLoop(self, p, TRACE_COLUMNS)  # gc control, stall records, OS scheduling
        self.solved_at_ns = 0
        self.published_at_ns = 0
        try:
            scenario_files = load_scenario(scenario_name).files
            aircraft_file = p["aircraft_file"] or scenario_files.aircraft
            self.aircraft = load_aircraft(aircraft_file)
            self.provenance = {
                "aircraft_file": str(aircraft_file or ""),
                "aircraft_sha256": content_hash(self.aircraft),
            }
            self.law_params = LawParameters(**from_node_parameters(LAW, p))
            # One terrain for the fly-up and the NMPC's clearance: the flight's own (same as the sim's).
            terrain_file = p["terrain_file"] or scenario_files.terrain
            self.fly_up = None
            if p["fly_up"]:
                self.fly_up = FlyUpMonitor(self.aircraft, load_terrain(terrain_file), parameters_from_si(p))
                # the same nodes either way (tf_core.compiled_plant); refused under "compiled" if it can't be
                report = select_recovery(self.fly_up, p["model_code"])
                self.get_logger().info(f"fly-up prediction: {report}")
        except TfCoreError as exc:
            raise ParameterError(str(exc)) from None
        except PlantCompileError as exc:
            raise ParameterError(
                f"model_code = compiled, but the fly-up's prediction can not be: {exc}"
            ) from None
        self.law = p["law"]
        self.nmpc_problem = nmpc_problem(self.aircraft, p, terrain_file) if self.law == Law.NMPC else None
        self.driver = DRIVERS[self.mode](self)
        self.core: ControllerCore | NmpcController | None = None
        self.latest: tuple[int, object] | None = None  # (stamp ns, PlantState) of the newest good state
        self.stamps = StampGuard()  # newest accepted stamp; refuses old and implausible ones
        self.rejected_references = 0
        self.solved_ns = -1  # stamp of the last state solved on
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)
        self.solves = 0
        self.not_converged = 0
        self.deadline_misses = 0
        self.solve_time_max_s = 0.0
        self.group = MutuallyExclusiveCallbackGroup()  # state, reference and timer never overlap
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.command_pub = self.diag_pub = self.status_pub = None
        self.create_subscription(
            Float64MultiArray, TOPIC_REFERENCE, self.on_reference, qos.LATCHED, callback_group=self.group
        )
        self.reference_timer = self.create_timer(
            p["reference_timeout_s"], self.on_reference_timeout, callback_group=self.group, clock=self.steady
        )

    # --- parameters and reference ---------------------------------------------------------------------

    def on_weights(self, changes: dict) -> str | None:
        """New weights mid-flight: validated by LawParameters; applied from the next solve."""
        changed = from_node_parameters(LAW, changes)
        if not changed:
            return None
        if self.law == Law.NMPC:
            return f"{', '.join(changed)}: weights of law predictive; this node flies law nmpc"
        try:
            params = LawParameters(**{**self.law_params.as_dict(), **changed})
        except TfCoreError as exc:
            return str(exc)
        # Only stored here: the parameter service may run beside the node's callback group, so solve()
        # (inside the group) swaps the law in, and a reference arriving meanwhile cannot lose the change.
        self.law_params = params
        self.get_logger().info(f"controller weights changed: {changed}")
        return None

    def on_reference_timeout(self) -> None:
        self.reference_timer.cancel()
        if self.core is None:
            self.get_logger().error(
                f"no reference on {TOPIC_REFERENCE} within reference_timeout_s = "
                f"{self.p['reference_timeout_s']} s (is tf_reference_node running?); exiting"
            )
            self.done.set_result(EXIT_FAILURE)

    def on_reference(self, msg: Float64MultiArray) -> None:
        refused = mismatch(reference_provenance(msg), self.provenance, self.get_name(), ("aircraft",))
        if refused:
            self.get_logger().error(f"{TOPIC_REFERENCE} refused: {refused}")
            self.reference_timer.cancel()
            self.finish(EXIT_FAILURE)
            return
        try:
            table = reference_from_msg(msg)
        except TfCoreError as exc:
            self.get_logger().error(f"{TOPIC_REFERENCE} refused: {exc}")
            return
        if self.core is not None:
            if not same_reference(table, self.core.reference):
                # The flight's reference is the first one; a second writer is not obeyed.
                self.rejected_references += 1
                self.get_logger().error(
                    f"{TOPIC_REFERENCE} refused: a second, different reference "
                    f"({len(table.X)} rows) after the first; still solving against the first"
                )
            return
        if self.nmpc_problem is not None:
            budget = self.driver.solve_budget_s
            self.core = NmpcController(self.nmpc_problem, table, time_budget_s=budget)
        else:
            self.core = ControllerCore(TerrainFollowingLaw(self.aircraft, self.law_params), table)
        self.reference_timer.cancel()
        self.get_logger().info(
            f"reference received: {len(table.X)} rows, flight time {table.flight_time_s:.2f} s"
        )
        # Subscribe to the state only now, so that a state is never received without a reference
        # to solve it against (the sim's transient_local history delivers the newest one on matching).
        stream = qos.stream_pub(self.mode, self.p["rate_hz"])
        self.command_pub = self.create_publisher(JointState, TOPIC_COMMAND, stream)
        self.diag_pub = self.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, stream)
        if self.fly_up is not None:
            self.status_pub = self.create_publisher(DiagnosticStatus, TOPIC_FLIGHT_STATUS, qos.STATUS)
        # State and command travel as CDR bytes packed by tf_ros.wire (the lock-step hot path).
        state_sub = self.create_subscription(
            Odometry,
            TOPIC_STATE,
            self.driver.on_state,
            qos.STREAM_LATEST_SUB,
            callback_group=self.group,
            raw=True,
        )
        self.driver.start(state_sub)

    # --- states and solves ----------------------------------------------------------------------------

    def take_state(self, data: bytes) -> None:
        """The input guards (:mod:`tf_ros.guards`); a state that passes is the latest, for the driver."""
        try:
            ns, state = decode_state(data)
            self.stamps.check(ns, self.clock_ns())
        except StateError as exc:
            self.rejected[exc.kind] += 1
            self.get_logger().warning(
                f"{TOPIC_STATE} rejected ({exc.kind}): {exc}", throttle_duration_sec=1.0
            )
            return
        self.stamps.accept(ns)
        self.latest = (ns, state)
        self.driver.state_in()

    def clock_ns(self) -> int | None:
        """Simulated time from /clock (lock-step with use_sim_time), or None."""
        clock = self.get_clock()
        if not clock.ros_time_is_active:
            return None
        return clock.now().nanoseconds

    def solve(self) -> None:
        """Solve on the latest state; publish the command (stamped with the state), then the diagnostics."""
        if self.nmpc_problem is None and self.core.law.params is not self.law_params:
            self.core.law = TerrainFollowingLaw(self.aircraft, self.law_params)
        ns, s = self.latest
        t0 = time.perf_counter()
        res = self.core.solve(s.X, s.h, s.V, s.gamma)
        fly = None
        if self.fly_up is not None:
            res, fly = self.fly_up.step(s.X, s.h, s.V, s.gamma, s.t_s, res, self.period_s)
            if self.nmpc_problem is None:
                self.core.applied(res.eta, res.alpha)  # (the model-error estimate's command)
        solve_s = time.perf_counter() - t0
        self.solved_at_ns = time.monotonic_ns()
        self.command_pub.publish(encode_command(ns, res.eta, res.alpha))
        self.published_at_ns = time.monotonic_ns()
        self.solved_ns = ns
        self.solves += 1
        self.not_converged += not res.converged
        self.solve_time_max_s = max(self.solve_time_max_s, solve_s)
        self.driver.solved(solve_s)
        level, message, values = solve_diagnostics(self, res, solve_s, fly)
        self.diag_pub.publish(encode_diagnostics(ns, f"{self.get_name()}/solve", level, message, values))
        if fly is not None and fly.event is not None:
            self.publish_fly_up(fly.event)

    def publish_fly_up(self, event: str) -> None:
        """A fly-up started or ended, on /tf/flight_status (never final: the sim ends the flight)."""
        level, message, values = fly_up_status(self.fly_up, event)
        self.status_pub.publish(status_msg(f"{self.get_name()}/fly_up", event, level, message, values))
        # Real time: off the loop's thread.
        self.loop.log("info", f"{event}: {message}", off_thread=self.driver.in_period)

    def destroy_node(self) -> None:
        self.driver.destroy()
        self.loop.close()
        super().destroy_node()


def nmpc_problem(aircraft, p, terrain_file) -> NmpcProblem:
    """The NMPC peer's problem from the nmpc_* parameters; built once (about a second), as the NLP
    does not depend on the reference."""
    try:
        nmpc_params = NmpcParameters(
            horizon_steps=p["nmpc_horizon_steps"],
            step=p["nmpc_step"],
            solver=p["nmpc_solver"],
            max_iterations=p["nmpc_max_iterations"],
            clearance=p["nmpc_clearance"],
            clearance_margin_ft=NMPC["clearance_margin_ft"].from_si(p["nmpc_clearance_margin_m"]),
        )
        terrain = load_terrain(terrain_file) if nmpc_params.clearance else None
        return NmpcProblem(aircraft, nmpc_params, terrain)
    except TfCoreError as exc:
        raise ParameterError(f"nmpc_*/terrain_file: {exc}") from None


def main(args: list[str] | None = None) -> int:
    """Console-script entry point: run until Ctrl-C, shutdown, or a missing reference (status 1)."""
    return run(ControllerNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
