"""The terrain-following predictive control law (Sec. III-IV, Eqs. 47-52; NOTES.md restatement).

At each evaluation the law predicts the tracking errors one horizon delta ahead (Eqs. 7-8 specialised
to h, V, gamma):

    e_h = dh + delta (tan g - tan g*) + delta^2 / 2 (f_g(x, u) / cos^2 g - g*' / cos^2 g*)
    e_V = dV + delta (f_V(x, u) - V*')
    e_g = dg + delta (f_g(x, u) - g*')

and makes J of Eq. 9 stationary in u = (eta, alpha), which gives the implicit law u = rho(u) (Eq. 13):

    eta   = eta*   - delta / R1 (P G21 + Q_V G11 e_V + Q_g G21 e_g)
    alpha = alpha* - delta / R2 (P G22 + Q_V G12 e_V + Q_g G22 e_g),   P = delta Q_h e_h / (2 cos^2 g)

with the sensitivities G = d(f_V, f_g)/d(eta, alpha) of Eqs. 50-51. It is solved by the fixed-point
iteration u_k = sat(rho(u_{k-1})) of Eqs. 15-16. The paper's Eqs. 47-48 are garbled in the source; the
restatement is checked to 1e-12 against the general machinery of :mod:`tf_core.predictive`.

One flight (Python floats) and a batch of flights (numpy arrays, any broadcast shape) share rho and the
rules of a step (:func:`_saturated_step`); in a batch the iteration runs until every flight has
converged or hit the cap, converged flights holding their value.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import NamedTuple

import numpy as np

from .aircraft import Aircraft, StateTerms
from .dynamics import control_sensitivities, specific_forces
from .elementary import MATH_OPS, clip_float, ops_for
from .errors import InputError
from .held_ops import HeldOps
from .parameters import LAW, SCHEDULED_WEIGHTS, check_all
from .reference import ReferencePoint


def error_shifted_reference(ref: ReferencePoint, delta: float, de_h, de_v, de_g) -> ReferencePoint:
    """``ref`` shifted so that the law's predicted errors (e_h, e_V, e_gamma) gain exactly
    ``(de_h, de_v, de_g)`` (floats, or arrays over a batch of flights)."""
    cgs = np.cos(ref.gamma) if isinstance(ref.gamma, np.ndarray) else math.cos(ref.gamma)
    # e_g = Δγ + δ(f_γ − γ*'): lowering γ*' by de_g/δ adds de_g; it also moves e_h's ½δ²γ*'/cos²γ* term,
    # which the shift of h* takes back while adding de_h.
    return ref._replace(
        dgamma=ref.dgamma - de_g / delta,
        h=ref.h - de_h + 0.5 * delta * de_g / (cgs * cgs),
        V=ref.V - de_v,
    )


def critical_q_h(delta: float, q_gamma: float) -> float:
    """Q_h giving critical damping of the altitude error dynamics, Eq. 38: 2 (sqrt 2 - 1) Q_g / delta^2."""
    return 2.0 * (math.sqrt(2.0) - 1.0) * q_gamma / (delta * delta)


@dataclass(frozen=True)
class LawParameters:
    """Controller parameters (Eq. 52 defaults). Horizon and weights are dimensionless.

    Parameters
    ----------
    delta : float
        Prediction horizon in X (0.005, about 193 ft).
    q_h, q_v, q_gamma : float
        Weights Q_h (Q_1) and Q_V, Q_gamma (Q_2 = diag{Q_V, Q_gamma}) of Eq. 9.
    r_eta, r_alpha : float
        Control weights R = diag{R1, R2} (> 0: the law is nonlinear in u, Sec. II).
    tolerance : float
        Fixed-point tolerance on both controls (eta, and alpha in rad), Eq. 16 (paper: 1e-4).
    max_iterations : int
        Iteration cap; a solve that reaches it returns its last iterate flagged not converged.
    bias_time_constant_s : float
        Time constant of the model-error estimate, s (:mod:`tf_core.model_error_aware`, applied by
        :class:`~tf_core.simulation.ControllerCore`); 0, the default, is the paper's law.
    schedule_near_ft, schedule_far_ft : float
        Gain schedule on the altitude error |h - h*|, ft (:mod:`tf_core.schedule`, applied by
        :class:`~tf_core.simulation.ControllerCore`): the weights above up to ``schedule_near_ft``,
        the ``far_*`` weights from ``schedule_far_ft`` on, the two commands blended between.
        ``schedule_far_ft`` = 0, the default, is no schedule (the paper's law).
    far_delta, far_q_h, far_q_v, far_q_gamma, far_r_eta, far_r_alpha : float
        The far weights of the schedule (ranges those of the weights above).
    """

    delta: float = LAW["delta"].default
    q_h: float = LAW["q_h"].default
    q_v: float = LAW["q_v"].default
    q_gamma: float = LAW["q_gamma"].default
    r_eta: float = LAW["r_eta"].default
    r_alpha: float = LAW["r_alpha"].default
    tolerance: float = LAW["tolerance"].default
    max_iterations: int = LAW["max_iterations"].default
    bias_time_constant_s: float = LAW["bias_time_constant_s"].default
    schedule_near_ft: float = LAW["schedule_near_ft"].default
    schedule_far_ft: float = LAW["schedule_far_ft"].default
    far_delta: float = LAW["far_delta"].default
    far_q_h: float = LAW["far_q_h"].default
    far_q_v: float = LAW["far_q_v"].default
    far_q_gamma: float = LAW["far_q_gamma"].default
    far_r_eta: float = LAW["far_r_eta"].default
    far_r_alpha: float = LAW["far_r_alpha"].default

    def __post_init__(self) -> None:
        check_all(self, LAW, "controller")  # defaults and ranges: tf_core.parameters.LAW
        if self.scheduled and not self.schedule_near_ft < self.schedule_far_ft:
            raise InputError(
                f"controller schedule_near_ft = {self.schedule_near_ft!r}, schedule_far_ft = "
                f"{self.schedule_far_ft!r}: a gain schedule needs schedule_near_ft < schedule_far_ft "
                "(schedule_far_ft = 0: no schedule)"
            )

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def scheduled(self) -> bool:
        """Whether the law flies a gain schedule (:mod:`tf_core.schedule`)."""
        return self.schedule_far_ft > 0.0

    @property
    def sampled_only(self) -> str | None:
        """Why these parameters need a sampled controller (a state history, or two solves blended),
        or None: paper mode, which solves the law alone at every RK4 stage, can fly them."""
        if self.bias_time_constant_s > 0.0:
            return f"bias_time_constant_s = {self.bias_time_constant_s!r}: the model-error estimate"
        if self.scheduled:
            return f"schedule_far_ft = {self.schedule_far_ft!r}: the gain schedule"
        return None

    def far(self) -> LawParameters:
        """The law of the schedule's far weights (the same tolerance, cap and estimate; no schedule)."""
        far = {k: getattr(self, f"far_{k}") for k in SCHEDULED_WEIGHTS}
        return replace(self, **far, schedule_near_ft=0.0, schedule_far_ft=0.0)


class LawResult(NamedTuple):
    """One solve of the law (floats, or arrays over a batch of flights)."""

    eta: float | np.ndarray
    """Throttle command, dimensionless in [eta_min, eta_max]."""
    alpha: float | np.ndarray
    """Angle-of-attack command, rad, in [alpha_min, alpha_max]."""
    iterations: int | np.ndarray
    """Fixed-point iterations used (Eq. 16)."""
    converged: bool | np.ndarray
    """Both controls changed by less than the tolerance in the last iteration."""
    eta_saturated: bool | np.ndarray
    """rho(u) asked for a throttle outside its bounds (Eq. 14), so eta is on a bound."""
    alpha_saturated: bool | np.ndarray
    """Likewise for alpha."""


class PredictedErrors(NamedTuple):
    """Predicted errors one horizon ahead (dimensionless; gamma in rad)."""

    e_h: float | np.ndarray
    e_v: float | np.ndarray
    e_gamma: float | np.ndarray


def _as_shape(v, shape) -> np.ndarray:
    """``v`` as a float array of ``shape`` (itself when it is one already)."""
    if isinstance(v, np.ndarray) and v.shape == shape:
        return v
    return np.broadcast_to(np.asarray(v, float), shape)


def _saturated_step(e_raw, a_raw, eta, alpha, box, tol, clip, isfinite) -> tuple:
    """The one copy of the rules of a step u_k = sat(rho(u_{k-1})) (Eqs. 14-16), floats or arrays.

    ``(e_raw, a_raw)`` is rho(u_{k-1}), ``(eta, alpha)`` is u_{k-1}, ``box`` the bounds
    ``(eta_min, eta_max, alpha_min, alpha_max)`` (alpha in rad) and ``tol`` the tolerance on both
    controls; ``clip`` and ``isfinite`` are the elementary functions of the argument kind
    (:func:`clip_float` and ``math.isfinite``, or ``np.clip`` and ``np.isfinite``). Returns
    ``(finite, eta_k, alpha_k, small, sat_eta, sat_alpha)``:

    * ``finite``: rho is finite; where it is not, the caller keeps the last iterate and its saturation
      flags and reports the flight not converged (a NaN state is a flag, never an exception);
    * ``eta_k, alpha_k``: rho clipped to the bounds (Eq. 14);
    * ``small``: both controls changed by less than ``tol`` (Eq. 16): converged;
    * ``sat_eta, sat_alpha``: rho asked for a control outside its bounds.
    """
    lo_e, hi_e, lo_a, hi_a = box
    e_new = clip(e_raw, lo_e, hi_e)
    a_new = clip(a_raw, lo_a, hi_a)
    return (
        isfinite(e_raw) & isfinite(a_raw),
        e_new,
        a_new,
        (abs(e_new - eta) < tol) & (abs(a_new - alpha) < tol),
        (e_raw < lo_e) | (e_raw > hi_e),
        (a_raw < lo_a) | (a_raw > hi_a),
    )


class TerrainFollowingLaw:
    """The problem object of the aircraft law: built once from the model and the weights.

    Parameters
    ----------
    aircraft : Aircraft
        The controller's model (nominal; a plant with model error is a different Aircraft).
    params : LawParameters

    Notes
    -----
    State and reference are in the paper's units: h, V, gamma (rad) at the current downrange X;
    the reference point comes from :meth:`ReferenceTable.at`.
    """

    def __init__(self, aircraft: Aircraft, params: LawParameters | None = None) -> None:
        self.aircraft = aircraft
        self.params = params or LawParameters()

    # The map rho of Eq. 13 for this system, shared by the scalar and the batch path.
    def rho(self, terms, h, V, gamma, ref: ReferencePoint, eta, alpha, ops=None):
        """Unsaturated right-hand side of the implicit law at controls (eta, alpha).

        ``ops`` (math or numpy elementary functions) may be given by a caller that knows the argument
        kinds, to skip the type dispatch. Returns (eta_new, alpha_new, PredictedErrors).
        """
        p = self.params
        d = p.delta
        ops = ops or ops_for(h, V, gamma, eta, alpha, ref.h)
        a_t, _, _, ca, sa, cg, sg, along, normal = specific_forces(terms, gamma, eta, alpha, ops)
        cg2 = cg * cg
        v_cg = V * cg
        v2_cg = V * v_cg
        # Eqs. 18-19: dynamics.path_rates' division, written here because v_cg and v2_cg serve
        # Eqs. 50-51 below too (a call to path_rates would redo specific_forces).
        f_v = along / v_cg
        f_g = normal / v2_cg
        cgs = ops.cos(ref.gamma)
        e_h = (
            (h - ref.h)
            + d * (sg / cg - ops.tan(ref.gamma))
            + 0.5 * d * d * (f_g / cg2 - ref.dgamma / (cgs * cgs))
        )
        e_v = (V - ref.V) + d * (f_v - ref.dV)
        e_g = (gamma - ref.gamma) + d * (f_g - ref.dgamma)
        g11, g12, g21, g22 = control_sensitivities(terms, alpha, a_t, ca, sa, v_cg, v2_cg)  # Eqs. 50-51
        P = 0.5 * d * p.q_h * e_h / cg2
        qv_ev = p.q_v * e_v
        qg_eg = p.q_gamma * e_g
        eta_new = ref.eta - d / p.r_eta * (P * g21 + qv_ev * g11 + qg_eg * g21)
        alpha_new = ref.alpha - d / p.r_alpha * (P * g22 + qv_ev * g12 + qg_eg * g22)
        return eta_new, alpha_new, PredictedErrors(e_h, e_v, e_g)

    def solve(self, h, V, gamma, ref: ReferencePoint, warm_start=None) -> LawResult:
        """Solve u = sat(rho(u)) by fixed-point iteration (Eqs. 14-16); never raises on non-convergence.

        Parameters
        ----------
        h, V, gamma : float or ndarray
            Dimensionless altitude, speed (Mach) and flight-path angle (rad) of the plant: floats (one
            flight), arrays of shape (n,) (a batch of flights), or arrays of any broadcast shape (each
            element iterates as a flight of its own).
        ref : ReferencePoint
            Reference at the plant's current X (floats, or arrays broadcasting to the state's shape).
        warm_start : (eta, alpha), optional
            Initial iterate u^0; defaults to the reference control r* (Theorem 1 takes u^0 near r*).

        Returns
        -------
        LawResult

        Notes
        -----
        One flight in floats has its own loop beside the array path, for speed: the same flights
        through the array path (arrays of shape (1,)) took 16-20x as long (case 1's node states,
        the two interleaved in one run, CPU time, on the shared 2-core host). Both loops take the rules
        of a step (saturation, convergence, NaN) from :func:`_saturated_step` and rho takes Eqs. 50-51
        from :func:`tf_core.dynamics.control_sensitivities`; against the former loop that wrote both
        inline, one float solve takes 1.02x as long (1,011 states of case 1, paired rounds) and a
        paper-mode flight of case 1 0.99x, with the same bits.
        """
        ac = self.aircraft
        p = self.params
        terms = ac.state_terms(h, V)
        eta, alpha = (ref.eta, ref.alpha) if warm_start is None else warm_start
        if isinstance(h, np.ndarray) or isinstance(V, np.ndarray):
            return self._solve_batch(terms, h, V, gamma, ref, eta, alpha)
        box = (ac.eta_min, ac.eta_max, ac.alpha_min_rad, ac.alpha_max_rad)
        tol = p.tolerance
        eta, alpha = clip_float(eta, box[0], box[1]), clip_float(alpha, box[2], box[3])
        sat_e = sat_a = False
        for k in range(1, p.max_iterations + 1):
            e_raw, a_raw, _ = self.rho(terms, h, V, gamma, ref, eta, alpha, MATH_OPS)
            finite, e_new, a_new, small, se, sa = _saturated_step(
                e_raw, a_raw, eta, alpha, box, tol, clip_float, math.isfinite
            )
            if not finite:  # keep the last iterate and its flags, report failure
                return LawResult(eta, alpha, k, False, sat_e, sat_a)
            eta, alpha, sat_e, sat_a = e_new, a_new, se, sa
            if small:
                return LawResult(eta, alpha, k, True, sat_e, sat_a)
        return LawResult(eta, alpha, p.max_iterations, False, sat_e, sat_a)

    def _solve_batch(self, terms, h, V, gamma, ref, eta, alpha) -> LawResult:
        # Each flight iterates as it would alone (the scalar loop above, elementwise). A flight that
        # has converged or failed holds its values; once a third of the flights still iterating have
        # stopped, the iteration goes on with the others only (rho evaluated on fewer flights; most
        # converge in one or two iterations, a few in a transient take ten or more).
        ac = self.aircraft
        p = self.params
        shape = np.broadcast(h, V, gamma).shape
        if len(shape) != 1:
            # Any other broadcast shape (0-d, a grid of states): its elements as a batch of flights,
            # the results in that shape again. Elementwise the same arithmetic, so the same bits as
            # every element iterating in place (test_batch_speed.py).
            n = math.prod(shape)

            def flat(v):
                return _as_shape(v, shape).reshape(n)

            res = self._solve_batch(
                StateTerms(*(flat(v) for v in terms)),
                flat(h),
                flat(V),
                flat(gamma),
                ReferencePoint(*(flat(v) for v in ref)),
                flat(eta),
                flat(alpha),
            )
            return LawResult(*(v.reshape(shape) for v in res))
        h, V, gamma = (_as_shape(v, shape) for v in (h, V, gamma))
        t_ = StateTerms(*(_as_shape(v, shape) for v in terms))
        r_ = ReferencePoint(*(_as_shape(v, shape) for v in ref))
        box = (ac.eta_min, ac.eta_max, ac.alpha_min_rad, ac.alpha_max_rad)
        e_ = np.clip(_as_shape(eta, shape), box[0], box[1])
        a_ = np.clip(_as_shape(alpha, shape), box[2], box[3])
        h_, v_, g_ = h, V, gamma
        out = None  # full-size results, once the iteration has left some flights behind
        idx = None  # indices (into the batch) of the flights iterated (None: all of them)
        live = None  # of those, the ones still iterating (None: all)
        it_ = conv_ = se_ = sa_ = None
        # the state's and the reference's gamma are the same in every iteration: their trig once
        ops = HeldOps(g_, r_.gamma)
        for k in range(1, p.max_iterations + 1):
            e_raw, a_raw, _ = self.rho(t_, h_, v_, g_, r_, e_, a_, ops)
            finite, e_new, a_new, small, se, sa = _saturated_step(
                e_raw, a_raw, e_, a_, box, p.tolerance, np.clip, np.isfinite
            )
            # a failed flight (not finite) keeps its last iterate and its flags, reported not converged
            upd = finite if live is None else finite & live
            if it_ is None:
                it_ = np.full(len(e_), k)
                conv_ = upd & small
                se_ = upd & se
                sa_ = upd & sa
            else:
                it_ = np.where(live, k, it_) if live is not None else np.full(len(e_), k)
                conv_ = conv_ | (upd & small)
                se_ = np.where(upd, se, se_)
                sa_ = np.where(upd, sa, sa_)
            e_ = np.where(upd, e_new, e_)
            a_ = np.where(upd, a_new, a_)
            stop = ~finite | small
            live = ~stop if live is None else live & ~stop
            n_live = int(np.count_nonzero(live))
            if n_live == 0:
                break
            if n_live <= (2 * len(live)) // 3:
                # leave the stopped flights behind: their values go to the full-size results
                if out is None:
                    out = [np.empty(shape), np.empty(shape), np.zeros(shape, int)] + [
                        np.zeros(shape, bool) for _ in range(3)
                    ]
                sel = slice(None) if idx is None else idx
                for o, v in zip(out, (e_, a_, it_, conv_, se_, sa_), strict=True):
                    o[sel] = v
                idx = np.nonzero(live)[0] if idx is None else idx[live]
                t_ = StateTerms(*(v[live] for v in t_))
                r_ = ReferencePoint(*(v[live] for v in r_))
                h_, v_, g_ = h_[live], v_[live], g_[live]
                e_, a_, it_, conv_, se_, sa_ = (v[live] for v in (e_, a_, it_, conv_, se_, sa_))
                live = None
                ops = HeldOps(g_, r_.gamma)
        if out is None:
            return LawResult(e_, a_, it_, conv_, se_, sa_)
        for o, v in zip(out, (e_, a_, it_, conv_, se_, sa_), strict=True):
            o[idx] = v
        return LawResult(*out)

    def predicted_errors(self, h, V, gamma, ref: ReferencePoint, eta, alpha) -> PredictedErrors:
        """(e_h, e_V, e_gamma) one horizon ahead at controls (eta, alpha)."""
        terms = self.aircraft.state_terms(h, V)
        return self.rho(terms, h, V, gamma, ref, eta, alpha)[2]
