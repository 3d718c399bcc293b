"""Gains by search (``tf-tune``): the law's weights scored on a set of flights, searched with Optuna.

The objective is one function, :func:`score_flights`, over a list of :class:`TuningFlight` (the six
scenarios of Sec. IV and dispersed flights drawn around them, or any other set). Each flight is flown
in sampled mode (what the nodes run); the score is lexicographic, folded into one number:

1. ground contacts (each flight that touches the ground, the terrain without its clearance);
2. the worst undershoot below the reference over all flights (ft);
3. the mean settling distance: downrange after which |Δy| stays within :data:`SETTLE_BAND_FT`;

with two constraints: nominal tracking stays exact (|Δy| at most :data:`NOMINAL_TOLERANCE_FT` on the
nominal flight, above everything; with Δ = 0 the law returns r* for any weights, so only the
fixed-point tolerance can spoil it), and the terminal errors of each paper scenario are no worse than
with the paper's gains (each |e| at most |e_paper| + floor, floors in :data:`TERMINAL_FLOORS`),
ranked after the contacts and before the undershoot.

The search space is log-uniform in each weight, inside the ranges of
:class:`tf_core.tf_law.LawParameters`; :data:`SEARCH_SPACE` holds the default bounds.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .aircraft import Aircraft
from .events import FlightEvent
from .metrics import TERMINAL_CROSSING_KEYS, flight_metrics, terminal_crossing
from .paper import PAPER_SCENARIOS
from .protection import FlyUpMonitor, FlyUpParameters
from .reference import ReferenceTable
from .scenarios import Scenario, load_scenario
from .simulation import Dispersion, simulate_sampled
from .terrain import Terrain
from .tf_law import LawParameters, critical_q_h
from .units import LENGTH_SCALE_FT
from .wind import SinusoidalVerticalWind

SCORING_SCENARIOS = tuple(n for n in PAPER_SCENARIOS if n != "nominal")
"""The default scoring set: every paper scenario but the nominal one, whose tracking is exact for any
weights (the law returns r* where every error is zero)."""
SEARCH_SPACE = {
    "delta": (1e-3, 2e-2),
    "q_h": (1e2, 1e7),
    "q_v": (1e-2, 1e2),
    "q_gamma": (1e-1, 1e2),
    "r_eta": (1e-4, 1e-1),
    "r_alpha": (1e-3, 1e1),
}
"""Default log-uniform bounds of each weight (inside LawParameters' ranges)."""
SCHEDULE_SPACE = {
    "schedule_near_ft": (10.0, 500.0),
    "schedule_width_ft": (10.0, 1000.0),
}
"""``tf-tune --schedule``: log-uniform bounds of the gain schedule's band (:mod:`tf_core.schedule`), ft:
its near edge, and its width (``schedule_far_ft`` = near + width, so the band is never empty). The far
weights are searched in :data:`SEARCH_SPACE` under ``far_<name>``; the near weights are each
scenario's own."""
SETTLE_BAND_FT = 20.0
"""|Δy| band of the settling distance, ft."""
NOMINAL_TOLERANCE_FT = 0.05
"""Largest |Δy| on the nominal flight for its tracking to count as exact, ft: above the sampled loop's
own error with the paper's gains (0.025 ft at 100 Hz, measured on this version), far below any
tracking error that matters."""
TERMINAL_FLOORS = {"dy_f_ft": 0.01, "dv_f_fps": 0.1, "dgamma_f_deg": 0.001}
"""The resolution of "no worse than the paper gains'": a terminal error counts as worse only where it
exceeds the paper gains' by more than this, so errors below it are equal whatever the paper gains'
value, and so are two errors this close (until 2026-12-24 the floor applied to small errors only:
|e| <= max(|e_paper|, floor); README, gains by search)."""
CONTACT_WEIGHT = 1e6
VIOLATION_WEIGHT = 1e4
UNDERSHOOT_WEIGHT = 100.0
SETTLE_WEIGHT = 1e-2
CONSTRAINT_WEIGHT = 1e8


@dataclass(frozen=True)
class TuningFlight:
    """One flight of the scoring set: a scenario (its dispersion, model error and wind) by label."""

    label: str
    scenario: Scenario


def paper_flights() -> list[TuningFlight]:
    """The six scenarios of Sec. IV."""
    return [TuningFlight(n, load_scenario(n)) for n in PAPER_SCENARIOS]


def dispersed_flights(count: int, seed: int = 14) -> list[TuningFlight]:
    """``count`` flights drawn around the paper's scenarios (a scalar stand-in for a campaign).

    Each draws the initial errors uniformly (Δy 0-1,400 ft, Δv -100-+557.5 ft/s, Δγ ±10°), the plant's
    C_Lα factor in [0.7, 1] and C_D0 factor in [1, 2] (Eq. 55's span), and, for one flight in three, a
    vertical wind of Eq. 59 with amplitude up to 60 ft/s.
    """
    rng = np.random.default_rng(seed)
    base = load_scenario("case2")
    out = []
    for i in range(count):
        dy, dv, dg = rng.uniform(0.0, 1400.0), rng.uniform(-100.0, 557.5), rng.uniform(-10.0, 10.0)
        cla, cd0 = rng.uniform(0.7, 1.0), rng.uniform(1.0, 2.0)
        w = rng.uniform(0.0, 60.0) if i % 3 == 2 else 0.0
        sc = dataclasses.replace(
            base,
            name=f"dispersed{i:03d}",
            description="tf-tune dispersed flight",
            dispersion=Dispersion(float(dy), float(dv), float(dg)),
            cl_alpha_factor=float(cla),
            cd0_factor=float(cd0),
            wind=SinusoidalVerticalWind(float(w)) if w > 0.0 else None,  # Eq. 59's wavelength
        )
        out.append(TuningFlight(sc.name, sc))
    return out


def settling_distance_ft(arrays: dict, reference: ReferenceTable, band_ft: float = SETTLE_BAND_FT) -> float:
    """Downrange after which |Δy| stays within ``band_ft`` (0 if it always does; x_f if it never settles)."""
    X = np.asarray(arrays["X"], float)
    dh = (np.asarray(arrays["h"], float) - reference.at(X).h) * LENGTH_SCALE_FT
    out = np.nonzero(np.abs(dh) > band_ft)[0]
    if out.size == 0:
        return 0.0
    i = int(out[-1])
    return float(X[min(i + 1, len(X) - 1)] * LENGTH_SCALE_FT)


def fly(
    flight: TuningFlight,
    law: LawParameters | Mapping[str, float] | None,
    aircraft: Aircraft,
    terrain: Terrain,
    reference: ReferenceTable,
    protection: FlyUpParameters | None = None,
    substeps: int | None = None,
    stop_on_contact: bool = False,
) -> dict[str, Any]:
    """Fly one flight in sampled mode with weights ``law`` (None: the scenario's; a mapping: fields laid
    over the scenario's own law, as a gain schedule's far weights and band) and score it.

    ``stop_on_contact`` ends the flight at a ground contact (a search need not fly on: the contact
    decides the score; the undershoot is then the depth reached)."""
    if isinstance(law, Mapping):
        law = dataclasses.replace(flight.scenario.law, **law)
    sc = flight.scenario if law is None else dataclasses.replace(flight.scenario, law=law)
    monitor = None if protection is None else FlyUpMonitor(aircraft, terrain, protection)
    log = simulate_sampled(
        sc.plant(aircraft),
        sc.controller(aircraft, reference),
        terrain,
        sc.initial_state(reference),
        sc.simulation.rate_hz,
        substeps or sc.simulation.substeps,
        stop_on_ground_contact=stop_on_contact,
        protection=monitor,
    )
    arrays = log.arrays()
    m = flight_metrics(arrays, reference, terrain, log.ended, log.ground_contact)
    m["settling_distance_ft"] = settling_distance_ft(arrays, reference)
    # how the flight meets x_f: in Eq. 59's gusts the terminal errors are one point of an oscillation
    m.update(
        terminal_crossing(arrays, reference)
        if m["dy_f_ft"] is not None
        else dict.fromkeys(TERMINAL_CROSSING_KEYS)
    )
    m["label"] = flight.label
    return m


@dataclass(frozen=True)
class Score:
    """The lexicographic score of one set of weights on a set of flights (lower is better)."""

    value: float
    contacts: int
    worst_undershoot_ft: float
    mean_settling_ft: float
    nominal_exact: bool
    terminal_violations: float
    flights: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def score_metrics(results: Sequence[dict], baseline: dict[str, dict] | None = None) -> Score:
    """Fold per-flight metrics (from :func:`fly`) into a :class:`Score`.

    ``baseline`` maps a label to the paper gains' metrics of that flight; the terminal errors of those
    flights must be no worse (a penalty otherwise).
    """
    contacts = sum(1 for m in results if m["crashed"] or m["ended"] != FlightEvent.X_FINAL)
    worst = max(0.0, max(-m["min_dh_ft"] for m in results))
    settle = float(np.mean([m["settling_distance_ft"] for m in results]))
    nominal = [m for m in results if m["label"] == "nominal"]
    exact = all(m["max_abs_dh_ft"] <= NOMINAL_TOLERANCE_FT for m in nominal)
    violations = 0.0
    for m in results:
        b = (baseline or {}).get(m["label"])
        if b is None:
            continue
        for key, floor in TERMINAL_FLOORS.items():
            if m[key] is None:
                violations += 1.0
                continue
            limit = (abs(b[key]) if b[key] is not None else math.inf) + floor
            violations += max(0.0, abs(m[key]) / limit - 1.0)
    value = fold(contacts, worst, settle, exact, violations)
    return Score(value, contacts, worst, settle, exact, violations, len(results))


def fold(
    contacts: int, worst_undershoot_ft: float, mean_settling_ft: float, nominal_exact: bool, violations: float
):
    """The lexicographic score as one number: nominal exactness, contacts, terminal errors worse than the
    paper gains' (capped at 50 units, so that they never outweigh a contact), undershoot, settling."""
    return (
        CONSTRAINT_WEIGHT * (not nominal_exact)
        + VIOLATION_WEIGHT * min(violations, 50.0)
        + CONTACT_WEIGHT * contacts
        + UNDERSHOOT_WEIGHT * worst_undershoot_ft
        + SETTLE_WEIGHT * mean_settling_ft
    )


def refolded(user_attrs: dict) -> float:
    """A stored trial's score folded again from its parts (so the weights of :func:`fold` may change)."""
    return fold(
        user_attrs["contacts"],
        user_attrs["worst_undershoot_ft"],
        user_attrs["mean_settling_ft"],
        user_attrs["nominal_exact"],
        user_attrs["terminal_violations"],
    )


def score_flights(
    law: LawParameters | None,
    flights: Sequence[TuningFlight],
    aircraft: Aircraft,
    terrain: Terrain,
    reference: ReferenceTable,
    protection: FlyUpParameters | None = None,
    substeps: int | None = None,
    baseline: dict[str, dict] | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[Score, list[dict]]:
    """The objective: fly every flight with weights ``law`` and score the set (see the module docstring)."""
    results = []
    for f in flights:
        results.append(fly(f, law, aircraft, terrain, reference, protection, substeps))
        if progress is not None:
            progress(len(results))
    return score_metrics(results, baseline), results


def damping_ratio_to_critical(law: LawParameters) -> float:
    """Q_h / Q_h,crit of Eq. 38 (1: critical damping of Δh; below: overdamped; Q_γ = 0 gives inf)."""
    crit = critical_q_h(law.delta, law.q_gamma) if law.q_gamma > 0.0 else 0.0
    return law.q_h / crit if crit > 0.0 else math.inf


def law_from_trial_params(params: dict, base: LawParameters | None = None) -> LawParameters:
    """LawParameters from an Optuna trial's parameters (the weights of SEARCH_SPACE)."""
    base = base or LawParameters()
    return LawParameters(
        **{**base.as_dict(), **{k: float(v) for k, v in params.items() if k in SEARCH_SPACE}}
    )


def schedule_search_space() -> dict[str, tuple[float, float]]:
    """``tf-tune --schedule``'s parameters and bounds: the far weights, then the band."""
    return {**{f"far_{k}": b for k, b in SEARCH_SPACE.items()}, **SCHEDULE_SPACE}


def schedule_from_trial_params(params: dict, bias_time_constant_s: float = 0.0) -> dict[str, float]:
    """The fields a ``--schedule`` trial lays over each scenario's own law (checked by LawParameters):
    the far weights, the band's edges, and the model-error estimate held for the study."""
    near = float(params["schedule_near_ft"])
    out = {f"far_{k}": float(params[f"far_{k}"]) for k in SEARCH_SPACE}
    out.update(schedule_near_ft=near, schedule_far_ft=near + float(params["schedule_width_ft"]))
    out["bias_time_constant_s"] = float(bias_time_constant_s)
    LawParameters(**out)  # every range, and near < far
    return out


def shown_law(law: LawParameters | Mapping[str, float]) -> LawParameters:
    """The law a report shows for ``law``: itself, or a mapping laid over Eq. 52's defaults."""
    return LawParameters(**law) if isinstance(law, Mapping) else law


def searched_weights(law: LawParameters) -> dict[str, float]:
    """The weights the search chose: a schedule's far weights and band, else the law's weights."""
    if law.scheduled:
        out = {f"far_{k}": getattr(law, f"far_{k}") for k in SEARCH_SPACE}
        out.update(schedule_near_ft=law.schedule_near_ft, schedule_far_ft=law.schedule_far_ft)
        return out
    return {k: getattr(law, k) for k in SEARCH_SPACE}


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``points`` (n, 2), both columns minimised, by the first."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    front, best = [], math.inf
    for i in order:
        if points[i, 1] < best:
            front.append(int(i))
            best = points[i, 1]
    return np.asarray(front, dtype=int)
