"""The contract between the core and the ROS boundary: topic names and the SI layout of every field.

This module is ROS-free: it converts between the core's paper units and the plain SI numbers that the
nodes copy into standard messages (REP 103: metres, seconds, radians; x forward along the downrange,
z up). The state, command and reference conversions of the node suite and of the bag tools happen
here; the nodes' scalar parameters (dispersion, contact depth) convert with the constants below.

Topics
------
==========================  ===============================  ===============================================
topic                       type                             content
==========================  ===============================  ===============================================
``/tf/reference``           std_msgs/Float64MultiArray        whole reference table, :data:`REFERENCE_COLUMNS`
                                                              (rows x columns, row-major), latched
``/tf/reference_path``      nav_msgs/Path                     reference altitude, frame ``terrain``, latched
``/tf/terrain_path``        nav_msgs/Path                     raw ground (with every sample), latched
``/tf/state``               nav_msgs/Odometry                 plant state, see :func:`state_to_si`
``/tf/command``             sensor_msgs/JointState            names ``throttle``, ``angle_of_attack``;
                                                              position = (eta [1], alpha [rad])
``/tf/controller/diagnostics`` diagnostic_msgs/DiagnosticArray per-solve iterations, convergence, saturation,
                                                              solve time, deadline misses
``/tf/flight_status``       diagnostic_msgs/DiagnosticStatus  key ``event``: waiting, flying, stale_command,
                                                              ground_contact, x_final, time_limit, diverged,
                                                              controller_timeout; latched
``/clock``                  rosgraph_msgs/Clock               simulated time (lock-step mode)
==========================  ===============================  ===============================================

State in ``nav_msgs/Odometry`` (frame ``terrain``: x downrange, z up, origin on the ground at x = 0;
child frame ``flight_path``: the velocity axes, x along the velocity):

* ``header.stamp``: simulated time t (s since the start of the flight);
* ``pose.pose.position.x`` = x (m), ``.z`` = y, altitude (m), ``.y`` = 0;
* ``pose.pose.orientation``: rotation of the flight-path axes, -gamma about +y (a climb, gamma > 0,
  turns x toward +z), i.e. (x, y, z, w) = (0, -sin(gamma/2), 0, cos(gamma/2));
* ``twist.twist.linear.x`` = v (m/s), along the flight-path x axis.

So the exact state (x, y, v, gamma, t) is recoverable: gamma = -2 atan2(q.y, q.w).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .errors import InputError
from .reference import TABLE_COLUMNS, ReferenceTable
from .simulation import PlantState, check_state_fields
from .units import LENGTH_SCALE_M, SPEED_SCALE_MPS

TOPIC_REFERENCE = "/tf/reference"
TOPIC_REFERENCE_PATH = "/tf/reference_path"
TOPIC_TERRAIN_PATH = "/tf/terrain_path"
TOPIC_STATE = "/tf/state"
TOPIC_COMMAND = "/tf/command"
TOPIC_DIAGNOSTICS = "/tf/controller/diagnostics"
TOPIC_FLIGHT_STATUS = "/tf/flight_status"
TOPIC_CLOCK = "/clock"

FRAME_TERRAIN = "terrain"
FRAME_FLIGHT_PATH = "flight_path"
COMMAND_NAMES = ("throttle", "angle_of_attack")

ALTITUDE_MIN_M = -10_000.0
ALTITUDE_MAX_M = 100_000.0
"""Altitudes a state may carry, m (REP 103 z up): wide, but where the model's numbers stay finite."""

LENGTH_M = LENGTH_SCALE_M
"""Metres per dimensionless length unit (v_s^2 / g in m), from :mod:`tf_core.units`."""
SPEED_MPS = SPEED_SCALE_MPS
"""Metres per second per dimensionless speed unit (v_s in m/s), from :mod:`tf_core.units`."""

REFERENCE_COLUMNS = (
    "x_m",
    "t_s",
    "y_m",
    "v_mps",
    "gamma_rad",
    "eta",
    "alpha_rad",
    "dv_dx_per_s",
    "dgamma_dx_rad_per_m",
)
"""Columns of ``/tf/reference`` in SI, one-to-one with :data:`tf_core.reference.TABLE_COLUMNS`."""

# SI value = dimensionless value * scale, column by column (dV/dX -> dv/dx: v_s / L; dgamma/dX -> 1 / L).
_REFERENCE_SCALE = (LENGTH_M, 1.0, LENGTH_M, SPEED_MPS, 1.0, 1.0, 1.0, SPEED_MPS / LENGTH_M, 1.0 / LENGTH_M)
if not len(TABLE_COLUMNS) == len(REFERENCE_COLUMNS) == len(_REFERENCE_SCALE):
    # A column added to the core's table must get its SI name and scale here (checked at import,
    # also under python -O, where an assert would vanish).
    raise ImportError(
        f"tf_core.interface: the reference table has {len(TABLE_COLUMNS)} columns "
        f"({', '.join(TABLE_COLUMNS)}) but REFERENCE_COLUMNS names {len(REFERENCE_COLUMNS)} and "
        f"_REFERENCE_SCALE scales {len(_REFERENCE_SCALE)}"
    )


class StateSI(NamedTuple):
    """Plant state in SI, as carried by ``/tf/state``."""

    t_s: float
    x_m: float
    y_m: float
    v_mps: float
    gamma_rad: float


def state_to_si(s: PlantState) -> StateSI:
    """Core state (paper units) to SI."""
    return StateSI(s.t_s, s.X * LENGTH_M, s.h * LENGTH_M, s.V * SPEED_MPS, s.gamma)


def state_from_si(s: StateSI) -> PlantState:
    """SI state to the core's units; rejects non-finite or impossible values naming the field."""
    check_state_fields("state", zip(StateSI._fields, s, strict=True), "v_mps", " m/s", "gamma_rad", "")
    if not ALTITUDE_MIN_M <= s.y_m <= ALTITUDE_MAX_M:
        # Far outside the atmosphere model and the thrust table; exp(-y/H) would overflow in the core.
        raise InputError(f"state.y_m = {s.y_m!r}: allowed range [{ALTITUDE_MIN_M:g}, {ALTITUDE_MAX_M:g}] m")
    return PlantState(s.x_m / LENGTH_M, s.y_m / LENGTH_M, s.v_mps / SPEED_MPS, s.gamma_rad, s.t_s)


def gamma_quaternion(gamma_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the flight-path axes for flight-path angle gamma (see the module docstring)."""
    return (0.0, -math.sin(0.5 * gamma_rad), 0.0, math.cos(0.5 * gamma_rad))


def gamma_from_quaternion(qx: float, qy: float, qz: float, qw: float) -> float:
    """Flight-path angle from the orientation of ``/tf/state``; rejects a rotation not about y."""
    if not all(math.isfinite(v) for v in (qx, qy, qz, qw)):
        raise InputError("state orientation: quaternion is not finite")
    if abs(qx) > 1e-9 or abs(qz) > 1e-9:
        raise InputError(f"state orientation: expected a rotation about y only, got x={qx!r}, z={qz!r}")
    return -2.0 * math.atan2(qy, qw)


def reference_to_si(table: ReferenceTable) -> np.ndarray:
    """Reference table as an SI array, shape (rows, len(REFERENCE_COLUMNS)), row-major."""
    data = np.column_stack(
        [table.X, table.t_s, table.h, table.V, table.gamma, table.eta, table.alpha, table.dV, table.dgamma]
    )
    return data * np.asarray(_REFERENCE_SCALE)


def reference_from_si(data: np.ndarray, metadata: dict | None = None) -> ReferenceTable:
    """Inverse of :func:`reference_to_si` (validates shape and values through ReferenceTable)."""
    data = np.asarray(data, float)
    if data.ndim != 2 or data.shape[1] != len(REFERENCE_COLUMNS):
        raise InputError(
            f"reference array: shape {data.shape}, expected (rows, {len(REFERENCE_COLUMNS)}) "
            f"with columns {', '.join(REFERENCE_COLUMNS)}"
        )
    cols = (data / np.asarray(_REFERENCE_SCALE)).T
    return ReferenceTable(*cols, metadata=dict(metadata or {}))


class CommandSI(NamedTuple):
    """Controller output as carried by ``/tf/command``."""

    eta: float
    """Throttle, dimensionless in [0, 1]."""
    alpha_rad: float
    """Angle of attack, rad."""
