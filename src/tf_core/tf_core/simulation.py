"""Closed-loop simulation of the terrain-following law (Sec. IV).

Two modes share one plant and one controller core:

* **paper mode** (:func:`simulate_paper`): RK4 in downrange X with step 1e-4, the controls solved by
  the fixed-point law at every right-hand-side evaluation, as the paper did;
* **sampled mode** (:func:`simulate_sampled`): a controller at a fixed rate in time with zero-order
  hold, the plant integrated by RK4 sub-steps in time. This is exactly what the ROS nodes run: the
  sim node owns a :class:`Plant`, the controller node a :class:`ControllerCore`.

Integration steps never straddle a throttle switch of the reference (paper mode) nor the end of the
flight x_f (both modes): a step that would is split there, because RK4 loses its order across a
discontinuity of the right-hand side.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import parameters
from .aircraft import Aircraft
from .dynamics import downrange_rates, dtau_dx, time_rates
from .errors import InputError
from .events import FlightEvent
from .model_error_aware import RateBias
from .reference import ReferencePoint, ReferenceTable
from .schedule import blend_weight, blended
from .terrain import Terrain
from .tf_law import LawParameters, LawResult, TerrainFollowingLaw
from .units import LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS, TIME_SCALE_S
from .wind import VerticalWind

if TYPE_CHECKING:
    from .protection import FlyUpMonitor


class PlantState(NamedTuple):
    """Plant state in the paper's units: X, h (Eq. 20), V (Mach), gamma (rad), and time t (s)."""

    X: float
    h: float
    V: float
    gamma: float
    t_s: float


@dataclass(frozen=True)
class Dispersion:
    """Initial errors relative to the reference at X = 0 (Eqs. 53-54), in the paper's units."""

    altitude_ft: float = 0.0
    speed_fps: float = 0.0
    gamma_deg: float = 0.0

    def initial_state(self, reference: ReferenceTable) -> PlantState:
        r = reference.at(float(reference.X[0]))
        return PlantState(
            float(reference.X[0]),
            r.h + self.altitude_ft / LENGTH_SCALE_FT,
            r.V + self.speed_fps / SPEED_OF_SOUND_FTPS,
            r.gamma + math.radians(self.gamma_deg),
            0.0,
        )


def check_state_fields(where: str, fields, speed: str, speed_unit: str, gamma: str, gamma_unit: str) -> None:
    """THE validity check of a flight state, for any naming of its fields (core units or SI).

    ``fields``: (name, value) pairs, each must be finite; the field named ``speed`` must be > 0 and the
    one named ``gamma`` in (-pi/2, pi/2) rad (where the model is defined). The message names the field
    as ``{where}.{name}`` with its allowed range. The domain is :func:`state_is_valid`'s test.
    """
    values = dict(fields)
    for name, value in values.items():
        if not math.isfinite(value):
            raise InputError(f"{where}.{name} = {value!r} is not finite")
    v, g = values[speed], values[gamma]
    if state_is_valid(0.0, 0.0, v, g):  # the domain's rule, written there once
        return
    if not state_is_valid(0.0, 0.0, v, 0.0):
        raise InputError(f"{where}.{speed} = {v!r}: allowed range (0, inf){speed_unit}")
    raise InputError(f"{where}.{gamma} = {g!r}{gamma_unit}: allowed range (-pi/2, pi/2)")


def check_state(state: PlantState, where: str = "state") -> None:
    """Reject a non-finite or physically impossible state with a message naming the field."""
    check_state_fields(where, zip(PlantState._fields, state, strict=True), "V", " (Mach)", "gamma", " rad")


def state_is_valid(X, h, V, gamma):
    """The divergence test: False where the state left the model's domain (:func:`check_state`'s test
    on the integrated components: X and h finite, V > 0, |gamma| < pi/2). Floats or arrays."""
    if isinstance(h, np.ndarray):
        return np.isfinite(h) & np.isfinite(X) & (V > 0.0) & (np.abs(gamma) < 0.5 * math.pi)
    return math.isfinite(h) and math.isfinite(X) and V > 0.0 and abs(gamma) < 0.5 * math.pi


class Plant:
    """The aircraft being flown: time-domain model of :func:`tf_core.dynamics.time_rates`.

    Parameters
    ----------
    aircraft : Aircraft
        The *plant's* aircraft (may differ from the controller's: Eq. 55).
    wind : VerticalWind, optional
        Eq. 59 wind, unknown to the controller.
    """

    def __init__(self, aircraft: Aircraft, wind: VerticalWind | None = None) -> None:
        self.aircraft = aircraft
        self.wind = wind

    def _rk4(self, s: PlantState, dtau: float, eta: float, alpha: float, ops=None) -> PlantState:
        """One RK4 step of :func:`~tf_core.dynamics.time_rates` with the command held.

        :func:`tf_core.numerics.rk4_step` unrolled by hand for the plant's four states (the same
        operations in the same order, so the same bits; test_simulation checks it): the plant steps
        ten times per control period of every flight, and the generic step with its closure and list
        comprehensions measured 1.22x the time of this one (scalar flight, interleaved timeit, one run).
        ``ops``: a batch's :class:`~tf_core.held_ops.HeldOps` for this period (arrays only).
        """
        ac, w = self.aircraft, self.wind
        X, h, V, g = s.X, s.h, s.V, s.gamma
        k1 = time_rates(ac, X, h, V, g, eta, alpha, w, ops)
        half = 0.5 * dtau
        k2 = time_rates(
            ac, X + half * k1[0], h + half * k1[1], V + half * k1[2], g + half * k1[3], eta, alpha, w, ops
        )
        k3 = time_rates(
            ac, X + half * k2[0], h + half * k2[1], V + half * k2[2], g + half * k2[3], eta, alpha, w, ops
        )
        k4 = time_rates(
            ac, X + dtau * k3[0], h + dtau * k3[1], V + dtau * k3[2], g + dtau * k3[3], eta, alpha, w, ops
        )
        c = dtau / 6.0
        return PlantState(
            X + c * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            h + c * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            V + c * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            g + c * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
            s.t_s + dtau * TIME_SCALE_S,
        )

    def advance(
        self,
        state: PlantState,
        dt_s: float,
        eta: float,
        alpha: float,
        substeps: int,
        x_stop: float | None = None,
    ) -> PlantState:
        """Integrate ``dt_s`` seconds with the controls held (zero-order hold) in ``substeps`` RK4 steps.

        If ``x_stop`` is given and is reached inside the interval, the integration ends exactly there
        (:func:`advance_held`: the last sub-step is shortened to land on it).
        """
        check_hold(dt_s, substeps)

        def step(s, _extra, dtau):
            return self._rk4(s, dtau, eta, alpha), None

        return advance_held(step, state, None, dt_s / TIME_SCALE_S / substeps, substeps, x_stop)[0]


def check_hold(dt_s: float, substeps: int) -> None:
    """The hold of one command: ``dt_s`` > 0 s in ``substeps`` >= 1 RK4 steps (else InputError)."""
    if not (dt_s > 0.0 and substeps >= 1):
        raise InputError(f"advance: dt_s = {dt_s!r} must be > 0 and substeps = {substeps!r} >= 1")


def advance_held(step, state: PlantState, extra, dtau: float, substeps: int, x_stop: float | None):
    """``substeps`` steps of length ``dtau`` with the command held; the last one lands on ``x_stop``.

    THE sub-step loop of one flight (:meth:`Plant.advance`, and
    :meth:`tf_core.stepper.FlightPlant.advance` with the actuator state as ``extra``); a batch's is
    its array form (``SampledBatch._advance``: the flights that would pass x_f land by this
    :func:`land_on`, one by one).
    ``step(state, extra, dtau) -> (state, extra)`` is one RK4 step. If ``x_stop`` is reached inside
    the interval the integration ends exactly there (:func:`land_on`), so terminal errors are those
    at x_f itself. Returns ``(state, extra)``.
    """
    s, e = state, extra
    for _ in range(substeps):
        nxt, nxe = step(s, e, dtau)
        if x_stop is not None and nxt.X >= x_stop:
            return land_on(step, s, e, x_stop, dtau)
        s, e = nxt, nxe
    return s, e


def land_on(step, s: PlantState, extra, x_stop: float, dtau_max: float):
    """The sub-step from ``s`` whose length lands X on ``x_stop`` (``step`` as in :func:`advance_held`).

    X(tau) is monotone (V cos gamma > 0): secant iteration on the sub-step length, at most 60 steps.
    """
    lo, hi = 0.0, dtau_max
    x_lo, x_hi = s.X, step(s, extra, dtau_max)[0].X
    out, oext = s, extra
    for _ in range(60):
        if x_hi == x_lo:
            break
        dt = lo + (x_stop - x_lo) * (hi - lo) / (x_hi - x_lo)
        dt = min(max(dt, 0.0), dtau_max)
        out, oext = step(s, extra, dt)
        if abs(out.X - x_stop) <= 1e-15:
            break
        if out.X < x_stop:
            lo, x_lo = dt, out.X
        else:
            hi, x_hi = dt, out.X
    return (out._replace(X=x_stop) if abs(out.X - x_stop) < 1e-12 else out), oext


class ControllerCore:
    """The sampled controller: reference look-up, warm start, and one solve of the law per call.

    The warm start carries the previous *correction* u - r* onto the current reference control, so a
    flight on the reference starts every solve at its exact solution (one iteration), and a flight in
    a transient starts at the previous solution's offset.
    """

    def __init__(self, law: TerrainFollowingLaw, reference: ReferenceTable) -> None:
        self.law = law
        self.reference = reference
        self._offset: tuple[float, float] | None = None
        self.bias = RateBias()
        self._far: TerrainFollowingLaw | None = None  # the gain schedule's far law (tf_core.schedule)
        self._far_offset: tuple[float, float] | None = None
        self._far_of: LawParameters | None = None  # the parameters self._far was made from
        self.blend: float | np.ndarray = 0.0
        """The gain schedule's share of the far law in the last command (0 without a schedule)."""

    def reset(self) -> None:
        self._offset = self._far_offset = None
        self.bias.reset()
        self.blend = 0.0

    def take(self, keep) -> None:
        """A batch controller keeps the warm starts of the flights ``keep`` (index or mask) only."""
        if self._offset is not None:
            self._offset = (self._offset[0][keep], self._offset[1][keep])
        if self._far_offset is not None:
            self._far_offset = (self._far_offset[0][keep], self._far_offset[1][keep])
        if isinstance(self.blend, np.ndarray):
            self.blend = self.blend[keep]
        self.bias.take(keep)

    def solve(
        self, X: float, h: float, V: float, gamma: float, ref: ReferencePoint | None = None
    ) -> LawResult:
        ref = self.reference.at(X) if ref is None else ref
        params = self.law.params
        tau_s = params.bias_time_constant_s
        if tau_s > 0.0:  # the model-error estimate (tf_core.model_error_aware; off in the paper's law)
            self.bias.update(self.law.aircraft, X, h, V, gamma, tau_s)
        elif self.bias.started:  # turned off mid-flight (a node's parameter): on again, it starts afresh
            self.bias.reset()
        res, self._offset = self._solve(self.law, h, V, gamma, ref, self._offset, tau_s > 0.0)
        if params.scheduled:  # tf_core.schedule: the far weights' solve too, blended by |h - h*|
            far = self._far_law(params)
            res_far, self._far_offset = self._solve(far, h, V, gamma, ref, self._far_offset, tau_s > 0.0)
            self.blend = blend_weight(h, ref.h, params.schedule_near_ft, params.schedule_far_ft)
            res = blended(res, res_far, self.blend)
        elif self._far is not None:  # turned off mid-flight: the far law's warm start is stale
            self._far = self._far_offset = self._far_of = None
            self.blend = 0.0
        if tau_s > 0.0:
            self.bias.solved(X, h, V, gamma, res.eta, res.alpha)
        return res

    def _solve(self, law, h, V, gamma, ref, offset, biased):
        """One law's solve from its own warm start; returns the result and the new offset."""
        if biased:
            ref = self.bias.shifted(law, ref)
        warm = None if offset is None else (ref.eta + offset[0], ref.alpha + offset[1])
        res = law.solve(h, V, gamma, ref, warm)
        return res, (res.eta - ref.eta, res.alpha - ref.alpha)

    def _far_law(self, params: LawParameters) -> TerrainFollowingLaw:
        if params is not self._far_of:  # new weights (a node's parameter change): the far law anew
            far = params.far()
            if self._far is None or self._far.params != far:
                self._far, self._far_offset = TerrainFollowingLaw(self.law.aircraft, far), None
            self._far_of = params
        return self._far

    def applied(self, eta, alpha) -> None:
        """The command applied over the coming period, where it is not the law's (a fly-up's)."""
        self.bias.applied(eta, alpha)


@dataclass
class FlightLog:
    """Time histories of one flight (one row per node or sample) and per-solve statistics.

    Node columns are dimensionless as in the paper (X, h, V, gamma in rad) plus t_s in seconds; the
    controls are those applied at the node (paper mode: the stage-1 solve of the RK4 step).
    """

    mode: str
    X: list = field(default_factory=list)
    t_s: list = field(default_factory=list)
    h: list = field(default_factory=list)
    V: list = field(default_factory=list)
    gamma: list = field(default_factory=list)
    eta: list = field(default_factory=list)
    alpha: list = field(default_factory=list)
    eta_saturated: list = field(default_factory=list)
    alpha_saturated: list = field(default_factory=list)
    thrust_clamped: list = field(default_factory=list)
    """The plant's (M, y) lay outside the thrust table at the node, so T_max was clamped to its edge."""
    solve_X: list = field(default_factory=list)
    solve_iterations: list = field(default_factory=list)
    solve_converged: list = field(default_factory=list)
    ground_contact: dict | None = None
    """First ground contact: {"x_ft", "t_s", "depth_ft"} (depth: deepest below ground while in contact)."""
    ended: str = FlightEvent.X_FINAL
    """Why the run stopped (:data:`tf_core.events.END_EVENTS`; ground contact when stopping on it)."""
    fly_up: list = field(default_factory=list)
    """Per node, with fly-up protection: the monitor's command was (partly) applied (tf_core.protection)."""
    predicted_clearance_ft: list = field(default_factory=list)
    """Per node, with fly-up protection: lowest clearance of the recovery predicted there, ft."""
    protection: dict | None = None
    """With fly-up protection: :meth:`tf_core.protection.FlyUpMonitor.report` at the end of the run."""

    def arrays(self) -> dict[str, np.ndarray]:
        extra = ("fly_up", "predicted_clearance_ft") if self.fly_up else ()
        return {
            k: np.asarray(getattr(self, k))
            for k in (
                "X",
                "t_s",
                "h",
                "V",
                "gamma",
                "eta",
                "alpha",
                "eta_saturated",
                "alpha_saturated",
                "thrust_clamped",
                "solve_X",
                "solve_iterations",
                "solve_converged",
                *extra,
            )
        }

    def record_node(self, s: PlantState, res: LawResult, thrust_clamped: bool = False) -> None:
        self.X.append(s.X)
        self.t_s.append(s.t_s)
        self.h.append(s.h)
        self.V.append(s.V)
        self.gamma.append(s.gamma)
        self.eta.append(res.eta)
        self.alpha.append(res.alpha)
        self.eta_saturated.append(res.eta_saturated)
        self.alpha_saturated.append(res.alpha_saturated)
        self.thrust_clamped.append(bool(thrust_clamped))

    def record_solve(self, X: float, res: LawResult) -> None:
        self.solve_X.append(X)
        self.solve_iterations.append(res.iterations)
        self.solve_converged.append(res.converged)


def ground_clearance_ft(terrain: Terrain, X, h):
    """Height above the ground, ft, at dimensionless (X, h): THE clearance every flight check uses.

    Floats or arrays. The ground is ``terrain.ground_ft``: the raw ground a sampled terrain was built
    over (never its smoothed profile), and for the analytic default its profile without the clearance;
    ground contact is a negative clearance.
    """
    return h * LENGTH_SCALE_FT - terrain.ground_ft(X * LENGTH_SCALE_FT)


class GroundMonitor:
    """Detects altitude below the raw ground (:func:`ground_clearance_ft`) and keeps the deepest point."""

    def __init__(self, terrain: Terrain) -> None:
        self.terrain = terrain
        self.contact: dict | None = None

    def check(self, s: PlantState, clearance_ft: float | None = None) -> bool:
        """True while the aircraft is below ground at state ``s`` (``clearance_ft``: its clearance, if
        the caller has it already)."""
        if clearance_ft is None:
            clearance_ft = ground_clearance_ft(self.terrain, s.X, s.h)
        if clearance_ft < 0.0:
            self.contact = note_contact(self.contact, s.X, s.t_s, -clearance_ft)
            return True
        return False


def note_contact(contact: dict | None, X: float, t_s: float, depth_ft: float) -> dict:
    """A flight's ground-contact record after a sample ``depth_ft`` > 0 below ground at (X, t_s).

    The first contact's place and time, and the deepest point while in contact:
    ``{"x_ft", "t_s", "depth_ft"}`` (one flight; the batch keeps one per flight).
    """
    if contact is None:
        return {"x_ft": float(X * LENGTH_SCALE_FT), "t_s": float(t_s), "depth_ft": float(depth_ft)}
    contact["depth_ft"] = max(contact["depth_ft"], float(depth_ft))
    return contact


def _paper_grid(reference: ReferenceTable, step: float) -> np.ndarray:
    """RK4 nodes in X at ``step``, with the reference's switch points and x_f inserted as breakpoints."""
    x0, xf = float(reference.X[0]), reference.x_final
    grid = np.arange(x0, xf, step)
    extra = [xf, *reference.switch_points.tolist()]
    grid = np.unique(np.concatenate([grid, extra]))
    keep = np.concatenate([[True], np.diff(grid) > 1e-12 * step])
    return grid[keep]


def fly_downrange(
    plant: Aircraft,
    wind: VerticalWind | None,
    xs: list[float],
    X: float,
    state: tuple[float, float, float, float],
    controls: Callable,
    node: Callable,
    valid: Callable | None = None,
    report: Callable[[float], None] | None = None,
    every: int = 1,
) -> FlightEvent:
    """THE downrange loop (paper mode and Theorem 2): RK4 in X on Eqs. 17-19 (56-58), a solve per stage.

    From ``X`` (= ``xs[0]``, dimensionless) and ``state = (h, V, gamma, tau)`` (gamma in rad, tau the
    dimensionless time g t / v_s) the loop steps to each node of ``xs`` in turn, the plant being
    :func:`~tf_core.dynamics.downrange_rates` of ``plant`` in ``wind`` beside dtau/dX
    (:func:`~tf_core.dynamics.dtau_dx`). The caller supplies the law and the record:

    * ``controls(k, stage, X, h, V, gamma) -> u`` solves the law at ``stage`` 0 (node k), 1 and 2 (the
      midpoint) and 3 (node k + 1) of step k; ``u.eta``, ``u.alpha`` (rad) drive the plant. At the
      last node (``k = len(xs) - 1``) it is called once more, stage 0, for the record;
    * ``node(k, X, h, V, gamma, tau, u) -> event or None`` records node k with its stage-0 controls
      ``u``, before the step from it (and the last node after the last step); a returned event ends
      the flight there (its return at the last node is ignored);
    * ``valid(X, h, V, gamma) -> bool`` after each step (e.g. :func:`state_is_valid`); False ends the
      flight as diverged. ``report(X)`` is called after every ``every``-th step.

    Returns the event that ended the flight: the node's, :attr:`FlightEvent.DIVERGED` or
    :attr:`FlightEvent.X_FINAL` (the last node reached).

    The RK4 step is :func:`tf_core.numerics.rk4_step` unrolled by hand (the same operations in the same
    order, so the same bits; test_fly_downrange checks it against the generic step): this loop on the
    generic step made the whole case-1 paper-mode flight 1.06x, 1.14x and 1.09x the time of this one
    (medians of the per-round ratios in three runs of 9-12 interleaved rounds, CPU time, shared host;
    1.23x before the loop was shared). Against the loop paper mode had before it was shared the ratio
    was 1.005, 1.014 and 0.957 in the same runs (no difference within the host's noise).
    """
    h, V, g, tau = state
    n = len(xs)
    for k in range(n - 1):
        u = controls(k, 0, X, h, V, g)
        stop = node(k, X, h, V, g, tau, u)
        if stop is not None:
            return stop
        # numerics.rk4_step unrolled (same bits; the ratio is in the docstring)
        s = xs[k + 1] - X
        k1 = downrange_rates(plant, X, h, V, g, u.eta, u.alpha, wind)
        t1 = dtau_dx(V, g)
        hs = 0.5 * s
        Xm = X + hs
        h2, V2, g2 = h + hs * k1[0], V + hs * k1[1], g + hs * k1[2]
        u = controls(k, 1, Xm, h2, V2, g2)
        k2 = downrange_rates(plant, Xm, h2, V2, g2, u.eta, u.alpha, wind)
        t2 = dtau_dx(V2, g2)
        h3, V3, g3 = h + hs * k2[0], V + hs * k2[1], g + hs * k2[2]
        u = controls(k, 2, Xm, h3, V3, g3)
        k3 = downrange_rates(plant, Xm, h3, V3, g3, u.eta, u.alpha, wind)
        t3 = dtau_dx(V3, g3)
        X4 = xs[k + 1]
        h4, V4, g4 = h + s * k3[0], V + s * k3[1], g + s * k3[2]
        u = controls(k, 3, X4, h4, V4, g4)
        k4 = downrange_rates(plant, X4, h4, V4, g4, u.eta, u.alpha, wind)
        t4 = dtau_dx(V4, g4)
        c = s / 6.0
        h += c * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
        V += c * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
        g += c * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
        tau += c * (t1 + 2.0 * (t2 + t3) + t4)
        X = X4
        if valid is not None and not valid(X, h, V, g):
            return FlightEvent.DIVERGED
        if report is not None and k % every == 0:
            report(X)
    node(n - 1, X, h, V, g, tau, controls(n - 1, 0, X, h, V, g))
    return FlightEvent.X_FINAL


def simulate_paper(
    plant: Aircraft,
    law: TerrainFollowingLaw,
    reference: ReferenceTable,
    terrain: Terrain,
    initial: PlantState,
    wind: VerticalWind | None = None,
    step: float = 1e-4,
    stop_on_ground_contact: bool = False,
    progress: Callable[[float], None] | None = None,
) -> FlightLog:
    """Paper mode: RK4 in X, the law solved at every right-hand-side evaluation (Sec. IV).

    The loop is :func:`fly_downrange` (Theorem 2's too); this function gives it the law's solves with
    their warm starts, the reference at every stage and the flight's record.

    Parameters
    ----------
    plant : Aircraft
        The plant's aircraft (the law keeps its own, nominal, model).
    law : TerrainFollowingLaw
    reference : ReferenceTable
    terrain : Terrain
        For ground-contact detection.
    initial : PlantState
    wind : VerticalWind, optional
    step : float
        Dimensionless RK4 step in X (paper: 1e-4).
    stop_on_ground_contact : bool
        End the run at the first contact (else run on to x_f as the paper did).
    progress : callable, optional
        Called with the fraction of x_f flown, about 100 times per run.
    """
    check_state(initial, "initial")
    parameters.SIMULATION["step"].check(step, "paper-mode")  # the registry's range
    if law.params.sampled_only:
        raise InputError(
            f"controller {law.params.sampled_only} works from the samples of a sampled controller; paper "
            "mode solves the law alone at every RK4 stage (use sampled mode, or 0)"
        )
    grid = _paper_grid(reference, step)
    mids = 0.5 * (grid[:-1] + grid[1:])
    # X is the independent variable, so every RK4 stage point is known in advance.
    ref_nodes = reference.at(grid)
    ref_mids = reference.at(mids)
    rn = [ReferencePoint(*vals) for vals in zip(*(c.tolist() for c in ref_nodes), strict=True)]
    rm = [ReferencePoint(*vals) for vals in zip(*(c.tolist() for c in ref_mids), strict=True)]
    xs = grid.tolist()
    # Left limits at the switches: the stage-4 evaluation at a switch belongs to the arc before it.
    r_end = rn[1:]
    for xsw in set(reference.switch_points.tolist()):
        if xsw in xs[1:]:
            r_end[xs.index(xsw) - 1] = _left_reference(reference, xsw)
    stage_refs = (rn, rm, rm, r_end)  # the reference at stage i of step k: stage_refs[i][k]
    log = FlightLog("paper")
    ground = GroundMonitor(terrain)
    # One warm-start offset per RK4 stage: the intermediate stage states sit off the trajectory by
    # O(step^2) in a way that repeats from step to step, so each stage's correction u - r* is smooth
    # along the flight while successive stages' are not. Carrying each stage's own offset makes the
    # first fixed-point iterate nearly exact (one iteration, and no tolerance-sized bias on the reference).
    offsets = [[0.0, 0.0] for _ in range(4)]
    solve = law.solve
    state_terms = plant.state_terms

    def controls(k, stage, X, h, V, g):
        ref = stage_refs[stage][k]
        offset = offsets[stage]
        res = solve(h, V, g, ref, (ref.eta + offset[0], ref.alpha + offset[1]))
        offset[0], offset[1] = res.eta - ref.eta, res.alpha - ref.alpha
        log.record_solve(X, res)
        return res

    def node(k, X, h, V, g, tau, res):
        s = PlantState(X, h, V, g, tau * TIME_SCALE_S)
        log.record_node(s, res, state_terms(h, V).thrust_clamped)
        if ground.check(s) and stop_on_ground_contact:
            return FlightEvent.GROUND_CONTACT
        return None

    x_final = reference.x_final
    log.ended = fly_downrange(
        plant,
        wind,
        xs,
        initial.X,
        (initial.h, initial.V, initial.gamma, initial.t_s / TIME_SCALE_S),
        controls,
        node,
        state_is_valid,
        None if progress is None else (lambda X: progress(X / x_final)),
        max(1, len(xs) // 100),
    )
    log.ground_contact = ground.contact
    if progress is not None:
        progress(1.0)
    return log


def _left_reference(reference: ReferenceTable, x_switch: float) -> ReferencePoint:
    """Reference at a switch point taken from the arc that ends there (left limit)."""
    X = reference.X
    k = int(np.nonzero(X == x_switch)[0][0])  # first of the duplicate pair: left values
    r = reference.at(float(np.nextafter(x_switch, -np.inf)))
    return r._replace(
        eta=float(reference.eta[k]),
        alpha=float(reference.alpha[k]),
        dV=float(reference.dV[k]),
        V=float(reference.V[k]),
    )


def simulate_sampled(
    plant: Plant,
    controller: ControllerCore,
    terrain: Terrain,
    initial: PlantState,
    rate_hz: float = parameters.SIMULATION["rate_hz"].default,
    substeps: int = parameters.SIMULATION["substeps"].default,
    stop_on_ground_contact: bool = False,
    max_time_s: float = parameters.FLIGHT["max_flight_time_s"].default,
    progress: Callable[[float], None] | None = None,
    protection: FlyUpMonitor | None = None,
    sensors=None,
    solve_times=None,
) -> FlightLog:
    """Sampled mode: controller at ``rate_hz`` with zero-order hold, plant RK4 in time (what the nodes run).

    Each control period: solve on the current state, then integrate ``1 / rate_hz`` s in ``substeps``
    RK4 steps with the command held. The run ends exactly at x_f (or at ground contact, if asked).
    The loop is :func:`tf_core.stepper.fly_sampled`, the batch's too; its plant side is
    :class:`tf_core.stepper.SampledFlight`, which the sim node steps. ``sensors``
    (:class:`tf_core.stepper.SensorErrors`) make the controller see a measured state.
    With ``protection`` (a :class:`tf_core.protection.FlyUpMonitor`, as the controller node runs it)
    the monitor may replace the law's command; without it, or while it stays out, the flight is the
    law's alone. ``solve_times`` (:class:`tf_core.stepper.SolveTimes`) records each solve's wall time.
    """
    from .stepper import SampledFlight, fly_sampled  # the loop, written once with the batch's

    x_final = controller.reference.x_final
    r0 = controller.reference.at(initial.X)
    flight = SampledFlight(
        plant,
        terrain,
        initial,
        x_final,
        rate_hz,
        substeps,
        stop_on_ground_contact,
        max_time_s,
        (r0.eta, r0.alpha),
    )
    log = FlightLog(f"sampled@{rate_hz:g}Hz")
    aircraft = plant.aircraft
    protect = None
    if protection is not None:
        protection.reset()
        dt_s = 1.0 / rate_hz

        def protect(seen, res):
            # The monitor sits in the controller: it sees what the controller sees.
            res, fly = protection.step(seen.X, seen.h, seen.V, seen.gamma, seen.t_s, res, dt_s)
            log.fly_up.append(fly.blend > 0.0)
            log.predicted_clearance_ft.append(fly.predicted_clearance_ft)
            return res

    def observe(_idx, s, res, _k):
        log.record_node(s, res, aircraft.state_terms(s.h, s.V).thrust_clamped)
        log.record_solve(s.X, res)

    report = None
    if progress is not None:
        last = [-1]

        def report(f):
            if f.ended is None and int(100 * f.state.X / x_final) > last[0]:
                last[0] = int(100 * f.state.X / x_final)
                progress(f.state.X / x_final)

    fly_sampled(flight, controller, sensors, observe, protect, report, solve_times)
    log.ended = flight.ended
    log.ground_contact = flight.ground.contact
    if protection is not None:
        log.protection = protection.report()
    return log
