"""Terrain-following reference trajectory by inverse dynamics (Sec. III, Eqs. 24-27, 45-46).

The reference follows the terrain-plus-clearance F(X) exactly (NOTES.md, "Reference trajectory"):

* h*(X) = F(X) and gamma*(X) = atan(F'(X)), so Eq. 17 holds identically;
* gamma*'(X) = F''(X) / (1 + F'(X)^2); given V, the angle of attack alpha* that makes Eq. 19 give
  gamma*' solves ``A_T sin(alpha) + A_L(alpha) = cos(gamma) (1 + V^2 gamma*')`` (Newton);
* V*(X) then follows from Eq. 18, a scalar ODE in X, integrated by RK4.

With h = F imposed, the second term of the cost of Eq. 27 vanishes and J = phi * tau_f (the
dimensionless flight time), so the time-optimal throttle is bang-bang in the band
[eta_low, eta_high] (Ref. 1). The switching point is found as a crossing of a forward pass from the
initial speed and a backward pass from the final speed (V(x_f) = 1.0 exactly, by construction); every
one-switch structure (high->low, low->high) and every crossing is a candidate, and the one of least J
is kept. :func:`tf_core.reference.check.direct_piecewise_optimum` is the independent check against a direct
optimisation.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from ..aircraft import Aircraft
from ..dynamics import dtau_dx, path_rates
from ..elementary import ops_for
from ..errors import InputError, TrajectoryError
from ..numerics import cubic_hermite
from ..parameters import REFERENCE
from ..terrain import Terrain
from ..units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS, TIME_SCALE_S, ft_to_dimensionless
from .problem import ReferenceProblem
from .table import ReferenceTable


def trim_alpha(terms, V, gamma, gamma_rate, eta, alpha0=0.0, tol=1e-14, max_iter=30):
    """Angle of attack that makes Eq. 19 produce ``gamma' = gamma_rate`` (rad), by Newton.

    Solves ``A_T sin(alpha) + A_L(alpha) = cos(gamma) (1 + V^2 gamma_rate)`` with
    ``A_T = eta A_Tmax`` and ``A_L = (qS/W) C_Lalpha alpha``. The left side is increasing in alpha on
    |alpha| < pi/2 for these data, so Newton from a nearby guess converges in a few steps.
    Floats or arrays (then iterated until every element has converged).
    """
    ops = ops_for(V, gamma, gamma_rate, eta, alpha0)
    a_t = eta * terms.a_tmax
    lift_slope = terms.qs_w * terms.cl_alpha
    target = ops.cos(gamma) * (1.0 + V * V * gamma_rate)
    alpha = alpha0 * 1.0
    for _ in range(max_iter):
        step = (a_t * ops.sin(alpha) + lift_slope * alpha - target) / (a_t * ops.cos(alpha) + lift_slope)
        alpha = alpha - step
        if (np.max(np.abs(step)) if isinstance(step, np.ndarray) else abs(step)) < tol:
            return alpha
    raise TrajectoryError(f"angle-of-attack trim did not converge in {max_iter} Newton steps (V={V!r})")


class _Pass(NamedTuple):
    """One RK4 pass of Eq. 18 along the terrain, in integration order."""

    X: np.ndarray
    V: np.ndarray
    tau: np.ndarray  # dimensionless time since the pass start, signed like the pass direction
    alpha: np.ndarray
    dV: np.ndarray


@dataclass(frozen=True)
class Candidate:
    """One feasible bang-bang structure found by :class:`ReferenceGenerator`."""

    levels: tuple[float, float]
    """Throttle before and after the switch."""
    switch_X: float
    """Switch point, dimensionless X."""
    flight_time_s: float
    cost_J: float
    """Eq. 27 (= phi * tau_f with h = F)."""


GENERATION_BYTES_PER_STEP = 1800
"""Peak memory of :meth:`ReferenceGenerator.generate` per RK4 step, bytes (measured: 2.9 GB resident
for the 1.68 million steps of step = 1e-6 on the default terrain; 15 MB traced for 16,825 steps)."""
GENERATION_MEMORY_LIMIT_BYTES = 1 << 30
"""Largest estimated peak memory a generation may need, bytes (also at most half the machine's)."""


def _check_memory(n_steps: int, step: float, x_final: float) -> None:
    """Refuse a step so fine that the generation would need more memory than allowed (before starting)."""
    limit = GENERATION_MEMORY_LIMIT_BYTES
    try:
        limit = min(limit, os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)
    except (ValueError, OSError, AttributeError):
        pass
    need = (n_steps + 1) * GENERATION_BYTES_PER_STEP
    if need > limit:
        finest = x_final * GENERATION_BYTES_PER_STEP / limit
        raise InputError(
            f"reference step = {step:g}: {n_steps:,} RK4 steps would need about {need / 1e9:.1f} GB of "
            f"memory (limit {limit / 1e9:.1f} GB); allowed range [{finest:.2g}, {REFERENCE['step'].hi:g}] "
            "(dimensionless X)"
        )


class ReferenceGenerator:
    """Inverse-dynamics reference generation (a problem object: set up once, then :meth:`generate`).

    Parameters
    ----------
    aircraft : Aircraft
    terrain : Terrain
        Gives F, F', F'' in dimensionless units (``terrain.profile(X)``).
    problem : ReferenceProblem
    """

    def __init__(self, aircraft: Aircraft, terrain: Terrain, problem: ReferenceProblem | None = None) -> None:
        self.aircraft = aircraft
        self.terrain = terrain
        self.problem = (problem or ReferenceProblem()).resolved(terrain)
        p = self.problem
        self.x_final = ft_to_dimensionless(terrain.x_final_ft)
        self.n_steps = max(1, math.ceil(self.x_final / p.step - 1e-9))
        _check_memory(self.n_steps, p.step, self.x_final)
        self.nodes = np.linspace(0.0, self.x_final, self.n_steps + 1)
        self.V0 = p.initial_speed_fps / SPEED_OF_SOUND_FTPS
        self.Vf = p.final_speed_fps / SPEED_OF_SOUND_FTPS

    # -- integration --------------------------------------------------------------------------------
    def _terrain_at(self, X: np.ndarray):
        F, FX, FXX = self.terrain.profile(X)
        return F, np.arctan(FX), FXX / (1.0 + FX * FX)

    def _rate(self, h, gamma, gamma_rate, V, eta, alpha_guess):
        """(V', alpha, tau') at one point of the terrain for speed V (Eqs. 18-19 inverted)."""
        terms = self.aircraft.state_terms(h, V)
        alpha = trim_alpha(terms, V, gamma, gamma_rate, eta, alpha_guess)
        f_v, _ = path_rates(terms, V, gamma, eta, alpha)
        return f_v, alpha, dtau_dx(V, gamma)

    def _integrate(self, X: np.ndarray, V_start: float, eta: float) -> _Pass:
        """RK4 of (V, tau) over the nodes ``X`` (increasing or decreasing), throttle ``eta``.

        :func:`tf_core.numerics.rk4_step` unrolled by hand (the same operations in the same order, so
        the same bits): the generation's passes take tens of thousands of these steps, and the generic
        step with its stage closure measured 1.25x the time of this loop (2,000 steps, interleaved, one
        run).
        """
        n = len(X)
        F, gam, grate = self._terrain_at(X)
        Xm = 0.5 * (X[:-1] + X[1:])
        Fm, gamm, gratem = self._terrain_at(Xm)
        F, gam, grate = F.tolist(), gam.tolist(), grate.tolist()
        Fm, gamm, gratem = Fm.tolist(), gamm.tolist(), gratem.tolist()
        xs = X.tolist()
        V_out = [0.0] * n
        tau_out = [0.0] * n
        a_out = [0.0] * n
        dv_out = [0.0] * n
        rate = self._rate
        V, tau, alpha = V_start, 0.0, 0.0
        for k in range(n - 1):
            s = xs[k + 1] - xs[k]
            k1v, alpha, k1t = rate(F[k], gam[k], grate[k], V, eta, alpha)
            V_out[k], tau_out[k], a_out[k], dv_out[k] = V, tau, alpha, k1v
            # the trim of each stage starts from the previous stage's (the midpoint's for the end)
            k2v, a2, k2t = rate(Fm[k], gamm[k], gratem[k], V + 0.5 * s * k1v, eta, alpha)
            k3v, _, k3t = rate(Fm[k], gamm[k], gratem[k], V + 0.5 * s * k2v, eta, a2)
            k4v, _, k4t = rate(F[k + 1], gam[k + 1], grate[k + 1], V + s * k3v, eta, a2)
            V += s / 6.0 * (k1v + 2.0 * (k2v + k3v) + k4v)
            tau += s / 6.0 * (k1t + 2.0 * (k2t + k3t) + k4t)
            if not (V > 0.0 and math.isfinite(V)):
                raise TrajectoryError(f"reference speed became {V!r} at X = {xs[k + 1]:.6f} with eta = {eta}")
        k1v, alpha, _ = rate(F[-1], gam[-1], grate[-1], V, eta, alpha)
        V_out[-1], tau_out[-1], a_out[-1], dv_out[-1] = V, tau, alpha, k1v
        return _Pass(X, np.array(V_out), np.array(tau_out), np.array(a_out), np.array(dv_out))

    # -- search ---------------------------------------------------------------------------------------
    def _crossings(self, fwd: _Pass, bwd_rev: _Pass) -> list[float]:
        """X where the forward and backward speed curves cross (cubic Hermite root on each segment)."""
        d = fwd.V - bwd_rev.V
        dd = fwd.dV - bwd_rev.dV
        roots = []
        X = fwd.X
        idx = np.nonzero(np.sign(d[:-1]) * np.sign(d[1:]) <= 0.0)[0]
        for k in idx.tolist():
            if d[k] == 0.0 and k > 0 and d[k - 1] == 0.0:
                continue
            h0 = X[k + 1] - X[k]
            lo, hi = 0.0, 1.0
            f_lo = d[k]
            for _ in range(60):  # bisection on the Hermite difference: robust and plenty fast
                mid = 0.5 * (lo + hi)
                f_mid = cubic_hermite(mid, h0, d[k], dd[k], d[k + 1], dd[k + 1])
                if (f_mid <= 0.0) == (f_lo <= 0.0):
                    lo, f_lo = mid, f_mid
                else:
                    hi = mid
            roots.append(X[k] + 0.5 * (lo + hi) * h0)
        return sorted(set(roots))

    def candidates(self, nodes: np.ndarray | None = None) -> tuple[list[Candidate], dict]:
        """All one-switch bang-bang trajectories that meet both speed boundary conditions.

        Each structure (high->low and low->high) is a forward pass from V(0) with the first level and
        a backward pass from V(x_f) with the second; every crossing of the two speed curves is a
        switching point that meets both boundary conditions. ``nodes`` defaults to the fine grid.
        """
        p = self.problem
        nodes = self.nodes if nodes is None else nodes
        fwd = {eta: self._integrate(nodes, self.V0, eta) for eta in (p.eta_high, p.eta_low)}
        bwd = {eta: self._backward(nodes, eta) for eta in (p.eta_high, p.eta_low)}
        result = []
        for first, second in ((p.eta_high, p.eta_low), (p.eta_low, p.eta_high)):
            for xs in self._crossings(fwd[first], bwd[second]):
                table = self._assemble(fwd[first], bwd[second], first, second, xs)
                result.append(
                    Candidate(
                        (first, second), xs, table.flight_time_s, p.phi * table.flight_time_s / TIME_SCALE_S
                    )
                )
        return result, {"forward": fwd, "backward": bwd}

    def _backward(self, nodes: np.ndarray, eta: float) -> _Pass:
        b = self._integrate(nodes[::-1], self.Vf, eta)
        return _Pass(*(np.asarray(c)[::-1] for c in b))

    def _refine(self, coarse: Candidate, coarse_step: float) -> tuple[_Pass, _Pass, float]:
        """Fine passes around a coarse switch estimate, and the fine switch point."""
        first, second = coarse.levels
        nodes = self.nodes
        margin = 5.0 * coarse_step
        k_hi = int(min(len(nodes) - 1, np.searchsorted(nodes, coarse.switch_X + margin)))
        k_lo = int(max(0, np.searchsorted(nodes, coarse.switch_X - margin) - 1))
        f = self._integrate(nodes[: k_hi + 1], self.V0, first)
        b = self._backward(nodes[k_lo:], second)
        nan = np.full(len(nodes), np.nan)

        def widen(part: _Pass, sl: slice) -> _Pass:
            cols = []
            for c in part[1:]:
                full = nan.copy()
                full[sl] = c
                cols.append(full)
            return _Pass(nodes, *cols)

        fwd = widen(f, slice(0, k_hi + 1))
        bwd = widen(b, slice(k_lo, len(nodes)))
        overlap = slice(k_lo, k_hi + 1)
        local = self._crossings(_Pass(*(c[overlap] for c in fwd)), _Pass(*(c[overlap] for c in bwd)))
        if not local:
            raise TrajectoryError("switch point lost between the coarse and the fine pass; reduce step")
        xs = min(local, key=lambda x: abs(x - coarse.switch_X))
        return fwd, bwd, xs

    def _assemble(self, fwd: _Pass, bwd: _Pass, first: float, second: float, xs: float) -> ReferenceTable:
        X = fwd.X
        k = int(np.searchsorted(X, xs, side="right") - 1)
        k = min(max(k, 0), len(X) - 2)
        # partial RK4 steps to land exactly on the switch from both sides
        left = self._integrate(np.array([X[k], xs]), float(fwd.V[k]), first) if xs > X[k] else None
        right = (
            self._integrate(np.array([X[k + 1], xs]), float(bwd.V[k + 1]), second) if xs < X[k + 1] else None
        )
        V_left = float(left.V[-1]) if left else float(fwd.V[k])
        V_right = float(right.V[-1]) if right else float(bwd.V[k + 1])
        F_s, gam_s, grate_s = (float(c[0]) for c in self._terrain_at(np.array([xs])))
        dv_l, alpha_l, _ = self._rate(F_s, gam_s, grate_s, V_left, first, float(fwd.alpha[k]))
        dv_r, alpha_r, _ = self._rate(F_s, gam_s, grate_s, V_right, second, float(fwd.alpha[k]))
        tau_sw = float(fwd.tau[k]) + (float(left.tau[-1]) if left else 0.0)
        # backward pass tau runs negative from x_f; shift so it continues from the switch
        tau_b_at_sw = float(bwd.tau[k + 1]) + (float(right.tau[-1]) if right else 0.0)
        iL = slice(0, k + 1) if xs > X[k] else slice(0, k)
        iR = slice(k + 1, len(X)) if xs < X[k + 1] else slice(k + 2, len(X))
        cols_X = np.concatenate([X[iL], [xs, xs], X[iR]])
        V = np.concatenate([fwd.V[iL], [V_left, V_right], bwd.V[iR]])
        tau = np.concatenate([fwd.tau[iL], [tau_sw, tau_sw], tau_sw + (bwd.tau[iR] - tau_b_at_sw)])
        alpha = np.concatenate([fwd.alpha[iL], [alpha_l, alpha_r], bwd.alpha[iR]])
        dV = np.concatenate([fwd.dV[iL], [dv_l, dv_r], bwd.dV[iR]])
        eta = np.concatenate([np.full(len(X[iL]) + 1, first), np.full(len(X[iR]) + 1, second)])
        F, gam, grate = self._terrain_at(cols_X)
        return ReferenceTable(cols_X, tau * TIME_SCALE_S, F, V, gam, eta, alpha, dV, grate)

    def generate(self) -> ReferenceTable:
        """The least-J one-switch reference; raises :class:`TrajectoryError` if none is feasible.

        The structures are compared on a grid ten times coarser (J to about 1e-9), then the chosen
        one is recomputed on the fine grid around its switching point.
        """
        p = self.problem
        n_coarse = max(4, math.ceil(self.n_steps / 10))
        coarse_nodes = np.linspace(0.0, self.x_final, n_coarse + 1)
        cands, passes = self.candidates(coarse_nodes)
        if not cands:
            raise TrajectoryError(self._no_switch_message(passes["forward"]))
        best = min(cands, key=lambda c: c.cost_J)
        fwd, bwd, xs = self._refine(best, self.x_final / n_coarse)
        table = self._assemble(fwd, bwd, best.levels[0], best.levels[1], xs)
        alpha_lo, alpha_hi = float(table.alpha.min()), float(table.alpha.max())
        if alpha_lo < self.aircraft.alpha_min_rad or alpha_hi > self.aircraft.alpha_max_rad:
            raise TrajectoryError(
                f"reference alpha* spans [{math.degrees(alpha_lo):.3f}, {math.degrees(alpha_hi):.3f}] deg, "
                f"outside the bounds [{math.degrees(self.aircraft.alpha_min_rad):g}, "
                f"{math.degrees(self.aircraft.alpha_max_rad):g}] deg (Eq. 43)"
            )
        metadata = {
            "flight_time_s": table.flight_time_s,
            "cost_J": p.phi * table.flight_time_s / TIME_SCALE_S,
            "switch_points_ft": [xs * LENGTH_SCALE_FT],
            "throttle_levels": list(best.levels),
            "final_mach": float(table.V[-1]),
            "candidates": [
                {
                    "levels": list(c.levels),
                    "switch_ft": c.switch_X * LENGTH_SCALE_FT,
                    "flight_time_s": c.flight_time_s,
                    "cost_J": c.cost_J,
                }
                for c in cands
            ],
            "problem": asdict(p),
        }
        return ReferenceTable(
            table.X,
            table.t_s,
            table.h,
            table.V,
            table.gamma,
            table.eta,
            table.alpha,
            table.dV,
            table.dgamma,
            metadata=metadata,
        )

    def _no_switch_message(self, forward: dict) -> str:
        """Why no one-switch throttle meets v(x_f), and which fields of reference.yaml would fix it."""
        p = self.problem
        where = f"{p.source}: " if p.source else ""
        v_low = float(forward[p.eta_low].V[-1]) * SPEED_OF_SOUND_FTPS
        v_high = float(forward[p.eta_high].V[-1]) * SPEED_OF_SOUND_FTPS
        length = self.terrain.x_final_ft
        head = (
            f"{where}no one-switch bang-bang throttle in the band [{p.eta_low:g}, {p.eta_high:g}] reaches "
            f"final.speed_fps = {p.final_speed_fps:g} ft/s from initial.speed_fps = {p.initial_speed_fps:g} "
            f"ft/s over this {length:.0f} ft terrain: eta_low throughout ends at {v_low:.1f} ft/s, eta_high "
            f"throughout at {v_high:.1f} ft/s. "
        )
        if v_low > p.final_speed_fps:
            return head + (
                f"Even the low throttle arrives too fast: lower throttle_band.eta_low, or raise "
                f"final.speed_fps to at least {v_low:.1f} ft/s (or fly a shorter terrain x_final_ft)"
            )
        if v_high < p.final_speed_fps:
            return head + (
                f"Even the high throttle arrives too slow: raise throttle_band.eta_high, or lower "
                f"final.speed_fps to at most {v_high:.1f} ft/s (or fly a longer terrain x_final_ft)"
            )
        return head + "Adjust throttle_band.eta_low/eta_high or final.speed_fps"
