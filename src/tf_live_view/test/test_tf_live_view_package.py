"""tf_live_view's own fast tests (run by ``colcon test``): the shipped layout and the advertised schemas.

The full test, with a client decoding streamed messages and tf-fly --foxglove, is in the repository's
test/nodes/test_live_view.py.
"""

from __future__ import annotations

import asyncio
import json

import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from tf_live_view.layout import layout_json, layout_path
from tf_live_view.live_view_node import HOST, LiveViewNode
from tf_live_view.topics import TOPICS


def test_the_installed_layout_is_the_generated_one():
    assert layout_path().read_text(encoding="utf-8") == layout_json()


async def _advertised(port: int) -> dict:
    import websockets

    async with websockets.connect(f"ws://{HOST}:{port}", subprotocols=["foxglove.sdk.v1"]) as ws:
        channels: dict = {}
        while set(channels) != set(TOPICS):
            msg = json.loads(await asyncio.wait_for(ws.recv(), timeout=10.0))
            if msg["op"] == "advertise":
                channels.update({ch["topic"]: ch for ch in msg["channels"]})
        return channels


def test_every_topic_is_advertised_as_cdr_with_its_ros2msg_schema():
    ctx = Context()
    rclpy.init(context=ctx, args=[])
    try:
        view = LiveViewNode(context=ctx, parameter_overrides=[Parameter("port", value=0)])
        try:
            channels = asyncio.run(_advertised(view.port))
        finally:
            view.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
    for topic, msgtype in TOPICS.items():
        ch = channels[topic]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", msgtype, "ros2msg")
        assert ch["schema"].strip()
