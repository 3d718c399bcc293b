"""Automatic fly-up protection: a ground-collision monitor modelled on Auto-GCAS (not in the paper).

The paper's law tracks its reference and knows nothing of the ground: started high, both controls
saturate in the dive and its pull-up can come too late (case 2, model error, wind with Δy(0) = 600 ft
end below ground with the substitute aircraft). The monitor guards the law the way automatic
ground-collision avoidance guards a pilot. Every control period it predicts the *recovery*: the
current command held for a reaction delay, then the strongest pull-up the aircraft can fly (full
throttle, angle of attack at its limit until the flight path reaches a climb angle, then held
there), through the plant's angle-of-attack and engine lags where the plant has them, over a
look-ahead time, against the terrain ahead. Only when that recovery would pass below the ground plus a
minimum clearance does it take over, and it flies the recovery itself; once a recovery started from the
law's command is safe again (by a margin) and the aircraft climbs away from the terrain, it hands control
back by blending from its command to the law's over a release time, so the command has no jump.

A flight whose recovery stays clear is never touched: the monitor returns the law's command object
itself, so such a flight is bit-for-bit the flight without protection.

Units: the core's (paper's) dimensionless state (Eq. 20) and seconds for times; clearances in ft, as
the rest of the core reports them. :meth:`FlyUpMonitor.predict` takes floats (one flight) or numpy
arrays (a batch of flights, one recovery each); the stateful engage/release logic is per flight.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import numpy as np

from .aircraft import Aircraft
from .dynamics import NUMPY_OPS, forces, ops_for
from .errors import InputError
from .terrain import Terrain
from .units import FT_TO_M, LENGTH_SCALE_FT, TIME_SCALE_S
from .wind import VerticalWind


@dataclass(frozen=True)
class FlyUpParameters:
    """Settings of the fly-up monitor (each with its allowed range, checked on construction).

    Parameters
    ----------
    min_clearance_ft : float
        The recovery must stay this high above the ground (terrain without its clearance), ft, [0, 5000].
    reaction_delay_s : float
        Time the current command is held before the predicted pull-up starts, s, [0, 5]. The actual
        fly-up starts at once, so the delay is margin for late detection and for the lags not modelled.
    look_ahead_s : float
        Length of the predicted recovery, s, (0, 60].
    climb_gamma_deg : float
        Flight-path angle the recovery pulls to and holds, deg, (0, 60); above the terrain's steepest
        slope, so that a recovery that has reached it climbs away from the ground.
    climb_gain : float
        Angle of attack per flight-path error of the recovery, rad/rad, (0, 100]: alpha = alpha_hold +
        gain (gamma_climb - gamma), saturated, so far below the climb angle the pull is at alpha_max.
    alpha_lag_s, engine_lag_s : float
        First-order time constants of the plant's angle-of-attack inner loop and engine, s, [0, 20]
        (0: the plant follows the command at once, as the paper's point-mass model does).
    step_s : float
        RK4 step of the prediction, s, (0, 1].
    release_margin_ft : float
        Hysteresis of the hand-back: a recovery from the law's command must clear min_clearance_ft by
        this much, ft, [0, 5000].
    release_time_s : float
        Blend from the fly-up command back to the law's, s, [0, 60] (0: hand back in one period).
    lift_factor, drag_factor : float
        The recovery is predicted for an aircraft with C_Lα times ``lift_factor``, (0, 1], and C_D0
        times ``drag_factor``, [1, 10], of the controller's model: a pessimistic aircraft, as a real
        fly-up does not rely on the nominal performance. The defaults are the worst plant of Eq. 55's
        model-error study (0.7 and 2), so the fly-up comes in time for that plant too.
    """

    min_clearance_ft: float = 50.0
    reaction_delay_s: float = 0.25
    look_ahead_s: float = 10.0
    climb_gamma_deg: float = 10.0
    climb_gain: float = 3.0
    alpha_lag_s: float = 0.0
    engine_lag_s: float = 0.0
    step_s: float = 0.2
    release_margin_ft: float = 50.0
    release_time_s: float = 1.0
    lift_factor: float = 0.7
    drag_factor: float = 2.0

    LIMITS = {
        "min_clearance_ft": (0.0, 5000.0, False),
        "reaction_delay_s": (0.0, 5.0, False),
        "look_ahead_s": (0.0, 60.0, True),
        "climb_gamma_deg": (0.0, 60.0, True),
        "climb_gain": (0.0, 100.0, True),
        "alpha_lag_s": (0.0, 20.0, False),
        "engine_lag_s": (0.0, 20.0, False),
        "step_s": (0.0, 1.0, True),
        "release_margin_ft": (0.0, 5000.0, False),
        "release_time_s": (0.0, 60.0, False),
        "lift_factor": (0.0, 1.0, True),
        "drag_factor": (1.0, 10.0, False),
    }
    """name -> (lo, hi, lo_open): the allowed range of each field (hi closed; climb_gamma_deg below 60)."""

    def __post_init__(self) -> None:
        for name, (lo, hi, lo_open) in self.LIMITS.items():
            v = getattr(self, name)
            ok = (
                isinstance(v, int | float)
                and math.isfinite(v)
                and (v > lo if lo_open else v >= lo)
                and v <= hi
            )
            if name == "climb_gamma_deg":
                ok = ok and v < hi
            if not ok:
                bracket = "(" if lo_open else "["
                close = ")" if name == "climb_gamma_deg" else "]"
                raise InputError(f"fly_up {name} = {v!r}: allowed range {bracket}{lo:g}, {hi:g}{close}")

    def as_dict(self) -> dict:
        return asdict(self)


class SiField(NamedTuple):
    """A FlyUpParameters field as a node parameter in SI units (REP 103)."""

    name: str
    """Node parameter name."""
    field: str
    """FlyUpParameters field."""
    to_si: float
    """Factor from the field's unit to the parameter's."""
    description: str


SI_FIELDS = (
    SiField(
        "fly_up_min_clearance_m",
        "min_clearance_ft",
        FT_TO_M,
        "lowest clearance above ground of the recovery, m",
    ),
    SiField(
        "fly_up_reaction_delay_s", "reaction_delay_s", 1.0, "command held before the predicted pull-up, s"
    ),
    SiField("fly_up_look_ahead_s", "look_ahead_s", 1.0, "length of the predicted recovery, s"),
    SiField(
        "fly_up_climb_angle_rad",
        "climb_gamma_deg",
        math.pi / 180.0,
        "flight-path angle the recovery holds, rad",
    ),
    SiField("fly_up_climb_gain", "climb_gain", 1.0, "recovery alpha per flight-path error, rad/rad"),
    SiField("fly_up_alpha_lag_s", "alpha_lag_s", 1.0, "plant's angle-of-attack lag in the prediction, s"),
    SiField("fly_up_engine_lag_s", "engine_lag_s", 1.0, "plant's engine lag in the prediction, s"),
    SiField("fly_up_step_s", "step_s", 1.0, "RK4 step of the prediction, s"),
    SiField(
        "fly_up_release_margin_m", "release_margin_ft", FT_TO_M, "hand-back hysteresis over the clearance, m"
    ),
    SiField("fly_up_release_time_s", "release_time_s", 1.0, "blend back to the law's command, s"),
)
"""The monitor's node parameters: one per FlyUpParameters field (defaults and ranges from it, in SI)."""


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
    """"fly_up" when a fly-up starts in this period, "fly_up_end" when the hand-back completes, else None."""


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


def _clip(x, lo, hi):
    if isinstance(x, np.ndarray):
        return np.clip(x, lo, hi)
    return lo if x < lo else (hi if x > hi else x)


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
        # The delay in equal steps of at most step_s, so the pull-up starts exactly at its end.
        n_delay = int(math.ceil(p.reaction_delay_s / p.step_s - 1e-9))
        delay = min(p.reaction_delay_s, p.look_ahead_s)
        n_pull = max(1, int(math.ceil((p.look_ahead_s - delay) / p.step_s - 1e-9)))
        self._steps = [(delay / n_delay / TIME_SCALE_S, True)] * n_delay if n_delay else []
        self._steps += [(p.step_s / TIME_SCALE_S, False)] * n_pull
        # Early end of a calm-air prediction: climbing 1 deg steeper than the steepest upslope of the
        # terrain (sampled every 25 ft, held flat beyond its end), the recovery can only gain clearance.
        grid = np.arange(0.0, terrain.x_final_ft + 25.0, 25.0)
        steepest = math.atan(max(0.0, float(np.max(terrain.profile_ft(grid)[1]))))
        exit_gamma = steepest + math.radians(1.0)
        self._exit_gamma = exit_gamma if wind is None and exit_gamma < self._gamma_c else None
        self.reset()

    def reset(self) -> None:
        """Forget the flight so far (a new flight starts with the law alone)."""
        self._f = _Flight()

    # --- the predicted recovery --------------------------------------------------------------------

    def _rates(self, X, h, V, g, a, e, a_cmd, e_cmd, ops):
        """d/dtau of (X, h, V, gamma, alpha, eta): time_rates' Eqs. 17-19 (56-58) plus the lags."""
        ac = self.recovery_aircraft
        p = self.params
        terms = ac.state_terms(h, V)
        a_t, a_l, a_d = forces(terms, e, a)
        cg, sg = ops.cos(g), ops.sin(g)
        dx = V * cg
        dh = V * sg
        dv = a_t * ops.cos(a) - a_d - sg
        dg = (a_t * ops.sin(a) + a_l - cg) / V
        if self.wind is not None:
            w, w_x = self.wind(X)
            dh = dh + w
            dv = dv - dx * w_x * sg
            dg = dg - w_x * cg * cg
        da = (a_cmd - a) * (TIME_SCALE_S / p.alpha_lag_s) if p.alpha_lag_s > 0.0 else 0.0 * a
        de = (e_cmd - e) * (TIME_SCALE_S / p.engine_lag_s) if p.engine_lag_s > 0.0 else 0.0 * e
        return dx, dh, dv, dg, da, de

    def _recovery_command(self, g, alpha_hold):
        """Full throttle; alpha pulls to the climb angle (saturated far below it) and holds it."""
        ac = self.aircraft
        return _clip(
            alpha_hold + self.params.climb_gain * (self._gamma_c - g), ac.alpha_min_rad, ac.alpha_max_rad
        )

    def predict(self, X, h, V, gamma, eta, alpha) -> Prediction:
        """The recovery from state (X, h, V, gamma) with the command (eta, alpha) held for the delay.

        Floats (one flight) or arrays (a batch, one recovery each). Returns the lowest clearance
        above the ground over the look-ahead. In calm air a recovery that climbs steeper than the
        terrain's steepest upslope (and so can only gain clearance from there on) ends early.
        """
        ac = self.recovery_aircraft
        p = self.params
        ops = ops_for(X, h, V, gamma, eta, alpha)
        batch = ops is NUMPY_OPS
        lags = p.alpha_lag_s > 0.0 or p.engine_lag_s > 0.0
        # Angle of attack that holds the climb angle (small-alpha lift balance at full throttle), from
        # the current state's aerodynamics: the recovery's trim, kept for the whole prediction.
        terms = ac.state_terms(h, V)
        alpha_hold = ops.cos(self._gamma_c) / (terms.a_tmax * ac.eta_max + terms.qs_w * terms.cl_alpha)
        e_max = ac.eta_max
        recovery = self._recovery_command
        rates = self._rates
        # Lagged controls start at the command now applied (the plant's lagged state is not measured).
        st = (X, h, V, gamma, alpha, eta)
        xs, ys = [X], [h]
        exit_gamma = self._exit_gamma
        for dtau, held in self._steps:
            half = 0.5 * dtau
            c6 = dtau / 6.0
            ks = []
            for c in (0.0, half, half, dtau):
                s = st if c == 0.0 else tuple(a + c * d for a, d in zip(st, ks[-1], strict=True))
                if held:
                    a_cmd, e_cmd = alpha, eta
                else:
                    a_cmd, e_cmd = recovery(s[3], alpha_hold), e_max
                # Without lags the plant flies the command itself (re-evaluated at every RK4 stage).
                a_act, e_act = (s[4], s[5]) if lags else (a_cmd, e_cmd)
                ks.append(rates(s[0], s[1], s[2], s[3], a_act, e_act, a_cmd, e_cmd, ops))
            k1, k2, k3, k4 = ks
            st = tuple(
                a + c6 * (d1 + 2.0 * (d2 + d3) + d4)
                for a, d1, d2, d3, d4 in zip(st, k1, k2, k3, k4, strict=True)
            )
            xs.append(st[0])
            ys.append(st[1])
            if exit_gamma is not None and not held:
                if (st[3] >= exit_gamma).all() if batch else st[3] >= exit_gamma:
                    break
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

    # --- the monitor of one flight -------------------------------------------------------------------

    def step(self, X: float, h: float, V: float, gamma: float, t_s: float, law, dt_s: float):
        """One control period: the command to apply, given the law's result ``law`` (LawResult).

        Returns ``(result, FlyUpCommand)``: ``result`` is ``law`` itself while the monitor stays out
        (so the flight is bit-for-bit the law's), else ``law`` with the applied eta and alpha.
        """
        f = self._f
        p = self.params
        ac = self.aircraft
        pred = self.predict(X, h, V, gamma, law.eta, law.alpha)
        clearance = float(pred.min_clearance_ft)
        f.periods += 1
        f.min_predicted_ft = min(f.min_predicted_ft, clearance)
        x_ft = X * LENGTH_SCALE_FT
        event = None
        if clearance < p.min_clearance_ft:
            if f.blend == 0.0:
                f.events.append(FlyUpEvent(x_ft, t_s))
                event = "fly_up"
            f.blend = 1.0
        elif f.blend > 0.0:
            slope = self.terrain.profile_ft(x_ft)[1]
            climbing = math.tan(gamma) >= slope
            if clearance >= p.min_clearance_ft + p.release_margin_ft and climbing:
                f.blend = 0.0 if p.release_time_s <= dt_s else max(0.0, f.blend - dt_s / p.release_time_s)
                if f.blend == 0.0:
                    ev = f.events[-1]
                    ev.end_x_ft, ev.end_t_s = x_ft, t_s
                    event = "fly_up_end"
        if f.events and (f.events[-1].end_x_ft is None or event == "fly_up_end"):
            f.events[-1].min_predicted_clearance_ft = min(f.events[-1].min_predicted_clearance_ft, clearance)
        if f.blend == 0.0:
            f.applied = (law.eta, law.alpha)
            return law, FlyUpCommand(law.eta, law.alpha, 0.0, clearance, event)
        f.engaged_periods += 1
        # The recovery command at this state (no delay: the fly-up flies now), blended with the law's.
        rec = self.recovery_aircraft
        terms = rec.state_terms(h, V)
        alpha_hold = math.cos(self._gamma_c) / (terms.a_tmax * rec.eta_max + terms.qs_w * terms.cl_alpha)
        a_rec = self._recovery_command(gamma, alpha_hold)
        b = f.blend
        if b == 1.0:
            eta, alpha = ac.eta_max, a_rec
        else:
            eta = law.eta + b * (ac.eta_max - law.eta)
            alpha = law.alpha + b * (a_rec - law.alpha)
        f.applied = (eta, alpha)
        return law._replace(eta=eta, alpha=alpha), FlyUpCommand(eta, alpha, b, clearance, event)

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
