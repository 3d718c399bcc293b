"""Live-view node ``tf_live_view``: the running flight served to Foxglove over its WebSocket protocol.

It subscribes to the flight's topics (:data:`tf_live_view.topics.TOPICS`) as a recorder does
(reliable, transient_local, deep history, serialized bytes) and forwards each message unchanged, as
CDR, on a Foxglove channel of the same name whose schema is the topic's full ``ros2msg`` definition
(the one tf_bag writes into a bag), so Foxglove decodes it exactly like the recorded flight and the
shipped layout (``share/tf_live_view/layouts/flight.json``) fits both. The latched topics (flight
status, terrain and reference paths) are sent again whenever a client subscribes, so a viewer that
connects mid-flight still sees the terrain.

The server binds to 127.0.0.1 only; ``port`` (default 8765, Foxglove's; 0 picks a free one) is the
one parameter. Connect Foxglove to ``ws://127.0.0.1:PORT`` ("Open connection", Foxglove WebSocket).
"""

from __future__ import annotations

import threading
import time

import foxglove

from tf_bag.msgdef import full_definition
from tf_bag.reader import message_class
from tf_core.interface import TOPIC_FLIGHT_STATUS
from tf_ros import qos
from tf_ros.loop import FlightNode
from tf_ros.params import ParameterError, ParamSpec, declare
from tf_ros.realtime import yield_to_loops
from tf_ros.runner import run
from tf_ros.transport import use_observer_transport

from .address import DEFAULT_PORT, HOST
from .topics import LATCHED, TOPICS

NODE_NAME = "tf_live_view"
PARAMETERS = [
    ParamSpec(
        "port",
        DEFAULT_PORT,
        "TCP port of the Foxglove WebSocket server on 127.0.0.1 (0: any free)",
        lo=0,
        hi=65535,
        read_only=True,
    ),
]
RESEND_PERIOD_S = 0.1
"""How soon a new subscriber gets the latched topics' last messages, s."""


class _Listener:
    """Foxglove server callbacks: note the channels that got a new subscriber (handled on a timer)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.resubscribed: set[str] = set()
        self.subscriptions = 0

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            self.resubscribed.add(channel.topic)
            self.subscriptions += 1

    def on_unsubscribe(self, client, channel) -> None:
        with self.lock:
            self.subscriptions -= 1


class LiveViewNode(FlightNode):
    """The live view (see the module docstring).

    Attributes
    ----------
    port : int
        The port the server listens on (the chosen one when the parameter is 0).
    forwarded : dict of str to int
        Messages forwarded per topic.
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        p = declare(self, PARAMETERS)
        self._fox = foxglove.Context()
        self._listener = _Listener()
        self._channels: dict[str, foxglove.Channel] = {}
        for topic, msgtype in TOPICS.items():
            schema = foxglove.Schema(
                name=msgtype, encoding="ros2msg", data=full_definition(msgtype).encode("utf-8")
            )
            self._channels[topic] = foxglove.Channel(
                topic, schema=schema, message_encoding="cdr", context=self._fox
            )
        try:
            self._server = foxglove.start_server(
                name="terrain-following flight",
                host=HOST,
                port=p["port"],
                context=self._fox,
                server_listener=self._listener,
            )
        except Exception as exc:  # the SDK raises its own error for a port in use
            raise ParameterError(f"port = {p['port']}: cannot serve on {HOST}: {exc}") from None
        self.port = self._server.port
        self.forwarded = dict.fromkeys(TOPICS, 0)
        self._latest: dict[str, bytes] = {}
        for topic, msgtype in TOPICS.items():
            profile = qos.STREAM_RECORD_SUB
            if topic in LATCHED:
                profile = qos.STATUS if topic == TOPIC_FLIGHT_STATUS else qos.LATCHED
            self.create_subscription(
                message_class(msgtype), topic, lambda data, t=topic: self._forward(t, data), profile, raw=True
            )
        self.create_timer(RESEND_PERIOD_S, self._resend_latched)
        self.get_logger().info(f"Foxglove live view on ws://{HOST}:{self.port}")

    def _forward(self, topic: str, data: bytes) -> None:
        if topic in LATCHED:
            self._latest[topic] = data
        self._channels[topic].log(data, log_time=time.time_ns())
        self.forwarded[topic] += 1

    def _resend_latched(self) -> None:
        with self._listener.lock:
            topics, self._listener.resubscribed = self._listener.resubscribed, set()
        for topic in topics & self._latest.keys():
            self._channels[topic].log(self._latest[topic], log_time=time.time_ns())

    def destroy_node(self) -> None:
        self._server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console-script entry point: serve until Ctrl-C (over UDP unless a transport is chosen)."""
    use_observer_transport()  # before rclpy.init: the flight must survive losing the live view
    yield_to_loops(NODE_NAME)  # an observer: the loops go first (tf_ros.realtime.OBSERVER_NICE)
    return run(LiveViewNode, NODE_NAME, args)


if __name__ == "__main__":
    raise SystemExit(main())
