"""``tf-reference``: generate the terrain-following reference trajectory (Sec. III, inverse dynamics).

    tf-reference generate --out DIR [--aircraft FILE] [--terrain FILE] [--reference FILE] [--flight-file FILE]
                          [--json]

writes ``DIR/reference.csv`` (format ``tf-reference-table/1``, see ReferenceTable.save),
``DIR/reference.png`` and ``DIR/summary.json``, and prints a summary (one JSON object with --json).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import TfCoreError
from ..flight_files import resolve
from ..reference import ReferenceGenerator
from ..terrain import terrain_summary
from ..units import LENGTH_SCALE_FT


def summarize(table, terrain, aircraft, elapsed_s: float) -> dict:
    """Summary of a generated table (the keys the issue and README name)."""
    seg = np.diff(table.X) > 0.0
    probe = np.concatenate([table.X, 0.5 * (table.X[:-1] + table.X[1:])[seg]])
    F, _, _ = terrain.profile(probe)
    h = table.at(probe).h
    return {
        "flight_time_s": table.flight_time_s,
        "switch_points_ft": [float(x) * LENGTH_SCALE_FT for x in table.switch_points],
        "throttle_levels": table.metadata.get("throttle_levels"),
        "final_mach": float(table.V[-1]),
        "alpha_range_deg": [math.degrees(float(table.alpha.min())), math.degrees(float(table.alpha.max()))],
        "max_dynamics_residual": table.dynamics_residual(aircraft),
        "max_altitude_error_ft": float(np.max(np.abs(h - F)) * LENGTH_SCALE_FT),
        "cost_J": table.metadata.get("cost_J"),
        "candidates": table.metadata.get("candidates"),
        "rows": int(len(table.X)),
        "generation_time_s": elapsed_s,
        "terrain": terrain_summary(terrain),
    }


def generate(args: argparse.Namespace) -> int:
    from ..outdir import prepare_out_dir

    prepare_out_dir(args.out)
    files = resolve(
        None, args.flight_file, aircraft=args.aircraft, terrain=args.terrain, reference=args.reference
    )
    aircraft, terrain, problem = files.load()
    t0 = time.perf_counter()
    table = ReferenceGenerator(aircraft, terrain, problem).generate()
    elapsed = time.perf_counter() - t0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table.save(out / "reference.csv")
    from ..plots import plot_reference

    plot_reference(table, terrain, out / "reference.png")
    summary = summarize(table, terrain, aircraft, elapsed)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"reference written to {out / 'reference.csv'} ({summary['rows']} rows) and reference.png")
        print(f"  flight time        {summary['flight_time_s']:.3f} s (paper, own data: 70.7 s)")
        print(
            f"  throttle           {summary['throttle_levels']} switching at "
            + ", ".join(f"{x:.1f} ft" for x in summary["switch_points_ft"])
        )
        print(f"  final Mach         {summary['final_mach']:.9f}")
        print("  alpha* range       {:.3f} .. {:.3f} deg".format(*summary["alpha_range_deg"]))
        print(f"  dynamics residual  {summary['max_dynamics_residual']:.2e} (Eqs. 17-19)")
        print(f"  |h* - F| max       {summary['max_altitude_error_ft']:.2e} ft")
        cost = summary["terrain"]["smoothing_cost"]
        print(
            f"  profile F          {cost['mean_extra_ft']:.1f} ft mean, {cost['max_extra_ft']:.1f} ft max "
            f"above ground + {terrain.clearance_ft:g} ft (the cost of smoothing)"
        )
        print(f"  generated in       {elapsed:.2f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tf-reference", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help="generate the reference table, plot and summary")
    gen.add_argument("--out", required=True, help="output directory")
    gen.add_argument("--aircraft", help="aircraft YAML (default config/aircraft.yaml)")
    gen.add_argument("--terrain", help="terrain YAML (default config/terrain.yaml)")
    gen.add_argument("--reference", help="reference problem YAML (default config/reference.yaml)")
    gen.add_argument(
        "--flight-file",
        dest="flight_file",
        help="flight file naming aircraft, terrain and reference (see tf-fly)",
    )
    gen.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    args = parser.parse_args(argv)
    try:
        return generate(args)
    except (TfCoreError, ValueError) as exc:
        print(f"tf-reference: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
