"""``tf-terrain``: ground profiles from elevation models, and the lowest safe profile over them.

    tf-terrain profile --dem FILE.tif (--start=LON,LAT --heading DEG (--length-m L | --length-ft L)
                                       | --waypoint=LON,LAT --waypoint=LON,LAT ...) [--spacing-m 30]
                                      [--band 1] [--elevation-unit m|ft] [--fill-nodata] [--sea-surface]
    tf-terrain profile --csv FILE     (header downrange_ft,elevation_ft or downrange_m,elevation_m)
    tf-terrain sample-dem OUT.tif     (matplotlib's topobathy.npz real relief as a GeoTIFF)
        common: --out DIR [--units ft|m] [--clearance-ft FT] [--max-slope-deg DEG]
                [--speed-fps V --pull-up-g N --push-over-g N [--load-factor-rate N]
                 | --pull-up-curvature K --push-over-curvature K]
                [--knot-spacing-ft FT] [--lp-check] [--json]
        (defaults and ranges of the limits: tf_core.parameters.TERRAIN, shown by --help)

writes ``DIR/ground.csv`` (the raw ground, its source, units and datum in the header),
``DIR/terrain.yaml`` (``kind: profile``: fly it with ``tf-fly --terrain DIR/terrain.yaml``),
``DIR/profile.png`` (raw ground, ground + clearance, the lowest safe profile and where the limits bind)
and ``DIR/summary.json`` (the cost of smoothing; with ``--lp-check`` also the point-value LP optimum).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import TfCoreError
from ..parameters import TERRAIN
from ..terrain import EnvelopeTerrain, ProfileLimits, RawGround, lp_optimum, read_profile_csv
from ..terrain.validation import _FieldError
from ..units import SPEED_OF_SOUND_FTPS, ft_to_m


def _lonlat(text: str) -> tuple[float, float]:
    try:
        lon, lat = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LON,LAT (two numbers, degrees)") from None
    return lon, lat


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tf-terrain", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    t = sub.add_parser(
        "sample-dem", help="write matplotlib's topobathy.npz relief (126-122 W, 48-50 N) as a GeoTIFF"
    )
    t.add_argument("out", help="GeoTIFF to write")
    p = sub.add_parser("profile", help="cut a ground profile and build the lowest safe profile over it")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--dem", help="GeoTIFF elevation model (any CRS)")
    src.add_argument(
        "--csv", help="ground profile CSV (downrange_ft,elevation_ft or downrange_m,elevation_m)"
    )
    p.add_argument("--start", type=_lonlat, help="track start LON,LAT (WGS 84 deg)")
    p.add_argument("--heading", type=float, help="initial true heading of the track, deg from north")
    length = p.add_mutually_exclusive_group()
    length.add_argument("--length-m", type=float, help="track length, m")
    length.add_argument("--length-ft", type=float, help="track length, ft")
    p.add_argument(
        "--waypoint",
        dest="waypoints",
        type=_lonlat,
        action="append",
        help="track as a polyline: --waypoint=LON,LAT once per point, in order (two or more)",
    )
    p.add_argument("--spacing-m", type=float, default=30.0, help="sample spacing along the track, m (30)")
    p.add_argument("--band", type=int, default=1, help="raster band (1)")
    p.add_argument("--elevation-unit", help="elevation unit of the raster if it does not say (m, ft, ...)")
    p.add_argument("--fill-nodata", action="store_true", help="fill nodata holes linearly along the track")
    p.add_argument(
        "--sea-surface", action="store_true", help="fly over the sea surface: elevations < 0 become 0"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--units", choices=("ft", "m"), default="ft", help="units of ground.csv (ft)")
    # defaults, units and ranges: tf_core.parameters.TERRAIN (as config/terrain.yaml's profile.* keys)
    for option, (key, note) in _OPTIONS.items():
        f = TERRAIN[key]
        shown = [] if f.default is None else [f"{f.default:g}"]
        help_text = f"{f.text} ({'; '.join([*shown, *([note] if note else []), f.allowed()])})"
        p.add_argument(option, type=float, default=f.default, help=help_text)
    p.add_argument("--lp-check", action="store_true", help="also solve the point-value LP on a 10 ft grid")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return parser


_OPTIONS = {
    "--clearance-ft": ("clearance_ft", ""),
    "--max-slope-deg": ("max_slope_deg", "config/terrain.yaml has no default"),
    "--speed-fps": ("speed_fps", f"M {TERRAIN['speed_fps'].default / SPEED_OF_SOUND_FTPS:g}"),
    "--pull-up-g": ("pull_up_g", ""),
    "--push-over-g": ("push_over_g", ""),
    "--load-factor-rate": ("rate_g_per_s", "0: none"),
    "--pull-up-curvature": ("pull_up_per_ft", "instead of g"),
    "--push-over-curvature": ("push_over_per_ft", "instead of g"),
    "--knot-spacing-ft": ("knot_spacing_ft", ""),
}
"""tf-terrain's limit options: (registry field, note after the default)."""


def _check_options(args) -> None:
    """Each limit option in its registry range (one line, exit 2: ``--max-slope-deg 50.0: allowed ...``)."""
    for option, (key, _) in _OPTIONS.items():
        value = getattr(args, option[2:].replace("-", "_"))
        if value is not None and not (key == "rate_g_per_s" and value == 0.0):
            TERRAIN[key].check_option(option, value)


def _limits(args) -> tuple[ProfileLimits, dict]:
    _check_options(args)
    if (args.pull_up_curvature is None) != (args.push_over_curvature is None):
        raise _FieldError("--pull-up-curvature/--push-over-curvature", "give both or neither")
    if args.pull_up_curvature is not None:
        limits = ProfileLimits(
            args.clearance_ft, args.max_slope_deg, args.pull_up_curvature, args.push_over_curvature
        )
        return limits, {
            "curvature": {
                "pull_up_per_ft": args.pull_up_curvature,
                "push_over_per_ft": args.push_over_curvature,
            }
        }
    rate = args.load_factor_rate or None
    limits = ProfileLimits.from_load_factors(
        clearance_ft=args.clearance_ft,
        max_slope_deg=args.max_slope_deg,
        speed_fps=args.speed_fps,
        pull_up_load_factor=args.pull_up_g,
        push_over_load_factor=args.push_over_g,
        load_factor_rate_g_per_s=rate,
    )
    factors = {"speed_fps": args.speed_fps, "pull_up_g": args.pull_up_g, "push_over_g": args.push_over_g}
    if rate:
        factors["rate_g_per_s"] = rate
    return limits, {"load_factors": factors}


def profile(args: argparse.Namespace) -> int:
    out = Path(args.out)
    limits, limit_yaml = _limits(args)
    header: list[str]
    if args.dem:
        from ..terrain.dem import cut_profile

        if args.waypoints is None and (args.start is None or args.heading is None):
            raise _FieldError(
                "--start/--heading/--length-m",
                "give a start and heading with a length, or --waypoint twice or more",
            )
        length_m = args.length_m if args.length_ft is None else ft_to_m(args.length_ft)
        cut = cut_profile(
            args.dem,
            start=args.start,
            heading_deg=args.heading,
            length_m=length_m,
            waypoints=args.waypoints,
            spacing_m=args.spacing_m,
            band=args.band,
            elevation_unit=args.elevation_unit,
            fill_nodata=args.fill_nodata,
            sea_surface=args.sea_surface,
        )
        x_ft, z_ft = cut.downrange_ft, cut.elevation_ft
        header = cut.header_lines()
        source = {
            "dem": str(args.dem),
            "crs": cut.crs,
            "elevation_unit": cut.elevation_unit,
            "vertical_datum": cut.vertical_datum,
            "filled_nodata_m": cut.filled,
        }
    else:
        x_ft, z_ft = read_profile_csv(args.csv)
        x_ft = x_ft - x_ft[0]
        header = [
            f"ground profile from {args.csv} (downrange shifted to start at 0)",
            "vertical datum: as in the input file",
        ]
        source = {"csv": str(args.csv)}
    ground = RawGround(x_ft, z_ft, source=str(args.dem or args.csv))
    terrain = EnvelopeTerrain(ground, limits, knot_spacing_ft=args.knot_spacing_ft)
    cost = terrain.smoothing_cost()
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "ground.csv"
    if args.units == "m":
        cols, data = "downrange_m,elevation_m", np.column_stack([ft_to_m(x_ft), ft_to_m(z_ft)])
    else:
        cols, data = "downrange_ft,elevation_ft", np.column_stack([x_ft, z_ft])
    lines = [f"# {h}" for h in header]
    lines.append(f"# units: {args.units} (downrange and elevation)")
    lines.append(cols)
    lines.extend(f"{a:.4f},{b:.4f}" for a, b in data.tolist())
    csv_path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    # The written (rounded) samples are what the flight will load; build the summary from them.
    terrain = EnvelopeTerrain(
        RawGround(*read_profile_csv(csv_path), source=str(csv_path)),
        limits,
        knot_spacing_ft=args.knot_spacing_ft,
    )
    cost = terrain.smoothing_cost()
    import yaml

    doc = {
        "kind": "profile",
        "x_final_ft": float(terrain.x_final_ft),
        "clearance_ft": float(args.clearance_ft),
        "profile": {
            "csv": "ground.csv",
            "max_slope_deg": float(args.max_slope_deg),
            "knot_spacing_ft": float(args.knot_spacing_ft),
            **limit_yaml,
        },
    }
    (out / "terrain.yaml").write_text(
        "# Terrain written by tf-terrain profile: the lowest safe profile over ground.csv "
        "(tf_core.terrain.envelope).\n" + yaml.safe_dump(doc, sort_keys=False),
        encoding="utf-8",
    )
    summary = {
        "source": source,
        "samples": int(len(x_ft)),
        "length_ft": float(terrain.x_final_ft),
        "ground_range_ft": [float(z_ft.min()), float(z_ft.max())],
        "limits": {
            "clearance_ft": limits.clearance_ft,
            "max_slope_deg": limits.max_slope_deg,
            "pull_up_curvature_per_ft": limits.pull_up_curvature_per_ft,
            "push_over_curvature_per_ft": limits.push_over_curvature_per_ft,
            "curvature_rate_per_ft2": limits.curvature_rate_per_ft2,
        },
        "smoothing_cost": cost,
        "terrain_yaml": str(out / "terrain.yaml"),
    }
    if args.lp_check:
        t0 = time.perf_counter()
        # The optimum of clearance, slope and curvature alone (no rate limit): what the profile costs.
        xg, fg = lp_optimum(
            terrain.ground, replace(limits, curvature_rate_per_ft2=None), terrain.x_final_ft, 10.0
        )
        lp_extra = float(np.mean(fg - terrain.ground(xg) - limits.clearance_ft))
        ours = float(np.mean(terrain.profile_ft(xg)[0] - terrain.ground(xg) - limits.clearance_ft))
        summary["lp_check"] = {
            "grid_step_ft": float(xg[1] - xg[0]),
            "lp_mean_extra_ft": lp_extra,
            "profile_mean_extra_ft": ours,
            "ratio": ours / lp_extra if lp_extra > 0 else None,
            "lp_time_s": time.perf_counter() - t0,
        }
    from ..plots import plot_terrain_profile

    plot_terrain_profile(
        terrain, out / "profile.png", f"lowest safe profile over {Path(args.dem or args.csv).name}"
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"ground profile {csv_path} ({len(x_ft)} samples over {terrain.x_final_ft:.0f} ft), "
            f"terrain {out / 'terrain.yaml'}, figure {out / 'profile.png'}"
        )
        for h in header:
            print(f"  {h}")
        print(f"  ground             {z_ft.min():.1f} .. {z_ft.max():.1f} ft")
        print(
            f"  extra height       mean {cost['mean_extra_ft']:.1f} ft, max {cost['max_extra_ft']:.1f} ft "
            f"(at {cost['max_extra_x_ft']:.0f} ft) over ground + {limits.clearance_ft:g} ft"
        )
        print(f"  min clearance      {cost['min_clearance_ft']:.3f} ft")
        print(
            f"  limits bind        slope {len(cost['binding_ft']['slope'])}, pull-up "
            f"{len(cost['binding_ft']['pull_up'])}, push-over {len(cost['binding_ft']['push_over'])} "
            "intervals; "
            f"on ground + clearance {100 * cost['on_ground_share']:.0f} % of the track"
        )
        if "lp_check" in summary:
            lp = summary["lp_check"]
            print(
                f"  LP optimum         mean extra {lp['lp_mean_extra_ft']:.2f} ft "
                f"(profile {lp['profile_mean_extra_ft']:.2f} ft, ratio {lp['ratio']:.4f})"
            )
        print(f"  built in           {cost['build_time_s']:.2f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "sample-dem":
            from ..terrain.dem import topobathy_geotiff

            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            topobathy_geotiff(args.out)
            print(f"wrote {args.out} (matplotlib sample data topobathy.npz, WGS 84, metres)")
            return 0
        return profile(args)
    except (TfCoreError, ValueError) as exc:
        print(f"tf-terrain: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
