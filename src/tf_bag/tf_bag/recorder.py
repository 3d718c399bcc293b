"""Recorder node: raw subscriptions written straight into a :class:`tf_bag.Writer`.

For each wanted topic the node waits until a publisher exists, takes the type from the
graph and the QoS from the publishers' offers (rosbag2's ``adapt_request_to_offers``:
reliable only if every publisher is, transient local only if every publisher is, so that
latched topics deliver their stored messages), and stores the offers in the bag.

The subscriptions are polled (:mod:`tf_ros.polling`): every ``poll_period_s`` the node takes what
waits in each reader's history and writes it in reception order, so recording a 100 Hz lock-step
flight does not wake the recorder (and take a core from the flight) three times per control step.
A message's log time is its DDS reception time (rmw's ``received_timestamp``, system clock), not the
time of the poll that took it; messages received after a poll began wait for the next poll, so log
times in the bag never go backwards. :meth:`Recorder.poll` with ``final=True`` writes everything,
as a recorder must before its writer closes.
"""

from __future__ import annotations

import bisect
import time
from collections.abc import Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tf_bag.errors import BagError
from tf_bag.qos import Durability, Reliability, qos_from_rclpy
from tf_bag.reader import message_class
from tf_bag.writer import Writer
from tf_ros.polling import PolledGroup, take_all

# Topics every node publishes; --all skips them as `ros2 bag record -a` does not (ours
# would only add noise to flight bags).
_SKIP_ALL = frozenset({"/rosout", "/parameter_events"})


class Recorder(Node):
    """Record topics into an open :class:`Writer`.

    Parameters
    ----------
    writer
        An opened writer; the caller closes it after destroying the node.
    topics
        Topic names to record (absolute).
    all_topics
        Also record every topic that appears (except ``/rosout`` and ``/parameter_events``).
    depth
        Subscription history depth; large so a burst is not dropped before the executor runs.
    discovery_period_s
        How often, in seconds, the graph is polled for new topics.
    flush_period_s
        How often, in seconds, the writer's open chunk is flushed to disk.
    poll_period_s
        How often, in seconds, the waiting messages are taken and written (``depth`` must hold what
        arrives on a topic in that time).
    context
        The rclpy context (default: the global one).
    """

    def __init__(
        self,
        writer: Writer,
        topics: Sequence[str] = (),
        *,
        all_topics: bool = False,
        depth: int = 10_000,
        discovery_period_s: float = 0.1,
        flush_period_s: float = 0.5,
        poll_period_s: float = 0.05,
        node_name: str = "tf_bag_recorder",
        context=None,
    ) -> None:
        super().__init__(node_name, context=context)
        if not topics and not all_topics:
            raise BagError("recorder: give topics to record or all_topics=True")
        if depth <= 0:
            raise BagError(f"recorder: depth must be > 0, got {depth}")
        self.writer = writer
        self.wanted = {t if t.startswith("/") else "/" + t for t in topics}
        self.all_topics = all_topics
        self.depth = depth
        self.received = 0
        self._subs: dict[str, object] = {}
        self._polled = PolledGroup()
        self._held: list[tuple[int, int, str, bytes]] = []  # taken, received after the last cut-off
        self._discover()
        self.create_timer(discovery_period_s, self._discover)
        self.create_timer(poll_period_s, self.poll)
        self.create_timer(flush_period_s, self.writer.flush)

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self._subs:
                continue
            if not (name in self.wanted or (self.all_topics and name not in _SKIP_ALL)):
                continue
            infos = [i for i in self.get_publishers_info_by_topic(name) if i.node_name != self.get_name()]
            if not infos:
                continue  # no publisher yet: its QoS decides ours, wait for it
            msgtype = types[0]
            cls = message_class(msgtype)
            if cls is None:
                self.get_logger().warning(f"{name}: type {msgtype} is not installed; not recording it")
                self._subs[name] = None
                continue
            offers = [qos_from_rclpy(i.qos_profile) for i in infos]
            request = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=self.depth,
                reliability=(
                    ReliabilityPolicy.RELIABLE
                    if all(o.reliability is Reliability.RELIABLE for o in offers)
                    else ReliabilityPolicy.BEST_EFFORT
                ),
                durability=(
                    DurabilityPolicy.TRANSIENT_LOCAL
                    if all(o.durability is Durability.TRANSIENT_LOCAL for o in offers)
                    else DurabilityPolicy.VOLATILE
                ),
            )
            self.writer.add_topic(name, msgtype, offers)
            self._subs[name] = self.create_subscription(
                cls, name, _never_called, request, raw=True, callback_group=self._polled
            )
            self.get_logger().info(f"recording {name} [{msgtype}]")

    def poll(self, final: bool = False) -> int:
        """Write the messages received so far, in reception order; returns how many were written.

        Messages received after this call began are held for the next one (unless ``final``), so that
        a message on one topic never lands in the bag before an earlier one on another topic.
        """
        cutoff_ns = time.time_ns()
        taken = list(self._held)
        for topic, sub in self._subs.items():
            if sub is None:
                continue
            for data, info in take_all(sub):
                # rmw gives 0 for a time it does not know; the poll time is the next best log time.
                log_ns = int(info.get("received_timestamp") or 0) or cutoff_ns
                # The source timestamp is the publisher's send time.
                publish_ns = int(info.get("source_timestamp") or 0) or log_ns
                taken.append((log_ns, publish_ns, topic, data))
        taken.sort(key=lambda m: m[0])  # stable: a topic's messages keep their order on equal times
        if final:
            ready, self._held = taken, []
        else:
            n = bisect.bisect_right([m[0] for m in taken], cutoff_ns)
            ready, self._held = taken[:n], taken[n:]
        for log_ns, publish_ns, topic, data in ready:
            self.writer.write(topic, data, log_ns, publish_ns)
        self.received += len(ready)
        return len(ready)

    @property
    def recorded_topics(self) -> list[str]:
        """Topics subscribed so far."""
        return sorted(t for t, s in self._subs.items() if s is not None)


def _never_called(_data) -> None:
    """Callback of a polled subscription: its messages are taken by Recorder.poll."""
