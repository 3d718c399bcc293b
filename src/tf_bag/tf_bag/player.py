"""Player node: publish a bag's messages with the recorded QoS at the recorded timing.

Timing follows the log times: message *k* goes out when ``(t_k - t_start) / rate`` of wall
time has passed since playback began (``t_start`` is the first log time plus the start
offset). With ``clock_hz`` the node also publishes ``/clock`` (rosgraph_msgs/Clock) carrying
the bag time, so nodes with ``use_sim_time`` follow the replay.

As rosbag2's (Jazzy) player: service-event topics (``<service>/_service_event``, type
``pkg/srv/X_Event``) are published as topics of the event type, selected by ``services`` apart from
``topics``; a bag whose topics are not all serialised as CDR is refused ("Could not find converter",
the message of rosbag2's converter factory: tf-bag has no converter plugins); ``delay_s`` sleeps
before each pass. Beyond it, ``wait_for_subscribers`` holds the first message until every played
topic has that many subscriptions matched, so a subscriber that is still being discovered does not
miss a short bag.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Iterable

from rclpy.node import Node
from rclpy.qos import QoSProfile

from tf_bag.errors import BagError
from tf_bag.qos import replay_qos
from tf_bag.reader import Reader, message_class
from tf_bag.services import event_class, install_hint, is_service_event_topic, service_event_topic

CDR = "cdr"
"""The serialization format of the rmw (Fast DDS, Cyclone DDS), the only one tf-bag plays."""


def check_serialization(reader: Reader) -> None:
    """Refuse a bag that rosbag2's player refuses for its serialization format.

    rosbag2 plays a bag only if all its topics share one serialization format, and converts it to the
    rmw's (CDR) through a converter plugin; tf-bag has none, so any other format is refused with
    rosbag2's own words.

    Raises
    ------
    BagError
        Naming the format and the topics recorded in it.
    """
    formats: dict[str, list[str]] = {}
    for t in reader.topics.values():
        formats.setdefault(t.serialization_format, []).append(t.name)
    if len(formats) > 1:
        listed = "; ".join(f"{f}: {', '.join(sorted(n))}" for f, n in sorted(formats.items()))
        raise BagError(
            f"{reader.path}: topics with different serialization formats ({listed}); "
            "all topics must have the same serialization format (as rosbag2 requires)"
        )
    for fmt, names in formats.items():
        if fmt != CDR:
            raise BagError(
                f"{reader.path}: Could not find converter for format {fmt} (topics "
                f"{', '.join(sorted(names))}); tf-bag plays {CDR} only and has no converter"
            )


def playable_class(topic: str, msgtype: str) -> type | None:
    """The rclpy class to publish ``topic`` with: the service's event type for a service event."""
    if is_service_event_topic(topic, msgtype):
        return event_class(msgtype)
    return message_class(msgtype)


def check_topic_name(name: str, what: str) -> None:
    """Raise BagError unless ``name`` is a valid absolute or relative ROS topic name."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        # validate_topic_name alone lets "a//b" through; the expanded full name is checked fully.
        validate_full_topic_name(expand_topic_name(name, "tf_bag", "/"))
    except (InvalidTopicNameException, ValueError) as exc:
        why = str(exc).splitlines()[0]
        raise BagError(f"{what} {name!r} is not a valid ROS topic name ({why})") from None


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``['/a:=/b', ...]`` -> ``{'/a': '/b'}``; a malformed item raises BagError naming it."""
    out = {}
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise BagError(f"remap {item!r} is not of the form from:=to")
        check_topic_name(dst, f"remap {item!r}: target")
        out[src] = dst
    return out


def wall_offset_ns(log_time_ns: int, start_ns: int, rate: float) -> int:
    """Wall time after the start of playback at which a message is due, integer nanoseconds.

    ``(log_time_ns - start_ns) / rate``: the bag's own spacing, compressed by ``rate``. The player
    never publishes a message before this; a busy machine can only make it later.
    """
    if not rate > 0:
        raise BagError(f"play: rate must be > 0, got {rate}")
    if log_time_ns < start_ns:
        raise BagError(f"play: log time {log_time_ns} ns precedes the start {start_ns} ns")
    return int((log_time_ns - start_ns) / rate)


class Player(Node):
    """Replay an opened :class:`Reader`.

    Parameters
    ----------
    reader
        An opened reader.
    rate
        Playback speed factor (> 0; 2.0 plays twice as fast).
    start_offset_ns
        Skip this much of the bag's beginning, integer nanoseconds (>= 0).
    topics
        Only these topics (default all that can be published). Service-event topics are chosen by
        ``services`` instead (a service-event topic named here is played too).
    services
        Only these services' events (service names, e.g. ``/add_two_ints``; default all).
    remaps
        Topic renames, recorded name -> published name.
    loop
        Start again at the end.
    clock_hz
        Publish ``/clock`` at this rate in Hz (bag time); None for no clock.
    delay_s
        Sleep this long before each pass through the bag, s (>= 0; ``ros2 bag play --delay``).
    wait_for_subscribers
        Before the first message, wait until every played topic has at least this many matched
        subscriptions (0: do not wait).
    wait_timeout_s
        Give up waiting for subscribers after this long, s (> 0); :meth:`play` then raises.
    context
        The rclpy context (default: the global one).
    """

    def __init__(
        self,
        reader: Reader,
        *,
        rate: float = 1.0,
        start_offset_ns: int = 0,
        topics: Iterable[str] | None = None,
        remaps: dict[str, str] | None = None,
        loop: bool = False,
        clock_hz: float | None = None,
        node_name: str = "tf_bag_player",
        context=None,
        services: Iterable[str] | None = None,
        delay_s: float = 0.0,
        wait_for_subscribers: int = 0,
        wait_timeout_s: float = 60.0,
    ) -> None:
        if not rate > 0:
            raise BagError(f"play: rate must be > 0, got {rate}")
        if not delay_s >= 0:
            raise BagError(f"play: delay must be >= 0 s, got {delay_s}")
        if wait_for_subscribers < 0:
            raise BagError(f"play: subscribers to wait for must be >= 0, got {wait_for_subscribers}")
        if not wait_timeout_s > 0:
            raise BagError(f"play: wait timeout must be > 0 s, got {wait_timeout_s}")
        check_serialization(reader)
        if start_offset_ns < 0:
            raise BagError(f"play: start offset must be >= 0 ns, got {start_offset_ns}")
        if clock_hz is not None and not clock_hz > 0:
            raise BagError(f"play: clock rate must be > 0 Hz, got {clock_hz}")
        super().__init__(node_name, context=context)
        self.reader = reader
        self.rate = rate
        self.loop = loop
        self.remaps = dict(remaps or {})
        self.published = 0
        self.delay_s = delay_s
        self.wait_for_subscribers = wait_for_subscribers
        self.wait_timeout_s = wait_timeout_s
        self._stop = threading.Event()
        bag_topics = reader.topics
        events = {n for n, i in bag_topics.items() if is_service_event_topic(n, i.type)}
        plain = set(bag_topics) - events
        wanted = plain if topics is None else set(topics)
        missing = wanted - set(bag_topics)
        if missing:
            raise BagError(f"{reader.path}: no topic(s) {', '.join(sorted(missing))} in bag")
        chosen = events if services is None else {service_event_topic(s) for s in services}
        missing = chosen - events
        if missing:
            raise BagError(f"{reader.path}: no service(s) {', '.join(sorted(missing))} in bag")
        wanted |= chosen
        self.service_event_topics = sorted(wanted & events)
        """The service-event topics this player publishes (or would, with their types installed)."""
        self.skipped: dict[str, str] = {}
        """Topics not played, with the reason (a type that is not installed)."""
        self._pubs = {}
        for name in sorted(wanted):
            info = bag_topics[name]
            cls = playable_class(name, info.type)
            if cls is None:
                what = "service event type" if name in events else "message type"
                self.skipped[name] = f"{what} {info.type} is not installed: {install_hint(info.type)}"
                warnings.warn(
                    f"{reader.path}: topic {name}: {self.skipped[name]}; not playing it", stacklevel=2
                )
                continue
            qos: QoSProfile = replay_qos(list(info.offered_qos_profiles))
            self._pubs[name] = self.create_publisher(cls, self.remaps.get(name, name), qos)
        start = reader.start_time_ns
        self.start_ns = None if start is None else start + start_offset_ns
        self.bag_time_ns = self.start_ns
        self._clock_pub = None
        if clock_hz is not None:
            from rosgraph_msgs.msg import Clock

            self._clock_msg = Clock
            self._clock_pub = self.create_publisher(Clock, "/clock", 10)
            self.create_timer(1.0 / clock_hz, self._publish_clock)

    def _publish_clock(self) -> None:
        if self._clock_pub is None or self.bag_time_ns is None:
            return
        msg = self._clock_msg()
        msg.clock.sec, msg.clock.nanosec = divmod(self.bag_time_ns, 1_000_000_000)
        self._clock_pub.publish(msg)

    def stop(self) -> None:
        """Ask :meth:`play` to return after the current message."""
        self._stop.set()

    def play(self) -> int:
        """Publish the bag (blocking; run the node's executor in another thread for /clock).

        Returns
        -------
        int
            Messages published.
        """
        if self.start_ns is None or not self._pubs:
            return 0
        self._wait_for_subscribers()
        while not self._stop.is_set():
            if self.delay_s > 0 and self._stop.wait(self.delay_s):
                break
            wall0 = time.monotonic_ns()
            for msg in self.reader.messages(self._pubs.keys(), start_ns=self.start_ns, recover=True):
                due = wall0 + wall_offset_ns(msg.log_time_ns, self.start_ns, self.rate)
                while not self._stop.is_set():
                    left = due - time.monotonic_ns()
                    if left <= 0:
                        break
                    # Sleep in slices so stop() and the /clock time stay responsive.
                    self._stop.wait(min(left, 50_000_000) / 1e9)
                    self.bag_time_ns = self.start_ns + int((time.monotonic_ns() - wall0) * self.rate)
                if self._stop.is_set():
                    break
                self.bag_time_ns = msg.log_time_ns
                self._pubs[msg.topic].publish(msg.data)
                self.published += 1
            if not self.loop:
                break
        return self.published

    def unmatched(self) -> dict[str, int]:
        """Played topics (published names) with fewer than ``wait_for_subscribers`` subscriptions."""
        counts = {pub.topic_name: pub.get_subscription_count() for pub in self._pubs.values()}
        return {name: n for name, n in counts.items() if n < self.wait_for_subscribers}

    def _wait_for_subscribers(self) -> None:
        if self.wait_for_subscribers <= 0:
            return
        deadline = time.monotonic() + self.wait_timeout_s
        while (short := self.unmatched()) and not self._stop.is_set():
            if time.monotonic() > deadline:
                listed = ", ".join(f"{name} ({n})" for name, n in sorted(short.items()))
                raise BagError(
                    f"play: after {self.wait_timeout_s:g} s fewer than "
                    f"{self.wait_for_subscribers} subscriber(s) on {listed}; nothing published"
                )
            self._stop.wait(0.02)
