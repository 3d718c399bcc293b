"""The sim node's two time modes, one small driver object each (:class:`~tf_sim_node.sim_node.SimNode`
builds the one its ``mode`` parameter names).

A driver decides when the plant advances: it starts the flight's loop, takes the commands that pass
the input guards, publishes the states, runs the mode's own timeout checks, and stops at the end. The
node keeps what both modes share (parameters, topics, guards, status).
"""

from __future__ import annotations

import time

from tf_core.events import FlightEvent as Ev
from tf_core.interface import TOPIC_COMMAND
from tf_core.parameters import TimeMode
from tf_ros.messages import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, stamp_ns
from tf_ros.polling import DIRECT_BUDGET_S, DirectWait, has_executor_to_itself, until_next_timer_s
from tf_ros.wire import encode_clock, encode_state


class Lockstep:
    """Lock-step: publish the state at t_k, wait for the command stamped t_k, advance one period with
    it held, repeat; /clock every ``clock_period_s`` of simulated time and at the end of the flight.

    With its executor to itself, the node waits for the commands on the subscription directly
    (:class:`tf_ros.polling.DirectWait`), for up to :data:`tf_ros.polling.DIRECT_BUDGET_S` at a time,
    or until one of its timers (the supervisor) is due.
    """

    stale_events = 0
    """Real time only (no stale command in lock-step)."""

    def __init__(self, node) -> None:
        self.node = node
        self.pending_ns: int | None = None  # stamp of the state awaiting its command
        self.sent_at = 0.0  # time.monotonic() when it went out
        self.clock_ns: int | None = None  # time of the last /clock message
        self.clock_period_ns = stamp_ns(node.p["clock_period_s"])
        self.direct: DirectWait | None = None

    def start(self) -> None:
        node = self.node
        if has_executor_to_itself(node):
            self.direct = DirectWait(node.command_sub, node.context, node.p["lockstep_spin_s"])
        self.send_state()

    def on_command(self, data: bytes) -> None:
        self.node.take_command(data)
        if self.direct is not None:
            # The commands of the next states, straight from the subscription; past the budget, or
            # with no answer yet, the executor runs and delivers the next one.
            budget = until_next_timer_s(self.node, DIRECT_BUDGET_S)  # the supervisor's next check
            self.direct.serve(self.node.take_command, budget, lambda: self.pending_ns is not None)

    def command(self, ns: int, eta: float, alpha: float) -> None:
        """A command that passed the guards: the awaited one advances the plant."""
        node = self.node
        if node.flight is None or node.flight.ended is not None:
            node.ignored_commands += 1
            return
        if self.pending_ns is not None and ns > self.pending_ns:
            node.reject_command(
                "implausible",
                f"stamp {ns * 1e-9:.6f} s is ahead of the awaited state ({self.pending_ns * 1e-9:.6f} s)",
            )
            return
        if ns != self.pending_ns:
            # A restarted controller answering an old state, or a duplicate: not the awaited command.
            node.ignored_commands += 1
            return
        self.pending_ns = None
        rx = time.monotonic_ns()
        node.advance(eta, alpha)
        # The next state is out: the controller works on it while this process collects, if due.
        node.loop.between_steps(rx, node.stepped_ns)

    def send_state(self) -> None:
        s = self.node.flight.state
        ns = stamp_ns(s.t_s)
        self.pending_ns = ns
        self.sent_at = time.monotonic()
        self.node.state_pub.publish(encode_state(s))
        if self.clock_ns is None or ns - self.clock_ns >= self.clock_period_ns:
            self.publish_clock(ns)

    def publish_clock(self, ns: int) -> None:
        # After the state: the controller solves on the state, /clock only moves the nodes' clocks. A
        # message to every node's time source per step costs as much as the state itself, hence the period.
        self.node.clock_pub.publish(encode_clock(ns))
        self.clock_ns = ns

    def supervise(self, now: float) -> None:
        """Wall-clock check: the command of the awaited state within ``controller_timeout_s``."""
        node = self.node
        if self.pending_ns is not None and now - self.sent_at > node.p["controller_timeout_s"]:
            node.publish_status(
                Ev.CONTROLLER_TIMEOUT,
                LEVEL_ERROR,
                f"no command for the state at t = {self.pending_ns * 1e-9:.3f} s within "
                f"controller_timeout_s = {node.p['controller_timeout_s']} s",
            )

    @property
    def in_period(self) -> bool:
        """Whether a log call now would land inside a real-time period (never in lock-step)."""
        return False

    def stop_direct(self) -> None:
        if self.direct is not None:
            self.direct.destroy()
            self.direct = None

    def end(self) -> None:
        """The flight is over: no more direct waits; the nodes' clocks end with the flight."""
        self.stop_direct()
        flight = self.node.flight
        if flight is not None and self.clock_ns is not None:
            ns = stamp_ns(flight.state.t_s)
            if ns != self.clock_ns:
                self.publish_clock(ns)
        self.pending_ns = None


class Realtime:
    """Real time: a steady wall-clock timer at ``rate_hz`` advances the plant with the last command.

    A command older than ``stale_command_timeout_s`` is reported (``stale_command``; the flight goes
    on with it held); a fresh one reports ``flying`` again; none for ``controller_timeout_s`` ends the
    flight. With its executor to itself, the node takes the commands between its periods on the
    subscription directly (:class:`tf_ros.polling.DirectWait`, :meth:`tf_ros.loop.NodeLoop.every`).
    """

    def __init__(self, node) -> None:
        self.node = node
        self.direct: DirectWait | None = None
        self.command_held: tuple[float, float] | None = None  # (eta, alpha)
        self.command_rx = 0.0  # time.monotonic() of its arrival
        self.last_command_ns = -1
        self.stale = False
        self.stale_events = 0

    def start(self) -> None:
        node = self.node
        if has_executor_to_itself(node):
            self.direct = DirectWait(node.command_sub, node.context)
        inputs = None if self.direct is None else (self.direct, node.take_command)
        node.loop.every(1.0 / node.rate_hz, self.tick, node.group, node.steady, inputs)
        self.send_state()

    def stop_direct(self) -> None:
        if self.direct is not None:
            self.direct.destroy()
            self.direct = None

    def on_command(self, data: bytes) -> None:
        self.node.take_command(data)

    def command(self, ns: int, eta: float, alpha: float) -> None:
        """A command that passed the guards: held from the next period on."""
        node = self.node
        if node.flight is None or node.flight.ended is not None:
            return
        newest = stamp_ns(node.flight.state.t_s)
        if ns > newest:
            node.reject_command(
                "implausible",
                f"stamp {ns * 1e-9:.6f} s is ahead of the newest state ({newest * 1e-9:.6f} s)",
            )
            return
        if ns < self.last_command_ns:
            # A restarted controller answering old history, or a late duplicate: not used.
            node.ignored_commands += 1
            return
        self.last_command_ns = ns
        self.command_held = (eta, alpha)
        self.command_rx = time.monotonic()
        if self.stale:
            self.stale = False
            node.publish_status(Ev.FLYING, LEVEL_OK, "commands resumed: the controller took over again")

    def send_state(self) -> None:
        self.node.state_pub.publish(encode_state(self.node.flight.state))

    def supervise(self, now: float) -> None:
        """Nothing: the period's own checks (:meth:`tick`) watch the commands."""

    @property
    def in_period(self) -> bool:
        """Whether a log call now would land inside a real-time period (the flight's loop runs)."""
        return self.node.loop.timer is not None

    def end(self) -> None:
        """The flight is over: no more direct waits; the timer stops (:meth:`tf_ros.loop.NodeLoop.close`)."""
        self.stop_direct()

    def tick(self) -> None:
        """One period: advance with the held command, publish the state."""
        node = self.node
        p = node.p
        start_ns, release_ns = node.loop.release()
        now = start_ns * 1e-9
        if self.command_held is None:
            if now - node.wall_start > p["controller_timeout_s"]:
                node.publish_status(
                    Ev.CONTROLLER_TIMEOUT,
                    LEVEL_ERROR,
                    f"no command on {TOPIC_COMMAND} within controller_timeout_s = "
                    f"{p['controller_timeout_s']} s of the start",
                )
            return  # the flight waits at its initial state for the first command
        age = now - self.command_rx
        if age > p["controller_timeout_s"]:
            node.publish_status(
                Ev.CONTROLLER_TIMEOUT,
                LEVEL_ERROR,
                f"no command for {age:.2f} s (controller_timeout_s = {p['controller_timeout_s']} s)",
            )
            return
        if age > p["stale_command_timeout_s"] and not self.stale:
            self.stale = True
            self.stale_events += 1
            node.publish_status(
                Ev.STALE_COMMAND,
                LEVEL_WARN,
                f"last command {age * 1e3:.0f} ms old (stale_command_timeout_s = "
                f"{p['stale_command_timeout_s']} s): holding it; controller lost?",
            )
        node.advance(*self.command_held)
        published_ns = time.monotonic_ns()
        node.loop.stats.finish(published_ns * 1e-9)
        if node.flight.ended is None:
            node.loop.period(node.flight.state.t_s, release_ns, start_ns, node.stepped_ns, published_ns)


DRIVERS = {TimeMode.LOCKSTEP: Lockstep, TimeMode.REALTIME: Realtime}
"""The driver of each ``mode``."""
