"""Packing of the core's values into standard messages and back, through :mod:`tf_core.interface`.

The field layout and every unit conversion are fixed in :mod:`tf_core.interface`; this module only copies
numbers between those SI tuples and message fields. Stamps are integer nanoseconds of simulated time
since the start of the flight (``t_s`` rounded to the nearest ns), so a command can be matched to the
state it answers by comparing integers.
"""

from __future__ import annotations

import array
import math
from collections.abc import Mapping

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from tf_core.errors import InputError
from tf_core.flight_files import decode_label, encode_label
from tf_core.interface import (
    COMMAND_NAMES,
    FRAME_FLIGHT_PATH,
    FRAME_TERRAIN,
    REFERENCE_COLUMNS,
    CommandSI,
    StateSI,
    gamma_from_quaternion,
    gamma_quaternion,
    reference_from_si,
    reference_to_si,
    state_from_si,
    state_to_si,
)
from tf_core.reference import ReferenceTable
from tf_core.simulation import PlantState

NS_PER_S = 1_000_000_000


def stamp_ns(t_s: float) -> int:
    """Simulated time in s to the integer-nanosecond stamp used on every topic."""
    return int(round(t_s * NS_PER_S))


def time_msg(ns: int) -> Time:
    """Integer nanoseconds to ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def time_ns(t: Time) -> int:
    """``builtin_interfaces/Time`` to integer nanoseconds."""
    return int(t.sec) * NS_PER_S + int(t.nanosec)


# --- /tf/state ---------------------------------------------------------------------------------------


def state_msg(state: PlantState) -> Odometry:
    """Plant state (core units) to ``nav_msgs/Odometry`` (layout of :mod:`tf_core.interface`)."""
    si = state_to_si(state)
    msg = Odometry()
    msg.header.stamp = time_msg(stamp_ns(si.t_s))
    msg.header.frame_id = FRAME_TERRAIN
    msg.child_frame_id = FRAME_FLIGHT_PATH
    p = msg.pose.pose.position
    p.x, p.y, p.z = si.x_m, 0.0, si.y_m
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = gamma_quaternion(si.gamma_rad)
    msg.twist.twist.linear.x = si.v_mps
    return msg


class StateError(InputError):
    """A ``/tf/state`` message that must not be used; ``kind`` is non_finite, impossible or malformed."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


class CommandError(InputError):
    """A ``/tf/command`` message that must not be used; ``kind``: see ``guards.COMMAND_REJECT_KINDS``."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def state_from_msg(msg: Odometry) -> tuple[int, PlantState]:
    """``nav_msgs/Odometry`` to (stamp in ns, plant state in core units).

    Raises
    ------
    StateError
        ``non_finite``: a used field is NaN or infinite; ``impossible``: v <= 0 or |gamma| >= pi/2;
        ``malformed``: wrong frame or an orientation that is not a rotation about y. The message names
        the field and the allowed range.
    """
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    return checked_state(
        time_ns(msg.header.stamp), msg.header.frame_id, p.x, p.z, q.x, q.y, q.z, q.w, msg.twist.twist.linear.x
    )


def checked_state(
    ns: int, frame_id: str, x_m: float, y_m: float, qx: float, qy: float, qz: float, qw: float, v_mps: float
) -> tuple[int, PlantState]:
    """The used fields of a ``/tf/state`` message, checked, to (ns, plant state); raises StateError."""
    fields = {
        "position.x": x_m,
        "position.z": y_m,
        "orientation.y": qy,
        "orientation.w": qw,
        "twist.linear.x": v_mps,
    }
    for name, value in fields.items():
        if not math.isfinite(value):
            raise StateError("non_finite", f"state {name} = {value!r} is not finite")
    if frame_id != FRAME_TERRAIN:
        raise StateError("malformed", f"state header.frame_id = {frame_id!r}: expected {FRAME_TERRAIN!r}")
    try:
        gamma = gamma_from_quaternion(qx, qy, qz, qw)
    except InputError as exc:
        raise StateError("malformed", str(exc)) from None
    try:
        state = state_from_si(StateSI(ns / NS_PER_S, x_m, y_m, v_mps, gamma))
    except InputError as exc:
        raise StateError("impossible", str(exc)) from None
    return ns, state


def clock_msg(ns: int) -> Clock:
    """``/clock`` at simulated time ``ns``."""
    return Clock(clock=time_msg(ns))


# --- /tf/command -------------------------------------------------------------------------------------


def command_msg(ns: int, eta: float, alpha_rad: float) -> JointState:
    """Throttle [1] and angle of attack [rad] as ``sensor_msgs/JointState`` stamped ``ns``."""
    msg = JointState()
    msg.header.stamp = time_msg(ns)
    msg.name = list(COMMAND_NAMES)
    msg.position = [float(eta), float(alpha_rad)]
    return msg


def command_from_msg(msg: JointState) -> tuple[int, CommandSI]:
    """``sensor_msgs/JointState`` to (stamp in ns, command); rejects a malformed or non-finite command."""
    return checked_command(time_ns(msg.header.stamp), msg.name, msg.position)


def checked_command(ns: int, names, positions) -> tuple[int, CommandSI]:
    """Joint names and positions of a ``/tf/command`` message, checked, to (ns, command)."""
    if tuple(names) != COMMAND_NAMES or len(positions) != len(COMMAND_NAMES):
        raise CommandError(
            "malformed",
            f"command: names {list(names)} with {len(positions)} positions, "
            f"expected names {list(COMMAND_NAMES)} with 2 positions",
        )
    eta, alpha = float(positions[0]), float(positions[1])
    if not (math.isfinite(eta) and math.isfinite(alpha)):
        raise CommandError("non_finite", f"command: position = ({eta!r}, {alpha!r}) is not finite")
    if ns < 0:
        raise CommandError("implausible", f"command stamp {ns} ns is before the start of the flight")
    return ns, CommandSI(eta, alpha)


# --- /tf/reference and the paths ---------------------------------------------------------------------


def reference_msg(table: ReferenceTable, provenance: dict | None = None) -> Float64MultiArray:
    """Whole reference table, SI, row-major; dim[1].label lists :data:`REFERENCE_COLUMNS`.

    ``provenance`` (:func:`tf_core.flight_files.provenance`: terrain and aircraft files and hashes)
    rides in dim[0].label after ``"rows "`` as JSON, so every node can check it flies the same ones.
    """
    data = np.ascontiguousarray(reference_to_si(table), dtype=np.float64)
    rows, cols = data.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=encode_label(provenance), size=rows, stride=rows * cols),
        MultiArrayDimension(label=",".join(REFERENCE_COLUMNS), size=cols, stride=cols),
    ]
    msg.layout.data_offset = 0
    msg.data = array.array("d", data.tobytes())
    return msg


def reference_from_msg(msg: Float64MultiArray) -> ReferenceTable:
    """Inverse of :func:`reference_msg`; checks the layout and the column labels."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[1].label != ",".join(REFERENCE_COLUMNS):
        raise InputError(
            f"reference layout: {[(d.label, d.size) for d in dims]}, expected 2 dimensions "
            f"(rows, columns {','.join(REFERENCE_COLUMNS)})"
        )
    data = np.frombuffer(msg.data, dtype=np.float64) if isinstance(msg.data, array.array) else msg.data
    data = np.asarray(data, dtype=np.float64)[msg.layout.data_offset :]
    rows, cols = int(dims[0].size), int(dims[1].size)
    if data.size != rows * cols:
        raise InputError(f"reference data: {data.size} values, layout says {rows} x {cols}")
    return reference_from_si(data.reshape(rows, cols))


def reference_provenance(msg: Float64MultiArray) -> dict | None:
    """The provenance that :func:`reference_msg` put in the message (None if it carries none)."""
    dims = msg.layout.dim
    return decode_label(dims[0].label) if dims else None


def path_msg(x_m: np.ndarray, y_m: np.ndarray, gamma_rad: np.ndarray | None = None) -> Path:
    """A profile in the vertical plane (x downrange, z up) as ``nav_msgs/Path`` in frame ``terrain``."""
    msg = Path()
    msg.header.frame_id = FRAME_TERRAIN
    poses = []
    for i in range(len(x_m)):
        pose = PoseStamped()
        pose.header.frame_id = FRAME_TERRAIN
        pose.pose.position.x = float(x_m[i])
        pose.pose.position.z = float(y_m[i])
        qx, qy, qz, qw = gamma_quaternion(float(gamma_rad[i]) if gamma_rad is not None else 0.0)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = qx, qy, qz, qw
        poses.append(pose)
    msg.poses = poses
    return msg


# --- /tf/flight_status and /tf/controller/diagnostics ------------------------------------------------

# DiagnosticStatus.OK etc. are one-byte ``bytes``; the nodes use ints and convert when packing.
LEVEL_OK = DiagnosticStatus.OK[0]
LEVEL_WARN = DiagnosticStatus.WARN[0]
LEVEL_ERROR = DiagnosticStatus.ERROR[0]


def format_value(value) -> str:
    """A diagnostic value as text: floats with repr (they parse back exactly), bools as true/false."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def key_values(values: Mapping[str, object]) -> list[KeyValue]:
    """Mapping to ``KeyValue`` pairs (floats with repr, so they parse back exactly; bools as true/false)."""
    return [KeyValue(key=k, value=format_value(v)) for k, v in values.items()]


def values_dict(status: DiagnosticStatus) -> dict[str, str]:
    """``KeyValue`` pairs of a status as a dict of strings."""
    return {kv.key: kv.value for kv in status.values}


def status_msg(
    name: str, event: str, level: int, message: str, values: Mapping[str, object]
) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` whose first key ``event`` names what happened (see the sim node)."""
    return DiagnosticStatus(
        level=bytes([level]),
        name=name,
        message=message,
        hardware_id="tf_plant",
        values=key_values({"event": event, **values}),
    )


CONTROLLER_HARDWARE_ID = "tf_controller"
"""``hardware_id`` of the controller's diagnostics."""


def diagnostics_msg(
    ns: int, name: str, level: int, message: str, values: Mapping[str, object]
) -> DiagnosticArray:
    """One ``DiagnosticArray`` with one status, stamped with the state it is about."""
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(ns)
    msg.status = [
        DiagnosticStatus(
            level=bytes([level]),
            name=name,
            message=message,
            hardware_id=CONTROLLER_HARDWARE_ID,
            values=key_values(values),
        )
    ]
    return msg


def level_of(status: DiagnosticStatus) -> int:
    """Numeric level of a ``DiagnosticStatus`` (the field is a one-byte ``bytes``)."""
    lv = status.level
    return lv[0] if isinstance(lv, bytes | bytearray) else int(lv)
