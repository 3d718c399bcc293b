"""Automatic fly-up protection: a ground-collision monitor modelled on Auto-GCAS (not in the paper).

The paper's law tracks its reference and knows nothing of the ground: started high, both controls
saturate in the dive and its pull-up can come too late (case 2, model error, wind with Δy(0) = 600 ft
end below ground with the substitute aircraft). The monitor guards the law the way automatic
ground-collision avoidance guards a pilot. Every control period it predicts the *recovery*: the
current command held for a reaction delay, then the strongest pull-up the aircraft can fly (full
throttle, angle of attack at its limit until the flight path reaches a climb angle, then held
there), through the plant's angle-of-attack and engine lags where the plant has them, over a
look-ahead time, against the terrain ahead. Only when that recovery would pass below the ground plus a
minimum clearance does it take over, and it flies the recovery itself. It hands control back by
blending from its command to the law's over a release time, so the command has no jump, and each
blend step only if the command one step nearer the law's, held for a release hold longer than the
reaction delay, still leaves a recovery that clears the minimum by a margin: a law still diving at its
limit gets control only once that dive is harmless, and does not dive straight back into a fly-up.

A flight whose recovery stays clear is never touched: the monitor returns the law's command object
itself, so such a flight is bit-for-bit the flight without protection.

Units: the core's (paper's) dimensionless state (Eq. 20) and seconds for times; clearances in ft, as
the rest of the core reports them. :meth:`FlyUpMonitor.predict` takes floats (one flight) or numpy
arrays (a batch of flights, one recovery each); the stateful engage/release logic is per flight.
"""

from __future__ import annotations

import array
import math
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from . import parameters
from .aircraft import Aircraft, polyval
from .dynamics import time_rates
from .elementary import NUMPY_OPS, clip_float, ops_for
from .events import ControllerEvent
from .numerics import rk4_step
from .symbolic import is_symbolic
from .terrain import Terrain
from .units import LENGTH_SCALE_FT, TIME_SCALE_S
from .wind import VerticalWind

_FLY_UP, _FLY_UP_END = ControllerEvent.FLY_UP, ControllerEvent.FLY_UP_END
"""The monitor's events, bound once (a module global is read faster than an enum attribute, per period)."""


@dataclass(frozen=True)
class FlyUpParameters:
    """Settings of the fly-up monitor (defaults, units and allowed ranges: :data:`tf_core.parameters.FLY_UP`,
    checked on construction).

    Parameters
    ----------
    min_clearance_ft : float
        The recovery must stay this high above the ground (terrain without its clearance), ft.
    reaction_delay_s : float
        Time the current command is held before the predicted pull-up starts, s. The actual
        fly-up starts at once, so the delay is margin for late detection and for the lags not modelled.
    look_ahead_s : float
        Length of the predicted recovery, s.
    climb_gamma_deg : float
        Flight-path angle the recovery pulls to and holds, deg; above the terrain's steepest
        slope, so that a recovery that has reached it climbs away from the ground.
    climb_gain : float
        Angle of attack per flight-path error of the recovery, rad/rad: alpha = alpha_hold +
        gain (gamma_climb - gamma), saturated, so far below the climb angle the pull is at alpha_max.
    alpha_lag_s, engine_lag_s : float
        First-order time constants of the plant's angle-of-attack inner loop and engine, s
        (0: the plant follows the command at once, as the paper's point-mass model does).
    step_s : float
        RK4 step of the prediction, s.
    release_margin_ft : float
        Hysteresis of the hand-back: the recovery of the hand-back test must clear min_clearance_ft by
        this much, ft.
    release_time_s : float
        Blend from the fly-up command back to the law's, s (0: hand back in one period).
    release_hold_s : float
        The hand-back test's hold, s: each period of a fly-up, the command one blend step
        nearer the law's is held this long before the predicted pull-up; the blend takes that step
        only if the recovery still clears min_clearance_ft + release_margin_ft, else it holds (or
        returns to the full recovery when even the command applied now would not clear the minimum).
        Longer than the reaction delay, so that a law still commanding a dive at its limit is not
        handed control until that dive is harmless, and does not dive straight back into a fly-up.
    lift_factor, drag_factor : float
        The recovery is predicted for an aircraft with C_Lα times ``lift_factor`` and C_D0
        times ``drag_factor`` of the controller's model: a pessimistic aircraft, as a real
        fly-up does not rely on the nominal performance. The defaults are the worst plant of Eq. 55's
        model-error study (0.7 and 2), so the fly-up comes in time for that plant too.
    """

    min_clearance_ft: float = parameters.FLY_UP["min_clearance_ft"].default
    reaction_delay_s: float = parameters.FLY_UP["reaction_delay_s"].default
    look_ahead_s: float = parameters.FLY_UP["look_ahead_s"].default
    climb_gamma_deg: float = parameters.FLY_UP["climb_gamma_deg"].default
    climb_gain: float = parameters.FLY_UP["climb_gain"].default
    alpha_lag_s: float = parameters.FLY_UP["alpha_lag_s"].default
    engine_lag_s: float = parameters.FLY_UP["engine_lag_s"].default
    step_s: float = parameters.FLY_UP["step_s"].default
    release_margin_ft: float = parameters.FLY_UP["release_margin_ft"].default
    release_time_s: float = parameters.FLY_UP["release_time_s"].default
    release_hold_s: float = parameters.FLY_UP["release_hold_s"].default
    lift_factor: float = parameters.FLY_UP["lift_factor"].default
    drag_factor: float = parameters.FLY_UP["drag_factor"].default

    def __post_init__(self) -> None:
        parameters.check_all(self, parameters.FLY_UP, "fly_up")  # ranges: tf_core.parameters.FLY_UP

    def as_dict(self) -> dict:
        return asdict(self)


class SiField(NamedTuple):
    """A FlyUpParameters field as a node parameter in SI units (REP 103)."""

    name: str
    """Node parameter name."""
    field: str
    """FlyUpParameters field."""
    to_si: float
    """Factor from the field's unit to the parameter's (Field.si_factor)."""
    description: str


SI_FIELDS = tuple(
    SiField(name, f, parameters.FLY_UP[f].si_factor, parameters.FLY_UP[f].si().text)
    for name, f in (
        ("fly_up_min_clearance_m", "min_clearance_ft"),
        ("fly_up_reaction_delay_s", "reaction_delay_s"),
        ("fly_up_look_ahead_s", "look_ahead_s"),
        ("fly_up_climb_angle_rad", "climb_gamma_deg"),
        ("fly_up_climb_gain", "climb_gain"),
        ("fly_up_alpha_lag_s", "alpha_lag_s"),
        ("fly_up_engine_lag_s", "engine_lag_s"),
        ("fly_up_step_s", "step_s"),
        ("fly_up_release_margin_m", "release_margin_ft"),
        ("fly_up_release_time_s", "release_time_s"),
        ("fly_up_release_hold_s", "release_hold_s"),
    )
)
"""The monitor's node parameters: one per FlyUpParameters field but the two pessimism factors (unit,
range, default and description from tf_core.parameters.FLY_UP, converted by Field.si)."""


def parameters_from_si(values) -> FlyUpParameters:
    """FlyUpParameters from node parameter values in SI (a mapping with the names of SI_FIELDS)."""
    return FlyUpParameters(**{f.field: float(values[f.name]) / f.to_si for f in SI_FIELDS})


class Prediction(NamedTuple):
    """One predicted recovery (floats, or arrays over a batch)."""

    min_clearance_ft: float | np.ndarray
    """Lowest height of the recovery above the ground, ft."""
    min_x_ft: float | np.ndarray
    """Downrange of that lowest point, ft."""


class FlyUpCommand(NamedTuple):
    """What the monitor decided in one control period."""

    eta: float
    alpha: float
    """Command to apply (the law's, the recovery's, or a blend), dimensionless and rad."""
    blend: float
    """Share of the recovery command in it, [0, 1] (0: the law alone, bit for bit)."""
    predicted_clearance_ft: float
    """Lowest height above ground of the recovery predicted from this state and the law's command, ft."""
    event: str | None
    """:class:`~tf_core.events.ControllerEvent`: ``fly_up`` when a fly-up starts in this period,
    ``fly_up_end`` when the hand-back completes, else None."""


@dataclass
class FlyUpEvent:
    """One fly-up, from its trigger to the end of the hand-back."""

    start_x_ft: float
    start_t_s: float
    end_x_ft: float | None = None
    end_t_s: float | None = None
    min_predicted_clearance_ft: float = math.inf

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class _Flight:
    blend: float = 0.0
    applied: tuple[float, float] | None = None
    events: list[FlyUpEvent] = field(default_factory=list)
    min_predicted_ft: float = math.inf
    periods: int = 0
    engaged_periods: int = 0


GROUND_SAMPLES = 4
"""Ground samples per prediction step (the path between RK4 nodes is interpolated linearly)."""
_FRACTIONS = np.arange(GROUND_SAMPLES) / GROUND_SAMPLES


class _RangeMax:
    """Upper bound of the ground (ft) over any downrange interval, from a precomputed table.

    The ground (``terrain.ground_ft``, whatever its kind: analytic, sampled, raw samples) is sampled
    every ``FINE_FT``; a cell of ``CELL_FT`` gets the largest sample on it (both ends included) plus
    L * FINE_FT / 2, L the largest slope between neighbouring samples (no point between two samples
    lies higher than that above the nearer one), plus ``SLACK_FT`` for the slope steepening between
    samples. A sparse table of cell maxima answers any interval in O(1). Outside [0, x_f] the ground
    is held at its end values, as the terrain does."""

    FINE_FT = 1.0
    CELL_FT = 50.0
    SLACK_FT = 1.0

    def __init__(self, terrain: Terrain) -> None:
        xf = terrain.x_final_ft
        per = int(round(self.CELL_FT / self.FINE_FT))
        n = int(math.ceil(xf / self.CELL_FT)) + 1
        fine = np.minimum(np.arange(n * per + 1) * self.FINE_FT, xf)
        g = np.asarray(terrain.ground_ft(fine), float)
        slope = float(np.max(np.abs(np.diff(g)))) / self.FINE_FT
        ends = np.maximum(g[:-1:per][:n], g[per::per][:n])
        inner = g[: n * per].reshape(n, per).max(axis=1)
        cell = np.maximum(ends, inner) + slope * self.FINE_FT / 2.0 + self.SLACK_FT
        self.table = [cell]
        while 2 ** len(self.table) <= n:
            prev, k = self.table[-1], 2 ** (len(self.table) - 1)
            self.table.append(np.maximum(prev[:-k], prev[k:]))
        self.n = n
        # The same doubles for the float path: indexing an array.array gives a float, not a numpy scalar.
        self._lists = [array.array("d", t) for t in self.table]

    def _cell(self, x_ft):
        """Cell indices of ``x_ft`` in the table (arrays), clipped to it; clipped before the cast to
        integers too, as a quotient past int64 would wrap to cell 0."""
        q = np.clip(np.asarray(x_ft) / self.CELL_FT, -1.0, float(self.n))
        return np.clip(np.floor(q).astype(int), 0, self.n - 1)

    def __call__(self, lo_ft, hi_ft):
        """Bound of the ground over [lo_ft, hi_ft] (floats, or arrays elementwise)."""
        if type(lo_ft) is float and type(hi_ft) is float and math.isfinite(lo_ft + hi_ft):
            # One flight (the monitor's every period): the array path's steps in Python's integers
            # (a floor of the cell index, clipped to the table; the level floor(log2(length)) as the
            # length's bit length - 1, exact), the same entries; numpy's scalar calls cost ~45 us here.
            last = self.n - 1
            a = min(max(math.floor(lo_ft / self.CELL_FT), 0), last)
            b = max(a, min(max(math.floor(hi_ft / self.CELL_FT), 0), last))
            level = (b - a + 1).bit_length() - 1
            t = self._lists[level]
            return max(t[a], t[b - 2**level + 1])
        a, b = self._cell(lo_ft), self._cell(hi_ft)
        b = np.maximum(a, b)
        level = np.floor(np.log2(b - a + 1)).astype(int)
        if level.ndim == 0:
            t = self.table[int(level)]
            return float(max(t[int(a)], t[int(b) - 2 ** int(level) + 1]))
        out = np.empty(a.shape)
        for lv in np.unique(level):
            m = level == lv
            t = self.table[lv]
            out[m] = np.maximum(t[a[m]], t[b[m] - 2**lv + 1])
        return out


def _mix(eta_law, alpha_law, eta_rec, alpha_rec, b):
    """The command with share ``b`` of the recovery's (b = 1: the recovery's itself, exactly)."""
    if isinstance(b, np.ndarray):
        full = b == 1.0
        eta = np.where(full, eta_rec, eta_law + b * (eta_rec - eta_law))
        return eta, np.where(full, alpha_rec, alpha_law + b * (alpha_rec - alpha_law))
    if b == 1.0:
        return eta_rec, alpha_rec
    return eta_law + b * (eta_rec - eta_law), alpha_law + b * (alpha_rec - alpha_law)


def _clip(x, lo, hi):
    if isinstance(x, np.ndarray):
        return np.clip(x, lo, hi)
    if is_symbolic(x):  # clip_float's comparisons, as CasADi selections (a NaN stays NaN there too)
        import casadi

        return casadi.if_else(x < lo, lo, casadi.if_else(x > hi, hi, x))
    return clip_float(x, lo, hi)


class _OneFlight:
    """The decision's selections for one flight (floats): a subset is the flight itself or nothing."""

    value = float
    maximum = max

    @staticmethod
    def where(c, a, b):
        return a if c else b

    @staticmethod
    def both(a, b):
        return a and b

    @staticmethod
    def negate(c):
        return not c

    any = staticmethod(bool)

    @staticmethod
    def select(_mask):
        return None

    @staticmethod
    def take(v, _idx):
        return v

    @staticmethod
    def put(_base, _idx, v):
        return v


class _Flights:
    """The decision's selections for a batch (arrays): a subset is an index array into the batch."""

    value = staticmethod(np.asarray)
    maximum = staticmethod(np.maximum)
    where = staticmethod(np.where)
    both = staticmethod(np.logical_and)
    negate = staticmethod(np.logical_not)

    @staticmethod
    def any(c):
        return bool(np.any(c))

    @staticmethod
    def select(mask):
        return np.nonzero(mask)[0]

    @staticmethod
    def take(v, idx):
        return np.asarray(v)[idx]

    @staticmethod
    def put(base, idx, v):
        out = base.copy()
        out[idx] = v
        return out


class Decision(NamedTuple):
    """One control period of the monitor (one flight: floats; a batch: arrays over its flights)."""

    result: object
    """The LawResult to apply: the law's own object while no flight is in a fly-up, else with the
    applied eta and alpha."""
    blend: float | np.ndarray
    """Share of the recovery command after this period, [0, 1]."""
    clearance_ft: float | np.ndarray
    """Lowest clearance of the recovery predicted from the law's command, ft."""
    started: bool | np.ndarray
    """A fly-up starts in this period."""


def decide(monitor: FlyUpMonitor, X, h, V, gamma, law, was, dt_s: float) -> Decision:
    """The monitor's rule for one period: trigger, hand-back and re-engagement, then the blend.

    The one statement of the rule, for one flight (floats, :meth:`FlyUpMonitor.step`) and for a
    batch (arrays, :class:`tf_core.protection_batch.ProtectedController`). ``was`` is the blend
    before this period. A fly-up starts when the recovery predicted from the law's command passes
    below the minimum clearance. In a fly-up, the blend steps toward the law's command when the
    command one blend step nearer the law's, held ``release_hold_s``, leaves a recovery clearing the
    minimum by the margin; otherwise it holds, or returns to the full recovery when even the command
    applied now would not clear the minimum. The selections (which flights are in a fly-up, which
    still blend) run through ``_OneFlight`` or ``_Flights``; the arithmetic is the same for both.
    """
    xp = _Flights if isinstance(was, np.ndarray) else _OneFlight
    p = monitor.params
    ac = monitor.aircraft
    pred = monitor.predict(X, h, V, gamma, law.eta, law.alpha, need=p.min_clearance_ft)
    clearance = xp.value(pred.min_clearance_ft)
    idle = was == 0.0
    started = xp.both(idle, clearance < p.min_clearance_ft)
    blend = xp.where(started, 1.0, was)
    a_rec = None
    engaged = xp.negate(idle)
    if xp.any(engaged):
        a_rec = monitor.recovery_alpha(h, V, gamma)
        e = xp.select(engaged)
        Xe, he, Ve, ge, le, la, re, we = (
            xp.take(v, e) for v in (X, h, V, gamma, law.eta, law.alpha, a_rec, was)
        )
        step = 1.0 if p.release_time_s <= dt_s else dt_s / p.release_time_s
        b_next = xp.maximum(0.0, we - step)
        eta_n, alpha_n = _mix(le, la, ac.eta_max, re, b_next)
        margin = p.min_clearance_ft + p.release_margin_ft
        c_next = xp.value(
            monitor.predict(Xe, he, Ve, ge, eta_n, alpha_n, release=True, need=margin).min_clearance_ft
        )
        release = c_next >= margin
        new = xp.where(release, b_next, we)
        partial = xp.both(xp.negate(release), we < 1.0)
        if xp.any(partial):
            q = xp.select(partial)
            lq, aq, rq, wq = (xp.take(v, q) for v in (le, la, re, we))
            eta_b, alpha_b = _mix(lq, aq, ac.eta_max, rq, wq)
            c_b = xp.value(
                monitor.predict(
                    *(xp.take(v, q) for v in (Xe, he, Ve, ge)), eta_b, alpha_b, need=p.min_clearance_ft
                ).min_clearance_ft
            )
            new = xp.put(new, q, xp.where(c_b < p.min_clearance_ft, 1.0, xp.take(new, q)))
        blend = xp.put(blend, e, new)
    if not xp.any(blend > 0.0):
        return Decision(law, blend, clearance, started)
    if a_rec is None:
        a_rec = monitor.recovery_alpha(h, V, gamma)
    # The recovery command at this state (no delay: the fly-up flies now), blended with the law's.
    eta, alpha = _mix(law.eta, law.alpha, ac.eta_max, a_rec, blend)
    return Decision(law._replace(eta=eta, alpha=alpha), blend, clearance, started)


class FlyUpMonitor:
    """The ground-collision monitor and fly-up of one flight (see the module docstring).

    Parameters
    ----------
    aircraft : Aircraft
        The controller's model of the aircraft (its control limits bound the recovery).
    terrain : Terrain
        The terrain ahead (its ground, F - clearance, is what the recovery must clear).
    params : FlyUpParameters, optional
    wind : VerticalWind, optional
        A vertical wind the monitor knows (Eqs. 56-58 in its prediction); None: calm air assumed.
    """

    def __init__(
        self,
        aircraft: Aircraft,
        terrain: Terrain,
        params: FlyUpParameters | None = None,
        wind: VerticalWind | None = None,
    ) -> None:
        self.params = params or FlyUpParameters()
        p = self.params
        self.aircraft = aircraft
        # The aircraft the recovery is predicted for: the model with the pessimistic lift and drag.
        self.recovery_aircraft = (
            aircraft
            if p.lift_factor == 1.0 and p.drag_factor == 1.0
            else aircraft.with_model_error(
                aircraft.cl_alpha_factor * p.lift_factor, aircraft.cd0_factor * p.drag_factor
            )
        )
        self.terrain = terrain
        self.wind = wind
        self._gamma_c = math.radians(p.climb_gamma_deg)
        self._steps = self._schedule(p.reaction_delay_s)
        self._release_steps = self._schedule(p.release_hold_s)
        # Early end of a calm-air prediction: climbing 1 deg steeper than the steepest upslope of the
        # terrain (sampled every 25 ft, held flat beyond its end), the recovery can only gain clearance.
        grid = np.arange(0.0, terrain.x_final_ft + 25.0, 25.0)
        steepest = math.atan(max(0.0, float(np.max(terrain.profile_ft(grid)[1]))))
        exit_gamma = steepest + math.radians(1.0)
        self._exit_gamma = exit_gamma if wind is None and exit_gamma < self._gamma_c else None
        self._ground_max = _RangeMax(terrain)
        self.reset()

    def _schedule(self, hold_s: float) -> list[tuple[float, bool]]:
        """RK4 steps (dtau, command held) of a recovery whose command is held ``hold_s``: the hold in
        equal steps of at most step_s, so the pull-up starts exactly at its end."""
        p = self.params
        n_delay = int(math.ceil(hold_s / p.step_s - 1e-9))
        delay = min(hold_s, p.look_ahead_s)
        n_pull = max(1, int(math.ceil((p.look_ahead_s - delay) / p.step_s - 1e-9)))
        steps = [(delay / n_delay / TIME_SCALE_S, True)] * n_delay if n_delay else []
        return steps + [(p.step_s / TIME_SCALE_S, False)] * n_pull

    def reset(self) -> None:
        """Forget the flight so far (a new flight starts with the law alone)."""
        self._f = _Flight()

    # --- the predicted recovery --------------------------------------------------------------------

    def _rates(self, X, h, V, g, a, e, a_cmd, e_cmd, ops):
        """d/dtau of (X, h, V, gamma, alpha, eta): :func:`~tf_core.dynamics.time_rates` plus the lags."""
        p = self.params
        dx, dh, dv, dg = time_rates(self.recovery_aircraft, X, h, V, g, e, a, self.wind, ops)
        da = (a_cmd - a) * (TIME_SCALE_S / p.alpha_lag_s) if p.alpha_lag_s > 0.0 else 0.0 * a
        de = (e_cmd - e) * (TIME_SCALE_S / p.engine_lag_s) if p.engine_lag_s > 0.0 else 0.0 * e
        return dx, dh, dv, dg, da, de

    def _recovery_command(self, g, alpha_hold):
        """Full throttle; alpha pulls to the climb angle (saturated far below it) and holds it."""
        ac = self.aircraft
        return _clip(
            alpha_hold + self.params.climb_gain * (self._gamma_c - g), ac.alpha_min_rad, ac.alpha_max_rad
        )

    def predict(
        self, X, h, V, gamma, eta, alpha, release: bool = False, need: float | None = None
    ) -> Prediction:
        """The recovery from state (X, h, V, gamma) with the command (eta, alpha) held for the delay
        (``release``: for the hand-back test's hold, release_hold_s).

        Floats (one flight) or arrays (a batch, one recovery each). Returns the lowest clearance
        above the ground over the look-ahead. In calm air a recovery that climbs steeper than the
        terrain's steepest upslope (and so can only gain clearance from there on) ends early.

        ``need`` (ft; fast path only): the caller only asks whether the clearance reaches ``need``.
        Where a lower bound proves it does (the recovery's lowest node against the highest ground under
        its whole downrange span, from the running-max table), the ground is not evaluated and that
        bound is returned as the clearance, with ``min_x_ft`` NaN: a lower bound at or above ``need``,
        so every comparison with ``need`` decides as the exact value would.
        """
        ops = ops_for(X, h, V, gamma, eta, alpha)
        batch = ops is NUMPY_OPS
        steps = self._release_steps if release else self._steps
        if self.fast_path and all(type(v) is float for v in (X, h, V, gamma, eta, alpha)):
            path = self._path_floats if self.compiled is None else self.compiled.path
            xs, ys = path(X, h, V, gamma, eta, alpha, steps)
            if need is not None:
                bound = min(ys) * LENGTH_SCALE_FT - self._ground_max(
                    min(xs) * LENGTH_SCALE_FT, max(xs) * LENGTH_SCALE_FT
                )
                if bound >= need:
                    return Prediction(bound, math.nan)
        elif self.fast_path and batch:
            xs, ys = self._path_batch(X, h, V, gamma, eta, alpha, steps)
            if need is not None:
                x_n = np.asarray(xs) * LENGTH_SCALE_FT
                bound = np.min(ys, axis=0) * LENGTH_SCALE_FT - self._ground_max(
                    np.min(x_n, axis=0), np.max(x_n, axis=0)
                )
                if (bound >= need).all():
                    return Prediction(bound, np.full(bound.shape, np.nan))
        else:
            xs, ys = self._path(X, h, V, gamma, eta, alpha, steps, ops)
        scale = LENGTH_SCALE_FT
        # The ground between the RK4 nodes too (a ridge narrower than a step would hide between
        # them): the path interpolated linearly at GROUND_SAMPLES points per step.
        x_n, y_n = np.asarray(xs), np.asarray(ys)
        w = _FRACTIONS.reshape((-1,) + (1,) * (x_n.ndim - 1))
        x_ft = (x_n[:-1, None] * (1.0 - w) + x_n[1:, None] * w).reshape((-1,) + x_n.shape[1:]) * scale
        y_ft = (y_n[:-1, None] * (1.0 - w) + y_n[1:, None] * w).reshape((-1,) + y_n.shape[1:]) * scale
        x_ft = np.concatenate([x_ft, x_n[-1:] * scale])
        y_ft = np.concatenate([y_ft, y_n[-1:] * scale])
        clearance = y_ft - self.terrain.ground_ft(x_ft)
        i = np.argmin(clearance, axis=0)
        if batch:
            cols = np.arange(clearance.shape[1])
            return Prediction(clearance[i, cols], x_ft[i, cols])
        return Prediction(float(clearance[i]), float(x_ft[i]))

    compiled = None
    """A :class:`tf_core.compiled_plant.CompiledRecovery` of this monitor flies the float fast path's
    recovery where set (:func:`tf_core.compiled_plant.select_recovery`; the same nodes, bit for bit)."""

    fast_path = True
    """Fly one flight's recovery with :meth:`_path_floats` (the same arithmetic as :meth:`_path`, in
    fewer Python operations: identical nodes, checked by test_protection_speed) and a batch's with
    :meth:`_path_batch` (each flight's recovery ends at its own early end); False: :meth:`_path`."""

    def alpha_hold(self, h, V, ops):
        """Angle of attack that holds the climb angle (small-alpha lift balance at full throttle), from
        the state's aerodynamics: the recovery's trim, kept for the whole prediction."""
        ac = self.recovery_aircraft
        terms = ac.state_terms(h, V)
        return ops.cos(self._gamma_c) / (terms.a_tmax * ac.eta_max + terms.qs_w * terms.cl_alpha)

    def recovery_step(self, st, dtau, held, alpha, eta, alpha_hold, ops):
        """One RK4 step of the recovery from ``st`` = (X, h, V, gamma, alpha, eta) (the last two: the
        lagged controls): the command (eta, alpha) held (``held``), else the pull-up at full throttle.

        ``held`` is a bool, or a CasADi 0/1 expression (the compiled prediction,
        :mod:`tf_core.compiled_plant`: the same values, each command picked by a selection).
        """
        p = self.params
        lags = p.alpha_lag_s > 0.0 or p.engine_lag_s > 0.0
        e_max = self.recovery_aircraft.eta_max
        recovery, rates = self._recovery_command, self._rates

        def stage(_i, s):
            if held is True or held is False:
                if held:
                    a_cmd, e_cmd = alpha, eta
                else:
                    a_cmd, e_cmd = recovery(s[3], alpha_hold), e_max
            else:
                import casadi

                a_cmd = casadi.if_else(held, alpha, recovery(s[3], alpha_hold))
                e_cmd = casadi.if_else(held, eta, e_max)
            # Without lags the plant flies the command itself (re-evaluated at every RK4 stage).
            a_act, e_act = (s[4], s[5]) if lags else (a_cmd, e_cmd)
            return rates(s[0], s[1], s[2], s[3], a_act, e_act, a_cmd, e_cmd, ops)

        return rk4_step(stage, st, dtau)

    def _path(self, X, h, V, gamma, eta, alpha, steps, ops):
        """The recovery's RK4 nodes (lists of X and h): floats, arrays or CasADi, with the wind."""
        batch = ops is NUMPY_OPS
        alpha_hold = self.alpha_hold(h, V, ops)
        # Lagged controls start at the command now applied (the plant's lagged state is not measured).
        st = (X, h, V, gamma, alpha, eta)
        xs, ys = [X], [h]
        exit_gamma = self._exit_gamma
        for dtau, held in steps:
            st = self.recovery_step(st, dtau, held, alpha, eta, alpha_hold, ops)
            xs.append(st[0])
            ys.append(st[1])
            if exit_gamma is not None and not held:
                if (st[3] >= exit_gamma).all() if batch else st[3] >= exit_gamma:
                    break
        return xs, ys

    def _path_batch(self, X, h, V, gamma, eta, alpha, steps):
        """:meth:`_path` on arrays (one recovery per flight), each flight's recovery ending where it
        climbs past the early-end angle, as a single flight's does: the flights still flying are
        integrated alone (the cost follows them), a finished one's last node is repeated (which adds
        no new point to its clearance)."""
        ac = self.recovery_aircraft
        p = self.params
        ops = NUMPY_OPS
        lags = p.alpha_lag_s > 0.0 or p.engine_lag_s > 0.0
        st = list(np.broadcast_arrays(*(np.asarray(v, float) for v in (X, h, V, gamma, alpha, eta))))
        terms = ac.state_terms(st[1], st[2])
        alpha_hold = ops.cos(self._gamma_c) / (terms.a_tmax * ac.eta_max + terms.qs_w * terms.cl_alpha)
        alpha_hold = np.broadcast_to(alpha_hold, st[0].shape)
        a_held, e_held = st[4], st[5]
        e_max = ac.eta_max
        recovery = self._recovery_command
        rates = self._rates
        last_x, last_h = st[0].copy(), st[1].copy()
        xs, ys = [last_x.copy()], [last_h.copy()]
        rows = None  # indices of the flights still flying (None: all)
        exit_gamma = self._exit_gamma
        for dtau, held in steps:

            def stage(_i, s, held=held, a_held=a_held, e_held=e_held, alpha_hold=alpha_hold):
                if held:
                    a_cmd, e_cmd = a_held, e_held
                else:
                    a_cmd, e_cmd = recovery(s[3], alpha_hold), e_max
                a_act, e_act = (s[4], s[5]) if lags else (a_cmd, e_cmd)
                return rates(s[0], s[1], s[2], s[3], a_act, e_act, a_cmd, e_cmd, ops)

            st = rk4_step(stage, st, dtau)
            if rows is None:
                last_x, last_h = st[0].copy(), st[1].copy()
            else:
                last_x[rows], last_h[rows] = st[0], st[1]
            xs.append(last_x.copy())
            ys.append(last_h.copy())
            if exit_gamma is not None and not held:
                done = st[3] >= exit_gamma
                if done.all():
                    break
                if done.any():
                    keep = ~done
                    rows = np.nonzero(keep)[0] if rows is None else rows[keep]
                    st = [a[keep] for a in st]
                    a_held, e_held, alpha_hold = a_held[keep], e_held[keep], alpha_hold[keep]
        return xs, ys

    def _path_floats(self, X, h, V, gamma, eta, alpha, steps):
        """:meth:`_path` for one flight of floats: the same floating-point operations in the same order
        (so the same nodes, bit for bit), with Aircraft.state_terms, dynamics.specific_forces /
        time_rates, _rates, the recovery command and numerics.rk4_step unrolled inline and, without
        lags, the lag states (whose rates are then zero) left out. Kept because it is faster: the
        generic :meth:`_path` measured 2.1x its time without lags and 3.6x with them (one flight's
        recovery, timeit, one run); the controller evaluates a recovery every control period."""
        ac = self.recovery_aircraft
        p = self.params
        lookup = ac.thrust._lookup_scalar
        exp, cos, sin = math.exp, math.cos, math.sin
        scale_h = ac.atmosphere.scale_height_ft
        weight = ac.weight_lbf
        qs_coeff = ac._qs_w_coeff
        cla_c, cd0_c = ac._cla, ac._cd0
        wind = self.wind
        lag_a = TIME_SCALE_S / p.alpha_lag_s if p.alpha_lag_s > 0.0 else None
        lag_e = TIME_SCALE_S / p.engine_lag_s if p.engine_lag_s > 0.0 else None
        lags = lag_a is not None or lag_e is not None
        a_lo, a_hi = self.aircraft.alpha_min_rad, self.aircraft.alpha_max_rad
        gain, gamma_c = p.climb_gain, self._gamma_c
        e_max = ac.eta_max

        def terms(hh, VV):
            alt = hh * LENGTH_SCALE_FT
            a_tmax = lookup(VV, alt).thrust_lbf / weight
            qs_w = qs_coeff * exp(-alt / scale_h) * VV * VV
            cl = polyval(cla_c, VV)
            return a_tmax, qs_w, cl, polyval(cd0_c, VV)

        a_tmax0, qs_w0, cl0, _ = terms(h, V)
        alpha_hold = cos(gamma_c) / (a_tmax0 * ac.eta_max + qs_w0 * cl0)
        x0, h0, v0, g0, al0, e0 = X, h, V, gamma, alpha, eta
        xs, ys = [X], [h]
        exit_gamma = self._exit_gamma

        def rates(x, hh, VV, g, al, e, held):
            if held:
                a_cmd, e_cmd = alpha, eta
            else:
                r = alpha_hold + gain * (gamma_c - g)
                a_cmd, e_cmd = (a_lo if r < a_lo else (a_hi if r > a_hi else r)), e_max
            a, ee = (al, e) if lags else (a_cmd, e_cmd)
            a_tmax, qs_w, cl, cd0 = terms(hh, VV)
            qs_cla = qs_w * cl
            a_t = ee * a_tmax
            a_l = qs_cla * a
            a_d = qs_w * cd0 + qs_cla * a * a
            cg, sg = cos(g), sin(g)
            dx = VV * cg
            dh = VV * sg
            dv = a_t * cos(a) - a_d - sg
            dg = (a_t * sin(a) + a_l - cg) / VV
            if wind is not None:
                w, w_x = wind(x)
                dh = dh + w
                dv = dv - dx * w_x * sg
                dg = dg - w_x * cg * cg
            if not lags:
                return dx, dh, dv, dg, 0.0, 0.0
            da = (a_cmd - al) * lag_a if lag_a is not None else 0.0 * al
            de = (e_cmd - e) * lag_e if lag_e is not None else 0.0 * e
            return dx, dh, dv, dg, da, de

        for dtau, held in steps:
            half = 0.5 * dtau
            c6 = dtau / 6.0
            k1 = rates(x0, h0, v0, g0, al0, e0, held)
            k2 = rates(
                x0 + half * k1[0],
                h0 + half * k1[1],
                v0 + half * k1[2],
                g0 + half * k1[3],
                al0 + half * k1[4],
                e0 + half * k1[5],
                held,
            )
            k3 = rates(
                x0 + half * k2[0],
                h0 + half * k2[1],
                v0 + half * k2[2],
                g0 + half * k2[3],
                al0 + half * k2[4],
                e0 + half * k2[5],
                held,
            )
            k4 = rates(
                x0 + dtau * k3[0],
                h0 + dtau * k3[1],
                v0 + dtau * k3[2],
                g0 + dtau * k3[3],
                al0 + dtau * k3[4],
                e0 + dtau * k3[5],
                held,
            )
            x0 = x0 + c6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            h0 = h0 + c6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            v0 = v0 + c6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
            g0 = g0 + c6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
            if lags:
                al0 = al0 + c6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
                e0 = e0 + c6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
            xs.append(x0)
            ys.append(h0)
            if exit_gamma is not None and not held and g0 >= exit_gamma:
                break
        return xs, ys

    # --- the monitor of one flight -------------------------------------------------------------------

    def step(self, X: float, h: float, V: float, gamma: float, t_s: float, law, dt_s: float):
        """One control period: the command to apply, given the law's result ``law`` (LawResult).

        Returns ``(result, FlyUpCommand)``: ``result`` is ``law`` itself while the monitor stays out
        (so the flight is bit-for-bit the law's), else ``law`` with the applied eta and alpha. The
        rule is :func:`decide`; this keeps the flight's events and counts.
        """
        f = self._f
        was = f.blend
        d = decide(self, X, h, V, gamma, law, was, dt_s)
        clearance = d.clearance_ft
        f.periods += 1
        f.min_predicted_ft = min(f.min_predicted_ft, clearance)
        x_ft = X * LENGTH_SCALE_FT
        event = None
        if d.started:
            f.events.append(FlyUpEvent(x_ft, t_s))
            event = _FLY_UP
        elif was > 0.0 and d.blend == 0.0:
            ev = f.events[-1]
            ev.end_x_ft, ev.end_t_s = x_ft, t_s
            event = _FLY_UP_END
        f.blend = d.blend
        if f.events and (f.events[-1].end_x_ft is None or event == _FLY_UP_END):
            f.events[-1].min_predicted_clearance_ft = min(f.events[-1].min_predicted_clearance_ft, clearance)
        res = d.result
        f.applied = (res.eta, res.alpha)
        if d.blend > 0.0:
            f.engaged_periods += 1
        return res, FlyUpCommand(res.eta, res.alpha, d.blend, clearance, event)

    def recovery_alpha(self, h, V, gamma):
        """The recovery's angle of attack now (floats or arrays): the pull to the climb angle from the
        trim that holds it (small-alpha lift balance at full throttle, the pessimistic aircraft)."""
        rec = self.recovery_aircraft
        terms = rec.state_terms(h, V)
        alpha_hold = math.cos(self._gamma_c) / (terms.a_tmax * rec.eta_max + terms.qs_w * terms.cl_alpha)
        return self._recovery_command(gamma, alpha_hold)

    @property
    def engaged(self) -> bool:
        """The monitor's command is (partly) the recovery's now."""
        return self._f.blend > 0.0

    def report(self) -> dict:
        """Fly-ups of the flight so far: events (start, end, lowest predicted clearance), counts."""
        f = self._f
        return {
            "fly_ups": len(f.events),
            "events": [e.as_dict() for e in f.events],
            "engaged_periods": f.engaged_periods,
            "periods": f.periods,
            "min_predicted_clearance_ft": f.min_predicted_ft if f.periods else None,
        }
