"""What the two loop nodes (sim and controller) share around their loops, written once.

* :class:`FlightNode`: the ``Node`` subclass every node of the suite derives from; it carries
  ``done``, the exit status that :func:`tf_ros.runner.run` waits for.
* :func:`declare_for_scenario`: ``scenario`` first, then the parameters whose defaults it gives.
* :class:`NodeLoop`: a node's loop hygiene (:mod:`tf_ros.realtime`): ``cpu_affinity`` checked when the
  node is built, the OS scheduling applied and reported and the collector frozen at the start of the
  flight, the lock-step work between two steps, the real-time timer's release stamps, the log calls
  that must stay off the loop's thread, and the close at the end.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

from rclpy.node import Node
from rclpy.task import Future

from tf_core.errors import TfCoreError

from .params import ParameterError, ParamSpec, declare
from .realtime import LogThread, LoopHygiene, check_cpus_parameter, configure_os, log_at
from .timing import LoopStats

REALTIME_BUDGET_S = 0.1
"""Real time, a node with its executor to itself: the longest run of periods back to back before the
executor runs again, s (the longest a timer, a parameter request or a status waits behind the loop)."""


class FlightNode(Node):
    """A node of the flight: ``done`` is the exit status it asks for (:func:`tf_ros.runner.run`).

    A ``Node`` subclass so that tests can compose it with the other nodes on one executor.

    Parameters
    ----------
    node_name : str
    context : rclpy Context, optional
    """

    def __init__(self, node_name: str, *, context=None, **kwargs) -> None:
        super().__init__(node_name, context=context, **kwargs)
        self.done = Future()

    def finish(self, status: int) -> None:
        """Ask for exit status ``status`` (the first request wins)."""
        if not self.done.done():
            self.done.set_result(status)


def declare_for_scenario(
    node: Node,
    scenario: ParamSpec,
    specs: Callable[[str], list[ParamSpec]],
    on_change: Callable[[Mapping[str, object]], str | None] | None = None,
) -> tuple[str, dict[str, object]]:
    """Declare ``scenario``, then ``specs(scenario name)``; returns (scenario name, parameter values).

    Raises
    ------
    ParameterError
        No such scenario (or a bad one), or a value out of its range.
    """
    name = declare(node, [scenario])["scenario"]
    try:
        declared = specs(name)
    except TfCoreError as exc:
        raise ParameterError(f"parameter scenario = {name!r}: {exc}") from None
    return name, declare(node, declared, on_change=on_change)


class NodeLoop:
    """A loop node's real-time hygiene (gc control, stall records, optional trace, OS scheduling).

    Parameters
    ----------
    node : FlightNode
    p : mapping
        The node's parameters (``cpu_affinity``, ``rt_priority``, ``gc_mode``, ``stall_threshold_s``
        of :func:`tf_ros.realtime.loop_specs`).
    trace_columns : tuple of str
        Columns of the ``TF_LOOP_TRACE`` file, if that is set.

    Raises
    ------
    ParameterError
        A ``cpu_affinity`` that is not a CPU list.
    """

    def __init__(self, node: FlightNode, p: Mapping[str, object], trace_columns: tuple[str, ...]) -> None:
        try:
            check_cpus_parameter(p["cpu_affinity"])
        except ValueError as exc:
            raise ParameterError(str(exc)) from None
        self.node = node
        self.p = p
        self.hygiene = LoopHygiene(node.get_name(), p["gc_mode"], p["stall_threshold_s"], trace_columns)
        self.log_thread = LogThread(node.get_logger())
        self.os_report: list[str] = []
        self.stats: LoopStats | None = None  # real time only
        self.timer = None
        self.period_ns = 0
        self._start_cpu_ns: int | None = None

    def start(self) -> None:
        """At the start of the flight: real-time priority and CPU affinity (reported), gc frozen."""
        self.os_report = configure_os(self.p["rt_priority"], self.p["cpu_affinity"], self.p["sched_slice_s"])
        for line in self.os_report:
            if "refused" in line:
                self.node.get_logger().warning(f"loop scheduling: {line}")
            else:
                self.node.get_logger().info(f"loop scheduling: {line}")
        self.hygiene.start()

    # --- lock-step ------------------------------------------------------------------------------------

    def between_steps(self, received_ns: int, done_ns: int, published_ns: int | None = None) -> None:
        """Lock-step, after a step's output is out: the trace row (if tracing), then collect if due
        while the peer works on it. ``published_ns`` None: now."""
        h = self.hygiene
        if h.trace is not None:
            published = time.monotonic_ns() if published_ns is None else published_ns
            h.trace.row(0, received_ns, done_ns, published, h.gc_watch.take()[0])
        h.gc.idle()
        h.check_interrupt()

    # --- real time ------------------------------------------------------------------------------------

    def every(
        self, period_s: float, callback: Callable[[], None], callback_group, clock, direct=None
    ) -> None:
        """Real time: call ``callback`` every ``period_s`` s on ``clock``; loop statistics from now.

        ``direct``: ``(wait, handle)``, a :class:`tf_ros.polling.DirectWait` on the period's input
        subscription and its handler, for a node with its executor to itself. The timer's callback
        then runs the periods back to back for up to :data:`REALTIME_BUDGET_S`, waiting for each
        release on that subscription and handing every message to ``handle`` as it comes (the
        executor would hand it over just the same, but its wake-up costs 0.5-0.9 ms of CPU here, two
        or three times a period: a quarter of a core at 100 Hz); then the executor runs once, right
        after a period, when the next release is furthest away.
        """
        self.period_ns = round(period_s * 1e9)
        self.stats = LoopStats(period_s, time.monotonic())
        self._period, self._direct = callback, direct
        run = callback if direct is None else self._periods
        self.timer = self.node.create_timer(period_s, run, callback_group=callback_group, clock=clock)

    def _periods(self) -> None:
        wait, handle = self._direct
        stats, timer, done = self.stats, self.timer, self.node.done
        end = time.monotonic() + REALTIME_BUDGET_S
        while not timer.is_canceled() and not wait.destroyed and self.node.context.ok():
            left = stats.next_release_s() - time.monotonic()
            if left > 0.0:
                wait.serve(handle, left)
                continue  # at the release, or woken early (a Ctrl-C): looked at again
            self._period()
            if time.monotonic() >= end or done.done():
                return

    def release(self) -> tuple[int, int]:
        """First thing in a real-time period: (start, release) in ns of ``time.monotonic_ns``.

        The release is the loop's schedule's (:class:`tf_ros.timing.LoopStats`: ``t0 + n T``), which
        is the timer's phase too (rcl keeps it: the next call is one period after this one's).
        """
        start_ns = time.monotonic_ns()
        self._start_cpu_ns = time.thread_time_ns()  # what the thread ran since the last output
        late_s = self.stats.start(start_ns * 1e-9)
        return start_ns, start_ns - round(late_s * 1e9)

    def period(self, t_s: float, release_ns: int, start_ns: int, done_ns: int, published_ns: int) -> None:
        """A real-time period's output is out: classify it (stall or not), then collect if due."""
        self.hygiene.period(
            t_s, release_ns, start_ns, done_ns, published_ns, self.period_ns, self._start_cpu_ns
        )

    def summary(self) -> dict[str, object]:
        """Real time: the loop's timing and hygiene figures (empty in lock-step)."""
        if self.stats is None:
            return {}
        return {**self.stats.summary(), **self.hygiene.summary()}

    def log(self, severity: str, text: str, off_thread: bool) -> None:
        """Log ``text`` (severity error, warning or info); ``off_thread``: queued for the log thread,
        for a call from inside a real-time period (a log call can block for long)."""
        if off_thread:
            self.log_thread.log(severity, text)
        else:
            log_at(self.node.get_logger(), severity, text)

    def close(self) -> None:
        """The flight is over: collector back, trace written, log thread drained."""
        if self.timer is not None:
            self.timer.cancel()
        self.hygiene.close()
        self.log_thread.close()
