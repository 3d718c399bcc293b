"""The controller node's two time modes, one small driver object each
(:class:`~tf_controller_node.controller_node.ControllerNode` builds the one its ``mode`` names).

A driver decides when the node solves: on every new state (lock-step) or on the latest state at
every period of a wall-clock timer (real time). The node keeps what both share (parameters, topics,
guards, the solve and its diagnostics).
"""

from __future__ import annotations

import time

from tf_core.parameters import TimeMode
from tf_ros.polling import (
    DIRECT_BUDGET_S,
    DirectWait,
    clock_subscriptions,
    has_executor_to_itself,
    until_next_timer_s,
)


class Lockstep:
    """Lock-step: solve on every new state (the sim waits for the answer; run with use_sim_time).

    With its executor to itself, the node then waits for the next state on the subscription directly
    (:class:`tf_ros.polling.DirectWait`) for up to :data:`tf_ros.polling.DIRECT_BUDGET_S`, or until
    one of its timers is due, taking ``/clock`` on the way (the stamp guard's bound).
    """

    solve_budget_s = None
    """An NMPC solve may take as long as it takes: the sim waits for it."""
    in_period = False
    """No log call lands inside a real-time period."""

    def __init__(self, node) -> None:
        self.node = node
        self.direct: DirectWait | None = None

    def start(self, state_sub) -> None:
        """The reference is in and the state subscribed: the loop's hygiene starts."""
        node = self.node
        if has_executor_to_itself(node):
            self.direct = DirectWait(
                state_sub, node.context, node.p["lockstep_spin_s"], inline=lambda: clock_subscriptions(node)
            )
        node.loop.start()

    def on_state(self, data: bytes) -> None:
        self.node.take_state(data)
        if self.direct is not None:
            # The next states, straight from the subscription; past the budget, or with the sim
            # quiet, the executor runs and delivers the next one.
            self.direct.serve(self.node.take_state, until_next_timer_s(self.node, DIRECT_BUDGET_S))

    def state_in(self) -> None:
        """A state passed the guards: solve on it at once."""
        node = self.node
        rx = time.monotonic_ns()
        node.solve()
        # Command and diagnostics are out: collect (if due) while the sim steps the plant.
        node.loop.between_steps(rx, node.solved_at_ns, node.published_at_ns)

    def solved(self, solve_s: float) -> None:
        if solve_s > self.node.period_s:
            self.node.deadline_misses += 1  # would have missed its deadline in real time

    def deadline_misses(self) -> int:
        return self.node.deadline_misses

    def destroy(self) -> None:
        if self.direct is not None:
            self.direct.destroy()
            self.direct = None


class Realtime:
    """Real time: solve on the latest state from a steady wall-clock timer at ``rate_hz``; count
    deadline misses, loop latency and jitter (:class:`tf_ros.loop.NodeLoop`).

    With its executor to itself, the node takes the states between its periods on the subscription
    directly (:class:`tf_ros.polling.DirectWait`, :meth:`tf_ros.loop.NodeLoop.every`).
    """

    def __init__(self, node) -> None:
        self.node = node
        self.direct: DirectWait | None = None

    @property
    def solve_budget_s(self) -> float:
        """An NMPC solve longer than the period is late, and its command is held instead."""
        return self.node.period_s

    @property
    def in_period(self) -> bool:
        return True

    def start(self, state_sub) -> None:
        """The reference is in and the state subscribed: the loop's hygiene starts, then its timer."""
        node = self.node
        node.loop.start()
        if has_executor_to_itself(node):
            self.direct = DirectWait(state_sub, node.context)
        inputs = None if self.direct is None else (self.direct, node.take_state)
        node.loop.every(node.period_s, self.tick, node.group, node.steady, inputs)

    def on_state(self, data: bytes) -> None:
        self.node.take_state(data)

    def state_in(self) -> None:
        """A state passed the guards: the next period solves on it."""

    def solved(self, solve_s: float) -> None:
        """Deadline misses are the loop's (:class:`tf_ros.timing.LoopStats`)."""

    def deadline_misses(self) -> int:
        return self.node.loop.stats.deadline_misses

    def tick(self) -> None:
        node = self.node
        loop = node.loop
        start_ns, release_ns = loop.release()
        latest = node.latest
        if latest is not None and latest[0] != node.solved_ns:
            node.solve()
            loop.stats.finish(node.published_at_ns * 1e-9)
            loop.period(node.latest[1].t_s, release_ns, start_ns, node.solved_at_ns, node.published_at_ns)
        else:
            now_ns = time.monotonic_ns()
            loop.stats.finish(now_ns * 1e-9)
            if latest is not None:  # flying, nothing new to solve (before the flight: not a period)
                loop.period(latest[1].t_s, release_ns, start_ns, now_ns, now_ns)

    def destroy(self) -> None:
        """The direct wait; the timer is the loop's (:meth:`tf_ros.loop.NodeLoop.close`)."""
        if self.direct is not None:
            self.direct.destroy()
            self.direct = None


DRIVERS = {TimeMode.LOCKSTEP: Lockstep, TimeMode.REALTIME: Realtime}
"""The driver of each ``mode``."""
