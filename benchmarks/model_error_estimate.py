"""The model-error estimate (``bias_time_constant_s``, :mod:`tf_core.model_error_aware`) on Sec. IV's
scenarios: the paper's gains and the tuned overlay's set for each scenario (its ``scenarios:`` entry, else
``controller:``; the model error's is the set searched with the estimate on), each without and with it.

Sampled mode at each scenario's rate and plant step (100 Hz, 10 RK4 sub-steps), without protection;
prints one Markdown table (terminal errors and the lowest point below the reference) and writes it with
the numbers to ``--out``::

    python benchmarks/model_error_estimate.py [--tau 0.1] [--out out/model_error_estimate]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from tqdm import tqdm

from tf_core.config import config_dir, load_aircraft, load_reference_problem, load_terrain
from tf_core.metrics import flight_metrics
from tf_core.overlay import load_overlay
from tf_core.parameters import LAW
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled

SCENARIOS = ("nominal", "model_error", "wind0")
TAU = LAW["bias_time_constant_s"]


def fly(name: str, weights: dict, tau_s: float, aircraft, terrain, table) -> dict:
    sc = load_scenario(name)
    sc = dataclasses.replace(
        sc, law=dataclasses.replace(sc.law, **{**weights, "bias_time_constant_s": tau_s})
    )
    s = sc.simulation
    log = simulate_sampled(
        sc.plant(aircraft),
        sc.controller(aircraft, table),
        terrain,
        sc.initial_state(table),
        s.rate_hz,
        s.substeps,
    )
    m = flight_metrics(log.arrays(), table, terrain, log.ended, log.ground_contact)
    return {k: m[k] for k in ("dy_f_ft", "dv_f_fps", "dgamma_f_deg", "min_dh_ft", "crashed")}


def cell(m: dict) -> str:
    contact = " (contact)" if m["crashed"] else ""
    return f"{m['dy_f_ft']:.3g}, {m['dv_f_fps']:.3g}, {m['dgamma_f_deg']:.2g}; {m['min_dh_ft']:.1f}{contact}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tau", type=float, default=0.1, help=f"{TAU.text} (default 0.1)")
    p.add_argument("--out", type=Path, default=Path("out/model_error_estimate"))
    args = p.parse_args(argv)
    TAU.check_option("--tau", args.tau)
    aircraft, terrain = load_aircraft(), load_terrain()
    table = ReferenceGenerator(
        aircraft, terrain, load_reference_problem(config_dir() / "reference.yaml")
    ).generate()
    path = config_dir() / "overlays" / "tuned.yaml"
    labels = ("paper gains", "paper gains + estimate", "tuned set", "tuned set + estimate")
    rows = {}
    with tqdm(total=len(SCENARIOS) * len(labels), desc="flights", file=sys.stderr) as bar:
        for name in SCENARIOS:
            tuned = {k: v for k, v in load_overlay(path, name).items() if k != TAU.name}
            columns = zip(labels, ({}, {}, tuned, tuned), (0.0, args.tau, 0.0, args.tau), strict=True)
            for label, weights, tau in columns:
                rows.setdefault(name, {})[label] = fly(name, weights, tau, aircraft, terrain, table)
                bar.update()
    lines = [
        f"Δy_f ft, Δv_f ft/s, Δγ_f °; lowest below the reference, ft (τ = {args.tau:g} s, sampled, 100 Hz, "
        "10 RK4 sub-steps, no protection)",
        "",
        "| scenario | " + " | ".join(labels) + " |",
        "| --- |" + " --- |" * len(labels),
    ]
    lines += [f"| {n} | " + " | ".join(cell(rows[n][c]) for c in labels) + " |" for n in SCENARIOS]
    text = "\n".join(lines) + "\n"
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text(text, encoding="utf-8")
    (args.out / "results.json").write_text(json.dumps({"tau_s": args.tau, "rows": rows}, indent=1) + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
