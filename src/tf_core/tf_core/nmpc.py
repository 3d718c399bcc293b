"""A constrained NMPC tracking controller: the peer most engineers would pick instead of the paper's law.

Not in the paper. The paper argues that its law handles the control limits "conveniently" with
"minimal computation"; this module is the comparison: nonlinear model predictive control with a
numerical optimiser (CasADi), on the *same* point-mass model. The model is not written again here: the
equations of :mod:`tf_core.dynamics` and :mod:`tf_core.aircraft` (Eqs. 17-23, 39-42, the thrust table)
are called with CasADi symbols (:mod:`tf_core.symbolic`), so law, plant and NMPC share every line.

The problem, in the paper's downrange form (independent variable X, state (h, V, gamma), controls
(eta, alpha); everything dimensionless as Eq. 20, angles in rad), over N intervals of length ``step``
starting at the plant's X_0 (so the reference and the terrain are known at every node in advance)::

    min  (1/N) sum_{k=1..N}  q_h (h_k - h*_k)^2 + q_v (V_k - V*_k)^2 + q_g (g_k - g*_k)^2
       + (1/N) sum_{k=0..N-1} r_eta (eta_k - eta*_k)^2 + r_alpha (alpha_k - alpha*_k)^2
       + w_slack sum s_k
    s.t. x_{k+1} = RK4(x_k, u_k, step)               (multiple shooting; Eqs. 17-19, ``substeps`` RK4 steps)
         x_0 = the plant's state
         eta_min <= eta_k <= eta_max, alpha_min <= alpha_k <= alpha_max      (Eqs. 43-44)
         [clearance] h_j + s_j >= ground_j + margin, s_j >= 0, at nodes 1..N and interval midpoints

The clearance constraint is soft with an exact (L1) penalty: while it can be met the penalty is exact and
the solution the hard-constrained one; when it cannot (a state already below the margin, model error)
the solver still returns the least violation instead of failing. The midpoint altitude is the cubic
Hermite interpolant of the nodes (h' = tan gamma, Eq. 17): a pull-out's path dips below both of its
nodes. ``ground_j`` is the highest ground (terrain without its clearance) within a quarter interval of
point j, so the margin holds between the points too.

A solve that fails (solver status, non-finite result) or is late (``time_budget_s``) does not reach the
aircraft: :class:`NmpcController` holds the previous plan's control at the current X (the planned,
constraint-respecting continuation), or the reference control if there is none, and counts it.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import threading
import time
import warnings
from collections import OrderedDict
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from . import parameters
from .aircraft import Aircraft
from .dynamics import downrange_rates
from .errors import InputError
from .numerics import cubic_hermite, rk4_step
from .reference import ReferenceTable
from .terrain import Terrain
from .units import LENGTH_SCALE_FT

SOLVERS = parameters.NMPC_SOLVERS
"""``sqp``: CasADi's sqpmethod with its qrqp active-set QP solver (exact Hessian); ``ipopt``: IPOPT."""

JIT_FLAGS = ["-O0"]
"""C compiler flags of the JIT: -O1 took minutes for the NLP's ~4 MB of C here, -O0 about one."""

JIT_FALLBACK: str | None = None
"""Why the last ``jit=True`` problem of this process runs interpreted (None: it was compiled)."""
_JIT_REPORTED = False

H_SCALE = 1000.0 / LENGTH_SCALE_FT
"""Altitude decision variables are in kft (dimensionless h / H_SCALE), so all unknowns are O(1)."""


@dataclass(frozen=True)
class NmpcParameters:
    """NMPC settings; horizon and weights dimensionless (Eq. 20) like :class:`~tf_core.tf_law.LawParameters`.

    Parameters
    ----------
    horizon_steps : int
        Shooting intervals N.
    step : float
        Interval length in dimensionless downrange X (0.005 is the paper's delta, about 193 ft).
    substeps : int
        RK4 steps per interval in the shooting constraints.
    q_h, q_v, q_gamma : float
        Weights of the altitude, speed and flight-path errors at every node.
    r_eta, r_alpha : float
        Weights of the controls' departure from the reference controls (eta*, alpha*).
    clearance : bool
        Impose h >= ground + ``clearance_margin_ft`` at every node of the horizon.
    clearance_margin_ft : float
        Margin over the ground (the terrain without its set clearance), ft.
    clearance_backoff_ft : float
        Tightening of the planned floor, ft: the plan holds each control over a whole interval and
        integrates it with one RK4 step, while the aircraft's command changes every sample; the flown
        path therefore departs from the planned one by about a foot (case 2 dips 1.1 ft below a
        planned margin without it), and the back-off keeps the *flown* path above the margin.
    slack_weight : float
        Exact-penalty weight on the clearance slack (per dimensionless altitude unit).
    solver : str
        One of :data:`SOLVERS`.
    max_iterations : int
        Solver iteration cap (SQP or interior-point iterations).
    tolerance : float
        Solver tolerance (IPOPT ``tol``; sqpmethod ``tol_du`` and ``tol_pr``).
    jit : bool
        Compile the NLP's functions to C with CasADi's JIT (the system C compiler, ``-O0``: about a
        minute per build here, once per process for each aircraft and settings, :func:`shared_nlp`;
        solves 1.3-1.5x as fast in the README's measurement, NMPC section). The problem is the same;
        without a compiler, or if compiling fails, the problem is built interpreted and
        :data:`JIT_FALLBACK` says why (reported once per process).
    """

    horizon_steps: int = parameters.NMPC["horizon_steps"].default
    step: float = parameters.NMPC["step"].default
    substeps: int = parameters.NMPC["substeps"].default
    q_h: float = parameters.NMPC["q_h"].default
    q_v: float = parameters.NMPC["q_v"].default
    q_gamma: float = parameters.NMPC["q_gamma"].default
    r_eta: float = parameters.NMPC["r_eta"].default
    r_alpha: float = parameters.NMPC["r_alpha"].default
    clearance: bool = parameters.NMPC["clearance"].default
    clearance_margin_ft: float = parameters.NMPC["clearance_margin_ft"].default
    clearance_backoff_ft: float = parameters.NMPC["clearance_backoff_ft"].default
    slack_weight: float = parameters.NMPC["slack_weight"].default
    solver: str = parameters.NMPC["solver"].default
    max_iterations: int = parameters.NMPC["max_iterations"].default
    tolerance: float = parameters.NMPC["tolerance"].default
    jit: bool = parameters.NMPC["jit"].default

    def __post_init__(self) -> None:
        parameters.check_all(self, parameters.NMPC, "nmpc")  # defaults and ranges: tf_core.parameters.NMPC

    @property
    def horizon(self) -> float:
        """Prediction horizon in dimensionless X (N * step)."""
        return self.horizon_steps * self.step

    def as_dict(self) -> dict:
        return asdict(self)


class NmpcPlan(NamedTuple):
    """A solution of the NLP, kept to warm-start the next solve and to hold a command from."""

    X: np.ndarray
    """Node positions X_0 + k step, shape (N + 1,)."""
    states: np.ndarray
    """(h, V, gamma) at the nodes, shape (N + 1, 3), dimensionless/rad."""
    controls: np.ndarray
    """(eta, alpha) on the intervals, shape (N, 2)."""
    slack: np.ndarray
    """Clearance slack at the 2N clearance points (midpoints and nodes), dimensionless altitude; empty
    without the constraint."""
    lam_x: np.ndarray
    lam_g: np.ndarray


class NmpcSolution(NamedTuple):
    """One call of :meth:`NmpcProblem.solve`."""

    success: bool
    """The solver reported success and the result is finite."""
    eta: float
    alpha: float
    """First control of the plan (the command), dimensionless and rad; only meaningful with ``success``."""
    iterations: int
    status: str
    """The solver's return status."""
    solve_time_s: float
    """Wall time of the solver call (building the parameters and warm start included)."""
    plan: NmpcPlan
    cost: float
    max_slack_ft: float
    """Largest clearance violation the plan accepts, ft (0 when the constraint is met or off)."""


class NmpcProblem:
    """The NMPC's NLP from the core's model (its solver built once per process, :func:`shared_nlp`);
    :meth:`solve` per control sample.

    Parameters
    ----------
    aircraft : Aircraft
        The controller's (nominal) model.
    params : NmpcParameters
    terrain : Terrain, optional
        Needed with ``params.clearance`` (the ground of the constraint).
    """

    def __init__(
        self, aircraft: Aircraft, params: NmpcParameters | None = None, terrain: Terrain | None = None
    ):
        import casadi

        self.aircraft = aircraft
        self.params = p = params or NmpcParameters()
        self.terrain = terrain
        if p.clearance and terrain is None:
            raise InputError("nmpc clearance = true needs a terrain (the ground of the constraint)")
        n = p.horizon_steps
        n_eq = 3 * (n + 1)
        n_slack = 2 * n if p.clearance else 0
        # Built once per process for each (model, settings), not per problem: see shared_nlp().
        nlp = shared_nlp(aircraft, p)
        self._solver, self.jit_active, self._n_w, self._n_g = nlp.solver, nlp.jit_active, nlp.n_w, nlp.n_g
        self._solver_lock = nlp.lock
        # Bounds: controls (Eqs. 43-44), a state box keeping the model meaningful (V > 0, |gamma| < 80 deg).
        lbw, ubw = [], []
        big = 1e3
        z_lo, z_hi = [-big, 0.05, -1.4], [big, 5.0, 1.4]
        for _ in range(n):
            lbw += z_lo + [aircraft.eta_min, aircraft.alpha_min_rad]
            ubw += z_hi + [aircraft.eta_max, aircraft.alpha_max_rad]
        lbw += z_lo
        ubw += z_hi
        lbw += [0.0] * n_slack
        ubw += [math.inf] * n_slack
        self._lbw, self._ubw = np.array(lbw), np.array(ubw)
        self._lbg = np.zeros(self._n_g)
        self._ubg = np.zeros(self._n_g)
        self._ubg[n_eq:] = math.inf
        # The bounds never change: converted to CasADi's matrices once, not on every solve.
        self._bounds = {
            k: casadi.DM(v)
            for k, v in (("lbx", self._lbw), ("ubx", self._ubw), ("lbg", self._lbg), ("ubg", self._ubg))
        }
        self._offsets = np.arange(n + 1) * p.step
        # Ground samples within half an interval of each node, for the floor.
        self._clearance_offsets = np.arange(1, 2 * n + 1) * (0.5 * p.step)
        # Ground samples within a quarter interval of each clearance point, for its floor.
        self._floor_offsets = self._clearance_offsets[:, None] + np.linspace(-0.25, 0.25, 5)[None, :] * p.step

    # --- per solve ------------------------------------------------------------------------------------

    def reference_at(self, reference: ReferenceTable, X0: float):
        """Node positions, reference states (3, N) at nodes X_0 + k step (k = 1..N), controls (2, N)."""
        xs = X0 + self._offsets
        # Point by point: for the horizon's 20 points the table's scalar look-up is cheaper than its
        # array path, whose hundred-odd numpy calls cost microseconds each (2026-12-17, quiet host:
        # 261-323 us against 377-557 us in three timeit rounds).
        at = reference.at
        nodes = np.array([at(x)[:3] for x in xs[1:].tolist()])  # h, V, gamma
        z_ref = nodes.T.copy()
        z_ref[0] /= H_SCALE
        # The interval's control: the reference at its midpoint (so an interval that straddles the
        # throttle switch takes the arc it mostly lies on).
        u_ref = np.array([at(x)[3:5] for x in (0.5 * (xs[:-1] + xs[1:])).tolist()]).T
        return xs, z_ref, u_ref

    def floor(self, X0: float) -> np.ndarray:
        """Altitude floor ground + margin at the 2N clearance points (interval midpoints and nodes 1..N,
        in X order), in kft (the decision variables' unit)."""
        x_ft = (X0 + self._floor_offsets) * LENGTH_SCALE_FT
        ground_ft = np.asarray(self.terrain.ground_ft(x_ft), float).max(axis=1)
        return (ground_ft + self.params.clearance_margin_ft + self.params.clearance_backoff_ft) / 1000.0

    def initial_guess(self, xs, z0, z_ref, u_ref, warm: NmpcPlan | None):
        """Primal and dual start: the previous plan moved to the new nodes ``xs``, else the reference."""
        n = self.params.horizon_steps
        if warm is None:
            # The reference itself from node 1 on, the measured state at node 0.
            states = np.vstack([z0, z_ref.T])
            controls = u_ref.T.copy()
            slack = np.zeros(2 * n if self.params.clearance else 0)
            return self._pack(states, controls, slack), None, None
        # The previous plan, interpolated at the new node positions (held beyond its end).
        states = np.column_stack([np.interp(xs, warm.X, warm.states[:, j]) for j in range(3)])
        states[:, 0] /= H_SCALE
        states[0] = z0
        xm = warm.X[:-1]
        controls = np.column_stack([np.interp(xs[:-1], xm, warm.controls[:, j]) for j in range(2)])
        if self.params.clearance:
            slack = np.interp(
                xs[0] + self._clearance_offsets, warm.X[0] + self._clearance_offsets, warm.slack
            )
        else:
            slack = np.zeros(0)
        return self._pack(states, controls, slack), warm.lam_x, warm.lam_g

    def _pack(self, states, controls, slack) -> np.ndarray:
        n = self.params.horizon_steps
        w = np.empty(self._n_w)
        body = np.hstack([states[:n], controls]).ravel()
        w[: 5 * n] = body
        w[5 * n : 5 * n + 3] = states[n]
        w[5 * n + 3 :] = slack / H_SCALE
        return w

    def _unpack(self, w: np.ndarray):
        n = self.params.horizon_steps
        body = w[: 5 * n].reshape(n, 5)
        states = np.vstack([body[:, :3], w[5 * n : 5 * n + 3]])
        controls = body[:, 3:].copy()
        slack = w[5 * n + 3 :] * H_SCALE
        states = states.copy()
        states[:, 0] *= H_SCALE
        return states, controls, slack

    def solve(self, state, reference: ReferenceTable, warm_start: NmpcPlan | None = None) -> NmpcSolution:
        """Solve the NLP from ``state`` = (X, h, V, gamma) (dimensionless, rad) against ``reference``.

        Never raises on a solver failure: ``success`` says whether the plan may be flown.
        """
        t0 = time.perf_counter()
        X0, h, V, gamma = (float(v) for v in state[:4])
        z0 = np.array([h / H_SCALE, V, gamma])
        xs, z_ref, u_ref = self.reference_at(reference, X0)
        w0, lam_x, lam_g = self.initial_guess(xs, z0, z_ref, u_ref, warm_start)
        floor = self.floor(X0) if self.params.clearance else np.zeros(0)
        par = np.concatenate([z0, [X0], z_ref.ravel(order="F"), u_ref.ravel(order="F"), floor])
        args = {"x0": w0, "p": par, **self._bounds}
        if lam_x is not None:
            args["lam_x0"] = lam_x
            args["lam_g0"] = lam_g
        with self._solver_lock:  # the solver may be shared (shared_nlp): its stats are of the last call
            out = self._solver(**args)
            stats = self._solver.stats()
        w = np.asarray(out["x"]).ravel()
        states, controls, slack = self._unpack(w)
        finite = bool(np.all(np.isfinite(w)))
        success = bool(stats.get("success", False)) and finite
        plan = NmpcPlan(
            xs, states, controls, slack, np.asarray(out["lam_x"]).ravel(), np.asarray(out["lam_g"]).ravel()
        )
        iterations = int(stats.get("iter_count", -1))
        return NmpcSolution(
            success,
            float(controls[0, 0]),
            float(controls[0, 1]),
            iterations,
            str(stats.get("return_status", "")),
            time.perf_counter() - t0,
            plan,
            float(out["f"]),
            float(slack.max() * LENGTH_SCALE_FT) if slack.size else 0.0,
        )


class _Nlp(NamedTuple):
    """A built NLP: its CasADi solver and sizes (what depends only on the model and the settings)."""

    solver: object
    """The ``casadi.nlpsol`` Function."""
    jit_active: bool
    n_w: int
    """Decision variables."""
    n_g: int
    """Constraint rows."""
    lock: threading.Lock
    """Held around a call and its ``stats()``, so problems sharing the solver on threads get their own."""


NLP_CACHE_SIZE = 8
"""Built NLPs :func:`shared_nlp` keeps per process (the least recently used beyond it are dropped,
freed once no problem holds them): a sweep over NMPC settings must not keep every solver."""

_NLPS: OrderedDict[tuple, _Nlp] = OrderedDict()
_NLPS_LOCK = threading.Lock()
NLP_BUILDS = 0
"""NLPs (CasADi solvers) built in this process; :func:`shared_nlp` builds each problem once."""


def shared_nlp(aircraft: Aircraft, params: NmpcParameters) -> _Nlp:
    """The NLP and solver of ``params`` on ``aircraft``, built on the first call in this process and
    returned again for every later problem with an equal model and settings.

    Why: a campaign builds an :class:`NmpcProblem` for every flight. Building one costs about 1 s
    interpreted (a minute with the JIT, which compiles and loads a new shared library each time),
    and a solver kept alive by anything that outlives the flight holds its memory (about 15 MB each,
    interpreted); ``benchmarks/compare_nmpc.py``'s dask workers held two per flight and grew by about 28 MB
    per flight until dask paused them (README, NMPC section). Keyed on the values that define the NLP: the
    frozen, hashable :class:`~tf_core.aircraft.Aircraft` and the whole :class:`NmpcParameters` (its clearance
    margin and back-off only enter the floors of each solve, so a sweep over them builds again), and with the
    JIT the C compiler it would use (the terrain only enters through the floor parameters of each solve). A
    solve starts from its own x0, multipliers and parameters, so a shared solver gives the results a fresh one
    gives (test_nmpc_memory checks it).
    """
    global NLP_BUILDS
    key = (aircraft, params, _jit_compiler() if params.jit else None)
    with _NLPS_LOCK:
        nlp = _NLPS.get(key)
        if nlp is None:
            nlp = _NLPS[key] = _build_nlp(aircraft, params)
            NLP_BUILDS += 1
            while len(_NLPS) > NLP_CACHE_SIZE:
                _NLPS.popitem(last=False)
        else:
            _NLPS.move_to_end(key)
    return nlp


def _jit_compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def _build_nlp(aircraft: Aircraft, p: NmpcParameters) -> _Nlp:
    """The NLP of ``p`` on ``aircraft``'s model and its CasADi solver (see the module docstring)."""
    import casadi

    n = p.horizon_steps
    sx = casadi.SX

    # One RK4 interval of the core's downrange equations (Eqs. 17-19), in scaled variables.
    z = sx.sym("z", 3)  # (h / H_SCALE, V, gamma)
    u = sx.sym("u", 2)  # (eta, alpha)
    x_pos = sx.sym("X")

    hstep = p.step / p.substeps
    zz, XX = [z[0], z[1], z[2]], x_pos
    for _ in range(p.substeps):
        stage_x = (XX, XX + 0.5 * hstep, XX + 0.5 * hstep, XX + hstep)

        def rates(i, y, stage_x=stage_x):
            d = downrange_rates(aircraft, stage_x[i], y[0] * H_SCALE, y[1], y[2], u[0], u[1])
            return d.dh / H_SCALE, d.dv, d.dgamma

        zz = rk4_step(rates, zz, hstep)
        XX = XX + hstep
    step_fn = casadi.Function("rk4_interval", [x_pos, z, u], [casadi.vertcat(*zz)])

    # Decision variables, node by node: z_0, u_0, z_1, u_1, ..., z_N, then the slacks s_1..s_N.
    Z = [sx.sym(f"z{k}", 3) for k in range(n + 1)]
    U = [sx.sym(f"u{k}", 2) for k in range(n)]
    # One slack per clearance point: every node k = 1..N and the midpoint of every interval.
    S = [sx.sym(f"s{j}", 1) for j in range(1, 2 * n + 1)] if p.clearance else []
    # Parameters: initial state, X_0, reference states at nodes 1..N, reference controls, floors.
    z_init = sx.sym("z_init", 3)
    x0 = sx.sym("X0")
    z_ref = sx.sym("z_ref", 3, n)
    u_ref = sx.sym("u_ref", 2, n)
    floor = sx.sym("floor", 2 * n) if p.clearance else sx(0, 1)
    h2 = H_SCALE * H_SCALE
    cost = 0
    g = [Z[0] - z_init]
    for k in range(n):
        g.append(step_fn(x0 + k * p.step, Z[k], U[k]) - Z[k + 1])
        e = Z[k + 1] - z_ref[:, k]
        du = U[k] - u_ref[:, k]
        cost += p.q_h * h2 * e[0] ** 2 + p.q_v * e[1] ** 2 + p.q_gamma * e[2] ** 2
        cost += p.r_eta * du[0] ** 2 + p.r_alpha * du[1] ** 2
    cost = cost / n
    if p.clearance:
        for k in range(n):
            # Between two nodes a pull-out's path dips below both, so the midpoint is held too:
            # the cubic Hermite of h with h' = tan(gamma) at the ends (Eq. 17), O(step^4).
            za, zb = Z[k], Z[k + 1]
            mid = cubic_hermite(0.5, p.step / H_SCALE, za[0], casadi.tan(za[2]), zb[0], casadi.tan(zb[2]))
            # Altitude plus slack above the floor, in kft (the constraint's rows are O(1) too).
            g.append(mid + S[2 * k] - floor[2 * k])
            g.append(zb[0] + S[2 * k + 1] - floor[2 * k + 1])
        for sj in S:
            # Exact L1 penalty, plus a small quadratic term that keeps every QP strictly convex.
            cost += p.slack_weight * H_SCALE * sj + 1e-3 * sj**2
    w = []
    for k in range(n):
        w += [Z[k], U[k]]
    w.append(Z[n])
    w += S
    w = casadi.vertcat(*w)
    par = casadi.vertcat(z_init, x0, casadi.vec(z_ref), casadi.vec(u_ref), floor)
    nlp = {"x": w, "p": par, "f": cost, "g": casadi.vertcat(*g)}
    # Gauss-Newton Hessian: the cost's own (constant, diagonal), the constraints' curvature left
    # out, as tracking NMPC usually does; it is positive semi-definite, so no convexification, and
    # costs nothing per iteration (the exact Hessian through the model was most of a solve).
    lam_f = sx.sym("lam_f")
    lam_g = sx.sym("lam_g", nlp["g"].shape[0])
    hess = lam_f * casadi.hessian(cost, w)[0]
    if p.solver == "ipopt":
        hess = casadi.triu(hess)  # IPOPT takes the upper triangle, sqpmethod the whole matrix
    hess_lag = casadi.Function(
        "nlp_hess_l", [w, par, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]
    )
    if p.solver == "ipopt":
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": p.tolerance,
            "ipopt.max_iter": p.max_iterations,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-9,
            "ipopt.warm_start_mult_bound_push": 1e-9,
            "ipopt.mu_init": 1e-4,
            "hess_lag": hess_lag,
        }
    else:
        opts = {
            "qpsol": "qrqp",
            "qpsol_options": {
                "print_iter": False,
                "print_header": False,
                "print_info": False,
                "error_on_fail": False,
            },
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "print_time": False,
            "max_iter": p.max_iterations,
            "tol_du": p.tolerance,
            "tol_pr": p.tolerance,
            "error_on_fail": False,
            "hess_lag": hess_lag,
        }
    plugin = "ipopt" if p.solver == "ipopt" else "sqpmethod"
    solver = _jit_nlpsol(plugin, nlp, opts) if p.jit else None
    jit_active = solver is not None
    if not jit_active:
        solver = casadi.nlpsol("nmpc", plugin, nlp, opts)
    return _Nlp(solver, jit_active, int(w.shape[0]), int(nlp["g"].shape[0]), threading.Lock())


def _jit_nlpsol(plugin: str, nlp: dict, opts: dict):
    """The NLP solver with its functions compiled by the system C compiler, or None (and
    :data:`JIT_FALLBACK` set, reported once per process) when that is not possible here."""
    import casadi

    global JIT_FALLBACK, _JIT_REPORTED
    compiler = _jit_compiler()
    reason = None
    solver = None
    if compiler is None:
        reason = "no C compiler on PATH (gcc, cc or $CC)"
    else:
        # CasADi writes the generated C and the library to the working directory unless told.
        tmp = tempfile.mkdtemp(prefix="tf-nmpc-jit-")
        jit_opts = {
            "jit": True,
            "compiler": "shell",
            "jit_options": {
                "compiler": compiler,
                "flags": JIT_FLAGS,
                "verbose": False,
                "directory": tmp + "/",
            },
        }
        try:
            solver = casadi.nlpsol("nmpc", plugin, nlp, {**opts, **jit_opts})
        except RuntimeError as exc:
            reason = f"compiling with {compiler} failed: {str(exc).strip().splitlines()[-1][:200]}"
    JIT_FALLBACK = reason
    if reason is None:
        return solver
    if not _JIT_REPORTED:
        _JIT_REPORTED = True
        warnings.warn(f"nmpc jit: {reason}; the NMPC runs interpreted (same problem)", stacklevel=3)
    return None


class NmpcResult(NamedTuple):
    """One control sample of :class:`NmpcController`, the fields of ``LawResult`` first."""

    eta: float
    alpha: float
    iterations: int
    converged: bool
    """The solve succeeded in time and its first control is the command."""
    eta_saturated: bool
    alpha_saturated: bool
    """The command lies on a bound (Eqs. 43-44)."""
    held: bool
    """The solve failed or was late: the command is the held one (see :class:`NmpcController`)."""
    late: bool
    status: str
    solve_time_s: float


class NmpcController:
    """The sampled NMPC controller: warm starts between solves, a held command on failure, counters.

    Duck-types :class:`~tf_core.simulation.ControllerCore` (``reference``, ``reset()``,
    ``solve(X, h, V, gamma)``), so :func:`~tf_core.simulation.simulate_sampled` and the controller node
    fly it as they fly the paper's law.

    Parameters
    ----------
    problem : NmpcProblem
    reference : ReferenceTable
    time_budget_s : float, optional
        A solve that takes longer is *late*: its result is not used (the command is held) and it is
        counted. None (simulation, lock-step) never declares a solve late, so flights stay
        deterministic.
    """

    def __init__(self, problem: NmpcProblem, reference: ReferenceTable, time_budget_s: float | None = None):
        if time_budget_s is not None and not (math.isfinite(time_budget_s) and time_budget_s > 0.0):
            raise InputError(f"nmpc time_budget_s = {time_budget_s!r}: allowed range (0, inf) s or None")
        self.problem = problem
        self.reference = reference
        self.time_budget_s = time_budget_s
        self.reset()

    def reset(self) -> None:
        self.plan: NmpcPlan | None = None
        self.solves = 0
        self.failures = 0
        self.late = 0
        self.held = 0
        self.solve_times_s: list[float] = []
        self.iterations: list[int] = []

    def held_command(self, X: float) -> tuple[float, float]:
        """The safe command when a solve cannot be used: the last good plan's control at ``X``.

        That plan was feasible (clearance included) from its start, so its continuation is the
        command the controller had committed to; past the plan's end, or before any plan, the
        reference control (the feed-forward that flies the reference).
        """
        plan = self.plan
        if plan is not None and plan.X[0] <= X < plan.X[-1]:
            k = min(int((X - plan.X[0]) / self.problem.params.step), len(plan.controls) - 1)
            return float(plan.controls[k, 0]), float(plan.controls[k, 1])
        r = self.reference.at(X)
        return float(r.eta), float(r.alpha)

    def solve(self, X: float, h: float, V: float, gamma: float) -> NmpcResult:
        sol = self.problem.solve((X, h, V, gamma), self.reference, self.plan)
        self.solves += 1
        self.solve_times_s.append(sol.solve_time_s)
        self.iterations.append(sol.iterations)
        late = self.time_budget_s is not None and sol.solve_time_s > self.time_budget_s
        if sol.success and not late:
            self.plan = sol.plan
            eta, alpha, held = sol.eta, sol.alpha, False
        else:
            self.failures += not sol.success
            self.late += late
            self.held += 1
            eta, alpha = self.held_command(X)
            held = True
        ac = self.problem.aircraft
        tol = 1e-7
        return NmpcResult(
            eta,
            alpha,
            sol.iterations,
            not held,
            eta <= ac.eta_min + tol or eta >= ac.eta_max - tol,
            alpha <= ac.alpha_min_rad + tol or alpha >= ac.alpha_max_rad - tol,
            held,
            late,
            sol.status,
            sol.solve_time_s,
        )

    def statistics(self) -> dict:
        """Solve-time percentiles (s), iterations and the failure/late/held counts so far."""
        t = np.asarray(self.solve_times_s)
        return {
            "solves": self.solves,
            "failures": self.failures,
            "late": self.late,
            "held": self.held,
            "solve_time_median_s": float(np.median(t)) if t.size else None,
            "solve_time_p99_s": float(np.percentile(t, 99)) if t.size else None,
            "solve_time_max_s": float(t.max()) if t.size else None,
            "iterations_max": int(max(self.iterations)) if self.iterations else None,
        }
