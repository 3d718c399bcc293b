"""Vertical wind disturbance of Sec. IV (Eqs. 56-59).

A wind model returns the dimensionless vertical wind speed ``W = w / v_s`` (positive up) and its
downrange gradient ``W_X = dW/dX`` at dimensionless downrange X. The controller is never told the
wind (Sec. IV): only the plant uses it. :func:`eqs56_58` is what the wind adds to the equations of
motion, written once for both the path (d/dX) and the time (d/dtau) forms of :mod:`tf_core.dynamics`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import parameters
from .elementary import ops_for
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


def eqs56_58(w, w_x, cos_gamma, sin_gamma, dx_ds, ds_dtau=None) -> tuple:
    """The one copy of the wind's terms of Eqs. 56-58, per unit of the independent variable s.

    A vertical wind W (positive up, Eq. 59) adds ``W dtau/ds`` to dh/ds, and, as the air the aircraft
    flies in changes at dW/ds = W_X dX/ds (chain rule), takes ``dW/ds sin(gamma)`` from dV/ds and
    ``(dW/dtau) cos(gamma) / V dtau/ds = W_X cos^2(gamma) dtau/ds`` from dgamma/ds (dX/dtau = V cos gamma).
    Returns ``(added to dh/ds, taken from dV/ds, taken from dgamma/ds)``, dimensionless:

    * time form, s = tau (``dx_ds = dX/dtau = V cos gamma``, ``ds_dtau`` None):
      ``(W, W_X V cos gamma sin gamma, W_X cos^2 gamma)``;
    * path form, s = X (``dx_ds = 1``, ``ds_dtau = dX/dtau``): the time form over dX/dtau, which is
      Eqs. 56-58 as printed, ``(W / (V cos gamma), W_X sin gamma, W_X cos gamma / V)``.

    The path form is the time form divided by dX/dtau, the rule :mod:`tf_core.dynamics` follows for the
    aircraft's forces; the chain rule's factor dX/ds keeps dV's term free of that division. The time
    form's operations are those of the separate copies this replaces (the same bits); the path form's
    dgamma term is now (W_X cos^2 gamma) / (V cos gamma) instead of W_X cos gamma / V, equal up to
    the last bits. Floats, arrays or CasADi expressions.
    """
    # dv: dW/ds = W_X dX/ds times sin(gamma); dh and dgamma per unit tau, then times dtau/ds
    if ds_dtau is None:
        return w, dx_ds * w_x * sin_gamma, w_x * cos_gamma * cos_gamma
    return w / ds_dtau, dx_ds * w_x * sin_gamma, w_x * cos_gamma * cos_gamma / ds_dtau


def altitude_holding_dgamma(w, V, gamma_ref):
    """The flight-path error γ − γ* (rad) that keeps the ground path on the reference's in a vertical
    wind: Eq. 56 with dh/dX = tan γ* (the reference's path, flown in calm air) gives
    sin γ + W / V = tan γ* cos γ, i.e. sin(γ − γ*) = −(W / V) cos γ*.

    ``w`` the dimensionless wind W = w / v_s (positive up), ``V`` the speed (Mach), ``gamma_ref`` γ*
    (rad); floats or arrays. About −W / V: a downdraft takes a steeper climb through the air.
    """
    return np.arcsin(-w * np.cos(gamma_ref) / V)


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
        ops = ops_for(X)
        return eq59(w0, k, k * X, ops.sin, ops.cos)
