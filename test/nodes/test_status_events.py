"""/tf/flight_status is a stream of events, every one of which counts.

A fly-up's start and its end come from the controller a few hundred milliseconds apart in a lock-step
flight; tf-fly's monitor takes them on an executor that is also polling three streams and asking the
graph for second writers. With a history of one (the profile of the latched reference) the end could
replace the start before the monitor took it, and a flight's summary then named a fly-up that ended
but never started (seen once in CI under load). These tests hold the monitor's executor still while
the events are published, as a busy host does.
"""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from tf_bringup.monitor import FlightMonitor
from tf_core.events import ControllerEvent, FlightEvent
from tf_core.interface import TOPIC_FLIGHT_STATUS
from tf_ros import qos
from tf_ros.messages import LEVEL_OK, status_msg

pytestmark = pytest.mark.ros

SIM = [FlightEvent.WAITING, FlightEvent.FLYING, FlightEvent.X_FINAL]
CONTROLLER = [ControllerEvent.FLY_UP, ControllerEvent.FLY_UP_END] * 3


def _writers(context, profile):
    """The sim's and the controller's status writers: (nodes, publishers)."""
    nodes = [Node(name, context=context) for name in ("status_sim", "status_controller")]
    return nodes, [n.create_publisher(DiagnosticStatus, TOPIC_FLIGHT_STATUS, profile) for n in nodes]


def _publish_flight(pubs) -> None:
    """Each writer's events, acknowledged by every matched reader (none is spun meanwhile); the
    controller's first, so that the sim's final comes last as in a flight."""
    for i, event in enumerate(CONTROLLER):
        pubs[1].publish(status_msg("c/fly_up", event, LEVEL_OK, f"controller {i}", {"final": False}))
    for event in SIM:
        final = event == FlightEvent.X_FINAL
        pubs[0].publish(status_msg("s/flight", event, LEVEL_OK, "sim", {"final": final}))
    for pub in pubs:
        assert pub.wait_for_all_acked()


def _spin_until(executor, done, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while not done() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


@pytest.mark.parametrize("late_joiner", [False, True], ids=["busy-reader", "late-joiner"])
def test_monitor_gets_every_status_event_in_order(context, late_joiner):
    """Whether the monitor was matched but busy while the events came, or started after them."""
    nodes, pubs = _writers(context, qos.STATUS)
    monitor = None
    executor = SingleThreadedExecutor(context=context)
    try:
        if late_joiner:
            _publish_flight(pubs)
            monitor = FlightMonitor("status_monitor", context=context)
        else:
            monitor = FlightMonitor("status_monitor", context=context)
            end = time.monotonic() + 10.0
            while min(p.get_subscription_count() for p in pubs) < 1 and time.monotonic() < end:
                time.sleep(0.02)
            _publish_flight(pubs)
        executor.add_node(monitor)
        _spin_until(executor, lambda: len(monitor.record.statuses) >= len(SIM) + len(CONTROLLER))
        statuses = monitor.record.statuses
        assert [s["event"] for s in statuses if s["message"] == "sim"] == SIM
        assert [s["message"] for s in statuses if s["message"] != "sim"] == [
            f"controller {i}" for i in range(len(CONTROLLER))
        ]
        assert [s["event"] for s in statuses if s["message"] != "sim"] == CONTROLLER
        assert monitor.record.final["event"] == FlightEvent.X_FINAL
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        if monitor is not None:
            monitor.destroy_node()


def test_a_history_of_one_loses_the_events_of_a_busy_reader(context):
    """The control: the reference's latched profile on the status topic keeps only the newest."""
    reader = Node("status_reader", context=context)
    got = []
    reader.create_subscription(DiagnosticStatus, TOPIC_FLIGHT_STATUS, got.append, qos.LATCHED)
    nodes, pubs = _writers(context, qos.LATCHED)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(reader)
    try:
        end = time.monotonic() + 10.0
        while pubs[1].get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.02)
        for i, event in enumerate(CONTROLLER):
            pubs[1].publish(status_msg("c/fly_up", event, LEVEL_OK, f"controller {i}", {"final": False}))
        assert pubs[1].wait_for_all_acked()
        _spin_until(executor, lambda: False, timeout_s=0.5)
        assert [m.message for m in got] == [f"controller {len(CONTROLLER) - 1}"]
    finally:
        executor.shutdown()
        for n in nodes:
            n.destroy_node()
        reader.destroy_node()
