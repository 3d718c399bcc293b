"""The Foxglove live view, checked with a real WebSocket client (``websockets``) speaking the Foxglove
WebSocket protocol (subprotocol ``foxglove.sdk.v1``, the one this foxglove-sdk serves): it connects,
reads the advertised channels and their schemas, subscribes, and decodes every binary message it
receives with rclpy's deserializer.
"""

from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import sys
import threading
import time

import pytest
from node_test_support import params
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from tf_core.simulation import PlantState
from tf_live_view.layout import flight_layout, layout_json
from tf_live_view.live_view_node import HOST, LiveViewNode
from tf_live_view.topics import LATCHED, TOPICS
from tf_ros import qos, wire
from tf_ros.messages import state_from_msg

pytestmark = pytest.mark.ros
SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01  # server -> client binary opcode


async def _session(port: int, topics: list[str], until, timeout_s: float = 30.0):
    """Connect, subscribe to ``topics``; return (advertised channels by topic, messages by topic).

    Each message is (log time ns, payload bytes). Stops when ``until(messages)`` is true.
    """
    import websockets

    channels: dict[str, dict] = {}
    got: dict[str, list[tuple[int, bytes]]] = {t: [] for t in topics}
    by_sub: dict[int, str] = {}
    async with websockets.connect(f"ws://{HOST}:{port}", subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        deadline = time.monotonic() + timeout_s
        subscribed = False
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except TimeoutError:
                continue
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                if not subscribed and all(t in channels for t in topics):
                    subs = [{"id": i + 1, "channelId": channels[t]["id"]} for i, t in enumerate(topics)]
                    by_sub = {s["id"]: t for s, t in zip(subs, topics, strict=True)}
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                    subscribed = True
                continue
            assert frame[0] == MESSAGE_DATA
            sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
            got[by_sub[sub_id]].append((log_time, bytes(frame[13:])))
            if until(got):
                break
    return channels, got


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _listening_on(port: int) -> list[str]:
    """Local addresses (hex, as /proc/net/tcp shows them) listening on ``port``."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(table, encoding="ascii").read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(":", 1)
            if int(p, 16) == port and state == "0A":  # LISTEN
                out.append(addr)
    return out


def test_live_view_serves_the_flight_topics_with_their_schemas(context):
    view = LiveViewNode(context=context, parameter_overrides=params(port=0))
    pub_node = Node("fake_sim", context=context)
    from nav_msgs.msg import Odometry, Path
    from sensor_msgs.msg import JointState

    state_pub = pub_node.create_publisher(Odometry, "/tf/state", qos.STREAM_PUB)
    command_pub = pub_node.create_publisher(JointState, "/tf/command", qos.STREAM_PUB)
    terrain_pub = pub_node.create_publisher(Path, "/tf/terrain_path", qos.LATCHED)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(view)
    executor.add_node(pub_node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.02)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    states = [PlantState(0.01 * k, 0.03 + 1e-4 * k, 0.9, 0.001 * k, 0.5 * k) for k in range(50)]
    terrain = Path()
    terrain.header.frame_id = "terrain"
    terrain.poses = [_pose(x, 61.0 + 0.01 * x) for x in (0.0, 100.0, 200.0)]
    terrain_pub.publish(terrain)  # latched, before any client: sent again on subscription

    def publish():
        # Until the client has subscribed nothing reaches it: keep the stream going as a flight does.
        k = 0
        while not stop.is_set() and k < 400:
            state_pub.publish(wire.encode_state(states[k % len(states)]))
            command_pub.publish(wire.encode_command(k * 10_000_000, 0.7, -0.01 * (k % 7)))
            k += 1
            time.sleep(0.02)

    publisher = threading.Thread(target=publish, daemon=True)
    try:
        assert HOST == "127.0.0.1"
        assert _listening_on(view.port) and set(_listening_on(view.port)) == {"0100007F"}
        publisher.start()
        topics = ["/tf/state", "/tf/command", "/tf/terrain_path"]
        channels, got = asyncio.run(
            _session(view.port, topics, lambda g: len(g["/tf/state"]) >= 20 and g["/tf/terrain_path"])
        )
    finally:
        stop.set()
        spinner.join(timeout=5)
        publisher.join(timeout=5)
        executor.shutdown()
        pub_node.destroy_node()
        view.destroy_node()
    # Every served topic is advertised as CDR with its full ros2msg definition.
    assert set(channels) == set(TOPICS)
    for topic, msgtype in TOPICS.items():
        ch = channels[topic]
        assert (ch["encoding"], ch["schemaName"], ch["schemaEncoding"]) == ("cdr", msgtype, "ros2msg")
    assert "MSG: geometry_msgs/PoseWithCovariance" in channels["/tf/state"]["schema"]
    assert "MSG: std_msgs/Header" in channels["/tf/command"]["schema"]
    # The client decodes what it receives: states in order, each one of those published.
    decoded = [state_from_msg(deserialize_message(data, Odometry)) for _, data in got["/tf/state"]]
    sent = {state_from_msg_wire(s) for s in states}
    assert len(decoded) >= 20 and all(d in sent for d in decoded)
    commands = [deserialize_message(data, JointState) for _, data in got["/tf/command"]]
    assert all(list(c.name) == ["throttle", "angle_of_attack"] and c.position[0] == 0.7 for c in commands)
    paths = [deserialize_message(data, Path) for _, data in got["/tf/terrain_path"]]
    assert [p.pose.position.z for p in paths[0].poses] == [61.0, 62.0, 63.0]
    log_times = [t for t, _ in got["/tf/state"]]
    assert all(b >= a for a, b in zip(log_times, log_times[1:], strict=False))


def state_from_msg_wire(state: PlantState):
    return wire.decode_state(wire.encode_state(state))


def _pose(x: float, z: float):
    from geometry_msgs.msg import PoseStamped

    p = PoseStamped()
    p.header.frame_id = "terrain"
    p.pose.position.x, p.pose.position.z = x, z
    p.pose.orientation.w = 1.0
    return p


def test_layout_names_only_served_topics_and_matches_the_shipped_file():
    from pathlib import Path

    doc = json.loads(flight_layout().to_json())
    paths = []

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("value", "xValuePath", "topicPath") and isinstance(value, str):
                    paths.append(value)
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(doc)
    named = {path.split(".", 1)[0] for path in paths}
    # Every path reads a served (and recorded) topic, and every served topic has a panel.
    assert named == set(TOPICS)
    shipped = Path(__file__).resolve().parents[2] / "src" / "tf_live_view" / "layouts" / "flight.json"
    assert shipped.read_text(encoding="utf-8") == layout_json(), "run tf-live-view-layout --out to refresh"
    assert set(LATCHED) <= set(TOPICS)


@pytest.mark.slow
def test_tf_fly_foxglove_serves_the_running_flight(domain_id, tmp_path):
    """tf-fly --foxglove PORT: a client connected during a real-time flight receives its states and
    the final flight status."""
    port = _free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tf_bringup.fly",
            "--scenario",
            "case1",
            "--mode",
            "realtime",
            "--max-flight-time",
            "8",
            "--foxglove",
            str(port),
            "--json",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not _listening_on(port) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        assert _listening_on(port), "the live view never listened"
        assert set(_listening_on(port)) == {"0100007F"}

        def final_seen(g):
            return any(_status(d).get("final") == "true" for _, d in g["/tf/flight_status"])

        channels, got = asyncio.run(_session(port, ["/tf/state", "/tf/flight_status"], final_seen, 90.0))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-3000:]
    summary = json.loads(out.strip().splitlines()[-1])
    from nav_msgs.msg import Odometry

    states = [state_from_msg(deserialize_message(d, Odometry)) for _, d in got["/tf/state"]]
    assert len(states) > 50
    xs = [s.X for _, s in states]
    assert all(b > a for a, b in zip(xs, xs[1:], strict=False))  # downrange only grows
    finals = [_status(d) for _, d in got["/tf/flight_status"] if _status(d).get("final") == "true"]
    assert finals[-1]["event"] == summary["ended"] == "time_limit"


def _status(data: bytes) -> dict:
    from diagnostic_msgs.msg import DiagnosticStatus

    return {kv.key: kv.value for kv in deserialize_message(data, DiagnosticStatus).values}
