"""Subscriptions read without the executor: batch polling, and direct waits for the lock-step loop.

An executor wakes a process for every message on every subscription it waits on. For a recorder or a
monitor that must see every sample of a 100 Hz lock-step flight but acts on none of them, those
wake-ups are the cost: on a two-core machine each one takes a core from the sim or the controller,
whose round trip is the flight's critical path (a monitor woken per message made the lock-step round
trip twice as long in ``benchmarks/bench_nodes.py``'s set-up).

A subscription created in a :class:`PolledGroup` is left out of every executor's wait set (rclpy's
executors only wait on entities whose callback group ``can_execute`` them), so DDS keeps its
messages in the reader history (size it for the longest gap between two polls), and :func:`take_all`
takes them all in one go, typically from a slow timer. Nothing is dropped as long as the history
holds what arrives between polls; messages keep their arrival order within a topic.

:class:`DirectWait` is the other way round: a node that has published a state (or a command) and
needs nothing but the answer waits on that one subscription with a wait set of its own, as rclpy's
``wait_for_message`` does, instead of going back through the executor, whose wait-set rebuild,
callback-group bookkeeping and task machinery cost about 0.2 ms per message here, twice per
lock-step control step. It goes back to the executor when a timer of the node is due
(:func:`until_next_timer_s`) or after :data:`DIRECT_BUDGET_S`; the node's ``/clock`` is taken on the
way (``inline``, :func:`clock_subscriptions`), so that its ROS time keeps up meanwhile. Each return
to the executor costs 0.5-0.6 ms here: with a 20 ms budget, the hop spikes they made took 3-10 % of
a lock-step flight's wall time (``docs/measurements/lockstep_compiled/executor_turns.md``).
"""

from __future__ import annotations

import time
from contextlib import ExitStack

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
from rclpy.executors import SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription


class PolledGroup(CallbackGroup):
    """A callback group whose entities no executor runs; their owner polls them with :func:`take_all`."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


def take_all(sub: Subscription, limit: int | None = None) -> list[tuple[object, dict]]:
    """Take every message waiting in ``sub``'s history, oldest first.

    Parameters
    ----------
    sub : rclpy Subscription
        Usually one created with ``callback_group=PolledGroup()``; its ``raw`` flag decides whether
        the messages come as serialized CDR ``bytes`` or as message objects.
    limit : int, optional
        Take at most this many (default: until the history is empty).

    Returns
    -------
    list of (message, info)
        ``info`` is rmw's message info (``source_timestamp`` and ``received_timestamp`` in ns since
        the epoch, on the system clock). Empty once the subscription has been destroyed.
    """
    out: list[tuple[object, dict]] = []
    try:
        with sub.handle:
            # The same call rclpy's executors and wait_for_message make to take one message.
            while limit is None or len(out) < limit:
                msg_info = sub.handle.take_message(sub.msg_type, sub.raw)
                if msg_info is None:
                    break
                out.append(msg_info)
    except InvalidHandle:  # the subscription was destroyed: nothing more to take
        pass
    return out


DIRECT_BUDGET_S = 0.1
"""Lock-step nodes: longest run of handling on direct waits before their executor runs again, s (the
longest a parameter request, a second reference or a QoS event waits behind the loop; a timer waits
for none of it: :func:`until_next_timer_s`)."""

CLOCK_TOPIC = "/clock"


def clock_subscriptions(node) -> list[Subscription]:
    """``node``'s subscriptions to ``/clock`` (its time source's, with ``use_sim_time``), for
    :class:`DirectWait`'s ``inline``: the node's ROS time then keeps up while its executor waits.
    Empty unless the node is on a single-threaded executor (on another, one of its threads may run
    the time source's callback meanwhile)."""
    if not isinstance(node.executor, SingleThreadedExecutor):
        return []
    return [s for s in node.subscriptions if s.topic_name == CLOCK_TOPIC]


def until_next_timer_s(node, cap_s: float) -> float:
    """Time until the first of ``node``'s timers is due, s: at most ``cap_s``, 0 if one is overdue
    (a cancelled timer never is)."""
    left = cap_s
    for timer in node.timers:
        ns = timer.time_until_next_call()
        if ns is not None:
            left = min(left, max(ns, 0) * 1e-9)
    return left


class DirectWait:
    """Blocking take of the next message of one subscription, outside the executor.

    The subscription stays an ordinary one (the executor still takes its messages when the owner is
    not waiting here). Ctrl-C wakes the wait at once, like rclpy's ``wait_for_message``.

    Parameters
    ----------
    sub : rclpy Subscription
    context : rclpy Context
        The context of the subscription's node.
    spin_s : float
        Before blocking, poll the subscription for up to this long, s (0: block at once). The answer
        of a peer that is working on the other core then costs no wake-up of this thread; a blocked
        wait is woken by the middleware's listener thread through a condition variable, one more
        scheduling round trip per message, and on a virtual machine whose idle CPUs halt, the wake-up
        of a halted CPU. A poll that ends without the answer makes the waits block at once until an
        answer comes within ``spin_s`` of its wait's start again (:attr:`polling`), so a slow peer or
        a loaded host costs at most one poll's CPU now and then.
    inline : sequence of rclpy Subscription, or a callable returning one
        Other subscriptions of the node whose messages are handed to their own callbacks on the
        way, as the executor would (e.g. :func:`clock_subscriptions`); only for a node alone on a
        single-threaded executor, where no callback of it runs meanwhile. A callable is asked again
        at every :meth:`serve` (``use_sim_time`` switched on or off meanwhile adds or removes the
        node's ``/clock`` subscription).
    """

    def __init__(self, sub: Subscription, context, spin_s: float = 0.0, inline=()) -> None:
        self.sub = sub
        self.spin_s = spin_s
        self.polling = spin_s > 0.0
        """Whether the next wait polls before it blocks (see ``spin_s``)."""
        self._context = context
        self._inline_source = inline if callable(inline) else None
        self.inline: tuple[Subscription, ...] = ()
        self._wait_set = None
        self._set_inline(inline() if callable(inline) else inline)
        self._sigint = SignalHandlerGuardCondition(context=context)
        self._destroyed = False

    def _set_inline(self, subs) -> None:
        subs = tuple(subs)
        if self._wait_set is not None and subs == self.inline:
            return
        self.inline = subs
        # The wait set rclpy's wait_for_message builds (one subscription, one guard condition), and
        # the inline subscriptions.
        self._wait_set = _rclpy.WaitSet(1 + len(subs), 1, 0, 0, 0, 0, self._context.handle)

    def _take_inline(self) -> int:
        """Hand what the inline subscriptions hold to their callbacks; how many messages."""
        n = 0
        for sub in self.inline:
            for msg, _info in take_all(sub):
                sub.callback(msg)
                n += 1
        return n

    def take(self, timeout_s: float) -> tuple[object, dict] | None:
        """The next message and its info, waiting at most ``timeout_s`` seconds; None if none came."""
        if self.inline:
            self._take_inline()
        got = take_all(self.sub, limit=1)
        if got:
            return got[0]
        if timeout_s <= 0.0:
            return None
        start = now = time.monotonic()
        end = start + timeout_s
        if self.polling:
            spin_end = min(now + self.spin_s, end)
            while now < spin_end:
                got = take_all(self.sub, limit=1)
                if got:
                    return got[0]
                now = time.monotonic()
            self.polling = False  # the answer is later than a poll: block until one comes within it
        while True:
            left = end - time.monotonic()
            if left <= 0.0:
                return None
            try:
                self._wait(int(left * 1e9))
            except InvalidHandle:
                return None
            inline = self._take_inline() if self.inline else 0
            got = take_all(self.sub, limit=1)
            if got:
                if self.spin_s > 0.0:
                    # re-armed by an answer that a poll would have caught
                    self.polling = time.monotonic() - start <= self.spin_s
                return got[0]
            if not inline:
                return None  # the timeout, or a Ctrl-C: the caller's executor looks at it

    def _wait(self, timeout_ns: int) -> None:
        ws = self._wait_set
        ws.clear_entities()
        with self.sub.handle, self._sigint.handle:
            ws.add_subscription(self.sub.handle)
            ws.add_guard_condition(self._sigint.handle)
            if not self.inline:
                ws.wait(timeout_ns)
                return
            with ExitStack() as handles:
                for sub in self.inline:
                    handles.enter_context(sub.handle)
                    ws.add_subscription(sub.handle)
                ws.wait(timeout_ns)

    def serve(self, handle, budget_s: float, more=lambda: True) -> int:
        """Hand each message to ``handle`` as it comes, for up to ``budget_s`` seconds.

        Stops early when no message comes within the budget, when ``more()`` turns false, or when
        ``handle`` destroyed this wait; returns how many messages were handled. The caller's executor
        runs again afterwards, so its timers and services wait at most ``budget_s``
        (:func:`until_next_timer_s` gives a budget that ends when the next timer is due).
        """
        if self._inline_source is not None:
            self._set_inline(self._inline_source())
        end = time.monotonic() + budget_s
        handled = 0
        while more() and not self._destroyed:
            left = end - time.monotonic()
            if left <= 0.0:
                break
            got = self.take(left)
            if got is None:
                break
            handle(got[0])
            handled += 1
        return handled

    @property
    def destroyed(self) -> bool:
        return self._destroyed

    def destroy(self) -> None:
        """Release the Ctrl-C guard condition."""
        if not self._destroyed:
            self._destroyed = True
            self._sigint.destroy()


def has_executor_to_itself(node) -> bool:
    """Whether ``node`` is the only node of its executor (so blocking in its callbacks starves nobody)."""
    executor = node.executor
    return executor is not None and executor.get_nodes() == [node]
