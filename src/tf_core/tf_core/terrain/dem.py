"""A downrange ground profile cut from a digital elevation model (GeoTIFF, any CRS) along a track.

The ground track is given in WGS 84 longitude/latitude, either as a start point and an initial
heading (true, clockwise from north) with a length, or as a polyline of waypoints. Points along it are
spaced by geodesic distance on the WGS 84 ellipsoid (:class:`pyproj.Geod`: each leg is a geodesic,
sampled with :meth:`~pyproj.Geod.fwd` from its start at its initial azimuth), transformed into the
raster's CRS (:class:`pyproj.Transformer`, whatever the CRS: geographic or projected) and the
elevation interpolated bilinearly between pixel centres.

Units and datum: the elevation unit comes from the band's unit (``metre``/``m``/``foot``/``ft``/``US
survey foot``) or is given; the vertical datum is the vertical CRS of a compound CRS, or is reported
as not stated by the file. Pixels equal to the band's nodata value (or NaN) are holes: a profile that
touches one is refused with the downrange interval and coordinates of every hole, unless filling is
asked for (linear along the track between the valid neighbours; a hole at an end is held flat).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..errors import InputError
from ..units import FT_TO_M, m_to_ft

ELEVATION_UNITS = {
    "m": 1.0,
    "metre": 1.0,
    "meter": 1.0,
    "metres": 1.0,
    "meters": 1.0,
    "ft": FT_TO_M,
    "foot": FT_TO_M,
    "feet": FT_TO_M,
    "us survey foot": 1200.0 / 3937.0,
    "us-ft": 1200.0 / 3937.0,
}
"""Elevation unit names (lower case) and their length in metres."""


@dataclass
class DemProfile:
    """A ground profile along a track: downrange (m) and elevation (m above the stated datum)."""

    downrange_m: npt.NDArray[np.float64]
    elevation_m: npt.NDArray[np.float64]
    lon_deg: npt.NDArray[np.float64]
    lat_deg: npt.NDArray[np.float64]
    source: str
    crs: str
    elevation_unit: str
    vertical_datum: str
    filled: list[list[float]] = field(default_factory=list)
    """Downrange intervals [m, m] of nodata holes that were filled (empty when none or refused)."""
    sea_surface: bool = False

    @property
    def downrange_ft(self) -> npt.NDArray[np.float64]:
        return m_to_ft(self.downrange_m)

    @property
    def elevation_ft(self) -> npt.NDArray[np.float64]:
        return m_to_ft(self.elevation_m)

    def header_lines(self) -> list[str]:
        """Comment lines that say where the profile came from, in which units and over which datum."""
        lines = [
            f"ground profile cut by tf-terrain from {self.source}",
            f"raster CRS: {self.crs}; elevation unit in the file: {self.elevation_unit} (converted)",
            f"vertical datum: {self.vertical_datum}",
            "downrange: geodesic distance along the track on the WGS 84 ellipsoid (pyproj.Geod)",
            f"track: from lon {self.lon_deg[0]:.6f}, lat {self.lat_deg[0]:.6f} to "
            f"lon {self.lon_deg[-1]:.6f}, lat {self.lat_deg[-1]:.6f} (WGS 84), "
            f"{len(self.downrange_m)} samples",
        ]
        if self.sea_surface:
            lines.append("elevations below 0 (sea floor) are replaced by the sea surface, 0")
        if self.filled:
            lines.append(f"nodata holes filled linearly along the track at downrange (m): {self.filled}")
        return lines


def track_points(
    *,
    start: tuple[float, float] | None = None,
    heading_deg: float | None = None,
    length_m: float | None = None,
    waypoints: list[tuple[float, float]] | None = None,
    spacing_m: float = 30.0,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Points along a geodesic ground track, every ``spacing_m`` (and at every waypoint).

    Give ``start`` (lon, lat deg), ``heading_deg`` and ``length_m``, or ``waypoints`` [(lon, lat), ...]
    (two or more). Returns (downrange_m, lon_deg, lat_deg).
    """
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise InputError(f"spacing_m: {spacing_m!r} is outside the allowed range (0, inf) m")
    if waypoints is None:
        if start is None or heading_deg is None or length_m is None:
            raise InputError("track: give start, heading and length, or waypoints")
        if not (math.isfinite(length_m) and length_m > 0.0):
            raise InputError(f"length_m: {length_m!r} is outside the allowed range (0, inf) m")
        if not math.isfinite(heading_deg):
            raise InputError(f"heading_deg: {heading_deg!r} is not finite")
        _check_lonlat("start", *start)
        n = max(5, math.ceil(length_m / spacing_m) + 1)
        d = np.linspace(0.0, length_m, n)
        lon, lat, _ = geod.fwd(np.full(n, start[0]), np.full(n, start[1]), np.full(n, heading_deg), d)
        return d, np.asarray(lon), np.asarray(lat)
    if len(waypoints) < 2:
        raise InputError(f"waypoints: {len(waypoints)} given, at least 2 are required")
    for i, (lo, la) in enumerate(waypoints):
        _check_lonlat(f"waypoints[{i}]", lo, la)
    dist, lons, lats = [np.zeros(1)], [np.array([waypoints[0][0]])], [np.array([waypoints[0][1]])]
    total = 0.0
    for i, ((lo1, la1), (lo2, la2)) in enumerate(zip(waypoints[:-1], waypoints[1:], strict=True)):
        az, _, leg = geod.inv(lo1, la1, lo2, la2)
        if not leg > 0.0:
            raise InputError(f"waypoints[{i + 1}]: the same point as waypoints[{i}] (a leg of length 0)")
        n = max(2, math.ceil(leg / spacing_m) + 1)
        d = np.linspace(0.0, leg, n)[1:]
        lon, lat, _ = geod.fwd(np.full(n - 1, lo1), np.full(n - 1, la1), np.full(n - 1, az), d)
        dist.append(total + d)
        lons.append(np.asarray(lon))
        lats.append(np.asarray(lat))
        total += leg
    return np.concatenate(dist), np.concatenate(lons), np.concatenate(lats)


def _check_lonlat(name: str, lon: float, lat: float) -> None:
    if not (math.isfinite(lon) and -180.0 <= lon <= 360.0):
        raise InputError(f"{name}: longitude {lon!r} is outside the allowed range [-180, 360] deg")
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise InputError(f"{name}: latitude {lat!r} is outside the allowed range [-90, 90] deg")


def cut_profile(
    path,
    *,
    start: tuple[float, float] | None = None,
    heading_deg: float | None = None,
    length_m: float | None = None,
    waypoints: list[tuple[float, float]] | None = None,
    spacing_m: float = 30.0,
    band: int = 1,
    elevation_unit: str | None = None,
    fill_nodata: bool = False,
    sea_surface: bool = False,
) -> DemProfile:
    """Cut the ground profile of a GeoTIFF along a track (see the module docstring).

    Raises
    ------
    InputError
        An unreadable file, a track leaving the raster (names the downrange and the coordinates),
        nodata holes (names each interval) unless ``fill_nodata``, an unknown elevation unit.
    """
    import rasterio
    from pyproj import CRS, Transformer

    downrange, lon, lat = track_points(
        start=start, heading_deg=heading_deg, length_m=length_m, waypoints=waypoints, spacing_m=spacing_m
    )
    try:
        src = rasterio.open(path)
    except (rasterio.errors.RasterioIOError, OSError) as exc:
        raise InputError(f"{path}: cannot read the elevation model ({exc})") from exc
    with src:
        if src.crs is None:
            raise InputError(
                f"{path}: the raster has no CRS, so a track in longitude/latitude cannot be placed"
            )
        if not 1 <= band <= src.count:
            raise InputError(f"band: {band} is outside the allowed range [1, {src.count}] for {path}")
        data = src.read(band).astype(float)
        nodata = src.nodatavals[band - 1]
        unit_name = elevation_unit or (src.units[band - 1] if src.units else None) or ""
        stated = bool(unit_name)
        unit_name = unit_name or "m"
        if unit_name.lower() not in ELEVATION_UNITS:
            raise InputError(
                f"elevation unit {unit_name!r} of {path}: allowed {', '.join(sorted(set(ELEVATION_UNITS)))}"
            )
        to_m = ELEVATION_UNITS[unit_name.lower()]
        crs = CRS.from_user_input(src.crs.to_wkt())
        vertical = [c for c in crs.sub_crs_list if c.is_vertical] if crs.is_compound else []
        datum = (
            vertical[0].name
            if vertical
            else "not stated by the file (heights as stored, e.g. above mean sea level)"
        )
        transformer = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        xs, ys = transformer.transform(lon, lat)
        if crs.is_geographic and src.bounds.left >= 180.0:
            xs = np.where(np.asarray(xs) < 0.0, np.asarray(xs) + 360.0, xs)  # a grid in 0-360 longitude
        # Fractional pixel coordinates; pixel centres at integer + 0.5 in rasterio's convention.
        cols, rows = ~src.transform @ (np.asarray(xs), np.asarray(ys))
        cols = np.asarray(cols) - 0.5
        rows = np.asarray(rows) - 0.5
        height, width = data.shape
        out = (cols < 0.0) | (rows < 0.0) | (cols > width - 1) | (rows > height - 1) | ~np.isfinite(cols)
        if out.any():
            i = int(np.argmax(out))
            raise InputError(
                f"{path}: the track leaves the raster at downrange {downrange[i]:.1f} m "
                f"(lon {lon[i]:.6f}, lat {lat[i]:.6f}); the raster covers {src.bounds} in {src.crs}"
            )
        hole = ~np.isfinite(data)
        if nodata is not None and math.isfinite(nodata):
            hole |= data == nodata
        c0 = np.minimum(np.floor(cols).astype(int), width - 2)
        r0 = np.minimum(np.floor(rows).astype(int), height - 2)
        fc = cols - c0
        fr = rows - r0
        z = np.zeros_like(cols)
        bad = np.zeros(cols.shape, dtype=bool)
        for dr, dc, w in (
            (0, 0, (1 - fr) * (1 - fc)),
            (0, 1, (1 - fr) * fc),
            (1, 0, fr * (1 - fc)),
            (1, 1, fr * fc),
        ):
            v = data[r0 + dr, c0 + dc]
            h = hole[r0 + dr, c0 + dc] & (w > 0.0)
            bad |= h
            z += np.where(h, 0.0, w * v)
        source = str(path)
        crs_name = f"{crs.name} ({src.crs.to_string()})"
    z = z * to_m
    filled: list[list[float]] = []
    if bad.any():
        runs = _runs(bad)
        where = "; ".join(
            f"{downrange[a]:.1f}-{downrange[b]:.1f} m (lon {lon[a]:.5f}, lat {lat[a]:.5f})"
            for a, b in runs[:10]
        )
        if not fill_nodata:
            raise InputError(
                f"{path}: nodata in the elevation model along the track at downrange {where}"
                + (f" and {len(runs) - 10} more" if len(runs) > 10 else "")
                + "; fill them along the track on request (--fill-nodata) or choose another track"
            )
        good = ~bad
        if not good.any():
            raise InputError(f"{path}: every sample along the track is nodata")
        z[bad] = np.interp(downrange[bad], downrange[good], z[good])
        filled = [[float(downrange[a]), float(downrange[b])] for a, b in runs]
    if sea_surface:
        z = np.maximum(z, 0.0)
    return DemProfile(
        downrange,
        z,
        lon,
        lat,
        source,
        crs_name,
        unit_name + ("" if stated else " (not stated; assumed)"),
        datum,
        filled,
        sea_surface,
    )


def _runs(flags: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Index runs [a, b] (inclusive) of True."""
    idx = np.flatnonzero(flags)
    if idx.size == 0:
        return []
    splits = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[idx[0]], idx[splits + 1]])
    ends = np.concatenate([idx[splits], [idx[-1]]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def write_geotiff(path, elevation, *, crs, transform, nodata=None, unit: str = "metre") -> None:
    """Write one band of elevations as a GeoTIFF (float32), e.g. for tests or a sample raster."""
    import rasterio

    elevation = np.asarray(elevation, dtype="float32")
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=elevation.shape[0],
        width=elevation.shape[1],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as dst:
        dst.write(elevation, 1)
        dst.set_band_unit(1, unit)


def topobathy_geotiff(path) -> None:
    """Write matplotlib's ``topobathy.npz`` sample as a WGS 84 GeoTIFF: real relief on a lon/lat grid of
    120 x 91 points (2 x 1.3 arc-minutes), 126-122 deg W, 48-50 deg N (southern Vancouver Island, the
    Strait of Georgia and the Coast Mountains), sea floor -1,437 m to 2,205 m."""
    from matplotlib import cbook
    from rasterio.transform import from_origin

    with cbook.get_sample_data("topobathy.npz") as dem:
        z = np.array(dem["topo"], dtype=float)
        lon = np.array(dem["longitude"], dtype=float)
        lat = np.array(dem["latitude"], dtype=float)
    lon = np.where(lon > 180.0, lon - 360.0, lon)  # stored as 234-238 deg east
    # Rows north at the top in a GeoTIFF.
    if lat[0] < lat[-1]:
        lat = lat[::-1]
        z = z[::-1]
    dlon = (lon[-1] - lon[0]) / (len(lon) - 1)
    dlat = (lat[0] - lat[-1]) / (len(lat) - 1)
    transform = from_origin(lon[0] - 0.5 * dlon, lat[0] + 0.5 * dlat, dlon, dlat)
    write_geotiff(path, z, crs="EPSG:4326", transform=transform, unit="metre")
