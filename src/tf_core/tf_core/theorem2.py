"""Theorem 2 of Sec. III: the R = 0 predictive law in the fictitious controls of Eqs. 28-29.

With the controls redefined as

    u1 = A_T cos(alpha) - A_D                                                       (Eq. 28)
    u2 = A_T sin(alpha) + A_L                                                       (Eq. 29)

and the state split as x1 = h, x2 = (V, T) with T = tan(gamma), the equations of motion (17-19) are
control-affine (Eqs. 30-32; primes are d/dX):

    h' = T                                                                          (Eq. 30)
    V' = -T / V + sqrt(1 + T^2) / V u1                                              (Eq. 31)
    T' = -(1 + T^2) / V^2 + (1 + T^2)^(3/2) / V^2 u2                                (Eq. 32)

so the closed form of Eq. 11 applies with R = 0. Written out (Eqs. 33-34, derived here afresh because
the source's Eq. 34 is garbled), with D = Q_h delta^2 / 4 + Q_gamma, Delta = actual - reference and
T*' = h*'':

    u1 = sin(gamma) + V cos(gamma) (V*' - Delta V / delta)                          (Eq. 33)
    u2 = cos(gamma) + V^2 cos^3(gamma) (h*'' - [Q_h / 2 (Dh + delta DT) + Q_gamma DT / delta] / D)
                                                                                     (Eq. 34)

Eq. 33 makes the predicted speed error vanish, Eq. 34 balances the predicted altitude and slope
errors. Substituted back they give the error dynamics

    Delta V' = -Delta V / delta                                                     (Eq. 35)
    D Dh'' + (Q_h delta / 2 + Q_gamma / delta) Dh' + Q_h / 2 Dh = 0                  (Eqs. 36-37)

which are critically damped when Q_h / Q_gamma = 2 (sqrt 2 - 1) / delta^2 (Eq. 38). The physical
controls (eta, alpha) follow from (u1, u2) by a 2-D Newton solve of Eqs. 28-29; when they fall outside
their bounds the law is saturated and Theorem 2 no longer applies (reported, never hidden).

Reference convention: the reference slope T* and its rate are taken as h*' and h*'' of the reference
table's altitude interpolant (``ReferencePoint.dh``, ``.d2h``). The paper's Assumption (h*' = tan gamma*)
holds exactly for that choice, so Eqs. 35-37 are exact for the interpolated reference; tan(gamma*) of
the separately interpolated gamma* agrees with h*' only at the table nodes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from . import parameters
from .aircraft import Aircraft, StateTerms
from .errors import InputError
from .predictive import PredictiveController, PredictiveSystem, ReferenceSample
from .reference import ReferencePoint
from .simulation import fly_downrange
from .tf_law import critical_q_h
from .units import TIME_SCALE_S
from .wind import VerticalWind

__all__ = [
    "InfeasibleControlError",
    "RecoveredControls",
    "Theorem2Flight",
    "Theorem2Law",
    "Theorem2Parameters",
    "Theorem2Result",
    "altitude_error",
    "altitude_error_coefficients",
    "characteristic_roots",
    "critical_q_h",
    "damping_ratio",
    "fictitious_controls",
    "recover_controls",
    "simulate_theorem2",
    "speed_error",
    "theorem2_system",
]


class InfeasibleControlError(InputError):
    """(u1, u2) need a throttle or angle of attack outside its bounds (the law would saturate)."""


# -- parameters ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Theorem2Parameters:
    """Weights of Theorem 2 (dimensionless): Q1 = Q_h, Q2 = diag{Q_V, Q_gamma}, R = 0.

    Parameters
    ----------
    delta : float
        Horizon in X (Eq. 52: 0.005, about 193 ft).
    q_h, q_gamma : float
        Altitude and slope weights, > 0 (Theorem 2 needs both positive).
    q_v : float
        Speed weight, > 0; it cancels out of the law (Sec. III: "immaterial").
    """

    delta: float = parameters.THEOREM2["delta"].default
    q_h: float = parameters.THEOREM2["q_h"].default
    q_v: float = parameters.THEOREM2["q_v"].default
    q_gamma: float = parameters.THEOREM2["q_gamma"].default

    def __post_init__(self) -> None:
        parameters.check_all(self, parameters.THEOREM2, "Theorem 2")  # tf_core.parameters.THEOREM2


# -- analytic error dynamics (Eqs. 35-38) ------------------------------------------------------------
def speed_error(X, dv0: float, delta: float):
    """Eq. 35 integrated: Delta V(X) = Delta V(0) exp(-X / delta) (X measured from the start, >= 0)."""
    return dv0 * np.exp(-np.asarray(X, float) / delta)


def altitude_error_coefficients(delta: float, q_h: float, q_gamma: float) -> tuple[float, float, float]:
    """(a, b, c) of Eq. 37, a Dh'' + b Dh' + c Dh = 0: (Q_h d^2/4 + Q_g, Q_h d/2 + Q_g/d, Q_h/2)."""
    return 0.25 * delta * delta * q_h + q_gamma, 0.5 * delta * q_h + q_gamma / delta, 0.5 * q_h


def characteristic_roots(delta: float, q_h: float, q_gamma: float) -> np.ndarray:
    """Roots of a s^2 + b s + c (Eq. 37), per unit X, shape (2,) complex; both in Re s < 0."""
    a, b, c = altitude_error_coefficients(delta, q_h, q_gamma)
    return np.roots([a, b, c]).astype(complex)


def damping_ratio(delta: float, q_h: float, q_gamma: float) -> float:
    """zeta = b / (2 sqrt(a c)) of Eq. 37; 1 exactly at the Q_h of Eq. 38, > 1 below it."""
    a, b, c = altitude_error_coefficients(delta, q_h, q_gamma)
    return b / (2.0 * math.sqrt(a * c))


def altitude_error(X, dh0: float, dh0_rate: float, delta: float, q_h: float, q_gamma: float):
    """Closed-form solution of Eq. 37: (Dh(X), Dh'(X)) from Dh(0) = dh0 and Dh'(0) = dh0_rate.

    With sigma = -b / (2a) and w^2 = sigma^2 - c/a,

        Dh(X) = exp(sigma X) [dh0 C(X) + (dh0_rate - sigma dh0) S(X)],

    C = cosh(w X), S = sinh(w X)/w (overdamped); cos, sin(w X)/w with w^2 -> -w^2 (underdamped);
    C = 1, S = X (critical, the double root of Eq. 38). The three forms are one analytic function
    of w^2, so the switch between them is continuous.

    Parameters
    ----------
    X : float or ndarray
        Downrange from the start of the error history (dimensionless, >= 0).
    dh0, dh0_rate : float
        Dh(0) (dimensionless altitude) and Dh'(0) = Delta tan(gamma) at X = 0.

    Returns
    -------
    (ndarray, ndarray)
        Dh and Dh' at X, shapes of X.
    """
    a, b, c = altitude_error_coefficients(delta, q_h, q_gamma)
    X = np.asarray(X, float)
    sigma = -b / (2.0 * a)
    w2 = sigma * sigma - c / a
    if w2 > 0.0:
        w = math.sqrt(w2)
        C, S, dS = np.cosh(w * X), np.sinh(w * X) / w, np.cosh(w * X)
        dC = w * np.sinh(w * X)
    elif w2 < 0.0:
        w = math.sqrt(-w2)
        C, S, dS = np.cos(w * X), np.sin(w * X) / w, np.cos(w * X)
        dC = -w * np.sin(w * X)
    else:
        C, S, dS, dC = np.ones_like(X), X.copy(), np.ones_like(X), np.zeros_like(X)
    k = dh0_rate - sigma * dh0
    e = np.exp(sigma * X)
    value = e * (dh0 * C + k * S)
    rate = sigma * value + e * (dh0 * dC + k * dS)
    return value, rate


# -- the law in the fictitious controls (Eqs. 30-34) ------------------------------------------------
def _slope_rate_gain(params: Theorem2Parameters):
    d = params.delta
    return 0.25 * params.q_h * d * d + params.q_gamma


def fictitious_controls(h, V, gamma, ref: ReferencePoint, params: Theorem2Parameters):
    """(u1, u2) of Eqs. 33-34 (floats or broadcasting arrays; gamma in rad; dimensionless)."""
    d = params.delta
    tan, cos, sin = (
        (np.tan, np.cos, np.sin) if isinstance(gamma, np.ndarray) else (math.tan, math.cos, math.sin)
    )
    cg = cos(gamma)
    dh = h - ref.h
    dT = tan(gamma) - ref.dh  # Delta tan(gamma) = Delta h' (see the module docstring)
    dV = V - ref.V
    u1 = sin(gamma) + V * cg * (ref.dV - dV / d)  # Eq. 33
    z = -(0.5 * params.q_h * (dh + d * dT) + params.q_gamma * dT / d) / _slope_rate_gain(params)
    u2 = cg + V * V * cg * cg * cg * (ref.d2h + z)  # Eq. 34: T' = h*'' + z
    return u1, u2


def theorem2_system() -> PredictiveSystem:
    """Eqs. 30-32 as a :class:`PredictiveSystem`: x = (h, V, T = tan gamma), u = (u1, u2), g2 = B2 u."""

    def f1(x):
        return np.array([x[2]])

    def F1(x):
        return np.array([[0.0, 0.0, 1.0]])

    def f2(x):
        V, T = x[1], x[2]
        return np.array([-T / V, -(1.0 + T * T) / (V * V)])

    def B2(x):
        V, T = x[1], x[2]
        sec = math.sqrt(1.0 + T * T)
        return np.array([[sec / V, 0.0], [0.0, sec**3 / (V * V)]])

    def g2(x, u):
        return B2(x) @ np.asarray(u, float)

    return PredictiveSystem(n1=1, n2=2, m=2, f1=f1, f2=f2, g2=g2, F1=F1, B2=B2)


def reference_sample(ref: ReferencePoint) -> ReferenceSample:
    """The reference of Eqs. 30-32 at one X: x* = (h*, V*, h*'), x*' = (h*', V*', h*''), x1*'' = h*''.

    r* is zero: with R = 0 it does not enter the law (Eq. 11).
    """
    x = np.array([ref.h, ref.V, ref.dh])
    dx = np.array([ref.dh, ref.dV, ref.d2h])
    return ReferenceSample(x, dx, np.array([ref.d2h]), np.zeros(2))


# -- recovery of the physical controls (Eqs. 28-29) ----------------------------------------------
class RecoveredControls(NamedTuple):
    """(eta, alpha) that realise (u1, u2) through Eqs. 28-29."""

    eta: float
    """Throttle applied, clipped to its bounds."""
    alpha: float
    """Angle of attack applied, rad, clipped to its bounds."""
    eta_raw: float
    """Unconstrained Newton solution for eta (outside the bounds when saturated)."""
    alpha_raw: float
    """Unconstrained Newton solution for alpha, rad."""
    iterations: int
    converged: bool
    eta_saturated: bool
    alpha_saturated: bool


def recover_controls(
    aircraft: Aircraft,
    terms: StateTerms,
    u1: float,
    u2: float,
    guess: tuple[float, float] = (0.5, 0.0),
    tolerance: float = 1e-14,
    max_iterations: int = 30,
    strict: bool = False,
) -> RecoveredControls:
    """Solve Eqs. 28-29 for (eta, alpha) by Newton's method in 2-D.

    The residual is r(eta, alpha) = (eta A_Tmax cos a - A_D(a) - u1, eta A_Tmax sin a + A_L(a) - u2)
    with Jacobian [[A_Tmax cos a, -eta A_Tmax sin a - 2 qS/W C_La a], [A_Tmax sin a, eta A_Tmax cos a
    + qS/W C_La]], whose determinant A_Tmax (eta A_Tmax + qS/W C_La (cos a + 2 a sin a)) is positive
    for |a| < pi/2 and eta >= 0, so Newton from a nearby guess (the last solution) converges fast.

    Parameters
    ----------
    aircraft : Aircraft
        Supplies the control bounds (Eqs. 43-44).
    terms : StateTerms
        ``aircraft.state_terms(h, V)`` at the current state.
    u1, u2 : float
        Fictitious controls (dimensionless specific forces).
    guess : (float, float)
        Starting (eta, alpha_rad).
    tolerance : float
        On the Newton step in both unknowns (eta, alpha in rad).
    strict : bool
        Raise :class:`InfeasibleControlError` when the solution leaves the bounds (or Newton fails)
        instead of returning it clipped and flagged.

    Returns
    -------
    RecoveredControls
    """
    eta, alpha = float(guess[0]), float(guess[1])
    atm, qs_cla, qs_cd0 = terms.a_tmax, terms.qs_w * terms.cl_alpha, terms.qs_w * terms.cd0
    converged = False
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 (the count is reported)
        ca, sa = math.cos(alpha), math.sin(alpha)
        r1 = eta * atm * ca - (qs_cd0 + qs_cla * alpha * alpha) - u1
        r2 = eta * atm * sa + qs_cla * alpha - u2
        j11, j12 = atm * ca, -eta * atm * sa - 2.0 * qs_cla * alpha
        j21, j22 = atm * sa, eta * atm * ca + qs_cla
        det = j11 * j22 - j12 * j21
        if not (math.isfinite(det) and det != 0.0 and math.isfinite(r1) and math.isfinite(r2)):
            break
        d_eta = (r1 * j22 - r2 * j12) / det
        d_alpha = (j11 * r2 - j21 * r1) / det
        eta -= d_eta
        alpha -= d_alpha
        if not (abs(alpha) < 0.5 * math.pi):  # left the domain of the model: no solution nearby
            break
        if abs(d_eta) < tolerance and abs(d_alpha) < tolerance:
            converged = True
            break
    lo_e, hi_e, lo_a, hi_a = (
        aircraft.eta_min,
        aircraft.eta_max,
        aircraft.alpha_min_rad,
        aircraft.alpha_max_rad,
    )
    sat_e = not (lo_e <= eta <= hi_e)
    sat_a = not (lo_a <= alpha <= hi_a)
    if strict and not converged:
        raise InfeasibleControlError(
            f"Eqs. 28-29: no (eta, alpha) found for u1 = {u1!r}, u2 = {u2!r} in {iterations} Newton steps"
        )
    if strict and (sat_e or sat_a):
        parts = []
        if sat_e:
            parts.append(f"eta = {eta:.6g} outside the allowed range [{lo_e:g}, {hi_e:g}]")
        if sat_a:
            parts.append(
                f"alpha = {math.degrees(alpha):.6g} deg outside the allowed range "
                f"[{math.degrees(lo_a):g}, {math.degrees(hi_a):g}] deg"
            )
        raise InfeasibleControlError(
            f"Eqs. 28-29 with u1 = {u1:.6g}, u2 = {u2:.6g} need "
            + " and ".join(parts)
            + " (the law saturates; Theorem 2 assumes it does not)"
        )
    e_app = min(max(eta, lo_e), hi_e) if eta == eta else lo_e
    a_app = min(max(alpha, lo_a), hi_a) if alpha == alpha else 0.0
    return RecoveredControls(e_app, a_app, eta, alpha, iterations, converged, sat_e, sat_a)


class Theorem2Result(NamedTuple):
    """One evaluation of Theorem 2's law."""

    u1: float
    u2: float
    eta: float
    """Applied throttle (clipped), dimensionless."""
    alpha: float
    """Applied angle of attack (clipped), rad."""
    iterations: int
    """Newton iterations of the recovery."""
    converged: bool
    eta_saturated: bool
    alpha_saturated: bool


class Theorem2Law:
    """Problem object of Theorem 2: the explicit Eqs. 33-34 plus the recovery of (eta, alpha).

    Parameters
    ----------
    aircraft : Aircraft
        The controller's (nominal) model: it maps (u1, u2) to (eta, alpha).
    params : Theorem2Parameters

    Notes
    -----
    :attr:`controller` is the same law built from the general machinery
    (:class:`~tf_core.predictive.PredictiveController` on :func:`theorem2_system` with R = 0, solved by
    ``solve_affine``); :meth:`fictitious_controls_general` evaluates it, for cross-checks.
    """

    def __init__(self, aircraft: Aircraft, params: Theorem2Parameters | None = None) -> None:
        self.aircraft = aircraft
        self.params = params or Theorem2Parameters()
        p = self.params
        self.controller = PredictiveController(
            theorem2_system(), p.delta, [[p.q_h]], np.diag([p.q_v, p.q_gamma]), np.zeros((2, 2))
        )

    def fictitious_controls(self, h, V, gamma, ref: ReferencePoint):
        """(u1, u2) by Eqs. 33-34."""
        return fictitious_controls(h, V, gamma, ref, self.params)

    def fictitious_controls_general(self, h: float, V: float, gamma: float, ref: ReferencePoint):
        """(u1, u2) by Eq. 11 through :meth:`PredictiveController.solve_affine` (slow; for checks)."""
        res = self.controller.solve_affine(np.array([h, V, math.tan(gamma)]), reference_sample(ref))
        return float(res.u[0]), float(res.u[1])

    def solve(
        self, h: float, V: float, gamma: float, ref: ReferencePoint, warm_start=None, strict: bool = False
    ) -> Theorem2Result:
        """(u1, u2) by Eqs. 33-34 and the (eta, alpha) that realise them (Eqs. 28-29).

        ``warm_start`` (eta, alpha) seeds the Newton solve (default: the reference controls). With
        ``strict`` an infeasible (saturating) solution raises :class:`InfeasibleControlError`; otherwise
        it is clipped and flagged. A non-finite state gives a flagged result, never an exception.
        """
        u1, u2 = self.fictitious_controls(h, V, gamma, ref)
        guess = (ref.eta, ref.alpha) if warm_start is None else warm_start
        if not (math.isfinite(u1) and math.isfinite(u2)):
            if strict:
                raise InfeasibleControlError(f"Theorem 2: non-finite controls u1 = {u1!r}, u2 = {u2!r}")
            return Theorem2Result(u1, u2, float(guess[0]), float(guess[1]), 0, False, False, False)
        terms = self.aircraft.state_terms(h, V)
        rec = recover_controls(self.aircraft, terms, u1, u2, guess, strict=strict)
        return Theorem2Result(
            u1, u2, rec.eta, rec.alpha, rec.iterations, rec.converged, rec.eta_saturated, rec.alpha_saturated
        )


# -- closed loop -------------------------------------------------------------------------------------
@dataclass
class Theorem2Flight:
    """Node histories of a Theorem 2 closed-loop run (dimensionless; gamma, alpha in rad; t in s)."""

    X: np.ndarray
    t_s: np.ndarray
    h: np.ndarray
    V: np.ndarray
    gamma: np.ndarray
    eta: np.ndarray
    alpha: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    saturated: np.ndarray
    """Any stage of the step starting at this node needed a clipped control."""
    recovery_converged: bool
    """Every Newton recovery converged."""


def simulate_theorem2(
    plant: Aircraft,
    law: Theorem2Law,
    reference: Callable[[float], ReferencePoint],
    X0: float,
    state0: tuple[float, float, float],
    X_end: float,
    step: float = 1e-4,
    wind: VerticalWind | None = None,
) -> Theorem2Flight:
    """Theorem 2 in closed loop: RK4 in X on Eqs. 17-19, the law evaluated at every stage.

    The loop is paper mode's, :func:`tf_core.simulation.fly_downrange`; the law here is Theorem 2's.

    The plant integrates the *physical* model with the recovered (eta, alpha), so the test of
    Eqs. 35-37 exercises the whole chain: Eqs. 33-34, the Newton recovery and the aircraft model.

    Parameters
    ----------
    plant : Aircraft
        The plant (the law keeps its own model).
    law : Theorem2Law
    reference : callable
        X -> ReferencePoint (e.g. ``ReferenceTable.at``).
    X0, X_end : float
        Start and end downrange (dimensionless), X_end > X0.
    state0 : (h, V, gamma)
        Initial state, dimensionless, gamma in rad.
    step : float
        RK4 step in X, (0, 0.01]; the last step is shortened to land on X_end.
    wind : VerticalWind, optional
        Plant-only disturbance (Eqs. 56-58).
    """
    parameters.SIMULATION["step"].check(step, "Theorem 2 simulation")  # the paper mode's step range
    if not (math.isfinite(X0) and math.isfinite(X_end) and X_end > X0):
        raise InputError(f"Theorem 2 simulation: need finite X0 < X_end, got {X0!r}, {X_end!r}")
    n = int(math.ceil((X_end - X0) / step - 1e-9))
    grid = [X0 + k * step for k in range(n)] + [X_end]
    warm = [None, None, None, None]  # each RK4 stage warm-starts from its own last solution
    rows = []
    saturated = []
    all_converged = True

    def controls(k, stage, X, h, V, g):
        nonlocal all_converged
        res = law.solve(h, V, g, reference(X), warm[stage])
        warm[stage] = (res.eta, res.alpha)
        all_converged &= res.converged
        if stage and (res.eta_saturated or res.alpha_saturated):
            saturated[k] = True  # any stage of the step from node k
        return res

    def node(k, X, h, V, g, tau, res):
        rows.append((X, tau * TIME_SCALE_S, h, V, g, res.eta, res.alpha, res.u1, res.u2))
        saturated.append(res.eta_saturated or res.alpha_saturated)

    h, V, g = (float(v) for v in state0)
    fly_downrange(plant, wind, grid, X0, (h, V, g, 0.0), controls, node)
    cols = list(zip(*rows, strict=True))
    arr = [np.asarray(c, float) for c in cols]
    return Theorem2Flight(*arr, saturated=np.asarray(saturated, bool), recovery_converged=all_converged)
