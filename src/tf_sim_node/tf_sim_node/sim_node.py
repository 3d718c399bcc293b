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
  for up to :data:`tf_ros.polling.DIRECT_BUDGET_S` at a time before letting the executor run its timers and
  services; composed with other nodes on one executor, every command comes through the executor.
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
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.config import load_aircraft, load_terrain
from tf_core.errors import TfCoreError
from tf_core.events import FlightEvent as Ev
from tf_core.flight_files import mismatch, provenance
from tf_core.interface import (
    LENGTH_M,
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_core.scenarios import GROUND_CONTACT_MODES, load_scenario
from tf_core.units import FT_TO_M
from tf_ros import qos
from tf_ros.guards import COMMAND_REJECT_KINDS, CommandEnvelope, WriterWatch, same_reference
from tf_ros.messages import (
    LEVEL_ERROR,
    LEVEL_OK,
    LEVEL_WARN,
    CommandError,
    reference_from_msg,
    reference_provenance,
    stamp_ns,
    status_msg,
)
from tf_ros.params import ParameterError, ParamSpec, declare
from tf_ros.polling import DIRECT_BUDGET_S, DirectWait, has_executor_to_itself
from tf_ros.realtime import LogThread, LoopHygiene, check_cpus_parameter, configure_os, loop_specs
from tf_ros.runner import EXIT_FAILURE, EXIT_OK, run
from tf_ros.timing import LoopStats
from tf_ros.wire import decode_command, encode_clock, encode_state

from .flight import Flight, PlantSettings

NODE_NAME = "tf_sim_node"
"""Default node name, also the executable name."""
MODES = ("lockstep", "realtime")
SUPERVISOR_PERIOD_S = 0.05
"""Period of the wall-clock check for timeouts and for the subscribers to start, s."""
LINGER_S = 0.5
"""With exit_on_end: time between the final status and the exit, so subscribers receive it, s."""
FINAL_EVENTS = (Ev.X_FINAL, Ev.TIME_LIMIT, Ev.DIVERGED, Ev.CONTROLLER_TIMEOUT)
WRITER_CHECK_EVERY = 10
"""The graph is asked for the flight topics' writers every this many supervisor periods (0.5 s)."""


def parameter_specs(scenario_name: str) -> list[ParamSpec]:
    """The sim node's parameters, with defaults from the scenario (SI units)."""
    sc = load_scenario(scenario_name)
    ps = PlantSettings.from_scenario(sc)
    ro = True  # plant and timing settings are fixed for a flight
    return [
        ParamSpec(
            "mode",
            "lockstep",
            "time mode: lockstep (simulated time, /clock) or realtime (wall clock)",
            choices=MODES,
            read_only=ro,
        ),
        ParamSpec(
            "rate_hz",
            sc.simulation.rate_hz,
            "control rate, Hz (plant advances 1/rate_hz s per command)",
            lo=0.0,
            hi=10_000.0,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "substeps",
            sc.simulation.substeps,
            "RK4 sub-steps of the plant per control period",
            lo=1,
            hi=1000,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_altitude_m",
            ps.dispersion_altitude_m,
            "initial altitude minus reference at x = 0, m (Eqs. 53-54)",
            lo=-3048.0,
            hi=30480.0,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_speed_mps",
            ps.dispersion_speed_mps,
            "initial speed minus reference at x = 0, m/s",
            lo=-3048.0,
            hi=3048.0,
            read_only=ro,
        ),
        ParamSpec(
            "dispersion_gamma_rad",
            ps.dispersion_gamma_rad,
            "initial flight-path angle minus reference at x = 0, rad",
            lo=-1.55,
            hi=1.55,
            read_only=ro,
        ),
        ParamSpec(
            "cl_alpha_factor",
            ps.cl_alpha_factor,
            "plant lift-slope factor (Eq. 55), 1 = nominal",
            lo=0.0,
            hi=10.0,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "cd0_factor",
            ps.cd0_factor,
            "plant zero-lift drag factor (Eq. 55), 1 = nominal",
            lo=0.0,
            hi=10.0,
            read_only=ro,
        ),
        ParamSpec(
            "wind_amplitude_mps",
            ps.wind_amplitude_mps,
            "vertical wind amplitude w0 of Eq. 59, m/s (0 = no wind)",
            lo=-304.8,
            hi=304.8,
            read_only=ro,
        ),
        ParamSpec(
            "wind_wavelength_m",
            ps.wind_wavelength_m,
            "vertical wind wavelength of Eq. 59, m",
            lo=0.0,
            hi=3.048e6,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "ground_contact",
            sc.simulation.ground_contact,
            "at ground contact: stop the flight, or continue to x_f (the paper)",
            choices=GROUND_CONTACT_MODES,
            read_only=ro,
        ),
        ParamSpec(
            "clock_period_s",
            0.1,
            "lock-step: simulated time between /clock messages, s (0: at every control step); "
            "every message carries its own stamp, so only the nodes' ROS time is this coarse",
            lo=0.0,
            hi=3600.0,
            read_only=ro,
        ),
        ParamSpec(
            "max_flight_time_s",
            600.0,
            "simulated time after which the flight ends (time_limit), s",
            lo=0.0,
            hi=3600.0,
            lo_open=True,
            read_only=ro,
        ),
        ParamSpec(
            "controller_timeout_s",
            10.0,
            "longest wait for a command (lock-step: for the command of a state; real time: "
            "since the last command) before the flight ends with controller_timeout, s",
            lo=0.05,
            hi=3600.0,
        ),
        ParamSpec(
            "stale_command_timeout_s",
            0.1,
            "real time: a command older than this is reported stale (controller lost), s",
            lo=0.001,
            hi=60.0,
        ),
        ParamSpec(
            "reference_timeout_s", 30.0, "longest wait for /tf/reference at start, s", lo=0.1, hi=3600.0
        ),
        ParamSpec(
            "wait_for_subscribers",
            1,
            "the flight starts once /tf/state has this many subscriptions (controller, monitors)",
            lo=0,
            hi=100,
            read_only=ro,
        ),
        ParamSpec("exit_on_end", False, "exit the process after the final status", read_only=ro),
        ParamSpec("aircraft_file", "", "aircraft YAML (empty: config/aircraft.yaml)", read_only=ro),
        ParamSpec("terrain_file", "", "terrain YAML (empty: config/terrain.yaml)", read_only=ro),
        ParamSpec(
            "campaign_dir",
            "",
            "fly one flight of this tf-campaign run directory instead of the scenario's plant "
            "(its drawn dispersions, plant errors, wind and actuators; empty: off)",
            read_only=ro,
        ),
        ParamSpec(
            "campaign_flight", 0, "the flight index K in campaign_dir", lo=0, hi=10_000_000, read_only=ro
        ),
        *loop_specs(),
    ]


class SimNode(Node):
    """Plant simulation node (see the module docstring for topics, modes and events).

    A ``Node`` subclass so that tests can compose it with the other nodes on one executor.

    Parameters
    ----------
    node_name : str
    context : rclpy Context, optional
    """

    def __init__(self, node_name: str = NODE_NAME, *, context=None, **kwargs) -> None:
        super().__init__(node_name, context=context, **kwargs)
        self.done = Future()
        scenario_name = declare(
            self, [ParamSpec("scenario", "case1", "scenario under config/scenarios/", read_only=True)]
        )["scenario"]
        try:
            specs = parameter_specs(scenario_name)
        except TfCoreError as exc:
            raise ParameterError(f"parameter scenario = {scenario_name!r}: {exc}") from None
        p = declare(self, specs, on_change=self.on_change)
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
        try:
            check_cpus_parameter(p["cpu_affinity"])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        self.p = p
        # Real-time hygiene of the loop (tf_ros.realtime): gc control, stall records, optional trace.
        self.hygiene = LoopHygiene(
            self.get_name(),
            p["gc_mode"],
            p["stall_threshold_s"],
            ("release", "start", "stepped", "published", "gc"),
        )
        self.os_report: list[str] = []
        self.stepped_ns = 0
        self.log_thread = LogThread(self.get_logger())
        self.flight: Flight | None = None
        self.reference = None
        self.waiting_since = time.monotonic()
        self.pending_ns: int | None = None  # lock-step: stamp of the state awaiting its command
        self.clock_ns: int | None = None  # lock-step: time of the last /clock message
        self.clock_period_ns = stamp_ns(p["clock_period_s"])
        self.command: tuple[float, float] | None = None  # real time: held (eta, alpha)
        self.command_rx = 0.0
        self.stale = False
        self.stale_events = 0
        self.ignored_commands = 0
        self.rejected_commands = 0
        self.rejected_by_kind = dict.fromkeys(COMMAND_REJECT_KINDS, 0)
        self.rejected_references = 0
        self.envelope = CommandEnvelope.from_aircraft(self.aircraft)
        self.last_command_ns = -1
        self.writers = WriterWatch(self)
        self.supervised = 0
        self.loop: LoopStats | None = None
        self.wall_start = 0.0
        self.t_start_s = 0.0

        # One mutually exclusive group: on a MultiThreadedExecutor the command callback and the timers
        # of this node never run at the same time, so the flight state needs no lock.
        group = MutuallyExclusiveCallbackGroup()
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.state_pub = self.create_publisher(Odometry, TOPIC_STATE, qos.STREAM_PUB)
        self.clock_pub = self.create_publisher(ClockMsg, TOPIC_CLOCK, qos.CLOCK)
        self.status_pub = self.create_publisher(DiagnosticStatus, TOPIC_FLIGHT_STATUS, qos.LATCHED)
        self.create_subscription(
            Float64MultiArray, TOPIC_REFERENCE, self.on_reference, qos.LATCHED, callback_group=group
        )
        # State, clock and command travel as CDR bytes packed by tf_ros.wire (the lock-step hot path).
        self.command_sub = self.create_subscription(
            JointState, TOPIC_COMMAND, self.on_command, qos.STREAM_LATEST_SUB, callback_group=group, raw=True
        )
        self.direct: DirectWait | None = None
        self.supervisor = self.create_timer(
            SUPERVISOR_PERIOD_S, self.supervise, callback_group=group, clock=self.steady
        )
        self.group = group
        self.step_timer = None
        self.publish_status("waiting", LEVEL_OK, f"waiting for {TOPIC_REFERENCE}")

    def on_change(self, changes: dict) -> None:
        """Settable parameters (timeouts) take effect at the next check; read-only ones never get here."""
        self.p.update(changes)
        self.get_logger().info(f"parameters changed: {changes}")

    # --- status ---------------------------------------------------------------------------------------

    def publish_status(self, event: str, level: int, message: str, **values) -> None:
        final = event in FINAL_EVENTS or (event == "ground_contact" and self.p["ground_contact"] == "stop")
        base = {"final": final, "mode": self.mode}
        if self.flight is not None:
            s = self.flight.state
            base.update(t_s=s.t_s, x_m=s.X * LENGTH_M, y_m=s.h * LENGTH_M, steps=self.flight.steps)
            contact = self.flight.ground.contact
            base["ground_contact"] = contact is not None
            if contact is not None:
                base.update(
                    contact_x_m=contact["x_ft"] * FT_TO_M,
                    contact_t_s=contact["t_s"],
                    contact_depth_m=contact["depth_ft"] * FT_TO_M,
                )
        if final:
            self.check_writers()
            if self.writers.compromised:
                level = LEVEL_ERROR
                message += f"; COMPROMISED: {'; '.join(self.writers.alarms)}"
            wall = time.monotonic() - self.wall_start if self.wall_start else 0.0
            base.update(
                stale_events=self.stale_events,
                ignored_commands=self.ignored_commands,
                rejected_commands=self.rejected_commands,
                **{f"rejected_commands_{k}": v for k, v in self.rejected_by_kind.items()},
                rejected_references=self.rejected_references,
                compromised=self.writers.compromised,
                writer_alarms=" | ".join(self.writers.alarms),
                wall_time_s=wall,
            )
            if self.flight is not None and wall > 0.0:
                base["real_time_factor"] = (self.flight.state.t_s - self.t_start_s) / wall
                message += f" (wall {wall:.2f} s, real-time factor {base['real_time_factor']:.1f})"
            if self.loop is not None:
                base.update({f"loop_{k}": v for k, v in self.loop.summary().items()})
                base.update({f"loop_{k}": v for k, v in self.hygiene.summary().items()})
            if self.os_report:
                base["os_scheduling"] = "; ".join(self.os_report)
        self.status_pub.publish(
            status_msg(f"{self.get_name()}/flight", event, level, message, {**base, **values})
        )
        t_log = time.monotonic_ns()
        severity = "error" if level == LEVEL_ERROR else "warning" if level == LEVEL_WARN else "info"
        if self.step_timer is not None and not final:
            # Real time, mid-flight: a log call can block for long (stderr, log file, /rosout); the
            # loop's thread only queues it (tf_ros.realtime.LogThread).
            self.log_thread.log(severity, f"{event}: {message}")
        else:
            self.log_direct(severity, f"{event}: {message}")
        self.hygiene.log_ns += time.monotonic_ns() - t_log
        if final:
            self.end(EXIT_FAILURE if level == LEVEL_ERROR else EXIT_OK)

    def log_direct(self, severity: str, text: str) -> None:
        # One call site per severity: rclpy's logger refuses a call site whose severity changes.
        log = self.get_logger()
        if severity == "error":
            log.error(text)
        elif severity == "warning":
            log.warning(text)
        else:
            log.info(text)

    def end(self, status: int) -> None:
        self.stop_direct()
        self.hygiene.close()
        self.log_thread.close()
        if self.mode == "lockstep" and self.flight is not None and self.clock_ns is not None:
            ns = stamp_ns(self.flight.state.t_s)
            if ns != self.clock_ns:
                self.publish_clock(ns)  # the nodes' clocks end with the flight
        self.supervisor.cancel()
        if self.step_timer is not None:
            self.step_timer.cancel()
        self.pending_ns = None
        if self.flight is not None and self.flight.ended is None:
            self.flight.ended = "aborted"
        if self.p["exit_on_end"]:

            def finish():
                if not self.done.done():
                    self.done.set_result(status)

            self.create_timer(LINGER_S, finish, callback_group=self.group, clock=self.steady)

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
            if not self.done.done():
                self.done.set_result(EXIT_FAILURE)
            return
        try:
            table = reference_from_msg(msg)
            self.reference = table
            plant = initial = None
            if self.p["campaign_dir"]:
                from tf_core.campaign.run import campaign_flight_plant

                plant, initial = campaign_flight_plant(
                    self.p["campaign_dir"], self.p["campaign_flight"], self.aircraft, table
                )
            self.flight = Flight(
                self.scenario,
                self.aircraft,
                self.terrain,
                table,
                self.rate_hz,
                self.p["substeps"],
                self.p["ground_contact"] == "stop",
                self.p["max_flight_time_s"],
                plant,
                initial,
            )
        except TfCoreError as exc:
            self.get_logger().error(f"{TOPIC_REFERENCE} refused: {exc}")
            return
        self.waiting_since = time.monotonic()
        self.publish_status(
            "waiting",
            LEVEL_OK,
            f"reference received; waiting for {self.p['wait_for_subscribers']} "
            f"subscriber(s) on {TOPIC_STATE}",
        )

    def on_command(self, data: bytes) -> None:
        self.take_command(data)
        if self.direct is not None:
            # Lock-step: the commands of the next states, straight from the subscription; past the
            # budget, or with no answer yet, the executor runs and delivers the next one.
            self.direct.serve(self.take_command, DIRECT_BUDGET_S, lambda: self.pending_ns is not None)

    def stop_direct(self) -> None:
        if self.direct is not None:
            self.direct.destroy()
            self.direct = None

    def destroy_node(self) -> None:
        self.stop_direct()
        self.hygiene.close()
        self.log_thread.close()
        super().destroy_node()

    def take_command(self, data: bytes) -> None:
        try:
            ns, cmd = decode_command(data)
            self.envelope.check(cmd.eta, cmd.alpha_rad)
        except CommandError as exc:
            self.reject_command(exc.kind, exc)
            return
        except TfCoreError as exc:
            self.reject_command("out_of_envelope", exc)
            return
        if self.flight is None or self.flight.ended is not None:
            self.ignored_commands += self.mode == "lockstep"
            return
        if self.mode == "realtime":
            newest = stamp_ns(self.flight.state.t_s)
            if ns > newest:
                self.reject_command(
                    "implausible",
                    f"stamp {ns * 1e-9:.6f} s is ahead of the newest state ({newest * 1e-9:.6f} s)",
                )
                return
            if ns < self.last_command_ns:
                # A restarted controller answering old history, or a late duplicate: not used.
                self.ignored_commands += 1
                return
            self.last_command_ns = ns
            self.command = (cmd.eta, cmd.alpha_rad)
            self.command_rx = time.monotonic()
            if self.stale:
                self.stale = False
                self.publish_status("flying", LEVEL_OK, "commands resumed: the controller took over again")
            return
        if self.pending_ns is not None and ns > self.pending_ns:
            self.reject_command(
                "implausible",
                f"stamp {ns * 1e-9:.6f} s is ahead of the awaited state ({self.pending_ns * 1e-9:.6f} s)",
            )
            return
        if ns != self.pending_ns:
            # A restarted controller answering an old state, or a duplicate: not the awaited command.
            self.ignored_commands += 1
            return
        self.pending_ns = None
        rx = time.monotonic_ns()
        self.advance(cmd.eta, cmd.alpha_rad)
        # The next state is out: the controller works on it while this process collects, if due.
        if self.hygiene.trace is not None:
            self.hygiene.trace.row(
                0, rx, self.stepped_ns, time.monotonic_ns(), self.hygiene.gc_watch.take()[0]
            )
        self.hygiene.gc.idle()
        self.hygiene.check_interrupt()

    def reject_command(self, kind: str, why) -> None:
        self.rejected_commands += 1
        self.rejected_by_kind[kind] += 1
        self.get_logger().warning(f"{TOPIC_COMMAND} rejected ({kind}): {why}", throttle_duration_sec=1.0)

    def check_writers(self) -> None:
        """Ask the graph for the flight topics' writers; a second node's writer is reported at once."""
        for alarm in self.writers.check():
            self.publish_status("compromised", LEVEL_ERROR, f"second writer: {alarm}")

    # --- the loop -------------------------------------------------------------------------------------

    def supervise(self) -> None:
        """Wall-clock checks: the reference, the subscribers to start, the lock-step command timeout."""
        now = time.monotonic()
        self.supervised += 1
        if self.supervised % WRITER_CHECK_EVERY == 0:
            self.check_writers()
        if self.flight is None:
            if now - self.waiting_since > self.p["reference_timeout_s"]:
                self.get_logger().error(
                    f"no reference on {TOPIC_REFERENCE} within reference_timeout_s = "
                    f"{self.p['reference_timeout_s']} s (is tf_reference_node running?)"
                )
                self.supervisor.cancel()
                self.done.set_result(EXIT_FAILURE)
            return
        if self.wall_start == 0.0:
            have = self.state_pub.get_subscription_count()
            if have >= self.p["wait_for_subscribers"]:
                self.start()
            elif now - self.waiting_since > self.p["controller_timeout_s"]:
                self.publish_status(
                    "controller_timeout",
                    LEVEL_ERROR,
                    f"only {have} of {self.p['wait_for_subscribers']} subscribers on "
                    f"{TOPIC_STATE} after controller_timeout_s = {self.p['controller_timeout_s']} s",
                )
            return
        if self.mode == "lockstep" and self.pending_ns is not None:
            if now - self.sent_at > self.p["controller_timeout_s"]:
                self.publish_status(
                    "controller_timeout",
                    LEVEL_ERROR,
                    f"no command for the state at t = {self.pending_ns * 1e-9:.3f} s within "
                    f"controller_timeout_s = {self.p['controller_timeout_s']} s",
                )

    def start(self) -> None:
        self.os_report = configure_os(self.p["rt_priority"], self.p["cpu_affinity"])
        for line in self.os_report:
            if "refused" in line:
                self.get_logger().warning(f"loop scheduling: {line}")
            else:
                self.get_logger().info(f"loop scheduling: {line}")
        self.hygiene.start()
        self.wall_start = time.monotonic()
        self.t_start_s = self.flight.state.t_s
        self.publish_status("flying", LEVEL_OK, f"flight started ({self.mode}, {self.rate_hz:g} Hz)")
        if self.mode == "lockstep":
            if has_executor_to_itself(self):
                self.direct = DirectWait(self.command_sub, self.context, self.p["lockstep_spin_s"])
            self.send_state()
        else:
            period = 1.0 / self.rate_hz
            self.period_ns = round(period * 1e9)
            self.loop = LoopStats(period, time.monotonic())
            self.step_timer = self.create_timer(
                period, self.tick, callback_group=self.group, clock=self.steady
            )
            self.send_state()

    def send_state(self) -> None:
        s = self.flight.state
        ns = stamp_ns(s.t_s)
        if self.mode == "lockstep":
            self.pending_ns = ns
            self.sent_at = time.monotonic()
        self.state_pub.publish(encode_state(s))
        if self.mode == "lockstep" and (self.clock_ns is None or ns - self.clock_ns >= self.clock_period_ns):
            self.publish_clock(ns)

    def publish_clock(self, ns: int) -> None:
        # After the state: the controller solves on the state, /clock only moves the nodes' clocks. A
        # message to every node's time source per step costs as much as the state itself, hence the period.
        self.clock_pub.publish(encode_clock(ns))
        self.clock_ns = ns

    def advance(self, eta: float, alpha: float) -> None:
        events = self.flight.step(eta, alpha)
        self.stepped_ns = time.monotonic_ns()
        for event in events:
            self.report(event)
        if self.flight.ended is None:
            self.send_state()

    def report(self, event: str) -> None:
        f = self.flight
        if event == "ground_contact":
            c = f.ground.contact
            stop = self.p["ground_contact"] == "stop"
            self.publish_status(
                "ground_contact",
                LEVEL_ERROR if stop else LEVEL_WARN,
                f"ground contact at x = {c['x_ft'] * FT_TO_M:.1f} m, t = {c['t_s']:.2f} s, "
                f"{c['depth_ft'] * FT_TO_M:.2f} m below ground" + ("" if stop else "; flying on to x_f"),
            )
        elif event == "x_final":
            self.publish_status("x_final", LEVEL_OK, f"x_f reached at t = {f.state.t_s:.3f} s")
        elif event == "time_limit":
            self.publish_status(
                "time_limit", LEVEL_OK, f"max_flight_time_s = {self.p['max_flight_time_s']} s reached"
            )
        elif event == "diverged":
            self.publish_status("diverged", LEVEL_ERROR, f"the plant state diverged: {f.state}")

    def tick(self) -> None:
        """Real-time step: advance one period with the held command, publish the state."""
        start_ns = time.monotonic_ns()
        # The timer's own release: rcl keeps its phase, so the next call is one period after this one's.
        late_ns = self.period_ns - self.step_timer.time_until_next_call()
        now = start_ns * 1e-9
        self.loop.start(now)
        if self.command is None:
            if now - self.wall_start > self.p["controller_timeout_s"]:
                self.publish_status(
                    "controller_timeout",
                    LEVEL_ERROR,
                    f"no command on {TOPIC_COMMAND} within controller_timeout_s = "
                    f"{self.p['controller_timeout_s']} s of the start",
                )
            return  # the flight waits at its initial state for the first command
        age = now - self.command_rx
        if age > self.p["controller_timeout_s"]:
            self.publish_status(
                "controller_timeout",
                LEVEL_ERROR,
                f"no command for {age:.2f} s (controller_timeout_s = {self.p['controller_timeout_s']} s)",
            )
            return
        if age > self.p["stale_command_timeout_s"] and not self.stale:
            self.stale = True
            self.stale_events += 1
            self.publish_status(
                "stale_command",
                LEVEL_WARN,
                f"last command {age * 1e3:.0f} ms old (stale_command_timeout_s = "
                f"{self.p['stale_command_timeout_s']} s): holding it; controller lost?",
            )
        self.advance(*self.command)
        published_ns = time.monotonic_ns()
        self.loop.finish(published_ns * 1e-9)
        if self.flight.ended is None:
            release_ns = start_ns - max(late_ns, 0)
            self.hygiene.period(
                self.flight.state.t_s, release_ns, start_ns, self.stepped_ns, published_ns, self.period_ns
            )


def main(args: list[str] | None = None) -> int:
    """Console-script entry point: run the node until the flight ends (exit_on_end), Ctrl-C or shutdown."""
    return run(SimNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
