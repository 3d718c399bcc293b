"""The wind cases' terminal errors: what the one sample at x_f is, for the paper's and the tuned gains.

In Eq. 59's wind (60 ft/s, 3,500 ft) the flight oscillates about the reference to the end, so its
terminal errors are one point of that oscillation. For each scenario (wind0, wind600) and controller
(the paper's gains; the tuned overlay's set for the scenario; each also with the wind-aware prediction,
the wind from the scenario, except a tuned gain schedule, which the wind-aware controller refuses),
sampled at the scenario's rate and plant step, no protection, this prints one Markdown table: the
terminal errors, how the flight crosses x_f (:func:`tf_core.metrics.terminal_crossing`: the rate of Δy
and the ground-track path angle against the reference's), the
terminal errors had the run ended 100, 250 or 500 ft earlier (the flight's own samples there: the law
does not look at x_f), and the envelope over the last 10 % of x_f (``metrics.END_FRACTION``); and
draws Δy and Δγ over that stretch (``end_of_flight_<scenario>.png``)::

    python benchmarks/wind_terminal.py [--overlay config/overlays/tuned.yaml] [--out out/wind_terminal]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from tf_core.config import config_dir, load_aircraft, load_reference_problem, load_terrain
from tf_core.metrics import END_FRACTION, flight_metrics, terminal_crossing, terminal_errors
from tf_core.overlay import apply_overlay, load_overlay
from tf_core.plots import plot_end_of_flight
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled
from tf_core.tf_law import TerrainFollowingLaw
from tf_core.units import LENGTH_SCALE_FT
from tf_core.wind import altitude_holding_dgamma
from tf_core.wind_aware import WindAwareController

SCENARIOS = ("wind0", "wind600")
EARLIER_FT = (100.0, 250.0, 500.0)
END = f"{END_FRACTION * 100:g} %"


def fly(sc, wind_aware: bool, aircraft, terrain, table):
    law = TerrainFollowingLaw(aircraft, sc.law)
    ctl = (
        WindAwareController(law, table, "scenario", sc.wind) if wind_aware else sc.controller(aircraft, table)
    )
    s = sc.simulation
    log = simulate_sampled(sc.plant(aircraft), ctl, terrain, sc.initial_state(table), s.rate_hz, s.substeps)
    arrays = log.arrays()
    m = flight_metrics(arrays, table, terrain, log.ended, log.ground_contact)
    if m["dy_f_ft"] is None:
        raise RuntimeError(f"{sc.name}: the flight ended {log.ended!r} before x_f; no terminal errors")
    row = {k: m[k] for k in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg", "min_dh_ft", "crashed")}
    row.update(terminal_crossing(arrays, table))
    X = arrays["X"]
    hold = altitude_holding_dgamma(sc.wind(X[-1])[0], arrays["V"][-1], table.at(X[-1]).gamma)
    row["hold_dgamma_f_deg"] = math.degrees(hold)
    for d in EARLIER_FT:
        xe = X[-1] - d / LENGTH_SCALE_FT
        r = table.at(xe)
        at = [float(np.interp(xe, X, arrays[k])) for k in ("h", "V", "gamma")]
        dy, dv, dg = terminal_errors(*at, r.h, r.V, r.gamma)
        row[f"dy_{d:g}ft_before"], row[f"dv_{d:g}ft_before"] = dy, dv
        row[f"dgamma_{d:g}ft_before"] = math.degrees(dg)
    return row, arrays


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--overlay", type=Path, default=config_dir() / "overlays" / "tuned.yaml")
    p.add_argument("--out", type=Path, default=Path("out/wind_terminal"))
    args = p.parse_args(argv)
    aircraft, terrain = load_aircraft(), load_terrain()
    table = ReferenceGenerator(
        aircraft, terrain, load_reference_problem(config_dir() / "reference.yaml")
    ).generate()
    args.out.mkdir(parents=True, exist_ok=True)
    rows: dict = {}
    with tqdm(total=len(SCENARIOS) * 4, desc="flights", file=sys.stderr) as bar:
        for name in SCENARIOS:
            paper = load_scenario(name)
            tuned = apply_overlay(paper, load_overlay(args.overlay, name))
            variants = [("paper gains", paper, False), ("paper gains, wind-aware", paper, True)]
            if tuned.law.scheduled:  # the wind shift uses one horizon; a schedule flies two (refused)
                variants.append(("tuned gain schedule", tuned, False))
                bar.update()
            else:
                variants += [("tuned set", tuned, False), ("tuned set, wind-aware", tuned, True)]
            figure = {}
            for label, sc, aware in variants:
                rows.setdefault(name, {})[label], arrays = fly(sc, aware, aircraft, terrain, table)
                figure[label] = (arrays, sc.wind)
                bar.update()
            plot_end_of_flight(
                figure,
                table,
                args.out / f"end_of_flight_{name}.png",
                title=f"{name}: the last {END} of x_f",
            )
    head = (
        "| scenario | controller | Δy_f ft, Δv_f ft/s, Δγ_f ° | Δγ that holds y, ° | Δy rate at x_f ft/s; "
        f"ground path − reference's ° | Δy, Δγ ° 100 / 250 / 500 ft before x_f | last {END}: "
        "max abs Δy ft, "
        "max abs Δγ ° | lowest below ref ft |"
    )
    lines = [head, "| --- " * 8 + "|"]
    for name in SCENARIOS:
        for label, r in rows[name].items():
            before = " / ".join(
                f"{r[f'dy_{d:g}ft_before']:.1f}, {r[f'dgamma_{d:g}ft_before']:.2f}" for d in EARLIER_FT
            )
            contact = " (contact)" if r["crashed"] else ""
            term = (
                "—"
                if r["dy_f_ft"] is None
                else f"{r['dy_f_ft']:.2f}, {r['dv_f_fps']:.1f}, {r['dgamma_f_deg']:.3f}"
            )
            lines.append(
                f"| {name} | {label} | {term} | {r['hold_dgamma_f_deg']:.2f} | {r['dy_rate_f_fps']:.1f}; "
                f"{r['dpath_f_deg']:.2f} | {before} | {r['max_abs_dh_end_ft']:.1f}, "
                f"{r['max_abs_dgamma_end_deg']:.2f} | {r['min_dh_ft']:.1f}{contact} |"
            )
    text = "\n".join(lines) + "\n"
    (args.out / "table.md").write_text(text, encoding="utf-8")
    (args.out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
