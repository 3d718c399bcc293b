"""CDR bytes of the lock-step loop's messages, written and read without rclpy message objects.

Every control step crosses two process boundaries: the sim publishes ``/tf/state``
(``nav_msgs/Odometry``, 724 bytes) and ``/clock``, the controller answers on ``/tf/command``
(``sensor_msgs/JointState``). Building an ``Odometry`` object and converting it to and from C costs
rclpy about 200 us per step (ten nested Python objects, two 36-element covariance arrays), more than
the controller's solve. ``Publisher.publish`` also takes serialized ``bytes`` and a subscription
created with ``raw=True`` hands them over, so this module packs and unpacks the CDR directly with
``struct``; the messages on the wire are the same standard types, and any other node, recorder or
``ros2 topic echo`` reads them as usual.

The controller's per-solve ``/tf/controller/diagnostics`` (about 25 key-value strings) is packed the
same way: not on the loop's critical path, but half the CPU time of building and converting the
message objects, on a machine with two cores for four processes.

The format is the one rmw_fastrtps writes: a 4-byte encapsulation header (``00 01 00 00``, plain
CDR little endian), then the fields in declaration order, each aligned to its size (8 for float64)
counted from the end of the header; strings are a uint32 length including the terminating NUL, then
the bytes; sequences a uint32 count, then the elements. The decoders read any valid message of the
type (any frame names, covariances, extra joints), fall back to rclpy for big-endian data, and
apply exactly the checks of :func:`tf_ros.messages.state_from_msg` and
:func:`~tf_ros.messages.command_from_msg`. ``test/nodes/test_wire.py`` checks both directions
against rclpy's serializer and rosbags' independent CDR reader.

Kept hand-written for speed over rosbags' serializer (``Typestore.serialize_cdr`` /
``deserialize_cdr`` of the Jazzy store, which writes the same bytes), measured in one run of
``benchmarks/bench_wire.py`` on the shared 2-core machine (per message, from the plant state or command
to bytes and back; the rosbags side builds its message objects, ours includes the decoders' checks):
encode state 6.7 us against 73 us (11x), decode state 26 us against 49 us (1.9x), encode command
1.5 us against 42 us (28x), decode command 22 us against 39 us (1.8x). rclpy's ``serialize_message``
of a built ``Odometry`` took 248 us (37x) in the same run. The decoders read the exact layout the
encoders write with one ``struct`` unpack before any general parse (the same checks after it): decode
state 9.0 -> 6.1 us, decode command 7.0 -> 2.7 us (two runs each, alternately, 2026-12-24).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping

from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from tf_core.errors import InputError
from tf_core.interface import (
    COMMAND_NAMES,
    FRAME_FLIGHT_PATH,
    FRAME_TERRAIN,
    CommandSI,
    gamma_quaternion,
    state_to_si,
)
from tf_core.simulation import PlantState

from .messages import (
    CONTROLLER_HARDWARE_ID,
    NS_PER_S,
    CommandError,
    StateError,
    checked_command,
    checked_state,
    command_from_msg,
    format_value,
    stamp_ns,
    state_from_msg,
)

ENCAPSULATION_LE = b"\x00\x01\x00\x00"
"""CDR encapsulation header: plain CDR, little endian (what rmw_fastrtps writes)."""
_HEADER = len(ENCAPSULATION_LE)
_COVARIANCE = 36 * 8
_U32 = struct.Struct("<I")


def _cdr_string(text: str, at: int) -> tuple[bytes, int]:
    """A CDR string after payload offset ``at``: padding to 4, length, bytes, NUL; and the new offset."""
    data = text.encode()
    pad = -at % 4
    return b"\x00" * pad + _U32.pack(len(data) + 1) + data + b"\x00", at + pad + 4 + len(data) + 1


class _Writer:
    """Minimal CDR writer (little endian), used once at import to lay out the constant parts."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def align(self, n: int) -> None:
        self.buf += b"\x00" * (-len(self.buf) % n)

    def u32(self, value: int) -> None:
        self.align(4)
        self.buf += struct.pack("<I", value)

    def string(self, text: str) -> None:
        self.buf += _cdr_string(text, len(self.buf))[0]


def _layout(write_fields) -> tuple[bytes, int]:
    """Bytes from the end of the stamp (payload offset 8) to the next float64 field, and its offset."""
    w = _Writer()
    w.buf += b"\x00" * 8  # the stamp, packed per message
    write_fields(w)
    w.align(8)
    return bytes(w.buf[8:]), len(w.buf)


# --- /tf/state: nav_msgs/Odometry --------------------------------------------------------------------

_STATE_FRAMES, _STATE_POSE_AT = _layout(lambda w: (w.string(FRAME_TERRAIN), w.string(FRAME_FLIGHT_PATH)))
# stamp, frames, pose.pose (position, orientation), pose.covariance, twist.twist, twist.covariance.
_STATE = struct.Struct(f"<4siI{len(_STATE_FRAMES)}s7d{_COVARIANCE}x6d{_COVARIANCE}x")
# The packed layout must put the pose where the CDR alignment rule puts it (a frame name whose length
# broke the 8-byte alignment would shift every float64); checked at import, also under python -O.
_STATE_SIZE = _HEADER + _STATE_POSE_AT + 7 * 8 + _COVARIANCE + 6 * 8 + _COVARIANCE
if _STATE.size != _STATE_SIZE:
    raise RuntimeError(
        f"tf_ros.wire: the Odometry layout packs {_STATE.size} bytes, CDR alignment gives {_STATE_SIZE} "
        f"(frames {FRAME_TERRAIN!r}, {FRAME_FLIGHT_PATH!r})"
    )


def encode_state(state: PlantState) -> bytes:
    """Plant state (core units) as the CDR of :func:`tf_ros.messages.state_msg`'s ``Odometry``."""
    si = state_to_si(state)
    sec, nanosec = divmod(stamp_ns(si.t_s), NS_PER_S)
    qx, qy, qz, qw = gamma_quaternion(si.gamma_rad)
    return _STATE.pack(
        ENCAPSULATION_LE, sec, nanosec, _STATE_FRAMES, si.x_m, 0.0, si.y_m, qx, qy, qz, qw, si.v_mps,
        0.0, 0.0, 0.0, 0.0, 0.0,
    )  # fmt: skip


class _Reader:
    """Cursor over one CDR payload; a read past the end raises ``struct.error``."""

    __slots__ = ("data", "off")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.off = _HEADER

    def unpack(self, fmt: struct.Struct, align: int):
        self.off += -(self.off - _HEADER) % align
        values = fmt.unpack_from(self.data, self.off)
        self.off += fmt.size
        return values

    def string(self) -> str:
        (n,) = self.unpack(_U32, 4)
        end = self.off + n
        if n == 0 or end > len(self.data) or self.data[end - 1] != 0:
            raise struct.error(f"string of length {n} at byte {self.off} is not NUL-terminated in the data")
        text = bytes(self.data[self.off : end - 1]).decode()
        self.off = end
        return text

    def skip(self, n: int) -> None:
        self.off += n
        if self.off > len(self.data):
            raise struct.error(f"{n} bytes to skip run past the end")


_STAMP = struct.Struct("<iI")
_POSE = struct.Struct("<7d")
_LINEAR_X = struct.Struct("<d")


def _little_endian(data: bytes) -> bool:
    if len(data) < _HEADER or data[0] != 0 or data[1] not in (0, 1):
        raise InputError(f"CDR data of {len(data)} bytes without a plain-CDR encapsulation header")
    return data[1] == 1


def decode_state(data: bytes) -> tuple[int, PlantState]:
    """CDR of a ``nav_msgs/Odometry`` to (stamp in ns, plant state in core units).

    Raises
    ------
    StateError
        As :func:`tf_ros.messages.state_from_msg`; ``malformed`` also for truncated or invalid CDR.
    """
    if len(data) == _STATE.size and data[:_HEADER] == ENCAPSULATION_LE:
        # The layout encode_state writes (every state of the flight): one unpack, the same checks.
        _, sec, nanosec, frames, px, _py, pz, qx, qy, qz, qw, v, *_ = _STATE.unpack(data)
        if frames == _STATE_FRAMES:
            return checked_state(sec * NS_PER_S + nanosec, FRAME_TERRAIN, px, pz, qx, qy, qz, qw, v)
    try:
        little = _little_endian(data)
    except InputError as exc:
        raise StateError("malformed", f"state message: {exc}") from None
    if not little:
        try:
            msg = deserialize_message(bytes(data), Odometry)
        except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError and others on bad CDR
            raise StateError(
                "malformed", f"state message ({len(data)} bytes, big endian) is not a valid Odometry: {exc}"
            ) from None
        return state_from_msg(msg)
    try:
        r = _Reader(data)
        sec, nanosec = r.unpack(_STAMP, 4)
        frame_id = r.string()
        r.string()  # child_frame_id
        px, _py, pz, qx, qy, qz, qw = r.unpack(_POSE, 8)
        r.skip(_COVARIANCE)
        (v,) = r.unpack(_LINEAR_X, 8)
        r.skip(5 * 8 + _COVARIANCE)
    except (struct.error, UnicodeDecodeError) as exc:
        raise StateError(
            "malformed", f"state message ({len(data)} bytes) is not a valid Odometry: {exc}"
        ) from None
    return checked_state(sec * NS_PER_S + nanosec, frame_id, px, pz, qx, qy, qz, qw, v)


# --- /tf/command: sensor_msgs/JointState -------------------------------------------------------------


def _command_fields(w: _Writer) -> None:
    w.string("")  # header.frame_id
    w.u32(len(COMMAND_NAMES))
    for name in COMMAND_NAMES:
        w.string(name)
    w.u32(len(COMMAND_NAMES))  # position count; the values follow, aligned to 8


_COMMAND_FIELDS, _COMMAND_POSITION_AT = _layout(_command_fields)
# stamp, frame and names, position[2], empty velocity and effort.
_COMMAND = struct.Struct(f"<4siI{len(_COMMAND_FIELDS)}s2dII")


def encode_command(ns: int, eta: float, alpha_rad: float) -> bytes:
    """The CDR of :func:`tf_ros.messages.command_msg`'s ``JointState``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return _COMMAND.pack(ENCAPSULATION_LE, sec, nanosec, _COMMAND_FIELDS, float(eta), float(alpha_rad), 0, 0)


_F64 = struct.Struct("<d")


def decode_command(data: bytes) -> tuple[int, CommandSI]:
    """CDR of a ``sensor_msgs/JointState`` to (stamp in ns, command); errors as ``command_from_msg``."""
    if len(data) == _COMMAND.size and data[:_HEADER] == ENCAPSULATION_LE:
        # The layout encode_command writes: one unpack, the same checks.
        _, sec, nanosec, fields, eta, alpha, _, _ = _COMMAND.unpack(data)
        if fields == _COMMAND_FIELDS:
            return checked_command(sec * NS_PER_S + nanosec, COMMAND_NAMES, (eta, alpha))
    try:
        little = _little_endian(data)
    except InputError as exc:
        raise CommandError("malformed", f"command message: {exc}") from None
    if not little:
        try:
            msg = deserialize_message(bytes(data), JointState)
        except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError and others on bad CDR
            raise CommandError(
                "malformed",
                f"command message ({len(data)} bytes, big endian) is not a valid JointState: {exc}",
            ) from None
        return command_from_msg(msg)
    try:
        r = _Reader(data)
        sec, nanosec = r.unpack(_STAMP, 4)
        r.string()  # header.frame_id
        (n,) = r.unpack(_U32, 4)
        names = [r.string() for _ in range(min(n, len(data)))]
        (n,) = r.unpack(_U32, 4)
        if n * 8 > len(data):
            raise struct.error(f"{n} positions cannot fit in the data")
        positions = [r.unpack(_F64, 8)[0] for _ in range(n)]
    except (struct.error, UnicodeDecodeError) as exc:
        raise CommandError(
            "malformed", f"command message ({len(data)} bytes) is not a valid JointState: {exc}"
        ) from None
    return checked_command(sec * NS_PER_S + nanosec, names, positions)


# --- /tf/controller/diagnostics: diagnostic_msgs/DiagnosticArray -------------------------------------


def encode_diagnostics(ns: int, name: str, level: int, message: str, values: Mapping[str, object]) -> bytes:
    """The CDR of :func:`tf_ros.messages.diagnostics_msg`'s ``DiagnosticArray`` (one status)."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    # header.frame_id is empty; one status follows, its level a single octet.
    parts = [ENCAPSULATION_LE, _STAMP.pack(sec, nanosec), _EMPTY_FRAME_ONE_STATUS, bytes([level])]
    at = 8 + len(_EMPTY_FRAME_ONE_STATUS) + 1
    for text in (name, message, CONTROLLER_HARDWARE_ID):
        chunk, at = _cdr_string(text, at)
        parts.append(chunk)
    pad = -at % 4
    parts.append(b"\x00" * pad + _U32.pack(len(values)))
    at += pad + 4
    for key, value in values.items():
        chunk, at = _cdr_string(key, at)
        parts.append(chunk)
        chunk, at = _cdr_string(format_value(value), at)
        parts.append(chunk)
    return b"".join(parts)


_EMPTY_FRAME_ONE_STATUS = _U32.pack(1) + b"\x00\x00\x00\x00" + _U32.pack(1)
"""header.frame_id "" (length 1, NUL, padding) and the status count 1."""


# --- /clock: rosgraph_msgs/Clock ---------------------------------------------------------------------

_CLOCK = struct.Struct("<4siI")


def encode_clock(ns: int) -> bytes:
    """The CDR of :func:`tf_ros.messages.clock_msg`'s ``Clock``."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    return _CLOCK.pack(ENCAPSULATION_LE, sec, nanosec)
