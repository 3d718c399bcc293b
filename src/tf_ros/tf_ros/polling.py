"""Polled subscriptions: messages that wait in the reader's history until the node takes them in a batch.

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
"""

from __future__ import annotations

from rclpy.callback_groups import CallbackGroup
from rclpy.exceptions import InvalidHandle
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
