"""Scaling of the paper's dimensionless variables (Lu & Pierson 1995, Eq. 20).

The core works in the paper's dimensionless units:

* downrange ``X = g x / v_s**2`` and altitude ``h = g y / v_s**2`` (``x``, ``y`` in ft),
* speed ``V = v / v_s`` (so Mach ``M = V``),
* dimensionless time ``tau = g t / v_s`` (``t`` in s), so that ``dX/dtau = V cos(gamma)``.

The aircraft data of the paper are imperial (ft, lbf, slug), so imperial is the core's dimensional
system; SI appears only at the ROS boundary, through the ``*_to_si`` helpers and the ft <-> m, ft/s <->
m/s converters below (REP 103), or a registered parameter's :meth:`tf_core.parameters.Field.to_si`. Each
converter multiplies by :data:`FT_TO_M` to SI and divides by it back (never by its reciprocal), so it
gives the bits of that arithmetic written out.
"""

from __future__ import annotations

import math

G_FTPS2: float = 32.174
"""Gravitational acceleration g, ft/s^2."""

SPEED_OF_SOUND_FTPS: float = 1114.9
"""Speed of sound v_s used by the paper (M = 1.0 <-> 1114.9 ft/s), ft/s."""

LENGTH_SCALE_FT: float = SPEED_OF_SOUND_FTPS**2 / G_FTPS2
"""v_s**2 / g = 38,633.74 ft (NOTES.md's 38,634.6 is 0.9 ft high): one dimensionless unit of X or h, ft."""

TIME_SCALE_S: float = SPEED_OF_SOUND_FTPS / G_FTPS2
"""v_s / g = 34.652 s: one dimensionless unit of time tau, s."""

FT_TO_M: float = 0.3048
"""Exact international foot, m/ft."""

DEG_TO_RAD: float = math.pi / 180.0
"""Radians per degree (for factors; ``math.radians`` for values)."""


def ft_to_m(length_ft):
    """Length in ft to m (``length_ft * FT_TO_M``). Works on floats and numpy arrays."""
    return length_ft * FT_TO_M


def m_to_ft(length_m):
    """Length in m to ft (``length_m / FT_TO_M``). Works on floats and numpy arrays."""
    return length_m / FT_TO_M


def fps_to_mps(speed_fps):
    """Speed in ft/s to m/s (``speed_fps * FT_TO_M``). Works on floats and numpy arrays."""
    return speed_fps * FT_TO_M


def mps_to_fps(speed_mps):
    """Speed in m/s to ft/s (``speed_mps / FT_TO_M``). Works on floats and numpy arrays."""
    return speed_mps / FT_TO_M


LBF_TO_N: float = 4.4482216152605
"""Pound-force, N/lbf."""

SLUG_FT3_TO_KG_M3: float = 515.378818
"""Density, (kg/m^3)/(slug/ft^3)."""


def ft_to_dimensionless(length_ft):
    """Eq. 20: x or y in ft to X or h (dimensionless). Works on floats and numpy arrays."""
    return length_ft / LENGTH_SCALE_FT


def dimensionless_to_ft(length):
    """Inverse of Eq. 20 for lengths: X or h to ft."""
    return length * LENGTH_SCALE_FT


def fps_to_dimensionless(speed_fps):
    """Eq. 20: v in ft/s to V = v / v_s (= Mach number)."""
    return speed_fps / SPEED_OF_SOUND_FTPS


def dimensionless_to_fps(speed):
    """Inverse of Eq. 20 for speeds: V to ft/s."""
    return speed * SPEED_OF_SOUND_FTPS


def seconds_to_dimensionless(time_s):
    """Time t in s to tau = g t / v_s."""
    return time_s / TIME_SCALE_S


def dimensionless_to_seconds(tau):
    """tau to t in s."""
    return tau * TIME_SCALE_S


LENGTH_SCALE_M: float = LENGTH_SCALE_FT * FT_TO_M
"""Metres per dimensionless length unit (v_s^2 / g in m): the one SI length scale of the project."""

SPEED_SCALE_MPS: float = SPEED_OF_SOUND_FTPS * FT_TO_M
"""Metres per second per dimensionless speed unit (v_s in m/s): the one SI speed scale."""


def length_to_si(length):
    """Dimensionless length (X or h) to metres."""
    return length * LENGTH_SCALE_M


def length_from_si(length_m):
    """Metres to dimensionless length (X or h)."""
    return length_m / LENGTH_SCALE_M


def speed_to_si(speed):
    """Dimensionless speed V to m/s."""
    return speed * SPEED_SCALE_MPS


def speed_from_si(speed_mps):
    """m/s to dimensionless speed V."""
    return speed_mps / SPEED_SCALE_MPS
