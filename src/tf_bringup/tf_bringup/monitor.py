"""The in-process monitor of ``tf-fly``: collects a flight's topics live.

It subscribes like a recorder (every sample kept: reliable, transient_local, deep history) to the
topics of :data:`tf_ros.flight_record.TOPICS` and hands each message to a
:class:`~tf_ros.flight_record.FlightRecord`, the same collector ``tf-bag report`` fills from a bag, so
a live flight and a recorded one become the same arrays. Callbacks only store; the pairing by stamp
happens after the flight.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_ros import qos
from tf_ros.flight_record import FlightRecord


class FlightMonitor(Node):
    """Collects one flight into :attr:`record` (see the module docstring).

    Parameters
    ----------
    node_name : str
    context : rclpy Context, optional
    """

    def __init__(self, node_name: str = "tf_fly_monitor", *, context=None) -> None:
        super().__init__(node_name, context=context)
        self.record = FlightRecord()
        self.first_state_wall: float | None = None
        self.final_wall: float | None = None
        rec = self.record
        sub = qos.STREAM_RECORD_SUB
        self.create_subscription(Odometry, TOPIC_STATE, self.on_state, sub)
        self.create_subscription(JointState, TOPIC_COMMAND, rec.add_command, sub)
        self.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, rec.add_diagnostics, sub)
        self.create_subscription(DiagnosticStatus, TOPIC_FLIGHT_STATUS, self.on_status, qos.LATCHED)
        self.create_subscription(Float64MultiArray, TOPIC_REFERENCE, rec.add_reference, qos.LATCHED)

    def on_state(self, msg: Odometry) -> None:
        if self.first_state_wall is None:
            self.first_state_wall = time.monotonic()
        self.record.add_state(msg)

    def on_status(self, msg: DiagnosticStatus) -> None:
        had_final = self.record.final is not None
        self.record.add_status(msg)
        if not had_final and self.record.final is not None:
            self.final_wall = time.monotonic()
