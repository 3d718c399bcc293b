"""Point-mass equations of motion in the vertical plane (Eqs. 17-23; with wind, Eqs. 56-58).

Two equivalent forms of the same model:

* downrange form (the paper's): independent variable X, state (h, V, gamma),
  ``h' = tan(gamma)``, ``V' = f_V``, ``gamma' = f_gamma`` (Eqs. 17-19);
* time form (what the plant simulation node integrates): independent variable tau = g t / v_s,
  state (X, h, V, gamma), obtained by multiplying the downrange form by ``dX/dtau = V cos(gamma)``.

Every function accepts Python floats (one flight, the fast path) or numpy arrays broadcasting over
flights, with a single copy of each equation: :func:`tf_core.elementary.ops_for` picks ``math`` or
``numpy`` elementary functions from the argument types. CasADi expressions are a third kind of argument
(:mod:`tf_core.symbolic`): the same equations then build the NMPC peer's symbolic model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .aircraft import Aircraft, StateTerms
from .elementary import MATH_OPS, ops_for
from .wind import VerticalWind, eqs56_58


def specific_forces(terms: StateTerms, gamma, eta, alpha, ops) -> tuple:
    """The one copy of Eqs. 21-23 (aerodynamics of Eqs. 39-40) and of the forces in Eqs. 18-19.

    Returns ``(a_t, a_l, a_d, cos alpha, sin alpha, cos gamma, sin gamma, along, normal)`` (alpha in rad,
    all dimensionless), with

    * ``A_T = eta A_Tmax`` (Eq. 22), ``A_L = (qS/W) C_Lalpha alpha``, ``A_D = (qS/W)(C_D0 + C_Lalpha
      alpha^2)`` (Eqs. 23, 39-40);
    * ``along = A_T cos(alpha) - A_D - sin(gamma)``, the specific force along the path: dV/dtau, and
      Eq. 18 is ``f_V = along / (V cos gamma)``;
    * ``normal = A_T sin(alpha) + A_L - cos(gamma)``, the specific force normal to it: V dgamma/dtau,
      and Eq. 19 is ``f_gamma = normal / (V^2 cos gamma)``.

    The path (downrange) and time forms and the law's map rho all take their rates from here; the
    trigonometric values are returned for the callers that need them again (the law's Eqs. 50-51).
    """
    qs_cla = terms.qs_w * terms.cl_alpha
    a_t = eta * terms.a_tmax
    a_l = qs_cla * alpha
    a_d = terms.qs_w * terms.cd0 + qs_cla * alpha * alpha
    ca, sa = ops.cos(alpha), ops.sin(alpha)
    cg, sg = ops.cos(gamma), ops.sin(gamma)
    return a_t, a_l, a_d, ca, sa, cg, sg, a_t * ca - a_d - sg, a_t * sa + a_l - cg


def control_sensitivities(terms: StateTerms, alpha, a_t, ca, sa, v_cg, v2_cg) -> tuple:
    """The one copy of Eqs. 50-51: G = d(f_V, f_gamma)/d(eta, alpha), as ``(G11, G12, G21, G22)``.

    ``G11 = A_Tmax cos(alpha) / (V cos gamma)``, ``G12 = -(A_T sin(alpha) + 2 (qS/W) C_Lalpha alpha) /
    (V cos gamma)``, ``G21 = A_Tmax sin(alpha) / (V^2 cos gamma)``, ``G22 = (A_T cos(alpha) +
    (qS/W) C_Lalpha) / (V^2 cos gamma)`` (alpha in rad, all dimensionless). Takes ``a_t``, cos and sin
    alpha as :func:`specific_forces` returns them for the same point, and ``v_cg = V cos gamma``,
    ``v2_cg = V^2 cos gamma``, so that the law's map rho evaluates nothing twice.
    """
    qs_cla = terms.qs_w * terms.cl_alpha
    return (
        terms.a_tmax * ca / v_cg,
        -(a_t * sa + 2.0 * qs_cla * alpha) / v_cg,
        terms.a_tmax * sa / v2_cg,
        (a_t * ca + qs_cla) / v2_cg,
    )


class Forces(NamedTuple):
    """Specific forces over weight (Eq. 21), dimensionless."""

    a_t: float | np.ndarray
    """A_T = eta T_max / W (Eq. 22)."""
    a_l: float | np.ndarray
    """A_L = q S C_Lalpha alpha / W (Eqs. 23, 39)."""
    a_d: float | np.ndarray
    """A_D = q S (C_D0 + C_Lalpha alpha^2) / W (Eqs. 23, 39-40)."""


def forces(terms: StateTerms, eta, alpha) -> Forces:
    """Eqs. 21-23 with the aerodynamic model of Eqs. 39-40 (alpha in rad): :func:`specific_forces`'."""
    return Forces(*specific_forces(terms, 0.0, eta, alpha, ops_for(eta, alpha))[:3])


def dtau_dx(V: float, gamma: float) -> float:
    """dtau/dX = 1 / (V cos gamma): dimensionless time per unit downrange (one flight, floats).

    What the downrange forms integrate beside (h, V, gamma) to know the time (tau = g t / v_s).
    """
    return 1.0 / (V * math.cos(gamma))


class PathRates(NamedTuple):
    """Right-hand sides of Eqs. 18-19 (derivatives with respect to X)."""

    f_v: float | np.ndarray
    f_gamma: float | np.ndarray


def path_rates(terms: StateTerms, V, gamma, eta, alpha) -> PathRates:
    """``f_V`` and ``f_gamma`` of Eqs. 18-19 for given state terms and controls (alpha in rad)."""
    ops = ops_for(V, gamma, eta, alpha)
    _, _, _, _, _, cg, _, along, normal = specific_forces(terms, gamma, eta, alpha, ops)
    v_cg = V * cg  # dX/dtau: the path form is the time form over it
    return PathRates(along / v_cg, normal / (V * v_cg))  # Eqs. 18-19


def path_wind_terms(V, gamma, w, w_x, ops=MATH_OPS) -> tuple:
    """What a vertical wind (W, W_X; Eq. 59) adds to d(h, V, gamma)/dX: the extra terms of Eqs. 56-58,
    ``(W / (V cos gamma), -W_X sin gamma, -W_X cos gamma / V)``, by :func:`tf_core.wind.eqs56_58`."""
    cg = ops.cos(gamma)
    w_h, w_v, w_g = eqs56_58(w, w_x, cg, ops.sin(gamma), 1.0, V * cg)  # per unit X: dX/dtau = V cos gamma
    return w_h, -w_v, -w_g


class DownrangeRates(NamedTuple):
    """d/dX of (h, V, gamma)."""

    dh: float | np.ndarray
    dv: float | np.ndarray
    dgamma: float | np.ndarray


def downrange_rates(
    aircraft: Aircraft, X, h, V, gamma, eta, alpha, wind: VerticalWind | None = None
) -> DownrangeRates:
    """Eqs. 17-19 (Eqs. 56-58 when ``wind`` is given): d(h, V, gamma)/dX.

    Parameters
    ----------
    aircraft : Aircraft
    X, h, V, gamma : float or ndarray
        Dimensionless downrange and altitude (Eq. 20), speed V = Mach, flight-path angle (rad).
    eta, alpha : float or ndarray
        Throttle (dimensionless) and angle of attack (rad).
    wind : callable, optional
        Vertical wind ``X -> (W, W_X)`` (dimensionless, Eq. 59); None for calm air.
    """
    ops = ops_for(X, h, V, gamma, eta, alpha)
    terms = aircraft.state_terms(h, V)
    f_v, f_gamma = path_rates(terms, V, gamma, eta, alpha)
    dh = ops.tan(gamma)  # Eq. 17
    if wind is None:
        return DownrangeRates(dh, f_v, f_gamma)
    w_h, w_v, w_g = path_wind_terms(V, gamma, *wind(X), ops)
    return DownrangeRates(dh + w_h, f_v + w_v, f_gamma + w_g)  # Eqs. 56-58


class TimeRates(NamedTuple):
    """d/dtau of (X, h, V, gamma), tau = g t / v_s."""

    dx: float | np.ndarray
    dh: float | np.ndarray
    dv: float | np.ndarray
    dgamma: float | np.ndarray


def time_rates(
    aircraft: Aircraft, X, h, V, gamma, eta, alpha, wind: VerticalWind | None = None, ops=None
) -> TimeRates:
    """Time form of Eqs. 17-19 / 56-58: the downrange rates times dX/dtau = V cos(gamma).

    Both forms take the forces of Eqs. 18-19 from :func:`specific_forces`; the time form does not
    divide them by dX/dtau (multiplying the path rates back by it would only add a rounding).

    In dimensional terms: dx/dt = v cos(gamma), dy/dt = v sin(gamma) + w,
    dv/dt = g (A_T cos(alpha) - A_D - sin(gamma)) - ..., the wind terms those of Eqs. 56-58 per unit
    tau (:func:`tf_core.wind.eqs56_58`, which also gives the downrange form's).
    Singular only at gamma = +-90 deg, like the downrange form. ``ops`` (elementary functions for
    the argument kinds) may be given by a caller that knows them, e.g. a batch plant's
    :class:`tf_core.held_ops.HeldOps` that evaluates the held command's trig once per period.
    """
    if ops is None:
        ops = ops_for(X, h, V, gamma, eta, alpha)
    terms = aircraft.state_terms(h, V)
    _, _, _, _, _, cg, sg, along, normal = specific_forces(terms, gamma, eta, alpha, ops)
    dx = V * cg  # dX/dtau
    dh = V * sg
    dv = along  # f_V dX/dtau (Eq. 18)
    dgamma = normal / V  # f_gamma dX/dtau (Eq. 19)
    if wind is not None:
        w, w_x = wind(X)
        w_h, w_v, w_g = eqs56_58(w, w_x, cg, sg, dx)  # Eqs. 56-58 per unit tau
        dh = dh + w_h
        dv = dv - w_v
        dgamma = dgamma - w_g
    return TimeRates(dx, dh, dv, dgamma)
