"""The sampled loop of a flight, written once: one flight (the sim node, ``simulate_sampled``) or a batch.

A sampled flight alternates, every ``1 / rate_hz`` s of simulated time:

1. the controller solves on the state it sees (the true state, or the true state with sensor errors);
2. :meth:`SampledFlight.step` / :meth:`SampledBatch.step` take the command and, **in this order**
   (:func:`end_of_flight`, one set of rules for both), check ground contact (and stop on it if asked),
   x_f and the time limit on the state the command answers, then advance the plant ``1 / rate_hz`` s
   with the command held (RK4 sub-steps, the last one shortened to land exactly on x_f:
   :func:`tf_core.simulation.advance_held`) and check for divergence.

:func:`fly_sampled` is that loop, for one flight (``simulate_sampled``) and for a batch
(:func:`simulate_batch`); the sim node steps a :class:`SampledFlight` itself, one command per message.
The final events are :data:`tf_core.events.END_EVENTS` (:class:`~tf_core.events.FlightEvent`).

Batch API (stable; used by campaigns and by other modules that fly many flights at once)
---------------------------------------------------------------------------------------
- :class:`FlightPlant`: the plant of one flight (floats) or of a batch (arrays of shape (n,)): the
  nominal aircraft with model-error, thrust and weight factors (:class:`PlantModel`), a vertical wind
  (:class:`tf_core.campaign.wind.DispersedWind` or any ``X -> (W, W_X)``) and optional actuator
  dynamics (:class:`Actuators`: alpha inner loop, engine lag, command rate limits). With no factors,
  no wind and no actuators it integrates exactly the arithmetic of :class:`tf_core.simulation.Plant`.
  ``plant.take(idx)`` is the plant of a subset, ``plant.item(i)`` the scalar plant of flight i.
- :func:`simulate_batch` ``(plant, controller, terrain, initial, rate_hz, substeps,
  stop_on_ground_contact, max_time_s, sensors=None, observer=None, progress=None, solve_times=None)
  -> BatchOutcome``
  flies n flights together: ``initial`` is a :class:`~tf_core.simulation.PlantState` of arrays, the
  controller a :class:`~tf_core.simulation.ControllerCore` (its law's batch path solves all flights
  at once). Flights that end (each on its own) are dropped from the arrays and stop costing time.
  ``observer(idx, state, result, step)`` sees every sample of the still-flying flights ``idx``
  (indices into the batch) before the end checks; :class:`tf_core.campaign.metrics.FlightStats` is
  the campaigns' observer.
- :class:`SampledBatch` is the stepper under :func:`simulate_batch`, for callers with their own
  controller (``state``, ``active`` indices, ``step(eta, alpha) -> keep mask``, ``ended``).

What makes the batch fast (each gives the bits of the straightforward evaluation; tested in
``test/core/test_batch_speed.py``): the command's cos/sin once per period (:class:`~tf_core.held_ops.
HeldOps`, passed to the one copy of the equations as their ``ops``); the thrust table's cells kept
while every flight stays in its cell (:class:`~tf_core.aircraft.ThrustTable`); the law's fixed-point
iteration on the still-iterating flights only; one reference look-up and one clearance per step,
shared by the controller, the observer and the end checks. numpy's cost per call is a few
microseconds, so batches of a thousand flights or more run best (``bench_campaign.py``).

Why a batch flight is not bit-identical to its scalar flight: numpy's vectorised ``sin``, ``cos``,
``exp`` and ``arctan`` may differ from ``math``'s in the last bit. The arithmetic is otherwise the same
(one copy of every equation, evaluated on floats or arrays), so the two agree to rounding
until a fixed-point iteration of the law stops one iteration earlier or later on one side (its
tolerance test is a hard threshold); after that they differ by the tolerance's effect, far below a
foot (see ``test/core/test_stepper.py`` for the measured bounds).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from . import parameters
from .aircraft import Aircraft, StateTerms
from .dynamics import time_rates
from .events import FlightEvent
from .held_ops import HeldOps
from .numerics import rk4_step
from .simulation import (
    ControllerCore,
    GroundMonitor,
    Plant,
    PlantState,
    advance_held,
    check_hold,
    check_state,
    ground_clearance_ft,
    land_on,
    note_contact,
    state_is_valid,
)
from .symbolic import is_symbolic
from .terrain import Terrain
from .units import TIME_SCALE_S


def _is_array(*values) -> bool:
    return any(isinstance(v, np.ndarray) for v in values)


def _pick(flag, on, off):
    """``on`` where ``flag`` else ``off``: a bool (one flight, or a batch that agrees), a mask (a
    batch), or a CasADi expression (a traced batch, :mod:`tf_core.compiled_batch`)."""
    if isinstance(flag, np.ndarray):
        return np.where(flag, on, off)
    if is_symbolic(flag):
        import casadi

        return casadi.if_else(flag, on, off)
    return on if flag else off


class PlantModel:
    """The plant's aircraft: the nominal one with C_Lalpha, C_D0 (Eq. 55), thrust and weight factors.

    Factors are floats (one flight) or arrays of shape (n,) (a batch). C_Lalpha and C_D0 factors scale
    the polynomial coefficients, as :meth:`Aircraft.with_model_error` does, so a float model with only
    those factors is that aircraft, bit for bit; thrust and weight factors scale A_Tmax by
    thrust / weight and qS/W by 1 / weight (the forces are over the weight, Eq. 21).
    """

    def __init__(
        self, base: Aircraft, cl_alpha_factor=1.0, cd0_factor=1.0, thrust_factor=1.0, weight_factor=1.0
    ) -> None:
        self.base = base
        self.factors = (cl_alpha_factor, cd0_factor, thrust_factor, weight_factor)
        if _is_array(*self.factors):
            n = max(np.size(f) for f in self.factors)
            cla, cd0, kt, kw = (np.broadcast_to(np.asarray(f, float), (n,)).copy() for f in self.factors)
            self.factors = (cla, cd0, kt, kw)
            ac = replace(base, cl_alpha_factor=1.0, cd0_factor=1.0)
            # Per-flight coefficients (c_k times the factor), so Horner's rule runs the float path's
            # arithmetic on arrays (Aircraft.state_terms is the one copy of Eqs. 21-23, 41-42).
            cla_c, cd0_c = base.model_error_coefficients(cla, cd0)  # Eq. 55
            object.__setattr__(ac, "_cla", cla_c)
            object.__setattr__(ac, "_cd0", cd0_c)
            self.aircraft = ac
            self._scale = None if (np.all(kt == 1.0) and np.all(kw == 1.0)) else (kt / kw, 1.0 / kw)
        else:
            fields = (*parameters.PLANT_ERROR.values(), *parameters.PLANT_FACTORS.values())
            for f, value in zip(fields, self.factors, strict=True):
                f.check(value, "plant")  # the ranges are declared there
            same = cl_alpha_factor == base.cl_alpha_factor and cd0_factor == base.cd0_factor
            self.aircraft = base if same else base.with_model_error(cl_alpha_factor, cd0_factor)
            kt, kw = thrust_factor, weight_factor
            self._scale = None if (kt == 1.0 and kw == 1.0) else (kt / kw, 1.0 / kw)

    def state_terms(self, h, V) -> StateTerms:
        t = self.aircraft.state_terms(h, V)
        if self._scale is None:
            return t
        kt, kw = self._scale
        # positional: NamedTuple._replace costs more than the two products at a batch's sizes
        return StateTerms(t[0] * kt, t[1] * kw, t[2], t[3], t[4])

    # What the Aircraft protocol of the dynamics needs beyond state_terms.
    @property
    def thrust(self):
        return self.aircraft.thrust

    def take(self, idx) -> PlantModel:
        return PlantModel(self.base, *(f[idx] if isinstance(f, np.ndarray) else f for f in self.factors))

    def item(self, i: int) -> PlantModel:
        return PlantModel(self.base, *(float(f[i]) if isinstance(f, np.ndarray) else f for f in self.factors))


class Actuators(NamedTuple):
    """Dynamics the point-mass model leaves out (the paper's open question of a stability augmentation
    system): floats or arrays of shape (n,). Zero means "off" for each.

    alpha_wn_rad_s : natural frequency of the second-order angle-of-attack inner loop, rad/s
        (alpha'' = wn^2 (alpha_c - alpha) - 2 zeta wn alpha').
    alpha_zeta : its damping ratio.
    engine_tau_s : first-order thrust lag, s (eta' = (eta_c - eta) / tau).
    alpha_rate_limit_rad_s, eta_rate_limit_per_s : command rate limits, applied to each sampled
        command against the previous applied one (rate times the control period).
    """

    alpha_wn_rad_s: float | np.ndarray = 0.0
    alpha_zeta: float | np.ndarray = parameters.ACTUATORS["alpha_damping"].default
    engine_tau_s: float | np.ndarray = 0.0
    alpha_rate_limit_rad_s: float | np.ndarray = 0.0
    eta_rate_limit_per_s: float | np.ndarray = 0.0

    def any_on(self) -> bool:
        return bool(
            np.any(np.asarray(self.alpha_wn_rad_s) > 0)
            or np.any(np.asarray(self.engine_tau_s) > 0)
            or np.any(np.asarray(self.alpha_rate_limit_rad_s) > 0)
            or np.any(np.asarray(self.eta_rate_limit_per_s) > 0)
        )

    def take(self, idx) -> Actuators:
        return Actuators(*(np.asarray(v, float)[idx] if np.ndim(v) else v for v in self))

    def item(self, i: int) -> Actuators:
        return Actuators(*(float(v[i]) if np.ndim(v) else float(v) for v in self))


class ActuatorState(NamedTuple):
    """alpha (rad), its rate d alpha / d tau, throttle eta: what the plant flies with under actuators;
    and the last applied (rate-limited) command."""

    alpha: float | np.ndarray
    alpha_rate: float | np.ndarray
    eta: float | np.ndarray
    cmd_eta: float | np.ndarray
    cmd_alpha: float | np.ndarray

    def take(self, idx) -> ActuatorState:
        return ActuatorState(*(v[idx] for v in self))


class FlightPlant:
    """The plant of one flight (floats) or a batch (arrays): aircraft with errors, wind, actuators.

    Without actuators :meth:`advance` is :meth:`tf_core.simulation.Plant.advance` on this aircraft and
    wind (the same code). With actuators the state gains alpha, its rate and eta (:class:`ActuatorState`,
    kept in the plant between calls of :meth:`advance` for one flight; explicit in the batch).
    """

    def __init__(self, model: PlantModel, wind=None, actuators: Actuators | None = None) -> None:
        self.model = model
        self.aircraft = model  # what Plant and the loggers read state terms from
        self.wind = wind
        self.actuators = actuators if (actuators is not None and actuators.any_on()) else None
        self._plant = Plant(model.aircraft if model._scale is None else model, wind)
        self.act: ActuatorState | None = None
        self._act_const = None

    def take(self, idx) -> FlightPlant:
        wind = self.wind.take(idx) if self.wind is not None else None
        out = FlightPlant(self.model.take(idx), wind, None)
        out.actuators = self.actuators.take(idx) if self.actuators is not None else None
        return out

    def item(self, i: int) -> FlightPlant:
        wind = self.wind.item(i) if self.wind is not None else None
        act = self.actuators.item(i) if self.actuators is not None else None
        return FlightPlant(self.model.item(i), wind, act)

    def start_actuators(self, eta, alpha) -> None:
        """Actuators at rest on the controls (eta, alpha) (the reference's at x = 0: trimmed)."""
        if self.actuators is not None:
            zero = alpha * 0.0
            self.act = ActuatorState(alpha, zero, eta, eta, alpha)

    def limit(self, act: ActuatorState, eta, alpha, dt_s: float):
        """The applied command: the new one moved at most rate * dt from the last applied one."""
        a = self.actuators
        ops_clip = np.clip if _is_array(eta, alpha, act.cmd_eta) else (lambda x, lo, hi: min(max(x, lo), hi))
        if np.any(np.asarray(a.eta_rate_limit_per_s) > 0):
            r = a.eta_rate_limit_per_s * dt_s
            lim = act.cmd_eta + ops_clip(eta - act.cmd_eta, -r, r)
            eta = (
                np.where(a.eta_rate_limit_per_s > 0, lim, eta) if _is_array(lim) else (lim if r > 0 else eta)
            )
        if np.any(np.asarray(a.alpha_rate_limit_rad_s) > 0):
            r = a.alpha_rate_limit_rad_s * dt_s
            lim = act.cmd_alpha + ops_clip(alpha - act.cmd_alpha, -r, r)
            alpha = (
                np.where(a.alpha_rate_limit_rad_s > 0, lim, alpha)
                if _is_array(lim)
                else (lim if r > 0 else alpha)
            )
        return eta, alpha

    def _act_constants(self):
        """What the actuator rates use that is constant over a flight, evaluated once (same bits)."""
        if self._act_const is None:
            a = self.actuators
            inner = a.alpha_wn_rad_s > 0
            lag = a.engine_tau_s > 0
            wn = a.alpha_wn_rad_s * TIME_SCALE_S  # rad per unit of tau
            tau_e = a.engine_tau_s / TIME_SCALE_S
            if isinstance(inner, np.ndarray):
                # one flag where all flights agree (np.where would pick every element anyway)
                inner = True if inner.all() else (False if not inner.any() else inner)
            if isinstance(lag, np.ndarray):
                lag = True if lag.all() else (False if not lag.any() else lag)
            # wn * wn * (alpha_c - al) - 2.0 * zeta * wn * q: the products of constants first, as
            # Python evaluates them; an engine without lag holds eta at its command (tau_e = 0
            # would divide by zero)
            self._act_const = (inner, lag, wn * wn, 2.0 * a.alpha_zeta * wn, tau_e + (tau_e == 0), tau_e > 0)
        return self._act_const

    def _rates(self, X, h, V, g, al, q, e, eta_c, alpha_c, ops=None):
        inner, lag, wn2, damp, tau_den, tau_on = self._act_constants()
        alpha = _pick(inner, al, alpha_c)
        eta = _pick(lag, e, eta_c)
        r = time_rates(self._plant.aircraft, X, h, V, g, eta, alpha, self.wind, ops)
        dq = wn2 * (alpha_c - al) - damp * q
        de = (eta_c - e) / tau_den * tau_on
        return (*r, q, dq, de)

    def _rk4_act(self, s: PlantState, act: ActuatorState, dtau, eta_c, alpha_c, ops=None):
        y = (s.X, s.h, s.V, s.gamma, act.alpha, act.alpha_rate, act.eta)

        def rates(_stage, y):
            return self._rates(*y, eta_c, alpha_c, ops)

        out = rk4_step(rates, y, dtau)
        return (
            PlantState(out[0], out[1], out[2], out[3], s.t_s + dtau * TIME_SCALE_S),
            ActuatorState(out[4], out[5], out[6], eta_c, alpha_c),
        )

    def rk4(self, s: PlantState, act: ActuatorState | None, dtau, eta, alpha, ops=None):
        """One RK4 step of length dtau (floats, or arrays with per-flight dtau).

        ``ops``: the batch's :class:`~tf_core.held_ops.HeldOps` for this period (arrays only).
        """
        if self.actuators is None:
            return self._plant._rk4(s, dtau, eta, alpha, ops), None
        return self._rk4_act(s, act, dtau, eta, alpha, ops)

    def advance(self, state: PlantState, dt_s: float, eta: float, alpha: float, substeps: int, x_stop=None):
        """One flight: as :meth:`Plant.advance` (the actuator state is kept in the plant)."""
        if self.actuators is None:
            return self._plant.advance(state, dt_s, eta, alpha, substeps, x_stop)
        check_hold(dt_s, substeps)
        eta, alpha = self.limit(self.act, eta, alpha, dt_s)

        def step(s, act, dtau):
            return self._rk4_act(s, act, dtau, eta, alpha)

        s, self.act = advance_held(step, state, self.act, dt_s / TIME_SCALE_S / substeps, substeps, x_stop)
        return s

    def land_on(self, s, act, x_stop, dtau_max, eta, alpha):
        """:func:`tf_core.simulation.land_on` for one flight of this plant, with its actuator state."""

        def step(s, act, dtau):
            return self.rk4(s, act, dtau, eta, alpha)

        return land_on(step, s, act, x_stop, dtau_max)


def end_of_flight(touched, X, t_s, x_final: float, max_time_s: float, stop_on_ground_contact: bool):
    """The end rules on the state a command answers, in their order: ``(contact, at_xf, late)``.

    Floats (one flight: bools) or arrays (a batch: masks, at most one True per flight). A flight that
    has touched the ground ends there if asked; else at x_f; else past the time limit. ``^ True`` is
    logical not for bools and bool arrays alike.
    """
    contact = touched & stop_on_ground_contact
    at_xf = (X >= x_final) & (contact ^ True)
    late = (t_s > max_time_s) & ((contact | at_xf) ^ True)
    return contact, at_xf, late


END_ORDER = (FlightEvent.GROUND_CONTACT, FlightEvent.X_FINAL, FlightEvent.TIME_LIMIT)
"""The final events of :func:`end_of_flight`'s masks, in order (divergence comes after the step): with
``diverged``, :data:`tf_core.events.END_EVENTS`, each final by :func:`tf_core.events.is_final` when
stopping on ground contact (``test/test_events.py`` checks both)."""


class SampledFlight:
    """The plant side of one sampled flight (what the sim node and :func:`simulate_sampled` step).

    Parameters
    ----------
    plant : Plant or FlightPlant
    terrain : Terrain
        For ground-contact detection.
    initial : PlantState
    x_final : float
        End of the flight, dimensionless X (the reference's x_f).
    rate_hz : float
        Control rate; the plant advances ``1 / rate_hz`` s per command.
    substeps : int
        RK4 sub-steps per control period.
    stop_on_ground_contact : bool
    max_time_s : float
        A flight still going at this simulated time ends with ``FlightEvent.TIME_LIMIT``.
    """

    def __init__(
        self,
        plant,
        terrain: Terrain,
        initial: PlantState,
        x_final: float,
        rate_hz: float,
        substeps: int,
        stop_on_ground_contact: bool,
        max_time_s: float,
        start_controls: tuple[float, float] | None = None,
    ) -> None:
        """``start_controls``: (eta, alpha) the actuators of a :class:`FlightPlant` start at rest on."""
        check_state(initial, "initial")
        if start_controls is not None and isinstance(plant, FlightPlant):
            plant.start_actuators(*start_controls)
        check_rate(rate_hz, substeps)
        self.plant = plant
        self.ground = GroundMonitor(terrain)
        self.x_final = x_final
        self.dt_s = 1.0 / rate_hz
        self.substeps = substeps
        self.stop_on_ground_contact = stop_on_ground_contact
        self.max_time_s = max_time_s
        self.state: PlantState = initial
        self.steps = 0
        self.ended: str | None = None

    terrain = property(lambda self: self.ground.terrain)
    active = None
    """One flight has no batch indices (the loop's sensors and observers take None)."""

    @property
    def flying(self) -> bool:
        return self.ended is None

    def step(self, eta: float, alpha: float, clearance_ft: float | None = None) -> list[str]:
        """Apply the command that answers :attr:`state`; returns the events, in order.

        ``clearance_ft``: :func:`~tf_core.simulation.ground_clearance_ft` of :attr:`state`, if the
        caller has it already. After a final event (:data:`tf_core.events.END_EVENTS`) :attr:`ended`
        is set and :attr:`state` is the last state of the flight.
        """
        if self.ended is not None:
            raise RuntimeError(f"flight already ended ({self.ended})")
        s = self.state
        events = []
        first_contact = self.ground.contact is None
        if self.ground.check(s, clearance_ft) and first_contact:
            events.append(FlightEvent.GROUND_CONTACT)
        ends = end_of_flight(
            self.ground.contact is not None,
            s.X,
            s.t_s,
            self.x_final,
            self.max_time_s,
            self.stop_on_ground_contact,
        )
        for event, hit in zip(END_ORDER, ends, strict=True):
            if hit:
                self.ended = event
                return events if event == FlightEvent.GROUND_CONTACT else [*events, event]
        try:
            s = self.plant.advance(s, self.dt_s, eta, alpha, self.substeps, x_stop=self.x_final)
        except ArithmeticError:  # overflow or division by zero: the plant left any meaningful state
            self.ended = FlightEvent.DIVERGED
            return [*events, FlightEvent.DIVERGED]
        self.steps += 1
        self.state = s
        if not state_is_valid(s.X, s.h, s.V, s.gamma):
            self.ended = FlightEvent.DIVERGED
            events.append(FlightEvent.DIVERGED)
        return events

    def command(self, eta: float, alpha: float, clearance_ft: float | None = None) -> bool:
        """:meth:`step` for :func:`fly_sampled`: whether the flight flies on."""
        self.step(eta, alpha, clearance_ft)
        return self.ended is None


def check_rate(rate_hz: float, substeps: int) -> None:
    parameters.SIMULATION["rate_hz"].check(rate_hz, unit=True)  # the ranges are declared there
    parameters.SIMULATION["substeps"].check(substeps)


def _take_state(s: PlantState, keep) -> PlantState:
    return PlantState(*(v[keep] for v in s))


class SampledBatch:
    """The plant side of n sampled flights together (arrays); each ends on its own (same rules, same
    order as :class:`SampledFlight`). ``model_code`` (:data:`~tf_core.parameters.MODEL_CODES`) chooses
    what runs the plant's periods: C where :mod:`tf_core.compiled_batch` covers the plant
    (``compiled``, ``auto``; :attr:`model_report` says which ran), or numpy (``python``).

    Attributes
    ----------
    active : ndarray of int
        Batch indices of the flights still flying; :attr:`state` and :attr:`plant` hold those only.
    ended : list of str or None
        Per batch index, the final event once there is one.
    contact : list of dict or None
        Per batch index, the first ground contact {"x_ft", "t_s", "depth_ft"} (depth: deepest).
    final_state : list of PlantState or None
        Per batch index, the last state of an ended flight.
    """

    def __init__(
        self,
        plant: FlightPlant,
        terrain: Terrain,
        initial: PlantState,
        x_final: float,
        rate_hz: float,
        substeps: int,
        stop_on_ground_contact: bool,
        max_time_s: float,
        model_code: str = "python",
    ) -> None:
        check_rate(rate_hz, substeps)
        n = len(initial.X)
        initial = PlantState(*(np.asarray(v, float).copy() for v in initial))
        for i in range(n):
            check_state(PlantState(*(float(v[i]) for v in initial)), f"initial[{i}]")
        self.plant = plant
        self.terrain = terrain
        self.x_final = x_final
        self.dt_s = 1.0 / rate_hz
        self.substeps = substeps
        self.stop_on_ground_contact = stop_on_ground_contact
        self.max_time_s = max_time_s
        self.state = initial
        self.active = np.arange(n)
        self.act: ActuatorState | None = None
        self.ended: list[str | None] = [None] * n
        self.contact: list[dict | None] = [None] * n
        self._touched = np.zeros(n, bool)  # has had ground contact, per batch index
        self.final_state: list[PlantState | None] = [None] * n
        self.steps = 0
        from .compiled_batch import select_batch

        # the periods in C where the plant is covered (tf_core.compiled_batch), else numpy's
        self.compiled, self.model_report = select_batch(
            plant, substeps, self.dt_s, x_final, model_code, flights=n
        )

    @property
    def flying(self) -> bool:
        return len(self.active) > 0

    def start_actuators(self, eta, alpha) -> None:
        """The batch's actuators at rest on the controls: :meth:`FlightPlant.start_actuators`'."""
        self.plant.start_actuators(eta, alpha)
        self.act = self.plant.act

    def _finish(self, local: np.ndarray, event: str, state: PlantState) -> None:
        for j in np.nonzero(local)[0]:
            i = int(self.active[j])
            self.ended[i] = event
            self.final_state[i] = PlantState(*(float(v[j]) for v in state))

    def _keep(self, keep: np.ndarray) -> None:
        if keep.all():
            return
        self.active = self.active[keep]
        self.state = _take_state(self.state, keep)
        self.plant = self.plant.take(keep)
        if self.compiled is not None:
            self.compiled = self.compiled.take(keep)
        if self.act is not None:
            self.act = self.act.take(keep)

    def step(self, eta: np.ndarray, alpha: np.ndarray, clearance_ft: np.ndarray | None = None) -> np.ndarray:
        """Apply the commands answering :attr:`state` (one per active flight).

        ``clearance_ft``: :func:`~tf_core.simulation.ground_clearance_ft` of :attr:`state`, if the
        caller has it already. Returns the keep mask over the flights that were active: False where
        the flight ended (the controller drops the same ones).
        """
        s = self.state
        if clearance_ft is None:
            clearance_ft = ground_clearance_ft(self.terrain, s.X, s.h)
        below = clearance_ft < 0.0
        if below.any():
            for j in np.nonzero(below)[0]:
                i = int(self.active[j])
                self.contact[i] = note_contact(self.contact[i], s.X[j], s.t_s[j], -clearance_ft[j])
            self._touched[self.active[below]] = True
        ends = end_of_flight(
            self._touched[self.active],
            s.X,
            s.t_s,
            self.x_final,
            self.max_time_s,
            self.stop_on_ground_contact,
        )
        done = np.zeros(len(s.X), bool)
        for event, hit in zip(END_ORDER, ends, strict=True):
            self._finish(hit, event, s)
            done |= hit
        keep = ~done
        self._keep(keep)
        eta, alpha = eta[keep], alpha[keep]
        if len(self.active) == 0:
            return keep
        nxt, act = self._advance(self.state, self.act, eta, alpha)
        bad = ~state_is_valid(nxt.X, nxt.h, nxt.V, nxt.gamma)
        self.state, self.act = nxt, act
        self.steps += 1
        if bad.any():
            self._finish(bad, FlightEvent.DIVERGED, nxt)
            self._keep(~bad)
            keep = keep.copy()
            keep[np.nonzero(keep)[0][bad]] = False
        return keep

    command = step
    """The stepper protocol of :func:`fly_sampled` (one flight's :meth:`SampledFlight.command`)."""

    def _advance(self, s: PlantState, act, eta, alpha):
        if self.compiled is None:
            return self._advance_numpy(self.plant, s, act, eta, alpha)
        applied = self.plant.limit(act, eta, alpha, self.dt_s) if act is not None else (eta, alpha)
        out, out_act, redo = self.compiled.period(self.plant, s, act, *applied)
        if redo.any():
            # the flights the C leaves to numpy (tf_core.compiled_batch): their period on numpy alone
            j = np.nonzero(redo)[0]
            again, again_act = self._advance_numpy(
                self.plant.take(j),
                _take_state(s, j),
                act.take(j) if act is not None else None,
                eta[j],
                alpha[j],
            )
            for v, w in zip(out, again, strict=True):
                v[j] = w
            if act is not None:
                for v, w in zip(out_act, again_act, strict=True):
                    v[j] = w
        return out, out_act

    def _advance_numpy(self, plant, s: PlantState, act, eta, alpha):
        # tf_core.simulation.advance_held on arrays: every flight steps on together until one would
        # pass x_f; that one lands on it by the one flight's land_on and is then held.
        if act is not None:
            eta, alpha = plant.limit(act, eta, alpha, self.dt_s)
        dtau = self.dt_s / TIME_SCALE_S / self.substeps
        landed = np.zeros(len(s.X), bool)
        ops = HeldOps(alpha)  # the command is held over the period: its trig once
        with np.errstate(all="ignore"):
            for _ in range(self.substeps):
                nxt, nact = plant.rk4(s, act, dtau, eta, alpha, ops)
                over = nxt.X >= self.x_final
                if not (over.any() or landed.any()):  # the common case: every flight steps on
                    s, act = nxt, nact
                    continue
                over &= ~landed
                go = ~landed & ~over
                s = PlantState(*(np.where(go, a, b) for a, b in zip(nxt, s, strict=True)))
                if act is not None:
                    act = ActuatorState(*(np.where(go, a, b) for a, b in zip(nact, act, strict=True)))
                for j in np.nonzero(over)[0]:
                    # Landing on x_f: the scalar secant of the flight alone, once per flight.
                    one = plant.item(int(j))
                    sj = PlantState(*(float(v[j]) for v in s))
                    aj = ActuatorState(*(float(v[j]) for v in act)) if act is not None else None
                    try:
                        out, oact = one.land_on(sj, aj, self.x_final, dtau, float(eta[j]), float(alpha[j]))
                    except ArithmeticError:
                        out, oact = PlantState(math.nan, math.nan, math.nan, math.nan, sj.t_s), aj
                    if act is not None and oact is None:  # this flight's actuators are all off
                        oact = aj
                    for v, x in zip(s, out, strict=True):
                        v[j] = x
                    if act is not None:
                        for v, x in zip(act, oact, strict=True):
                            v[j] = x
                landed |= over
                if landed.all():
                    break
        return s, act


class BatchOutcome(NamedTuple):
    """What :func:`simulate_batch` returns, per batch index."""

    ended: list
    contact: list
    final_state: list
    steps: int
    model_report: str = "python"
    """What ran the plant's periods (:func:`tf_core.compiled_batch.select_batch`'s report)."""


class SolveTimes:
    """Wall time of every controller call of a sampled loop, and how many flights it solved.

    One entry per control period: ``times_s[i]`` (s, ``time.perf_counter``) around the controller's
    solve with its reference look-up (for a :class:`~tf_core.simulation.ControllerCore` the loop
    looks the reference up and hands it over; any other controller, the NMPC, looks it up inside
    its call), ``flights[i]`` the flights in that call (1 for one flight; the flights still flying
    for a batch). A batch's cost per flight and period is :meth:`per_flight_s`; one flight's is its
    call's time.
    """

    def __init__(self) -> None:
        self.times_s: list[float] = []
        self.flights: list[int] = []

    def per_flight_s(self) -> np.ndarray:
        """Each call's time divided by its flights, s."""
        return np.asarray(self.times_s, float) / np.maximum(np.asarray(self.flights, float), 1.0)


def fly_sampled(
    stepper, controller, sensors=None, observer=None, protect=None, progress=None, solve_times=None
) -> int:
    """THE sampled loop: one flight (:class:`SampledFlight`) or a batch (:class:`SampledBatch`).

    Every ``1 / rate_hz`` s, until no flight flies on: the controller solves on the state it sees
    (``sensors.measure``), ``protect(seen, result) -> result`` may replace its command (one flight's
    fly-up monitor), ``observer(idx, state, result, step)`` sees the sample, and the stepper applies
    the command (``stepper.command``: end checks, plant step, divergence). Flights that end are dropped
    from the controller and the sensors too. Returns the number of samples. ``solve_times``
    (:class:`SolveTimes`) records each controller call's wall time; the loop times it itself so that
    one flight, a batch and either law are timed alike.

    The reference at the sample and its clearance are computed once per step and shared by the
    controller (a :class:`~tf_core.simulation.ControllerCore`), the observer (if it
    ``takes_shared_terms``) and the end checks; they would each look them up again otherwise.
    """
    controller.reset()
    sensors = sensors.fresh() if sensors is not None else None
    batched = stepper.active is not None
    core = isinstance(controller, ControllerCore)
    shared = observer is not None and getattr(observer, "takes_shared_terms", False)
    table = controller.reference
    terrain = stepper.terrain
    k = 0
    while stepper.flying:
        s = stepper.state
        seen = sensors.measure(stepper.active, s, k) if sensors is not None else s
        if solve_times is not None and core:
            # the law's reference look-up is part of its solve (a ControllerCore would do it itself;
            # the NMPC does its own inside the call), so it is timed with it
            t0 = time.perf_counter()
        ref = table.at(s.X) if (core or shared) else None
        # the sensors leave X as it is (the same object): the reference is the true X's
        args = (seen.X, seen.h, seen.V, seen.gamma, ref if seen.X is s.X else None) if core else seen[:4]
        if solve_times is not None and not core:
            t0 = time.perf_counter()
        if batched:
            with np.errstate(all="ignore"):  # flights about to be dropped may hold inf or NaN
                res = controller.solve(*args)
        else:
            res = controller.solve(*args)
        if solve_times is not None:
            solve_times.times_s.append(time.perf_counter() - t0)
            solve_times.flights.append(stepper.active.size if batched else 1)
        if protect is not None:
            res = protect(seen, res)
            if core:
                controller.applied(res.eta, res.alpha)  # (the model-error estimate's command)
        clearance = ground_clearance_ft(terrain, s.X, s.h)
        if observer is not None:
            if shared:
                observer(stepper.active, s, res, k, ref=ref, clearance_ft=clearance)
            else:
                observer(stepper.active, s, res, k)
        keep = stepper.command(res.eta, res.alpha, clearance)
        if batched and not keep.all():
            controller.take(keep)
            if sensors is not None:
                sensors.take(keep)
        k += 1
        if progress is not None:
            progress(stepper)
    return k


def simulate_batch(
    plant: FlightPlant,
    controller: ControllerCore,
    terrain: Terrain,
    initial: PlantState,
    rate_hz: float = parameters.SIMULATION["rate_hz"].default,
    substeps: int = parameters.SIMULATION["substeps"].default,
    stop_on_ground_contact: bool = False,
    max_time_s: float = parameters.FLIGHT["max_flight_time_s"].default,
    sensors=None,
    observer=None,
    progress=None,
    solve_times: SolveTimes | None = None,
    model_code: str = "python",
) -> BatchOutcome:
    """n sampled flights together (see the module docstring): :func:`fly_sampled` on a batch.

    ``model_code`` (:data:`~tf_core.parameters.MODEL_CODES`): the plant's periods in C where
    :mod:`tf_core.compiled_batch` covers the plant (``compiled``, ``auto``), or numpy (``python``).
    """
    batch = SampledBatch(
        plant,
        terrain,
        initial,
        controller.reference.x_final,
        rate_hz,
        substeps,
        stop_on_ground_contact,
        max_time_s,
        model_code,
    )
    ref0 = controller.reference.at(batch.state.X)
    batch.start_actuators(ref0.eta, ref0.alpha)
    k = fly_sampled(batch, controller, sensors, observer, progress=progress, solve_times=solve_times)
    return BatchOutcome(batch.ended, batch.contact, batch.final_state, k, batch.model_report)


class SensorErrors:
    """The state the controller sees: true + bias + sigma * n, n ~ N(0, 1) per sample (h, V, gamma).

    Biases and standard deviations are in the paper's units (h dimensionless, V Mach, gamma rad),
    floats (one flight) or arrays of shape (n,). Each flight draws its noise from its own stream
    (``seeds``: one ``numpy.random.SeedSequence`` per flight) in blocks of :attr:`BLOCK` samples, so a
    flight sees the same noise alone or in any batch.
    """

    BLOCK = 256

    def __init__(self, bias, sigma, seeds) -> None:
        self.bias = tuple(bias)
        self.sigma = tuple(sigma)
        self.noisy = any(np.any(np.asarray(v) != 0.0) for v in self.sigma)
        self.scalar = not _is_array(*self.bias, *self.sigma)
        self.seeds = list(seeds) if not self.scalar else [seeds]
        self._gens = [np.random.Generator(np.random.PCG64(ss)) for ss in self.seeds] if self.noisy else []
        self._buf = None

    def fresh(self) -> SensorErrors:
        """The same sensors from the start of every flight's stream (each run draws from a fresh copy)."""
        return SensorErrors(self.bias, self.sigma, self.seeds if not self.scalar else self.seeds[0])

    def take(self, keep) -> None:
        idx = np.nonzero(keep)[0] if np.asarray(keep).dtype == bool else np.asarray(keep)
        self.bias = tuple(np.asarray(b)[idx] if np.ndim(b) else b for b in self.bias)
        self.sigma = tuple(np.asarray(v)[idx] if np.ndim(v) else v for v in self.sigma)
        self.seeds = [self.seeds[int(i)] for i in idx]
        if self.noisy:
            self._gens = [self._gens[int(i)] for i in idx]
            if self._buf is not None:
                self._buf = self._buf[idx]

    def item(self, i: int) -> SensorErrors:
        """Flight i's sensors alone, from the start of its stream (for a scalar re-run)."""

        def pick(v):
            return float(v[i]) if np.ndim(v) else float(v)

        return SensorErrors([pick(b) for b in self.bias], [pick(v) for v in self.sigma], self.seeds[i])

    def measure(self, active, s: PlantState, k: int) -> PlantState:
        (bh, bv, bg), (sh, sv, sg) = self.bias, self.sigma
        if not self.noisy:
            return s._replace(h=s.h + bh, V=s.V + bv, gamma=s.gamma + bg)
        j = k % self.BLOCK
        if j == 0:
            self._buf = np.stack([g.standard_normal((self.BLOCK, 3)) for g in self._gens])
        n = self._buf[:, j, :]
        if self.scalar:
            nh, nv, ng = (float(x) for x in n[0])
        else:
            nh, nv, ng = n[:, 0], n[:, 1], n[:, 2]
        return s._replace(h=s.h + (bh + sh * nh), V=s.V + (bv + sv * nv), gamma=s.gamma + (bg + sg * ng))
