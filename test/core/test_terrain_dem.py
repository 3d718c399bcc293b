"""Profiles cut from GeoTIFFs (tf_core.terrain.dem), checked against the analytic surfaces written into them,
and tf-terrain on real relief (matplotlib's topobathy.npz sample: Vancouver Island, the Coast Mountains)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pyproj import Geod, Transformer
from rasterio.transform import from_origin

from tf_core.cli import terrain_cli
from tf_core.config import load_terrain
from tf_core.errors import InputError
from tf_core.terrain import EnvelopeTerrain
from tf_core.terrain.dem import cut_profile, topobathy_geotiff, track_points, write_geotiff

GEOD = Geod(ellps="WGS84")


def utm_surface(e, n):
    """Elevation (m) at UTM 10N easting/northing (m): a tilted plane with a smooth hill pattern."""
    return (
        400.0
        + 0.01 * (e - 500000.0)
        + 250.0 * np.sin(2 * np.pi * e / 6000.0) * np.cos(2 * np.pi * n / 9000.0)
    )


def lonlat_surface(lon, lat):
    """Elevation (m) as a function of longitude and latitude (deg)."""
    return 800.0 + 300.0 * np.sin(np.radians(60.0 * (lon + 123.0))) * np.cos(np.radians(90.0 * (lat - 47.5)))


@pytest.fixture(scope="module")
def utm_tif(tmp_path_factory):
    path = tmp_path_factory.mktemp("dem") / "utm.tif"
    pixel = 10.0
    e0, n0 = 490000.0, 5270000.0
    cols, rows = 2000, 2000  # 20 km square
    e = e0 + pixel * (np.arange(cols) + 0.5)
    n = n0 - pixel * (np.arange(rows) + 0.5)
    z = utm_surface(e[None, :], n[:, None])
    write_geotiff(path, z, crs="EPSG:32610", transform=from_origin(e0, n0, pixel, pixel))
    return path


@pytest.fixture(scope="module")
def geo_tif(tmp_path_factory):
    path = tmp_path_factory.mktemp("dem") / "geo.tif"
    step = 1.0 / 3600.0  # 1 arc-second
    lon0, lat0 = -123.2, 47.7
    cols, rows = 1440, 1080
    lon = lon0 + step * (np.arange(cols) + 0.5)
    lat = lat0 - step * (np.arange(rows) + 0.5)
    z = lonlat_surface(lon[None, :], lat[:, None]) / 0.3048  # stored in feet
    write_geotiff(path, z, crs="EPSG:4326", transform=from_origin(lon0, lat0, step, step), unit="ft")
    return path


def test_projected_crs_profile_matches_the_surface(utm_tif):
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32610", always_xy=True)
    to_ll = Transformer.from_crs("EPSG:32610", "EPSG:4326", always_xy=True)
    start = to_ll.transform(495000.0, 5255000.0)
    cut = cut_profile(utm_tif, start=start, heading_deg=60.0, length_m=9000.0, spacing_m=15.0)
    e, n = to_utm.transform(cut.lon_deg, cut.lat_deg)
    # Bilinear between 10 m pixel centres: error <= h^2/8 |z''| ~ 0.02 m for this surface.
    assert np.abs(cut.elevation_m - utm_surface(np.asarray(e), np.asarray(n))).max() < 0.05
    # Geodesic downrange: equal steps that add up to the inverse geodesic between the ends, and a
    # ground length on the UTM grid close to it times the grid scale (0.9996 near the central meridian).
    _, _, total = GEOD.inv(cut.lon_deg[0], cut.lat_deg[0], cut.lon_deg[-1], cut.lat_deg[-1])
    assert cut.downrange_m[-1] == pytest.approx(9000.0, abs=1e-6)
    assert total == pytest.approx(9000.0, abs=1e-3)
    grid = math.hypot(e[-1] - e[0], n[-1] - n[0])
    assert grid / 9000.0 == pytest.approx(0.9996, abs=2e-4)
    assert "WGS 84 / UTM zone 10N" in cut.crs and cut.elevation_unit.startswith("metre")
    assert "not stated" in cut.vertical_datum


def test_geographic_crs_waypoints_feet_units(geo_tif):
    wps = [(-123.15, 47.68), (-123.0, 47.55), (-122.85, 47.5)]
    cut = cut_profile(geo_tif, waypoints=wps, spacing_m=25.0)
    assert cut.elevation_unit == "ft"
    # Heights stored in feet come back in metres; bilinear on 1" pixels of this surface: < 0.05 m.
    assert np.abs(cut.elevation_m - lonlat_surface(cut.lon_deg, cut.lat_deg)).max() < 0.05
    legs = [GEOD.inv(*a, *b)[2] for a, b in zip(wps[:-1], wps[1:], strict=True)]
    assert cut.downrange_m[-1] == pytest.approx(sum(legs), abs=1e-6)
    # Every waypoint is a sample, at its cumulative geodesic distance.
    k = int(np.argmin(np.abs(cut.downrange_m - legs[0])))
    assert cut.downrange_m[k] == pytest.approx(legs[0], abs=1e-6)
    assert (cut.lon_deg[k], cut.lat_deg[k]) == pytest.approx(wps[1], abs=1e-9)
    assert np.all(np.diff(cut.downrange_m) <= 25.0 + 1e-9)


def test_nodata_refused_with_where_or_filled(tmp_path):
    pixel = 30.0
    e0, n0 = 490000.0, 5270000.0
    e = e0 + pixel * (np.arange(400) + 0.5)
    z = np.tile(100.0 + 0.02 * (e - e0), (400, 1))
    z[:, 200:205] = -9999.0  # a strip of holes across the track
    path = tmp_path / "holes.tif"
    write_geotiff(path, z, crs="EPSG:32610", transform=from_origin(e0, n0, pixel, pixel), nodata=-9999.0)
    ll = Transformer.from_crs("EPSG:32610", "EPSG:4326", always_xy=True)
    wps = [ll.transform(e0 + 1000.0, n0 - 6000.0), ll.transform(e0 + 11000.0, n0 - 6000.0)]
    with pytest.raises(
        InputError, match=r"nodata in the elevation model along the track at downrange (\d+\.\d)-(\d+\.\d) m"
    ):
        cut_profile(path, waypoints=wps, spacing_m=10.0)
    cut = cut_profile(path, waypoints=wps, spacing_m=10.0, fill_nodata=True)
    assert len(cut.filled) == 1
    a, b = cut.filled[0]
    # The hole is where the strip is (pixels 200-205: 6000-6150 m east of e0, 5000-5150 m down the track,
    # widened by the bilinear stencil); filled linearly, the plane is recovered.
    assert 4900.0 < a < 5000.0 and 5150.0 < b < 5250.0
    assert np.all(cut.elevation_m > 0.0) and np.all(np.abs(np.diff(cut.elevation_m, 2)) < 1.0)


def test_track_leaving_the_raster_is_refused(utm_tif):
    to_ll = Transformer.from_crs("EPSG:32610", "EPSG:4326", always_xy=True)
    with pytest.raises(InputError, match=r"the track leaves the raster at downrange 5\d\d\d\.\d m"):
        cut_profile(utm_tif, start=to_ll.transform(505000.0, 5260000.0), heading_deg=90.0, length_m=20000.0)


def test_track_points_heading_is_geodesic():
    d, lon, lat = track_points(start=(-123.0, 48.0), heading_deg=0.0, length_m=100000.0, spacing_m=1000.0)
    # Due north on a meridian: longitude fixed, and the inverse geodesic gives back every distance.
    assert np.allclose(lon, -123.0, atol=1e-9)
    _, _, back = GEOD.inv(np.full(len(d), -123.0), np.full(len(d), 48.0), lon, lat)
    assert np.allclose(back, d, atol=1e-6)


@pytest.fixture(scope="module")
def topobathy_tif(tmp_path_factory):
    path = tmp_path_factory.mktemp("dem") / "topobathy.tif"
    topobathy_geotiff(path)
    return path


def test_real_relief_through_tf_terrain(topobathy_tif, tmp_path, capsys):
    from matplotlib import cbook

    out = tmp_path / "olympics"
    # From Howe Sound north-east into the Coast Mountains, over the grid's highest point (about 43 km).
    code = terrain_cli.main(
        [
            "profile",
            "--dem",
            str(topobathy_tif),
            "--waypoint=-123.45,49.55",
            "--waypoint=-123.0,49.83",
            "--spacing-m",
            "60",
            "--sea-surface",
            "--out",
            str(out),
            "--lp-check",
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    with cbook.get_sample_data("topobathy.npz") as dem:
        top = float(np.max(dem["topo"]))
    lo, hi = summary["ground_range_ft"]
    # Real mountains: over 1,000 m along the track, never above the grid's highest point (2,205 m).
    assert 1000.0 / 0.3048 < hi <= top / 0.3048 + 1e-6 and lo >= 0.0
    assert summary["smoothing_cost"]["min_clearance_ft"] >= 200.0 - 1e-6
    assert summary["lp_check"]["ratio"] <= 1.05
    terrain = load_terrain(out / "terrain.yaml")
    assert isinstance(terrain, EnvelopeTerrain)
    assert terrain.ground_ft(terrain.ground.downrange_ft).max() == pytest.approx(hi, abs=1e-3)
    header = (out / "ground.csv").read_text().splitlines()[:8]
    assert any("vertical datum" in h for h in header) and any("units: ft" in h for h in header)
    assert (out / "profile.png").stat().st_size > 10000


def test_tf_terrain_errors_exit_2(tmp_path, topobathy_tif, capsys):
    code = terrain_cli.main(
        [
            "profile",
            "--dem",
            str(topobathy_tif),
            "--start=-100,10",
            "--heading",
            "0",
            "--length-m",
            "1000",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("tf-terrain: error: ") and "leaves the raster at downrange 0.0 m" in err
    assert len(err.strip().splitlines()) == 1
