"""The in-process monitor of ``tf-fly``: collects a flight's topics and turns them into core log arrays.

It subscribes like a recorder (every sample kept: reliable, transient_local, deep history) to
``/tf/state``, ``/tf/command``, ``/tf/controller/diagnostics``, ``/tf/flight_status`` and
``/tf/reference``. Callbacks only store numbers; :meth:`FlightMonitor.arrays` pairs them by stamp
after the flight into the columns of :meth:`tf_core.simulation.FlightLog.arrays`, so that the flight
is scored by :func:`tf_core.metrics.flight_metrics` and compared with the core like any other log.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tf_core.errors import TfCoreError
from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)
from tf_core.reference import ReferenceTable
from tf_ros import qos
from tf_ros.messages import (
    command_from_msg,
    level_of,
    reference_from_msg,
    state_from_msg,
    time_ns,
    values_dict,
)


class FlightMonitor(Node):
    """Collects one flight (see the module docstring).

    Parameters
    ----------
    node_name : str
    context : rclpy Context, optional
    """

    def __init__(self, node_name: str = "tf_fly_monitor", *, context=None) -> None:
        super().__init__(node_name, context=context)
        self.states: dict[int, tuple] = {}
        self.commands: dict[int, tuple[float, float]] = {}
        self.diagnostics: dict[int, dict[str, str]] = {}
        self.statuses: list[dict[str, str]] = []
        self.reference: ReferenceTable | None = None
        self.final: dict[str, str] | None = None
        self.first_state_wall: float | None = None
        self.final_wall: float | None = None
        self.errors: list[str] = []
        sub = qos.STREAM_RECORD_SUB
        self.create_subscription(Odometry, TOPIC_STATE, self.on_state, sub)
        self.create_subscription(JointState, TOPIC_COMMAND, self.on_command, sub)
        self.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, self.on_diagnostics, sub)
        self.create_subscription(DiagnosticStatus, TOPIC_FLIGHT_STATUS, self.on_status, qos.LATCHED)
        self.create_subscription(Float64MultiArray, TOPIC_REFERENCE, self.on_reference, qos.LATCHED)

    def on_state(self, msg: Odometry) -> None:
        if self.first_state_wall is None:
            self.first_state_wall = time.monotonic()
        try:
            ns, s = state_from_msg(msg)
        except TfCoreError as exc:
            self.errors.append(f"{TOPIC_STATE}: {exc}")
            return
        self.states[ns] = (s.X, s.h, s.V, s.gamma)

    def on_command(self, msg: JointState) -> None:
        try:
            ns, c = command_from_msg(msg)
        except TfCoreError as exc:
            self.errors.append(f"{TOPIC_COMMAND}: {exc}")
            return
        self.commands[ns] = (c.eta, c.alpha_rad)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        if msg.status:
            self.diagnostics[time_ns(msg.header.stamp)] = values_dict(msg.status[0])

    def on_status(self, msg: DiagnosticStatus) -> None:
        values = {"message": msg.message, "level": str(level_of(msg)), **values_dict(msg)}
        self.statuses.append(values)
        if values.get("final") == "true" and self.final is None:
            self.final = values
            self.final_wall = time.monotonic()

    def on_reference(self, msg: Float64MultiArray) -> None:
        try:
            self.reference = reference_from_msg(msg)
        except TfCoreError as exc:
            self.errors.append(f"{TOPIC_REFERENCE}: {exc}")

    # --- after the flight ------------------------------------------------------------------------------

    def arrays(self, lockstep: bool) -> dict[str, np.ndarray]:
        """The flight as ``FlightLog.arrays()`` columns, one row per state.

        Lock-step: each state with the command stamped with it (a state left unanswered, e.g. at a
        controller timeout, is dropped, as the core records a sample only with its solve). Real time:
        each state with the newest command stamped at or before it (the one being held then).
        """
        if lockstep:
            stamps = sorted(ns for ns in self.states if ns in self.commands)
            cmds = [self.commands[ns] for ns in stamps]
        else:
            stamps = sorted(self.states)
            cstamps = np.asarray(sorted(self.commands), dtype=np.int64)
            k = np.searchsorted(cstamps, np.asarray(stamps, dtype=np.int64), side="right") - 1
            cmds = [self.commands[int(cstamps[i])] if i >= 0 else (np.nan, np.nan) for i in k]
        st = np.asarray([self.states[ns] for ns in stamps], dtype=float).reshape(-1, 4)
        cm = np.asarray(cmds, dtype=float).reshape(-1, 2)
        solved = [ns for ns in sorted(self.diagnostics) if ns in self.states]
        diag = [self.diagnostics[ns] for ns in solved]
        sat = {ns: d for ns, d in zip(solved, diag, strict=True)}

        def flag(key):
            return np.asarray([sat.get(ns, {}).get(key) == "true" for ns in stamps], dtype=bool)

        return {
            "X": st[:, 0],
            "t_s": np.asarray(stamps, dtype=float) * 1e-9,
            "h": st[:, 1],
            "V": st[:, 2],
            "gamma": st[:, 3],
            "eta": cm[:, 0],
            "alpha": cm[:, 1],
            "eta_saturated": flag("eta_saturated"),
            "alpha_saturated": flag("alpha_saturated"),
            "solve_X": np.asarray([self.states[ns][0] for ns in solved], dtype=float),
            "solve_iterations": np.asarray([int(d["iterations"]) for d in diag], dtype=int),
            "solve_converged": np.asarray([d["converged"] == "true" for d in diag], dtype=bool),
        }

    def last_diagnostics(self) -> dict[str, str]:
        """Values of the newest controller diagnostics (cumulative counters), or {}."""
        return self.diagnostics[max(self.diagnostics)] if self.diagnostics else {}
