"""Nonlinear continuous predictive control of Sec. II (Eqs. 1-16), for any system of the form

    x1' = f1(x),            x1 in R^n1                                   (Eq. 1)
    x2' = f2(x) + g2(x, u), x2 in R^n2, u in U = {L <= u <= U} in R^m      (Eq. 2)

tracking a reference x*(t) with control r*(t) that satisfy the same equations. Over a horizon delta
the tracking error is predicted by Taylor series (second order in x1, first order in x2, Eqs. 3-8):

    e1(t + delta) = e1 + delta e1' + delta^2 / 2 (F11 f1 + F12 f2 + F12 g2 - x1*'')     (Eq. 7)
    e2(t + delta) = e2 + delta (f2 + g2 - x2*')                                          (Eq. 8)

and u minimises J = 1/2 e1^T Q1 e1 + 1/2 e2^T Q2 e2 + 1/2 (u - r*)^T R (u - r*) (Eq. 9).

* :meth:`PredictiveController.solve_affine`: the closed form of Eqs. 11-12 for control-affine
  systems (g2 = B2(x) u), with R >= 0 (R = 0 is exactly Eq. 11);
* :meth:`PredictiveController.solve`: the implicit law u = s(rho(u)) of Eqs. 13-15, by the
  fixed-point iteration of Eq. 16, with tolerance, iteration cap and warm start. A solve that does not
  converge returns its last iterate flagged ``converged=False``; it never raises.

Jacobians (F11 = df1/dx1, F12 = df1/dx2, G = dg2/du) are the user's where given, else central
differences. The independent variable is whatever the system's derivatives are taken against (time,
or downrange X in the aircraft problem).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .errors import InputError

ArrayFn = Callable[..., np.ndarray]


def numerical_jacobian(
    fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, rel_step: float = 1e-6
) -> np.ndarray:
    """Central-difference Jacobian d fun / dx, shape (len(fun(x)), len(x))."""
    x = np.asarray(x, float)
    f0 = np.atleast_1d(fun(x))
    jac = np.empty((f0.size, x.size))
    for j in range(x.size):
        step = rel_step * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += step
        xm[j] -= step
        jac[:, j] = (np.atleast_1d(fun(xp)) - np.atleast_1d(fun(xm))) / (2.0 * step)
    return jac


@dataclass(frozen=True)
class PredictiveSystem:
    """A system of the form of Eqs. 1-2.

    Parameters
    ----------
    n1, n2, m : int
        Sizes of x1, x2 and u.
    f1 : callable ``f1(x) -> (n1,)``
    f2 : callable ``f2(x) -> (n2,)``
    g2 : callable ``g2(x, u) -> (n2,)``
    F1 : callable ``F1(x) -> (n1, n)``, optional
        Jacobian of f1 with respect to the whole state x = (x1, x2); its first n1 columns are F11 and
        the rest F12 (Eq. 3). Central differences if omitted.
    G2 : callable ``G2(x, u) -> (n2, m)``, optional
        dg2/du. Central differences if omitted.
    B2 : callable ``B2(x) -> (n2, m)``, optional
        For control-affine systems (Eq. 10): g2(x, u) = B2(x) u. Enables :meth:`solve_affine`.
    """

    n1: int
    n2: int
    m: int
    f1: ArrayFn
    f2: ArrayFn
    g2: ArrayFn
    F1: ArrayFn | None = None
    G2: ArrayFn | None = None
    B2: ArrayFn | None = None

    def jac_f1(self, x: np.ndarray) -> np.ndarray:
        if self.F1 is not None:
            return np.atleast_2d(np.asarray(self.F1(x), float))
        return numerical_jacobian(self.f1, x)

    def jac_g2(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        if self.G2 is not None:
            return np.atleast_2d(np.asarray(self.G2(x, u), float))
        if self.B2 is not None:
            return np.atleast_2d(np.asarray(self.B2(x), float))
        return numerical_jacobian(lambda v: self.g2(x, v), u)


class ReferenceSample(NamedTuple):
    """Reference at one instant: x*, its derivative x*', x1*'' and the reference control r*."""

    x: np.ndarray
    """x* = (x1*, x2*), shape (n,)."""
    dx: np.ndarray
    """x*', shape (n,)."""
    d2x1: np.ndarray
    """x1*'', shape (n1,)."""
    r: np.ndarray
    """r*, shape (m,)."""


class PredictiveResult(NamedTuple):
    """Outcome of one solve."""

    u: np.ndarray
    """Control, shape (m,), inside the bounds."""
    iterations: int
    converged: bool
    saturated: np.ndarray
    """Per control: rho(u) was outside its bounds (Eq. 14) in the last iteration, shape (m,) bool."""
    step: float
    """Largest |u_k - u_{k-1}| of the last iteration (0 for the closed form)."""


class PredictiveController:
    """Continuous predictive controller (problem object; Sec. II).

    Parameters
    ----------
    system : PredictiveSystem
    delta : float
        Prediction horizon (> 0), in the units of the independent variable.
    Q1 : array, (n1, n1); Q2 : array, (n2, n2); R : array, (m, m)
        Weights of Eq. 9 (Q1, Q2 >= 0; R > 0 for :meth:`solve`, R >= 0 for :meth:`solve_affine`).
    lower, upper : array, (m,)
        Control bounds L and U (Eq. 14); +-inf for none.
    tolerance : float
        Fixed-point tolerance on every control (Eq. 16), max-norm.
    max_iterations : int
    """

    def __init__(
        self,
        system: PredictiveSystem,
        delta: float,
        Q1,
        Q2,
        R,
        lower=None,
        upper=None,
        tolerance: float = 1e-4,
        max_iterations: int = 50,
    ) -> None:
        self.system = system
        if not (np.isfinite(delta) and delta > 0):
            raise InputError(f"delta = {delta!r}: allowed range (0, inf)")
        self.delta = float(delta)
        self.Q1 = np.atleast_2d(np.asarray(Q1, float))
        self.Q2 = np.atleast_2d(np.asarray(Q2, float))
        self.R = np.atleast_2d(np.asarray(R, float))
        for name, mat, n in (("Q1", self.Q1, system.n1), ("Q2", self.Q2, system.n2), ("R", self.R, system.m)):
            if mat.shape != (n, n):
                raise InputError(f"{name}: shape {mat.shape}, expected ({n}, {n})")
            if not np.all(np.isfinite(mat)) or np.min(np.linalg.eigvalsh(0.5 * (mat + mat.T))) < -1e-12:
                raise InputError(f"{name}: must be finite and positive semidefinite")
        m = system.m
        self.lower = np.full(m, -np.inf) if lower is None else np.asarray(lower, float).reshape(m)
        self.upper = np.full(m, np.inf) if upper is None else np.asarray(upper, float).reshape(m)
        if np.any(self.lower >= self.upper):
            raise InputError(f"control bounds: need lower < upper, got {self.lower} and {self.upper}")
        if not (tolerance > 0):
            raise InputError(f"tolerance = {tolerance!r}: allowed range (0, inf)")
        if not (isinstance(max_iterations, int) and max_iterations >= 1):
            raise InputError(f"max_iterations = {max_iterations!r}: allowed range [1, inf) (integer)")
        self.tolerance = float(tolerance)
        self.max_iterations = max_iterations
        self._R_pd = bool(np.min(np.linalg.eigvalsh(0.5 * (self.R + self.R.T))) > 0.0)

    # -- predicted errors (Eqs. 7-8) -----------------------------------------------------------
    def _split(self, x: np.ndarray):
        n1 = self.system.n1
        return x[:n1], x[n1:]

    def predicted_errors(self, x: np.ndarray, ref: ReferenceSample, u: np.ndarray):
        """(e1(t+delta), e2(t+delta)) of Eqs. 7-8, shapes (n1,), (n2,)."""
        s, d = self.system, self.delta
        x = np.asarray(x, float)
        f1 = np.atleast_1d(s.f1(x))
        f2g2 = np.atleast_1d(s.f2(x)) + np.atleast_1d(s.g2(x, u))
        F1 = s.jac_f1(x)
        x1, x2 = self._split(x)
        xs1, xs2 = self._split(ref.x)
        dxs1, dxs2 = self._split(ref.dx)
        n1 = s.n1
        second = F1[:, :n1] @ f1 + F1[:, n1:] @ f2g2 - ref.d2x1
        e1 = (x1 - xs1) + d * (f1 - dxs1) + 0.5 * d * d * second
        e2 = (x2 - xs2) + d * (f2g2 - dxs2)
        return e1, e2

    def rho(self, x: np.ndarray, ref: ReferenceSample, u: np.ndarray) -> np.ndarray:
        """Right-hand side of the implicit law, Eq. 13 (unsaturated), shape (m,)."""
        if not self._R_pd:
            raise InputError("R must be positive definite for the implicit law of Eq. 13")
        s, d = self.system, self.delta
        x = np.asarray(x, float)
        u = np.asarray(u, float)
        e1, e2 = self.predicted_errors(x, ref, u)
        F12 = s.jac_f1(x)[:, s.n1 :]
        G = s.jac_g2(x, u)
        grad = 0.5 * d * (F12 @ G).T @ (self.Q1 @ e1) + G.T @ (self.Q2 @ e2)
        return ref.r - d * np.linalg.solve(self.R, grad)

    def solve(
        self, x: np.ndarray, ref: ReferenceSample, warm_start: np.ndarray | None = None
    ) -> PredictiveResult:
        """Fixed-point solution of u = s(rho(u)) (Eqs. 15-16) from ``warm_start`` (default r*)."""
        u = np.clip(np.asarray(ref.r if warm_start is None else warm_start, float), self.lower, self.upper)
        saturated = np.zeros(self.system.m, dtype=bool)
        step = np.inf
        for k in range(1, self.max_iterations + 1):
            raw = self.rho(x, ref, u)
            if not np.all(np.isfinite(raw)):
                return PredictiveResult(u, k, False, saturated, float("nan"))
            saturated = (raw < self.lower) | (raw > self.upper)
            new = np.clip(raw, self.lower, self.upper)
            step = float(np.max(np.abs(new - u)))
            u = new
            if step < self.tolerance:
                return PredictiveResult(u, k, True, saturated, step)
        return PredictiveResult(u, self.max_iterations, False, saturated, step)

    def solve_affine(self, x: np.ndarray, ref: ReferenceSample) -> PredictiveResult:
        """Closed-form minimiser of Eq. 9 for g2 = B2(x) u (Eqs. 11-12), then clipped to the bounds.

        With R = 0 this is Eq. 11 with P of Eq. 12; with R > 0 the same stationarity condition gains
        R on the left and R r* on the right. ``saturated`` flags the controls the bounds changed (the
        closed form itself ignores the bounds, as the paper says).
        """
        s, d = self.system, self.delta
        if s.B2 is None:
            raise InputError("solve_affine needs a control-affine system (PredictiveSystem.B2)")
        x = np.asarray(x, float)
        B = np.atleast_2d(np.asarray(s.B2(x), float))
        zero = np.zeros(s.m)
        e1_0, e2_0 = self.predicted_errors(x, ref, zero)  # the part of Eqs. 7-8 without u
        F12B = s.jac_f1(x)[:, s.n1 :] @ B
        # d e1/du = delta^2/2 F12 B and d e2/du = delta B: J is quadratic in u.
        A1 = 0.5 * d * d * F12B
        A2 = d * B
        H = A1.T @ self.Q1 @ A1 + A2.T @ self.Q2 @ A2 + self.R
        g = A1.T @ self.Q1 @ e1_0 + A2.T @ self.Q2 @ e2_0 - self.R @ ref.r
        u = -np.linalg.solve(H, g)
        saturated = (u < self.lower) | (u > self.upper)
        return PredictiveResult(np.clip(u, self.lower, self.upper), 1, True, saturated, 0.0)
