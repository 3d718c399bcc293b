"""Benchmark (not a test): the lowest safe profile over real ground, beside the LP optimum, and its time.

    .venv/bin/python benchmarks/bench_terrain.py [--grid-step-ft 10]

Real relief (matplotlib's topobathy.npz: the Coast Mountains and the Strait of Georgia, written to a
GeoTIFF) is cut along two tracks, 65,000 ft and 300,000 ft (30 m samples, sea surface over water), and
for each the profile is built with the default limits of ``tf-terrain profile`` (200 ft clearance,
8 deg, pull-up 3 g and push-over 0 g at 1114.9 ft/s, load-factor rate 2 g/s). Printed per track: the
DEM cut and the profile build times; the mean extra height over ground + clearance of the profile, of
the point-value LP optimum on a ``--grid-step-ft`` grid (clearance, slope and curvature limits, scipy
HiGHS; the rate limit left out, so the ratio includes what it costs) and their ratio (target <= 1.05);
and for comparison the smoothing-spline profile (:class:`tf_core.terrain.SampledTerrain`, one
curvature limit, the smaller of the two) over the same ground.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "src" / "tf_core"))

from tf_core.terrain import EnvelopeTerrain, ProfileLimits, RawGround, SampledTerrain, lp_optimum  # noqa: E402
from tf_core.terrain.dem import cut_profile, topobathy_geotiff  # noqa: E402
from tf_core.units import FT_TO_M  # noqa: E402

TARGET_RATIO = 1.05
TRACKS = {
    "65,000 ft (Howe Sound to the Coast Mountains)": dict(
        start=(-123.25, 49.62), heading_deg=50.0, length_ft=65000.0
    ),
    "300,000 ft (Vancouver Island, the Strait, the Coast Mountains)": dict(
        start=(-124.75, 49.55), heading_deg=75.0, length_ft=300000.0
    ),
}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid-step-ft", type=float, default=10.0, help="LP grid step, ft (default 10)")
    args = parser.parse_args(argv)
    limits = ProfileLimits.from_load_factors(
        clearance_ft=200.0,
        max_slope_deg=8.0,
        speed_fps=1114.9,
        pull_up_load_factor=3.0,
        push_over_load_factor=0.0,
        load_factor_rate_g_per_s=2.0,
    )
    print(
        f"limits: clearance 200 ft, slope 8 deg, pull-up {limits.pull_up_curvature_per_ft:.3e} 1/ft, "
        f"push-over {limits.push_over_curvature_per_ft:.3e} 1/ft, "
        f"curvature rate {limits.curvature_rate_per_ft2:.3e} 1/ft^2 (2 g/s)"
    )
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        tif = Path(tmp) / "topobathy.tif"
        topobathy_geotiff(tif)
        for name, track in TRACKS.items():
            t0 = time.perf_counter()
            cut = cut_profile(
                tif,
                start=track["start"],
                heading_deg=track["heading_deg"],
                length_m=track["length_ft"] * FT_TO_M,
                spacing_m=30.0,
                sea_surface=True,
            )
            t_cut = time.perf_counter() - t0
            ground = RawGround(cut.downrange_ft, cut.elevation_ft)
            t0 = time.perf_counter()
            profile = EnvelopeTerrain(ground, limits)
            t_build = time.perf_counter() - t0
            t0 = time.perf_counter()
            x, f_lp = lp_optimum(
                ground, replace(limits, curvature_rate_per_ft2=None), profile.x_final_ft, args.grid_step_ft
            )
            t_lp = time.perf_counter() - t0
            g = ground(x)
            lp_extra = float(np.mean(f_lp - g - 200.0))
            ours = float(np.mean(profile.profile_ft(x)[0] - g - 200.0))
            ratio = ours / lp_extra
            worst = max(worst, ratio)
            spline = SampledTerrain(
                ground.downrange_ft,
                ground.elevation_ft,
                x_final_ft=profile.x_final_ft,
                clearance_ft=200.0,
                max_slope_deg=8.0,
                max_curvature_per_ft=min(limits.pull_up_curvature_per_ft, limits.push_over_curvature_per_ft),
            )
            spline_extra = float(np.mean(spline.profile_ft(x)[0] - g - 200.0))
            cost = profile.smoothing_cost()
            print(f"\n{name}: {len(ground.downrange_ft)} samples, ground {g.min():.0f} .. {g.max():.0f} ft")
            print(f"  DEM cut                {t_cut:7.2f} s")
            print(f"  lowest safe profile    {t_build:7.2f} s  ({len(profile._breaks)} B-spline spans)")
            print(f"  LP optimum             {t_lp:7.2f} s  ({len(x)} grid values)")
            print(f"  mean extra, profile    {ours:7.2f} ft  (max {cost['max_extra_ft']:.1f} ft)")
            print(f"  mean extra, LP optimum {lp_extra:7.2f} ft")
            print(
                f"  ratio profile / LP     {ratio:7.4f}  "
                f"(target <= {TARGET_RATIO}: {ratio / TARGET_RATIO:.3f} of it)"
            )
            print(
                f"  smoothing spline       {spline_extra:7.2f} ft  "
                f"({spline_extra / lp_extra:.2f}x the LP optimum)"
            )
    print(f"\nworst ratio {worst:.4f} -> {'meets' if worst <= TARGET_RATIO else 'MISSES'} the 5 % target")
    return 0 if worst <= TARGET_RATIO else 1


if __name__ == "__main__":
    sys.exit(main())
