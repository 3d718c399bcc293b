"""Recorder node: raw subscriptions written straight into a :class:`tf_bag.Writer`.

For each wanted topic the node waits until a publisher exists, takes the type from the
graph and the QoS from the publishers' offers (rosbag2's ``adapt_request_to_offers``:
reliable only if every publisher is, transient local only if every publisher is, so that
latched topics deliver their stored messages), and stores the offers in the bag.
"""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tf_bag.errors import BagError
from tf_bag.qos import Durability, Reliability, qos_from_rclpy
from tf_bag.reader import message_class
from tf_bag.writer import Writer

# Topics every node publishes; --all skips them as `ros2 bag record -a` does not (ours
# would only add noise to flight bags).
_SKIP_ALL = frozenset({'/rosout', '/parameter_events'})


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
    context
        The rclpy context (default: the global one).
    """

    def __init__(self, writer: Writer, topics: Sequence[str] = (), *, all_topics: bool = False,
                 depth: int = 10_000, discovery_period_s: float = 0.1, flush_period_s: float = 0.5,
                 node_name: str = 'tf_bag_recorder', context=None) -> None:
        super().__init__(node_name, context=context)
        if not topics and not all_topics:
            raise BagError('recorder: give topics to record or all_topics=True')
        if depth <= 0:
            raise BagError(f'recorder: depth must be > 0, got {depth}')
        self.writer = writer
        self.wanted = {t if t.startswith('/') else '/' + t for t in topics}
        self.all_topics = all_topics
        self.depth = depth
        self.received = 0
        self._subs: dict[str, object] = {}
        self._discover()
        self.create_timer(discovery_period_s, self._discover)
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
                self.get_logger().warning(f'{name}: type {msgtype} is not installed; not recording it')
                self._subs[name] = None
                continue
            offers = [qos_from_rclpy(i.qos_profile) for i in infos]
            request = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                reliability=(ReliabilityPolicy.RELIABLE if all(o.reliability is Reliability.RELIABLE
                                                                for o in offers)
                             else ReliabilityPolicy.BEST_EFFORT),
                durability=(DurabilityPolicy.TRANSIENT_LOCAL if all(o.durability is Durability.TRANSIENT_LOCAL
                                                                     for o in offers)
                            else DurabilityPolicy.VOLATILE),
            )
            self.writer.add_topic(name, msgtype, offers)
            self._subs[name] = self.create_subscription(
                cls, name, self._callback(name), request, raw=True)
            self.get_logger().info(f'recording {name} [{msgtype}]')

    def _callback(self, topic: str):
        clock = self.get_clock()

        def on_message(data: bytes, info: dict) -> None:
            log_ns = clock.now().nanoseconds
            # The source timestamp is the publisher's send time (rmw gives 0 when unknown).
            publish_ns = int(info.get('source_timestamp') or 0) or log_ns
            self.writer.write(topic, data, log_ns, publish_ns)
            self.received += 1

        return on_message

    @property
    def recorded_topics(self) -> list[str]:
        """Topics subscribed so far."""
        return sorted(t for t, s in self._subs.items() if s is not None)
