"""The observers (bag recorder, live view) receive over UDP only unless a transport is set (tf_ros.transport).

A Fast DDS shared-memory reader that is SIGKILLed can leave its port's process-shared mutex locked,
and a writer then blocks inside ``publish`` (eProsima/Fast-DDS#5469). So ``tf-bag record`` and the
live view, however started, choose UDP in their own environment before ``rclpy.init`` when no
transport is set, and keep a transport that is set. The real processes are checked by what Fast
DDS maps: a shared-memory input port is a segment ``/dev/shm/fastrtps_port<N>`` that the reader
maps and every writer to it maps too (the writer that froze had the killed reader's port mapped).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from nav_msgs.msg import Odometry

from tf_core.interface import TOPIC_STATE
from tf_core.simulation import PlantState
from tf_ros import qos
from tf_ros.messages import state_msg
from tf_ros.transport import (
    OBSERVER_PROFILE,
    OBSERVER_TRANSPORT,
    PROFILES_VARIABLE,
    RANGE_VARIABLE,
    TRANSPORT_VARIABLE,
    use_observer_transport,
)

pytestmark = pytest.mark.ros

SHM_PORT_PREFIXES = ("/dev/shm/fastrtps_port", "/dev/shm/fastdds_port")
START_TIMEOUT_S = 30.0
LOCALHOST = {RANGE_VARIABLE: "LOCALHOST"}
UDP_LOOPBACK = {
    TRANSPORT_VARIABLE: "UDPv4",
    PROFILES_VARIABLE: str(OBSERVER_PROFILE),
    RANGE_VARIABLE: "SYSTEM_DEFAULT",
}


class _Init(Exception):
    """Raised by the stand-in for rclpy.init: the entry point got there."""


@pytest.fixture
def seen_at_init(monkeypatch) -> list:
    """(transport, profiles file, discovery range) as each rclpy.init call saw them (the stand-in
    raises _Init)."""
    seen = []

    def init(*args, **kwargs):
        seen.append(tuple(os.environ.get(k) for k in (TRANSPORT_VARIABLE, PROFILES_VARIABLE, RANGE_VARIABLE)))
        raise _Init

    monkeypatch.setattr(rclpy, "init", init)
    return seen


def _unset(monkeypatch) -> None:
    # setenv first: monkeypatch then restores the variables as they were, whatever the entry point does.
    for name in (TRANSPORT_VARIABLE, PROFILES_VARIABLE, "ROS_LOCALHOST_ONLY"):
        monkeypatch.setenv(name, "unset below")
        monkeypatch.delenv(name)
    monkeypatch.setenv(RANGE_VARIABLE, "LOCALHOST")


def test_the_helper_chooses_udp_only_where_nothing_is_chosen():
    assert OBSERVER_TRANSPORT == "UDPv4" and OBSERVER_PROFILE.is_file()
    env = dict(LOCALHOST)
    assert use_observer_transport(env) == "UDPv4"
    assert env == UDP_LOOPBACK  # the range that leaves the transports to the loopback-only profile
    # Beyond LOCALHOST Fast DDS reads the variable itself; the loopback-only profile would be wrong.
    for other in ({}, {RANGE_VARIABLE: "SUBNET"}):
        env = dict(other)
        assert use_observer_transport(env) == "UDPv4"
        assert env == {**other, TRANSPORT_VARIABLE: "UDPv4"}
    env = {"ROS_LOCALHOST_ONLY": "1"}  # deprecated; rcl would take it over the range
    use_observer_transport(env)
    assert env == UDP_LOOPBACK


@pytest.mark.parametrize("chosen", ["SHM", "DEFAULT", "LARGE_DATA"])
def test_a_chosen_transport_is_left_as_it_is(chosen):
    env = {**LOCALHOST, TRANSPORT_VARIABLE: chosen}
    assert use_observer_transport(env) == chosen
    assert env == {**LOCALHOST, TRANSPORT_VARIABLE: chosen}


def test_udp_chosen_gets_the_profile_and_a_chosen_profile_stays():
    env = {**LOCALHOST, TRANSPORT_VARIABLE: "UDPv4"}  # tf-fly --dds-transport udp
    use_observer_transport(env)
    assert env == UDP_LOOPBACK
    env = {**LOCALHOST, PROFILES_VARIABLE: "/mine.xml"}
    use_observer_transport(env)
    assert env == {**LOCALHOST, TRANSPORT_VARIABLE: "UDPv4", PROFILES_VARIABLE: "/mine.xml"}


@pytest.mark.parametrize("preset", [None, "SHM"])
def test_the_recorder_chooses_before_rclpy_init(preset, seen_at_init, monkeypatch, tmp_path):
    from tf_bag.cli import main

    _unset(monkeypatch)
    if preset:
        monkeypatch.setenv(TRANSPORT_VARIABLE, preset)
    with pytest.raises(_Init):
        main(["record", "--out", str(tmp_path / "bag"), "--topics", "/tf/state"])
    assert seen_at_init == [EXPECTED[preset]]


EXPECTED = {None: tuple(UDP_LOOPBACK.values()), "SHM": ("SHM", None, "LOCALHOST")}


@pytest.mark.parametrize("preset", [None, "SHM"])
def test_the_live_view_chooses_before_rclpy_init(preset, seen_at_init, monkeypatch, capsys):
    from tf_live_view.live_view_node import main

    _unset(monkeypatch)
    if preset:
        monkeypatch.setenv(TRANSPORT_VARIABLE, preset)
    # tf_ros.runner.run reports an rclpy.init failure as bad ROS arguments, status 2.
    assert main(["--ros-args", "-p", "port:=0"]) == 2
    assert seen_at_init == [EXPECTED[preset]]


def test_a_player_is_no_observer(seen_at_init, monkeypatch, tmp_path):
    # tf-bag play writes to the flight's readers; its transport stays Fast DDS's default.
    from tf_bag.cli import main

    _unset(monkeypatch)
    bag = _tiny_bag(tmp_path)
    with pytest.raises(_Init):
        main(["play", str(bag)])
    assert seen_at_init == [(None, None, "LOCALHOST")]


def _tiny_bag(tmp_path: Path) -> Path:
    from std_msgs.msg import String

    from tf_bag.writer import Writer

    bag = tmp_path / "tiny"
    with Writer(bag) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        w.write("/chatter", String(data="hi"), 1)
    return bag


# -- the real processes ------------------------------------------------------------------------------
def _shm_ports(pid: int) -> set[str]:
    """The Fast DDS shared-memory port segments the process has mapped (its own input ports, and
    those of the readers it writes to)."""
    out = set()
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        fields = line.split(maxsplit=5)
        if len(fields) == 6 and fields[5].startswith(SHM_PORT_PREFIXES):
            out.add(fields[5])
    return out


def _shm_files(pid: int) -> set[str]:
    """Every Fast DDS shared-memory file the process has mapped (segments and ports)."""
    return {
        line.split(maxsplit=5)[5]
        for line in Path(f"/proc/{pid}/maps").read_text().splitlines()
        if "/dev/shm/fastrtps_" in line or "/dev/shm/fastdds_" in line
    }


def _udp_sockets(pid: int) -> list[str]:
    """The local addresses (hex ``ADDR:PORT`` of /proc/net/udp) of the process's UDP sockets."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("udp", "udp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            if line.split()[9] in inodes:
                out.append(line.split()[1])
    return out


OBSERVERS = {
    "recorder": lambda tmp: ["tf_bag.cli", "record", "--out", str(tmp / "bag"), "--topics", TOPIC_STATE],
    "live_view": lambda tmp: ["tf_live_view.live_view_node", "--ros-args", "-p", "port:=0"],
}


@pytest.mark.parametrize("preset", [None, "SHM"], ids=["unset", "SHM"])
@pytest.mark.parametrize("observer", sorted(OBSERVERS))
def test_an_observer_process_has_no_shared_memory_port_unless_told_shm(observer, preset, context, tmp_path):
    """Under LOCALHOST discovery (scripts/test): the observer, started as a user would (no transport
    set), maps no shared memory at all and holds UDP sockets on 127.0.0.1 only, and a node's writer
    maps no port of its; the messages still arrive. Told ``SHM``, it is a shared-memory reader as
    before (so the check can fail)."""
    env = {k: v for k, v in os.environ.items() if k not in (TRANSPORT_VARIABLE, PROFILES_VARIABLE)}
    env.update(LOCALHOST)
    if preset:
        env[TRANSPORT_VARIABLE] = preset
    node = rclpy.create_node("transport_probe", context=context)
    # A node's writer, as the sim's: the middleware's default transports, its state topic and QoS
    # (reliable, transient local, deep history).
    pub = node.create_publisher(Odometry, TOPIC_STATE, qos.STREAM_PUB)
    before = _shm_ports(os.getpid())  # this process's own input ports
    proc = subprocess.Popen(
        [sys.executable, "-m", *OBSERVERS[observer](tmp_path)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        end = time.monotonic() + START_TIMEOUT_S
        while pub.get_subscription_count() == 0:
            assert proc.poll() is None, f"{observer} exited: {proc.communicate()[1]}"
            assert time.monotonic() < end, f"{observer} never subscribed to {TOPIC_STATE}"
            time.sleep(0.05)
        for k in range(20):
            pub.publish(state_msg(PlantState(0.001 * k, 0.03, 0.9, 0.0, 0.0)))
            time.sleep(0.02)
        time.sleep(0.5)
        # The observer also maps this process's ports (it writes its log and graph info to them).
        own, udp = _shm_ports(proc.pid) - before, _udp_sockets(proc.pid)
        mapped = _shm_files(proc.pid)
        writer_maps = _shm_ports(os.getpid()) - before
    finally:
        node.destroy_node()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    if preset == "SHM":
        assert own, f"{observer} with {TRANSPORT_VARIABLE}=SHM opened no shared-memory port"
        assert own & writer_maps, "the writer mapped none of the observer's shared-memory ports"
        return
    assert not mapped, f"{observer} maps shared memory {sorted(mapped)}"
    assert not own and not writer_maps
    # Nothing beyond loopback: every UDP socket bound to 127.0.0.1 (0100007F), none to 0.0.0.0.
    assert udp and all(addr.startswith("0100007F:") for addr in udp), f"{observer} UDP sockets {udp}"
    if observer == "recorder":
        assert proc.returncode == 0, err
        assert "recorded 20 messages on 1 topics" in out, out + err
