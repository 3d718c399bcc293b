"""The in-process monitor of ``tf-fly``: collects a flight's topics live.

It subscribes like a recorder (every sample kept: reliable, transient_local, deep history) to the
topics of :data:`tf_ros.flight_record.TOPICS` and hands each message to a
:class:`~tf_ros.flight_record.FlightRecord`, the same collector ``tf-bag report`` fills from a bag, so
a live flight and a recorded one become the same arrays.

The three streams (state, command, diagnostics: three messages per control step) are polled
(:mod:`tf_ros.polling`): a timer takes them in batches of serialized bytes every
:data:`POLL_PERIOD_S`, and they are decoded into the record only when someone reads :attr:`record`.
A monitor woken for every message would take a core from the lock-step loop on every step. The
flight status and the reference are rare and arrive on ordinary callbacks.

Nothing a stream carries can crash the monitor: bytes that do not deserialise are counted as
``malformed`` in the record's rejections, as are commands outside the aircraft's envelope; every
:data:`WRITER_CHECK_PERIOD_S` the graph is asked whether a flight topic has writers of more than one
node (:class:`tf_ros.guards.WriterWatch`, alarms in :attr:`FlightMonitor.writer_alarms`).
"""

from __future__ import annotations

import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.config import load_aircraft
from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_ros import qos
from tf_ros.flight_record import FlightRecord
from tf_ros.guards import CommandEnvelope, WriterWatch
from tf_ros.polling import PolledGroup, take_all

POLL_PERIOD_S = 0.05
"""Period of the batch take of the streams, s (qos.RECORD_HISTORY holds 100 s of them at 100 Hz)."""
WRITER_CHECK_PERIOD_S = 0.5
"""Period of the graph check for second writers, s."""


class FlightMonitor(Node):
    """Collects one flight into :attr:`record` (see the module docstring).

    Parameters
    ----------
    node_name : str
    context : rclpy Context, optional
    """

    def __init__(self, node_name: str = "tf_fly_monitor", *, context=None) -> None:
        super().__init__(node_name, context=context)
        self._record = FlightRecord(CommandEnvelope.from_aircraft(load_aircraft()))
        self.writers = WriterWatch(self)
        self.first_state_wall: float | None = None
        """time.monotonic() of the poll that took the first state (to POLL_PERIOD_S), s."""
        self.final_wall: float | None = None
        """time.monotonic() at the final status, s."""
        self._lock = threading.Lock()  # polls from the timer and from readers of `record`
        self._pending: list[tuple[object, list[bytes]]] = []
        polled = PolledGroup()
        sub = qos.STREAM_RECORD_SUB
        rec = self._record
        self._streams = [
            (self.create_subscription(t, topic, _unused, sub, callback_group=polled, raw=True), add)
            for t, topic, add in (
                (Odometry, TOPIC_STATE, rec.add_state),
                (JointState, TOPIC_COMMAND, rec.add_command),
                (DiagnosticArray, TOPIC_DIAGNOSTICS, rec.add_diagnostics),
            )
        ]
        self.create_subscription(DiagnosticStatus, TOPIC_FLIGHT_STATUS, self.on_status, qos.STATUS)
        self.create_subscription(Float64MultiArray, TOPIC_REFERENCE, rec.add_reference, qos.LATCHED)
        self.create_timer(POLL_PERIOD_S, self.poll)
        self.create_timer(WRITER_CHECK_PERIOD_S, self.check_writers)

    def check_writers(self) -> list[str]:
        """Ask the graph once for second writers; the new alarms (logged as errors)."""
        new = self.writers.check()
        for alarm in new:
            self.get_logger().error(f"second writer: {alarm}")
        return new

    @property
    def writer_alarms(self) -> list[str]:
        return list(self.writers.alarms)

    @property
    def record(self) -> FlightRecord:
        """The flight so far: every stream message taken up to now, decoded."""
        self.poll()
        with self._lock:
            pending, self._pending = self._pending, []
            for (sub, add), batch in pending:
                for data in batch:
                    try:
                        msg = deserialize_message(data, sub.msg_type)
                    except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError and others on bad CDR
                        self._record.reject(sub.topic_name, "malformed", f"{len(data)} bytes: {exc}")
                        continue
                    add(msg)
        return self._record

    def poll(self) -> int:
        """Take the waiting stream messages (kept serialized until :attr:`record` is read); their number."""
        taken = 0
        with self._lock:
            for stream in self._streams:
                batch = [data for data, _info in take_all(stream[0])]
                if batch:
                    self._pending.append((stream, batch))
                    taken += len(batch)
                    if self.first_state_wall is None and stream is self._streams[0]:
                        self.first_state_wall = time.monotonic()
        return taken

    def on_status(self, msg: DiagnosticStatus) -> None:
        rec = self._record
        had_final = rec.final is not None
        rec.add_status(msg)
        if not had_final and rec.final is not None:
            self.final_wall = time.monotonic()


def _unused(_msg) -> None:
    """Callback of a polled subscription (never called: see tf_ros.polling)."""
