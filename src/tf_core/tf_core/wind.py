"""Vertical wind disturbance of Sec. IV (Eqs. 56-59).

A wind model returns the dimensionless vertical wind speed ``W = w / v_s`` (positive up) and its
downrange gradient ``W_X = dW/dX`` at dimensionless downrange X. The controller is never told the
wind (Sec. IV): only the plant uses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import parameters
from .errors import InputError
from .units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS


class VerticalWind(Protocol):
    """Anything that gives (W, W_X) at dimensionless downrange X (floats or arrays)."""

    def __call__(self, X): ...


def eq59_constants(amplitude_fps, wavelength_ft):
    """Eq. 59's amplitude and wavenumber in the paper's units: (w0 / v_s, 2 pi (v_s^2 / g) / lambda).

    ``amplitude_fps`` ft/s and ``wavelength_ft`` ft, floats or arrays; the wavenumber is rad per unit
    of dimensionless X.
    """
    return amplitude_fps / SPEED_OF_SOUND_FTPS, 2.0 * math.pi * LENGTH_SCALE_FT / wavelength_ft


def eq59(w0, k, arg, sin, cos):
    """One sinusoid of Eq. 59 at phase ``arg = k X (+ phase)``: (W, W_X) = (w0 sin(arg), w0 k cos(arg)).

    ``sin``/``cos`` are math's (floats) or numpy's (arrays); the campaigns' turbulence components are
    sinusoids of the same form.
    """
    return w0 * sin(arg), w0 * k * cos(arg)


@dataclass(frozen=True)
class SinusoidalVerticalWind:
    """Eq. 59: ``w = w0 sin(2 pi x / wavelength)``, x in ft.

    Parameters
    ----------
    amplitude_fps : float
        w0, ft/s (paper: 60 ft/s).
    wavelength_ft : float
        Spatial period, ft (paper: 3,500 ft).
    """

    amplitude_fps: float = 60.0
    wavelength_ft: float = parameters.WIND["wavelength_ft"].default

    def __post_init__(self) -> None:
        if not math.isfinite(self.amplitude_fps):
            raise InputError(f"wind amplitude_fps = {self.amplitude_fps!r} is not finite")
        if not (math.isfinite(self.wavelength_ft) and self.wavelength_ft > 0):
            raise InputError(f"wind wavelength_ft = {self.wavelength_ft!r}: allowed range (0, inf)")

    def __call__(self, X):
        """(W, W_X) at dimensionless downrange X; W = w / v_s and W_X = dW/dX (Eqs. 56-58)."""
        w0, k = eq59_constants(self.amplitude_fps, self.wavelength_ft)
        if isinstance(X, np.ndarray):
            return eq59(w0, k, k * X, np.sin, np.cos)
        return eq59(w0, k, k * X, math.sin, math.cos)
