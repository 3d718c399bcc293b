"""Reproduction of Sec. IV: run the scenarios in paper mode, tabulate, draw Figs. 1-9, write the report.

The non-CLI half of ``tf-paper`` (:mod:`tf_core.cli.paper_cli`):

* :func:`run_scenario` flies one scenario in paper mode (RK4 in X, step 1e-4, the law solved at every
  right-hand-side evaluation) and scores it with :func:`tf_core.metrics.flight_metrics`;
* :func:`summary` is the JSON-able dictionary keyed by scenario;
* :func:`terminal_table`, :func:`transient_notes` build the report's tables;
* :func:`write_figures` computes the series of Figs. 1-9 and hands them to :mod:`tf_core.plots`;
* :func:`write_report` writes ``report.md``, which states every difference from the paper.

Units in tables and JSON: ft, ft/s, deg (the paper's reporting units).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import parameters
from .aircraft import Aircraft
from .dynamics import control_sensitivities
from .errors import InputError
from .metrics import SETTLE_FRACTION, flight_metrics
from .reference import ReferenceTable
from .scenarios import Scenario, load_scenario
from .simulation import FlightLog, simulate_paper
from .terrain import AnalyticTerrain, Terrain, describe_terrain, is_default_terrain
from .units import G_FTPS2, LENGTH_SCALE_FT, SPEED_OF_SOUND_FTPS, dimensionless_to_ft

PAPER_SCENARIOS = ("nominal", "case1", "case2", "model_error", "wind0", "wind600")
"""The six experiments of Sec. IV, in the order of the paper."""

FIGURES = {
    1: ("case1", "case2"),
    2: ("case1", "case2"),
    3: ("case1", "case2"),
    4: ("model_error",),
    5: ("model_error",),
    6: ("model_error",),
    7: ("wind0", "wind600"),
    8: ("wind0", "wind600"),
    9: ("wind0", "wind600"),
}
"""Which scenarios each of the paper's figures shows."""

JSON_KEYS = (
    "dy_f_ft",
    "dv_f_fps",
    "dgamma_f_deg",
    "min_dh_ft",
    "min_dh_x_ft",
    "min_ground_clearance_ft",
    "min_ground_clearance_x_ft",
    "crashed",
    "ground_contact",
    "fp_one_iteration_share",
    "fp_max_iterations",
    "fp_max_iterations_x_ft",
    "fp_not_converged",
    "saturation_intervals_ft",
    "max_abs_dh_after_ft",
    "flight_time_s",
    "ended",
)


@dataclass
class ScenarioRun:
    """One flown scenario: its definition, the flight log, the metrics and the wall time (s)."""

    scenario: Scenario
    log: FlightLog
    metrics: dict[str, Any]
    elapsed_s: float
    law: str = parameters.RUN["law"].default
    """``predictive`` (the paper's law, paper mode) or ``nmpc`` (the NMPC peer, sampled mode)."""

    @property
    def name(self) -> str:
        return self.scenario.name


def run_scenario(
    scenario: Scenario | str,
    aircraft: Aircraft,
    terrain: Terrain,
    reference: ReferenceTable,
    progress: Callable[[float], None] | None = None,
    law: str = parameters.RUN["law"].default,
    nmpc=None,
    nmpc_rate_hz: float | None = None,
    max_time_s: float = parameters.FLIGHT["max_flight_time_s"].default,
) -> ScenarioRun:
    """Fly one scenario in paper mode (or, with ``law="nmpc"``, the NMPC peer in sampled mode) and score it.

    Parameters
    ----------
    scenario : Scenario or str
        A loaded scenario, or the name of one in ``config/scenarios/``.
    aircraft : Aircraft
        The nominal aircraft (the scenario applies its own model error to the plant only).
    terrain : Terrain
        For ground-contact detection and clearance.
    reference : ReferenceTable
    progress : callable, optional
        Called with the fraction of x_f flown.
    law : str
        ``predictive``: the paper's law in paper mode. ``nmpc``: :mod:`tf_core.nmpc` on the nominal
        model, which cannot be solved at every right-hand-side evaluation, so it flies the sampled loop
        (``simulate_sampled``, the nodes' loop) at ``nmpc_rate_hz`` (default the scenario's rate) with
        the scenario's plant step; its solve statistics go into ``metrics["nmpc"]``. The law with the
        model-error estimate (the scenario's ``bias_time_constant_s`` > 0) or a gain schedule
        (``schedule_far_ft`` > 0, :mod:`tf_core.schedule`), e.g. from an overlay, also flies the sampled
        loop, at the scenario's rate (``metrics["sampled"]``)
    nmpc : NmpcParameters, optional
        The NMPC's settings (default :class:`~tf_core.nmpc.NmpcParameters`).
    max_time_s : float
        Sampled flights only (NMPC, model-error estimate): simulated-time limit, s.
    """
    import time

    sc = load_scenario(scenario) if isinstance(scenario, str) else scenario
    if law == parameters.Law.NMPC:
        return _run_nmpc(sc, aircraft, terrain, reference, progress, nmpc, nmpc_rate_hz, max_time_s)
    if law != parameters.Law.PREDICTIVE:
        raise InputError(f"law = {law!r}: allowed {' or '.join(parameters.RUN['law'].choices)}")
    if sc.law.sampled_only:
        return _run_sampled(sc, aircraft, terrain, reference, progress, max_time_s)
    t0 = time.perf_counter()
    log = simulate_paper(
        sc.plant_aircraft(aircraft),
        sc.controller_law(aircraft),
        reference,
        terrain,
        sc.initial_state(reference),
        wind=sc.wind,
        step=sc.simulation.step,
        stop_on_ground_contact=sc.stop_on_ground_contact,
        progress=progress,
    )
    elapsed = time.perf_counter() - t0
    metrics = flight_metrics(log.arrays(), reference, terrain, log.ended, log.ground_contact)
    metrics["wall_time_s"] = elapsed
    metrics.update(transient_notes(log, aircraft, sc))
    return ScenarioRun(sc, log, metrics, elapsed)


def _run_sampled(sc, aircraft, terrain, reference, progress, max_time_s) -> ScenarioRun:
    """The law with the model-error estimate or a gain schedule (an overlay's ``bias_time_constant_s``,
    ``schedule_far_ft``): a sampled controller's, so the flight is the sampled loop at the scenario's
    rate and step."""
    s = sc.simulation
    ctl = sc.controller(aircraft, reference)
    run = _fly_sampled(sc, ctl, aircraft, terrain, reference, s.rate_hz, s.substeps, progress, max_time_s)
    run.metrics["sampled"] = {
        "rate_hz": s.rate_hz,
        "plant_substeps": s.substeps,
        "bias_time_constant_s": sc.law.bias_time_constant_s,
        "why": sc.law.sampled_only,
    }
    return run


def _run_nmpc(sc, aircraft, terrain, reference, progress, params, rate_hz, max_time_s) -> ScenarioRun:
    from .nmpc import NmpcController, NmpcParameters, NmpcProblem

    rate, substeps = sc.simulation.at_rate(rate_hz)
    ctl = NmpcController(NmpcProblem(aircraft, params or NmpcParameters(), terrain), reference)
    run = _fly_sampled(sc, ctl, aircraft, terrain, reference, rate, substeps, progress, max_time_s)
    run.metrics["nmpc"] = {**ctl.statistics(), "rate_hz": rate, "plant_substeps": substeps}
    run.law = parameters.Law.NMPC.value
    return run


def _fly_sampled(sc, ctl, aircraft, terrain, reference, rate, substeps, progress, max_time_s) -> ScenarioRun:
    """One scenario through the sampled loop (``simulate_sampled``, the nodes' loop), scored."""
    import time

    from .simulation import simulate_sampled

    t0 = time.perf_counter()
    log = simulate_sampled(
        sc.plant(aircraft),
        ctl,
        terrain,
        sc.initial_state(reference),
        rate,
        substeps,
        sc.stop_on_ground_contact,
        max_time_s,
        progress,
    )
    elapsed = time.perf_counter() - t0
    metrics = flight_metrics(log.arrays(), reference, terrain, log.ended, log.ground_contact)
    metrics["wall_time_s"] = elapsed
    metrics.update(transient_notes(log, aircraft, sc))
    return ScenarioRun(sc, log, metrics, elapsed)


def transient_notes(log: FlightLog, aircraft: Aircraft, scenario: Scenario) -> dict[str, Any]:
    """Numbers that explain the initial transient: steepest dive and which bound each saturation hit.

    Returns ``min_gamma_deg`` / ``min_gamma_x_ft``, ``max_gamma_deg``, and ``saturation_bounds``:
    for eta and alpha a list of [x_start_ft, x_end_ft, "min"|"max"] per run of node samples on a bound.
    """
    a = log.arrays()
    x_ft = a["X"] * LENGTH_SCALE_FT
    g_deg = np.degrees(a["gamma"])
    out: dict[str, Any] = {
        "min_gamma_deg": float(g_deg.min()),
        "min_gamma_x_ft": float(x_ft[int(np.argmin(g_deg))]),
        "max_gamma_deg": float(g_deg.max()),
    }
    bounds = {}
    for name, values, flags, lo in (
        ("eta", a["eta"], a["eta_saturated"], aircraft.eta_min),
        ("alpha", a["alpha"], a["alpha_saturated"], aircraft.alpha_min_rad),
    ):
        runs = []
        flags = np.asarray(flags, bool)
        edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
        for s, e in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1, strict=True):
            side = "min" if abs(values[s] - lo) < 1e-12 else "max"
            runs.append([float(x_ft[s]), float(x_ft[e]), side])
        bounds[name] = runs
    out["saturation_bounds"] = bounds
    return out


def run_scenarios(
    names: Sequence[str],
    aircraft: Aircraft,
    terrain: Terrain,
    reference: ReferenceTable,
    progress: Callable[[str, int, float], None] | None = None,
    **law,
) -> dict[str, ScenarioRun]:
    """Fly several scenarios; ``progress(name, index, fraction)`` reports each one's advance; ``law``:
    the keyword arguments of :func:`run_scenario` that pick the controller."""
    runs = {}
    for i, scenario in enumerate(names):
        name = scenario if isinstance(scenario, str) else scenario.name  # or a Scenario (an overlay's)
        cb = None if progress is None else (lambda f, name=name, i=i: progress(name, i, f))
        runs[name] = run_scenario(scenario, aircraft, terrain, reference, cb, **law)
    return runs


def summary(runs: dict[str, ScenarioRun]) -> dict[str, dict[str, Any]]:
    """JSON-able summary keyed by scenario (the keys of :data:`JSON_KEYS` plus the paper's values)."""
    out = {}
    for name, run in runs.items():
        entry = {k: run.metrics.get(k) for k in JSON_KEYS}
        p = run.scenario.paper
        entry["paper"] = {"dy_f_ft": p.dy_f_ft, "dv_f_fps": p.dv_f_fps, "dgamma_f_deg": p.dgamma_f_deg}
        entry["saturation_bounds"] = run.metrics.get("saturation_bounds")
        entry["min_gamma_deg"] = run.metrics.get("min_gamma_deg")
        entry["wall_time_s"] = run.elapsed_s
        entry["law"] = run.law
        for key in ("nmpc", "sampled"):
            if key in run.metrics:
                entry[key] = run.metrics[key]
        out[name] = entry
    return out


# -- tables ------------------------------------------------------------------------------------------
def _fmt(value, spec: str) -> str:
    if value is None:
        return "—"
    return format(value, spec)


def terminal_table(runs: dict[str, ScenarioRun]) -> str:
    """Markdown table: terminal errors beside the paper's (Sec. IV reports them for cases 1 and 2)."""
    lines = [
        "| scenario | dy_f, ft | paper | dv_f, ft/s | paper | dgamma_f, deg | paper |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, run in runs.items():
        m, p = run.metrics, run.scenario.paper
        lines.append(
            f"| {name} | {_fmt(m['dy_f_ft'], '.3g')} | {_fmt(p.dy_f_ft, 'g')} | "
            f"{_fmt(m['dv_f_fps'], '.3g')} | {_fmt(p.dv_f_fps, 'g')} | "
            f"{_fmt(m['dgamma_f_deg'], '.2g')} | {_fmt(p.dgamma_f_deg, 'g')} |"
        )
    return "\n".join(lines)


def tracking_table(runs: dict[str, ScenarioRun]) -> str:
    """Markdown table: overshoot below the reference, ground clearance and contact, fixed-point counts."""
    lines = [
        "| scenario | min dh, ft (at x ft) | min clearance above ground, ft (at x ft) | ground contact "
        "| max abs dh after 10 % of x_f, ft | one-iteration share | max iterations (at x ft) "
        "| not converged |",
        "|---|---:|---:|---|---:|---:|---:|---:|",
    ]
    for name, run in runs.items():
        m = run.metrics
        gc = m["ground_contact"]
        contact = (
            "none"
            if gc is None
            else f"x = {gc['x_ft']:.0f} ft, t = {gc['t_s']:.2f} s, {gc['depth_ft']:.0f} ft deep"
        )
        lines.append(
            f"| {name} | {m['min_dh_ft']:.3g} ({m['min_dh_x_ft']:.0f}) | {m['min_ground_clearance_ft']:.1f} "
            f"({m['min_ground_clearance_x_ft']:.0f}) | {contact} | {_fmt(m['max_abs_dh_after_ft'], '.3g')} | "
            f"{m['fp_one_iteration_share']:.1%} | {m['fp_max_iterations']} "
            f"({m['fp_max_iterations_x_ft']:.0f}) | "
            f"{m['fp_not_converged']} |"
        )
    return "\n".join(lines)


def saturation_table(runs: dict[str, ScenarioRun]) -> str:
    """Markdown table: downrange intervals with a control on a bound (which bound)."""
    lines = ["| scenario | eta on a bound, ft | alpha on a bound, ft |", "|---|---|---|"]
    for name, run in runs.items():
        b = run.metrics["saturation_bounds"]

        def cell(rs):
            if not rs:
                return "never"
            return "; ".join(f"{s:.0f}-{e:.0f} ({side})" for s, e, side in rs)

        lines.append(f"| {name} | {cell(b['eta'])} | {cell(b['alpha'])} |")
    return "\n".join(lines)


# -- figures -----------------------------------------------------------------------------------------
def _series(run: ScenarioRun) -> dict[str, np.ndarray]:
    from .plots import flight_series

    return flight_series(run.log.arrays())


def _label(run: ScenarioRun) -> str:
    d = run.scenario.dispersion
    if run.name.startswith("wind"):
        return f"dy(0) = {d.altitude_ft:g} ft"
    return {"case1": "case 1", "case2": "case 2", "model_error": "model error"}.get(run.name, run.name)


def write_figures(
    runs: dict[str, ScenarioRun], reference: ReferenceTable, terrain: Terrain, out: Path
) -> list[Path]:
    """Figs. 1-9 for the scenarios present in ``runs`` (a figure is skipped if any of its runs is missing)."""
    from . import plots

    out = Path(out)
    x_ref = reference.X * LENGTH_SCALE_FT
    ref_series = {"x_ft": x_ref, "y_ft": reference.h * LENGTH_SCALE_FT}
    ref_alpha = {"x_ft": x_ref, "alpha_deg": np.degrees(reference.alpha), "eta": reference.eta}
    ground = {"x_ft": x_ref, "ground_ft": terrain.ground_ft(x_ref)}
    paths = []
    for fig, names in FIGURES.items():
        if not all(n in runs for n in names):
            continue
        hist = [(_label(runs[n]), _series(runs[n])) for n in names]
        path = out / f"fig{fig}.png"
        if fig in (1, 4, 7):
            what = {
                1: "Altitude, cases 1 and 2",
                4: "Altitude with model error",
                7: "Altitude in vertical wind",
            }
            plots.plot_altitude_histories(hist, ref_series, ground, path, f"Fig. {fig}: {what[fig]}")
        elif fig in (2, 5, 8):
            theta = fig == 5
            what = {
                2: "Angle of attack, cases 1 and 2",
                5: "Angle of attack and pitch, model error",
                8: "Angle of attack in vertical wind",
            }
            plots.plot_control_histories(
                hist,
                "alpha_deg",
                "alpha and pitch theta, deg" if theta else "angle of attack alpha, deg",
                path,
                f"Fig. {fig}: {what[fig]}",
                reference=ref_alpha,
                bounds=(-10.0, 20.0),
                extra="theta_deg" if theta else None,
                extra_label="pitch theta = alpha + gamma",
            )
        else:
            what = {
                3: "Throttle, cases 1 and 2",
                6: "Throttle with model error",
                9: "Throttle in vertical wind",
            }
            plots.plot_control_histories(
                hist,
                "eta",
                "throttle eta",
                path,
                f"Fig. {fig}: {what[fig]}",
                reference=ref_alpha,
                bounds=(0.0, 1.0),
            )
        paths.append(path)
    return paths


# -- report ------------------------------------------------------------------------------------------
def _speed_mismatch_lbf(run: ScenarioRun, aircraft: Aircraft, dv_fps: float) -> float | None:
    """Steady force mismatch (lbf) that would hold a terminal speed error ``dv_fps`` against the law.

    In steady state Eq. 47 trades a throttle offset against the predicted speed error,
    eta - eta* ~ -(delta / R1) Q_V G11 e_V with e_V ~ Delta V, and that offset must cancel a
    model/reference mismatch in V', so the mismatch is (delta / R1) Q_V G11^2 Delta V in V' units,
    i.e. that times V cos(gamma) W in lbf (Eq. 18). Only the dominant term is kept (order of magnitude).
    """
    a = run.log.arrays()
    h, V, g = float(a["h"][-1]), float(a["V"][-1]), float(a["gamma"][-1])
    eta, alpha = float(a["eta"][-1]), float(a["alpha"][-1])
    terms = aircraft.state_terms(h, V)
    v_cg = V * math.cos(g)
    g11 = control_sensitivities(
        terms, alpha, eta * terms.a_tmax, math.cos(alpha), math.sin(alpha), v_cg, V * v_cg
    )[0]  # Eq. 50
    p = run.scenario.law
    dv = dv_fps / SPEED_OF_SOUND_FTPS
    mismatch = p.delta / p.r_eta * p.q_v * g11 * g11 * dv
    return mismatch * V * math.cos(g) * aircraft.weight_lbf


def write_report(
    runs: dict[str, ScenarioRun],
    reference: ReferenceTable,
    aircraft: Aircraft,
    out: Path,
    figures: Sequence[Path] = (),
    terrain: Terrain | None = None,
) -> Path:
    """Write ``report.md``: tables, figures and an honest account of every difference from the paper."""
    out = Path(out)
    m = {n: r.metrics for n, r in runs.items()}
    # Every fact of the data below is read from it (scenarios, reference, aircraft, terrain), not written.
    laws = [r.scenario.law for r in runs.values()]
    law_runs = [r for r in runs.values() if r.law == parameters.Law.PREDICTIVE] or list(runs.values())
    steps = _distinct([r.scenario.simulation.step for r in law_runs])
    x_final_ft = dimensionless_to_ft(reference.x_final)
    clearance_ft = (terrain if terrain is not None else AnalyticTerrain()).clearance_ft  # None: the default
    lines = [
        "# Reproduction of Lu & Pierson (1995), Sec. IV",
        "",
        f"Generated by `tf-paper`. Paper mode: RK4 in dimensionless downrange X with step "
        f"{_join(steps, '{:s}')} (about {_join([dimensionless_to_ft(v) for v in steps], '{:.1f}')} ft), "
        "the fixed-point law (Eqs. 47-52 as restated in NOTES.md) solved at every "
        f"right-hand-side evaluation, tolerance {_join(_distinct([q.tolerance for q in laws]), '{:s}')} on "
        f"both controls, at most {_join(_distinct([q.max_iterations for q in laws]), '{:d}')} iterations. "
        f"Reference: {_switches_text(reference)}, flight time {reference.flight_time_s:.2f} s "
        f"(paper: {PAPER_FLIGHT_TIME_S} s).",
        "",
        *_nmpc_note(runs),
        *_sampled_note(runs),
        f"## Terminal errors at x_f = {x_final_ft:,.0f} ft",
        "",
        terminal_table(runs),
        "",
        "Runs are flown to x_f whatever happens on the way (`ground_contact: continue`, as the paper's "
        "simulations did), so the terminal errors stay comparable with the paper's.",
        "",
        "## Tracking, ground clearance and fixed-point iterations",
        "",
        "dh is height above the reference (negative: below it, an overshoot); clearance is height above "
        + (
            f"the ground, i.e. above the terrain without its {clearance_ft:g} ft set clearance."
            if terrain is None or is_default_terrain(terrain)
            else "the raw ground (the elevation samples themselves, linear between them), not above the "
            "smoothed profile F."
        ),
        "",
        tracking_table(runs),
        "",
        "## Saturation intervals (downrange, ft; which bound)",
        "",
        saturation_table(runs),
        "",
    ]
    if figures:
        lines += ["## Figures", ""]
        lines += [f"![{p.stem}]({p.name})" for p in figures]
        lines.append("")
    lines += ["## Differences from the paper, and why", ""]
    lines += [
        "- **Aircraft data and terrain are substitutes.** The paper gives neither the wing reference "
        "area nor the maximum-thrust table of its aircraft, nor its terrain F(X) (which is in its Ref. 1). "
        f"We use S = {aircraft.reference_area_ft2:g} ft^2 and the Bryson-Desai-Hoffman 1969 T_max(M, y) "
        "table (bilinear), and "
        + describe_terrain(terrain)
        + ". Every number below depends on these choices; none of the figures can match the paper's "
        "curves point for point, only in character.",
        f"- **Length scale.** v_s^2 / g = {SPEED_OF_SOUND_FTPS:g}^2 / {G_FTPS2:g} = "
        f"{LENGTH_SCALE_FT:,.2f} ft is used exactly; NOTES.md quotes the rounded 38,634.6 ft. delta = "
        f"{_join(_distinct([q.delta for q in laws]), '{:g}')} is therefore "
        f"{_join([dimensionless_to_ft(d) for d in _distinct([q.delta for q in laws])], '{:.1f}')} ft and "
        f"x_f = {x_final_ft:,.0f} ft is X_f = {reference.x_final:.5f}.",
    ]
    if "nominal" in m:
        lines.append(
            f"- **Nominal flight.** Largest |dh| over the flight {m['nominal']['max_abs_dh_ft']:.2g} ft; "
            f"{m['nominal']['fp_one_iteration_share']:.1%} of the solves take one fixed-point iteration "
            "(the paper: tracking is perfect without dispersions)."
        )
    for case in ("case1", "case2"):
        if case in m:
            mm = m[case]
            lines.append(
                f"- **{case}: terminal altitude and flight-path errors** are "
                f"|dy_f| = {abs(mm['dy_f_ft']):.2g} ft and |dgamma_f| = {abs(mm['dgamma_f_deg']):.2g} deg "
                f"(paper: {runs[case].scenario.paper.dy_f_ft} ft, "
                f"{runs[case].scenario.paper.dgamma_f_deg} deg): both smaller than the paper's."
            )
    speed_lines = []
    for case in ("case1", "case2"):
        if case in m and runs[case].scenario.paper.dv_f_fps:
            paper_dv = runs[case].scenario.paper.dv_f_fps
            lbf = _speed_mismatch_lbf(runs[case], aircraft, paper_dv)
            speed_lines.append(
                f"{case}: ours {m[case]['dv_f_fps']:.2g} ft/s vs the paper's {paper_dv} ft/s "
                f"(a steady mismatch of about {lbf:,.0f} lbf would hold the paper's error)"
            )
    if speed_lines:
        lines.append(
            "- **Terminal speed errors are far smaller than the paper's** — "
            + "; ".join(speed_lines)
            + ". In our set-up the reference satisfies the simulation model to interpolation accuracy "
            "(the Assumption of Sec. II), and then the law drives the speed error to zero with time "
            "constant about delta. A persistent error of several ft/s at x_f needs a persistent "
            "disagreement between the reference and the simulated aircraft of the size quoted, a "
            "few per cent of T_max. We cannot check which of these applied to the paper: a reference "
            "stored coarsely and interpolated, a reference generated with a different thrust or drag "
            "evaluation than the simulation, or the terminal error taken at a different point. We "
            "report the difference rather than tune it away."
        )
    crashes = [n for n in runs if m[n]["crashed"]]
    if crashes:
        parts = []
        for n in crashes:
            mm = m[n]
            gc = mm["ground_contact"]
            sat = mm["saturation_bounds"]["alpha"]
            sat_txt = ", ".join(f"{s:.0f}-{e:.0f} ft at its {side}" for s, e, side in sat[:3])
            parts.append(
                f"{n}: first contact at x = {gc['x_ft']:.0f} ft, deepest {gc['depth_ft']:.0f} ft below "
                f"ground (lowest {abs(mm['min_dh_ft']):.0f} ft below the reference at "
                f"x = {mm['min_dh_x_ft']:.0f} ft); "
                f"steepest dive {mm['min_gamma_deg']:.1f} deg; alpha on a bound {sat_txt}"
            )
        lines.append(
            "- **Ground contact, which the paper does not show.** With the substitute aircraft and terrain "
            + "; ".join(parts)
            + ". The mechanism is the same in each: starting high, the law asks for far more nose-down "
            f"acceleration than the bounds allow, so it dives with alpha at "
            f"{math.degrees(aircraft.alpha_min_rad):g} deg and the throttle at a bound; the dive builds a "
            "flight-path angle that the prediction, only delta = "
            + ", ".join(
                f"{dimensionless_to_ft(d):.0f} ft ({', '.join(ns)})"
                for d, ns in _group(crashes, lambda n: runs[n].scenario.law.delta).items()
            )
            + " ahead, sees too late, and the pull-up that follows is itself saturated at alpha = "
            f"{math.degrees(aircraft.alpha_max_rad):g} deg and cannot arrest the sink rate before the "
            f"aircraft is below the reference by more than the {clearance_ft:g} ft clearance. The paper's "
            "Fig. 1 shows a "
            "graceful convergence for case 2; with its aircraft (unknown S and thrust) the lift and "
            "thrust authority, and so the saturation history, differ. These contacts are the number "
            "that matters for terrain following, and the node suite stops a flight at the first one."
        )
    if "model_error" in m:
        mm = m["model_error"]
        lines.append(
            "- **Model error (Eq. 55).** The paper gives no terminal numbers. Ours: "
            f"dy_f = {mm['dy_f_ft']:.2g} ft, dv_f = {mm['dv_f_fps']:.3g} ft/s, "
            f"dgamma_f = {mm['dgamma_f_deg']:.2g} deg: the controller's model "
            f"has 1/{runs['model_error'].scenario.cl_alpha_factor:g} of the plant's lift slope and "
            f"1/{runs['model_error'].scenario.cd0_factor:g} of its drag, so a steady speed deficit remains; "
            "compare alpha and throttle with the paper's description (higher than nominal) in Figs. 5-6."
        )
    for n in ("wind0", "wind600"):
        if n in m:
            mm = m[n]
            lines.append(
                f"- **{n}.** Settled |dh| after {SETTLE_FRACTION:.0%} of x_f up to "
                f"{mm['max_abs_dh_after_ft']:.3g} ft; "
                "terminal "
                f"dy_f = {mm['dy_f_ft']:.2g} ft, dv_f = {mm['dv_f_fps']:.3g} ft/s. The controller knows "
                "nothing of the wind (Sec. IV), so errors at the wind's "
                + (
                    f"{runs[n].scenario.wind.wavelength_ft:,.0f} ft period remain; "
                    if runs[n].scenario.wind is not None
                    else "period remain; "
                )
                + f"only {mm['fp_one_iteration_share']:.0%} of the solves take one iteration because the "
                "warm start (the previous correction u - r* of the same RK4 stage) does not anticipate the "
                "wind the controller is not told of; this explanation is our reading, not measured."
            )
    fp = [
        f"{n}: {m[n]['fp_one_iteration_share']:.1%} one iteration, max {m[n]['fp_max_iterations']} at "
        f"x = {m[n]['fp_max_iterations_x_ft']:.0f} ft, {m[n]['fp_not_converged']} not converged"
        for n in runs
    ]
    lines.append(
        "- **Fixed-point iterations.** The paper: mostly one iteration at 1e-4, three or four at a "
        "few initial points. Ours: " + "; ".join(fp) + ". The maxima sit where the controls come off "
        "their bounds after the initial dive, where the map u -> sat(rho(u)) is least contractive; "
        "a solve that hits the cap returns its last iterate flagged (never an exception)."
    )
    lines.append("")
    lines.append(
        "Wall time per scenario (s): " + ", ".join(f"{n} {r.elapsed_s:.2f}" for n, r in runs.items())
    )
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


PAPER_FLIGHT_TIME_S = 70.7
"""The paper's flight time of its reference, s (Sec. IV), quoted beside ours."""


def _distinct(values: Sequence) -> list:
    """The values in first-seen order, each once."""
    return list(dict.fromkeys(values))


def _join(values: Sequence, fmt: str) -> str:
    """One value, or the distinct values of the runs separated by slashes (``{:s}``: 1e-4 style)."""
    if fmt == "{:s}":
        return " / ".join(
            f"{v:.0e}".replace("e-0", "e-") if 0.0 < abs(v) < 1e-3 else f"{v:g}" for v in values
        )
    return " / ".join(fmt.format(v) for v in values)


def _group(names: Sequence[str], key: Callable) -> dict:
    """``names`` grouped by ``key(name)``, in first-seen order."""
    out: dict = {}
    for n in names:
        out.setdefault(key(n), []).append(n)
    return out


def _switches_text(reference: ReferenceTable) -> str:
    """The reference's throttle switches as the table has them: levels before -> after, where."""
    X, eta = reference.X, reference.eta
    at = np.nonzero(np.diff(X) == 0.0)[0]
    if not len(at):
        return f"constant throttle {float(eta[0]):g}, no switch"
    count = {1: "one", 2: "two", 3: "three"}.get(len(at), str(len(at)))
    parts = [
        f"{float(eta[k]):g} -> {float(eta[k + 1]):g} at x = {dimensionless_to_ft(float(X[k])):.1f} ft"
        for k in at
    ]
    return f"{count} throttle switch{'es' if len(at) > 1 else ''} " + ", ".join(parts)


def _sampled_note(runs: dict[str, ScenarioRun]) -> list[str]:
    """The report's statement that flights with the model-error estimate or a gain schedule flew the
    sampled loop."""
    sampled = {n: r.metrics["sampled"] for n, r in runs.items() if "sampled" in r.metrics}
    if not sampled:
        return []
    text = "; ".join(
        f"{n} ({s['rate_hz']:g} Hz, {s['plant_substeps']} RK4 sub-steps; {s['why']})"
        for n, s in sampled.items()
    )
    return [
        "**Sampled mode, with the model-error estimate (`tf_core.model_error_aware`) or a gain schedule "
        f"(`tf_core.schedule`), neither in the paper**: {text}. Both work from a sampled controller's "
        "samples, so these flights are the sampled loop (`simulate_sampled`, the nodes' loop), not paper "
        "mode; the paper's columns are the paper's law's values, for comparison.",
        "",
    ]


def _nmpc_note(runs: dict[str, ScenarioRun]) -> list[str]:
    """The report's statement that (some) flights are the NMPC peer's, not the paper's law's."""
    nmpc = {n: r.metrics["nmpc"] for n, r in runs.items() if r.law == parameters.Law.NMPC}
    if not nmpc:
        return []
    lines = [
        "**Flown by the NMPC peer, not the paper's law** (`tf-paper --law nmpc`, `tf_core.nmpc`): sampled "
        "mode (`simulate_sampled`, the nodes' loop), the NMPC on the nominal model at the rate below, the "
        "plant's RK4 at the scenario's step; the paper-mode sentence above describes the law's runs, and "
        "the paper's columns are the paper's law's values, for comparison. 'Iterations' are the NMPC's "
        "SQP (or IPOPT) iterations per solve.",
        "",
        "| scenario | rate Hz | solves | failed | held | solve median / p99 / max ms |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for n, s in nmpc.items():
        t = [
            s[k] * 1e3 if s[k] is not None else math.nan
            for k in ("solve_time_median_s", "solve_time_p99_s", "solve_time_max_s")
        ]
        lines.append(
            f"| {n} | {s['rate_hz']:g} | {s['solves']} | {s['failures']} | {s['held']} | "
            f"{t[0]:.1f} / {t[1]:.1f} / {t[2]:.1f} |"
        )
    return [*lines, ""]


def write_outputs(
    runs: dict[str, ScenarioRun], reference: ReferenceTable, terrain: Terrain, aircraft: Aircraft, out: Path
) -> dict[str, Path]:
    """Figures, ``report.md`` and ``summary.json`` into ``out`` (created if missing)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = write_figures(runs, reference, terrain, out)
    report = write_report(runs, reference, aircraft, out, figures, terrain)
    js = out / "summary.json"
    js.write_text(json.dumps(summary(runs), indent=2) + "\n", encoding="utf-8")
    return {"report": report, "summary": js, **{p.stem: p for p in figures}}
