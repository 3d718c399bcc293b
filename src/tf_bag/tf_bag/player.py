"""Player node: publish a bag's messages with the recorded QoS at the recorded timing.

Timing follows the log times: message *k* goes out when ``(t_k - t_start) / rate`` of wall
time has passed since playback began (``t_start`` is the first log time plus the start
offset). With ``clock_hz`` the node also publishes ``/clock`` (rosgraph_msgs/Clock) carrying
the bag time, so nodes with ``use_sim_time`` follow the replay.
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


def parse_remaps(items: Iterable[str]) -> dict[str, str]:
    """``['/a:=/b', ...]`` -> ``{'/a': '/b'}``; a malformed item raises BagError naming it."""
    out = {}
    for item in items:
        src, sep, dst = item.partition(':=')
        if not sep or not src or not dst:
            raise BagError(f'remap {item!r} is not of the form from:=to')
        out[src] = dst
    return out


def wall_offset_ns(log_time_ns: int, start_ns: int, rate: float) -> int:
    """Wall time after the start of playback at which a message is due, integer nanoseconds.

    ``(log_time_ns - start_ns) / rate``: the bag's own spacing, compressed by ``rate``. The player
    never publishes a message before this; a busy machine can only make it later.
    """
    if not rate > 0:
        raise BagError(f'play: rate must be > 0, got {rate}')
    if log_time_ns < start_ns:
        raise BagError(f'play: log time {log_time_ns} ns precedes the start {start_ns} ns')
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
        Only these topics (default all that can be published).
    remaps
        Topic renames, recorded name -> published name.
    loop
        Start again at the end.
    clock_hz
        Publish ``/clock`` at this rate in Hz (bag time); None for no clock.
    context
        The rclpy context (default: the global one).
    """

    def __init__(self, reader: Reader, *, rate: float = 1.0, start_offset_ns: int = 0,
                 topics: Iterable[str] | None = None, remaps: dict[str, str] | None = None,
                 loop: bool = False, clock_hz: float | None = None, node_name: str = 'tf_bag_player',
                 context=None) -> None:
        if not rate > 0:
            raise BagError(f'play: rate must be > 0, got {rate}')
        if start_offset_ns < 0:
            raise BagError(f'play: start offset must be >= 0 ns, got {start_offset_ns}')
        if clock_hz is not None and not clock_hz > 0:
            raise BagError(f'play: clock rate must be > 0 Hz, got {clock_hz}')
        super().__init__(node_name, context=context)
        self.reader = reader
        self.rate = rate
        self.loop = loop
        self.remaps = dict(remaps or {})
        self.published = 0
        self._stop = threading.Event()
        bag_topics = reader.topics
        wanted = set(bag_topics) if topics is None else set(topics)
        missing = wanted - set(bag_topics)
        if missing:
            raise BagError(f'{reader.path}: no topic(s) {", ".join(sorted(missing))} in bag')
        self._pubs = {}
        for name in sorted(wanted):
            info = bag_topics[name]
            cls = message_class(info.type)
            if cls is None:
                warnings.warn(f'{reader.path}: message type {info.type} (topic {name}) is not installed; '
                              'not playing it', stacklevel=2)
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
            self._clock_pub = self.create_publisher(Clock, '/clock', 10)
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
        while not self._stop.is_set():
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
