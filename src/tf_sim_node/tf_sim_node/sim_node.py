"""Plant simulation node: integrates the aircraft, holds the latest command, publishes the state.

Topics (layout and units in :mod:`tf_core.interface`, QoS in :mod:`tf_ros.qos`):

* subscribes ``/tf/reference`` (latched; gives the initial state and x_f) and ``/tf/command``;
* publishes ``/tf/state``, ``/clock`` (lock-step only) and ``/tf/flight_status`` (latched).

Modes (parameter ``mode``):

* ``lockstep``: publish the state at t_k (and /clock, every ``clock_period_s`` of simulated time and
  at the end of the flight), wait for the command stamped t_k, advance one
  period with it held, repeat. Nothing else paces the loop, so it runs as fast as the nodes answer and
  reproduces :func:`tf_core.simulation.simulate_sampled`. No command within ``controller_timeout_s``
  ends the flight with ``controller_timeout``. A node that has its executor to itself (its own
  process) waits for the command on the subscription directly (:class:`tf_ros.polling.DirectWait`)
  until one of its timers is due, or for up to :data:`tf_ros.polling.DIRECT_BUDGET_S`, before letting
  the executor run; composed with other nodes on one executor, every command comes through the executor.
* ``realtime``: a steady wall-clock timer at ``rate_hz`` advances the plant with the last command
  received. A command older than ``stale_command_timeout_s`` is reported (``stale_command``, the flight
  goes on with the held command); a fresh command reports ``flying`` again (a restarted controller
  took over); none for ``controller_timeout_s`` ends the flight.

``/tf/flight_status`` events: ``waiting`` (for the reference or the subscribers), ``flying``,
``ground_contact`` (with x and depth; final if ``ground_contact`` is ``stop``), ``stale_command``, and the
final ``x_final``, ``time_limit``, ``diverged``, ``controller_timeout``. A final status has
``final: true``; after it the node publishes nothing more, and exits if ``exit_on_end`` is set.

Input guards (:mod:`tf_ros.guards`): a command that is malformed, not finite, outside the aircraft's
envelope, or stamped ahead of the state it can answer is refused and counted by kind
(``rejected_commands_<kind>``; one older than the last applied is ignored, ``ignored_commands``); a
second, different reference is refused (``rejected_references``). A flight topic that gains a writer
of another node raises the event ``compromised`` naming the writers, and the final status then has
level ERROR and ``compromised: true``.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.compiled_plant import PlantCompileError
from tf_core.config import load_aircraft, load_terrain
from tf_core.errors import TfCoreError
from tf_core.events import FlightEvent as Ev
from tf_core.events import Unfinished, is_final
from tf_core.flight_files import mismatch, provenance
from tf_core.interface import TOPIC_CLOCK, TOPIC_COMMAND, TOPIC_FLIGHT_STATUS, TOPIC_REFERENCE, TOPIC_STATE
from tf_core.scenarios import load_scenario
from tf_ros import qos
from tf_ros.guards import COMMAND_REJECT_KINDS, CommandEnvelope, WriterWatch, same_reference
from tf_ros.loop import FlightNode, NodeLoop, declare_for_scenario
from tf_ros.messages import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    CommandError,
    reference_from_msg,
    reference_provenance,
    status_msg,
)
from tf_ros.params import ParameterError
from tf_ros.runner import EXIT_FAILURE, EXIT_OK, run
from tf_ros.wire import decode_command

from . import parameters
from .drivers import DRIVERS
from .flight import Flight, PlantSettings
from .status import event_status, flight_values

NODE_NAME = "tf_sim_node"
"""Default node name, also the executable name."""
SUPERVISOR_PERIOD_S = 0.05
"""Period of the wall-clock check for timeouts and for the subscribers to start, s."""
LINGER_S = 0.5
"""With exit_on_end: time between the final status and the exit, so subscribers receive it, s."""
WRITER_CHECK_EVERY = 2
"""The graph is asked for one flight topic's writers every this many supervisor periods (0.1 s; all
six in 0.6 s), so that no one turn of the executor holds the loop's thread for a whole check."""
TRACE_COLUMNS = ("release", "start", "stepped", "published", "gc")
"""Stamps of one step in the ``TF_LOOP_TRACE`` file (:class:`tf_ros.realtime.PeriodTrace`)."""


class SimNode(FlightNode):
    """Plant simulation node (see the module docstring for topics, modes and events).

    The mode's loop is a driver object (:mod:`tf_sim_node.drivers`); the node wires the topics, the
    input guards, the supervisor and the status.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        scenario_name, p = declare_for_scenario(self, parameters.SCENARIO, parameters.specs, self.on_change)
        self.mode = p["mode"]
        self.rate_hz = p["rate_hz"]
        self.scenario = PlantSettings(*(p[f] for f in PlantSettings.__dataclass_fields__)).apply(
            load_scenario(scenario_name)
        )
        try:
            # Files: the parameters, else the scenario's flight files, else config/ (tf_core.flight_files).
            files = self.scenario.files.override(aircraft=p["aircraft_file"], terrain=p["terrain_file"])
            self.aircraft = load_aircraft(files.aircraft)
            self.terrain = load_terrain(files.terrain)
        except TfCoreError as exc:
            raise ParameterError(f"aircraft_file/terrain_file: {exc}") from None
        self.provenance = provenance(self.terrain, self.aircraft, files.terrain, files.aircraft)
        self.loop = NodeLoop(self, p, TRACE_COLUMNS)  # gc control, stall records, OS scheduling
        self.p = p
        self.flight: Flight | None = None
        self.reference = None
        self.waiting_since = time.monotonic()
        self.wall_start = 0.0
        self.t_start_s = 0.0
        self.stepped_ns = 0
        self.envelope = CommandEnvelope.from_aircraft(self.aircraft)
        self.ignored_commands = 0
        self.rejected_commands = 0
        self.rejected_by_kind = dict.fromkeys(COMMAND_REJECT_KINDS, 0)
        self.rejected_references = 0
        self.writers = WriterWatch(self)
        self.supervised = 0
        self.driver = DRIVERS[self.mode](self)

        # One mutually exclusive group: on a MultiThreadedExecutor the command callback and the timers
        # of this node never run at the same time, so the flight state needs no lock.
        self.group = MutuallyExclusiveCallbackGroup()
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.state_pub = self.create_publisher(Odometry, TOPIC_STATE, qos.stream_pub(self.mode, self.rate_hz))
        self.clock_pub = self.create_publisher(ClockMsg, TOPIC_CLOCK, qos.CLOCK)
        self.status_pub = self.create_publisher(DiagnosticStatus, TOPIC_FLIGHT_STATUS, qos.STATUS)
        self.create_subscription(
            Float64MultiArray, TOPIC_REFERENCE, self.on_reference, qos.LATCHED, callback_group=self.group
        )
        # State, clock and command travel as CDR bytes packed by tf_ros.wire (the lock-step hot path).
        self.command_sub = self.create_subscription(
            JointState,
            TOPIC_COMMAND,
            self.driver.on_command,
            qos.STREAM_LATEST_SUB,
            callback_group=self.group,
            raw=True,
        )
        self.supervisor = self.create_timer(
            SUPERVISOR_PERIOD_S, self.supervise, callback_group=self.group, clock=self.steady
        )
        self.publish_status(Ev.WAITING, LEVEL_OK, f"waiting for {TOPIC_REFERENCE}")

    def on_change(self, changes: dict) -> None:
        """Settable parameters (timeouts) take effect at the next check; read-only ones never get here."""
        self.p.update(changes)
        self.get_logger().info(f"parameters changed: {changes}")

    # --- inputs ---------------------------------------------------------------------------------------

    def on_reference(self, msg: Float64MultiArray) -> None:
        if self.flight is not None:
            try:
                same = same_reference(reference_from_msg(msg), self.reference)
            except TfCoreError:
                same = False
            if not same:
                self.rejected_references += 1
                self.get_logger().error(
                    f"{TOPIC_REFERENCE} refused: a second, different reference; the flight keeps its own"
                )
            return
        refused = mismatch(reference_provenance(msg), self.provenance, self.get_name())
        if refused:
            # Another terrain than the reference's would report false contacts: refuse to fly.
            self.get_logger().error(f"{TOPIC_REFERENCE} refused: {refused}")
            self.supervisor.cancel()
            self.finish(EXIT_FAILURE)
            return
        try:
            self.reference = table = reference_from_msg(msg)
            self.flight = Flight.from_parameters(self.scenario, self.aircraft, self.terrain, table, self.p)
        except TfCoreError as exc:
            self.get_logger().error(f"{TOPIC_REFERENCE} refused: {exc}")
            return
        except PlantCompileError as exc:
            self.get_logger().error(f"model_code = compiled, but the plant can not be compiled: {exc}")
            self.supervisor.cancel()
            self.finish(EXIT_FAILURE)
            return
        self.get_logger().info(f"plant: {self.flight.model_code}")
        self.waiting_since = time.monotonic()
        self.publish_status(
            Ev.WAITING,
            LEVEL_OK,
            f"reference received; waiting for {self.p['wait_for_subscribers']} "
            f"subscriber(s) on {TOPIC_STATE}",
        )

    def take_command(self, data: bytes) -> None:
        """The input guards (:mod:`tf_ros.guards`), then the driver's use of a command that passed."""
        try:
            ns, cmd = decode_command(data)
            self.envelope.check(cmd.eta, cmd.alpha_rad)
        except CommandError as exc:
            self.reject_command(exc.kind, exc)
            return
        except TfCoreError as exc:
            self.reject_command("out_of_envelope", exc)
            return
        self.driver.command(ns, cmd.eta, cmd.alpha_rad)

    def reject_command(self, kind: str, why) -> None:
        self.rejected_commands += 1
        self.rejected_by_kind[kind] += 1
        self.get_logger().warning(f"{TOPIC_COMMAND} rejected ({kind}): {why}", throttle_duration_sec=1.0)

    def check_writers(self, one_topic: bool = False) -> None:
        """Ask the graph for the flight topics' writers (``one_topic``: the next topic's only); a second
        node's writer is reported at once."""
        for alarm in self.writers.check_next() if one_topic else self.writers.check():
            self.publish_status(Ev.COMPROMISED, LEVEL_ERROR, f"second writer: {alarm}")

    # --- the flight -----------------------------------------------------------------------------------

    def supervise(self) -> None:
        """Wall-clock checks: the reference, the subscribers to start, the driver's own timeouts."""
        now = time.monotonic()
        self.supervised += 1
        if self.supervised % WRITER_CHECK_EVERY == 0:
            self.check_writers(one_topic=True)
        if self.flight is None:
            if now - self.waiting_since > self.p["reference_timeout_s"]:
                self.get_logger().error(
                    f"no reference on {TOPIC_REFERENCE} within reference_timeout_s = "
                    f"{self.p['reference_timeout_s']} s (is tf_reference_node running?)"
                )
                self.supervisor.cancel()
                self.done.set_result(EXIT_FAILURE)
        elif self.wall_start == 0.0:
            have = self.state_pub.get_subscription_count()
            if have >= self.p["wait_for_subscribers"]:
                self.start()
            elif now - self.waiting_since > self.p["controller_timeout_s"]:
                self.publish_status(
                    Ev.CONTROLLER_TIMEOUT,
                    LEVEL_ERROR,
                    f"only {have} of {self.p['wait_for_subscribers']} subscribers on "
                    f"{TOPIC_STATE} after controller_timeout_s = {self.p['controller_timeout_s']} s",
                )
        else:
            self.driver.supervise(now)

    def start(self) -> None:
        self.loop.start()
        self.wall_start = time.monotonic()
        self.t_start_s = self.flight.state.t_s
        self.publish_status(Ev.FLYING, LEVEL_OK, f"flight started ({self.mode}, {self.rate_hz:g} Hz)")
        self.driver.start()

    def advance(self, eta: float, alpha: float) -> None:
        """One control period with the command held; its events reported, then the next state out."""
        events = self.flight.step(eta, alpha)
        self.stepped_ns = time.monotonic_ns()
        for event in events:
            said = event_status(event, self.flight, self.p)
            if said is not None:
                self.publish_status(event, *said)
        if self.flight.ended is None:
            self.driver.send_state()

    def publish_status(self, event: str, level: int, message: str, **values) -> None:
        """One /tf/flight_status message (and log line); a final one ends the flight."""
        final = is_final(event, self.flight is not None and self.flight.stop_on_ground_contact)
        base = {"final": final, "mode": self.mode}
        if self.flight is not None:
            base.update(flight_values(self.flight))
        if final:
            self.check_writers()
            if self.writers.compromised:
                level = LEVEL_ERROR
                message += f"; COMPROMISED: {'; '.join(self.writers.alarms)}"
            wall = time.monotonic() - self.wall_start if self.wall_start else 0.0
            base.update(self.final_values(wall))
            if self.flight is not None and wall > 0.0:
                base["real_time_factor"] = (self.flight.state.t_s - self.t_start_s) / wall
                message += f" (wall {wall:.2f} s, real-time factor {base['real_time_factor']:.1f})"
            base.update({f"loop_{k}": v for k, v in self.loop.summary().items()})
            if self.loop.os_report:
                base["os_scheduling"] = "; ".join(self.loop.os_report)
        self.status_pub.publish(
            status_msg(f"{self.get_name()}/flight", event, level, message, {**base, **values})
        )
        t_log = time.monotonic_ns()
        severity = "error" if level == LEVEL_ERROR else "warning" if level == LEVEL_WARN else "info"
        # Real time, mid-flight: a log call can block for long (stderr, log file, /rosout); the loop's
        # thread only queues it (tf_ros.realtime.LogThread).
        self.loop.log(severity, f"{event}: {message}", off_thread=self.driver.in_period and not final)
        self.loop.hygiene.log_ns += time.monotonic_ns() - t_log
        if final:
            self.end(EXIT_FAILURE if level == LEVEL_ERROR else EXIT_OK)

    def final_values(self, wall_s: float) -> dict:
        """What the final status adds: the input guards' counts, the writers, the wall time."""
        return {
            "model_code": self.flight.model_code if self.flight is not None else "",
            "stale_events": self.driver.stale_events,
            "ignored_commands": self.ignored_commands,
            "rejected_commands": self.rejected_commands,
            **{f"rejected_commands_{k}": v for k, v in self.rejected_by_kind.items()},
            "rejected_references": self.rejected_references,
            "compromised": self.writers.compromised,
            "writer_alarms": " | ".join(self.writers.alarms),
            "wall_time_s": wall_s,
        }

    def end(self, status: int) -> None:
        """The final status is out: the loop stops; with exit_on_end, exit after LINGER_S."""
        self.driver.end()
        self.loop.close()
        self.supervisor.cancel()
        if self.flight is not None and self.flight.ended is None:
            self.flight.ended = Unfinished.ABORTED
        if self.p["exit_on_end"]:
            self.create_timer(
                LINGER_S, lambda: self.finish(status), callback_group=self.group, clock=self.steady
            )

    def destroy_node(self) -> None:
        stop = getattr(self.driver, "stop_direct", None)
        if stop is not None:
            stop()
        self.loop.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console-script entry point: run the node until the flight ends (exit_on_end), Ctrl-C or shutdown."""
    return run(SimNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
