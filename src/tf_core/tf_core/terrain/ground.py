"""The raw ground: the elevation samples a user supplied, the truth for clearance and contact.

A smoothed profile F (the lowest safe profile of :mod:`tf_core.terrain.envelope`, or the smoothing
spline of :class:`tf_core.terrain.SampledTerrain`) is what the reference flies; clearance, ground
contact, ``crashed`` and every figure are measured against the ground itself, which is the
piecewise-linear curve through the samples (held at its end values outside them).
"""

from __future__ import annotations

import bisect
import hashlib
import math

import numpy as np
import numpy.typing as npt

from .base import FloatOrArray
from .validation import _FieldError

MIN_SAMPLES: int = 5
"""Fewest samples a profile may have (the cubic smoothing spline needs five)."""

LOWEST_ELEVATION_FT: float = -36200.0
"""Lowest plausible elevation, ft: below the Challenger Deep (-10,935 m, about -35,876 ft)."""

HIGHEST_ELEVATION_FT: float = 29100.0
"""Highest plausible elevation, ft: above Mount Everest (8,849 m, about 29,032 ft)."""


class RawGround:
    """Piecewise-linear ground through elevation samples, ft (float in, float out; array in, array out).

    Parameters
    ----------
    downrange_ft, elevation_ft : array_like, shape (n,)
        Downrange (finite, strictly increasing, ``n >= 5``) and elevation (finite, within
        [:data:`LOWEST_ELEVATION_FT`, :data:`HIGHEST_ELEVATION_FT`]) of each sample, ft.
    source : str
        Where the samples came from (file, track, units, datum), for reports.

    Raises
    ------
    InputError
        Naming the sample (index and downrange) that is not finite, not increasing or not a
        plausible elevation on Earth (a unit mix-up or an undeclared nodata value, e.g. -32768).
    """

    def __init__(self, downrange_ft: npt.ArrayLike, elevation_ft: npt.ArrayLike, source: str = "") -> None:
        x = np.array(downrange_ft, dtype=float)
        z = np.array(elevation_ft, dtype=float)
        check_ground_samples(x, z)
        x.flags.writeable = False
        z.flags.writeable = False
        self.downrange_ft = x
        self.elevation_ft = z
        self.source = source
        self._x_list = x.tolist()
        self._z_list = z.tolist()

    def __repr__(self) -> str:
        x = self.downrange_ft
        return f"RawGround(n={len(x)}, span=[{x[0]:g}, {x[-1]:g}] ft)"

    def __call__(self, x_ft: FloatOrArray) -> FloatOrArray:
        """Ground elevation at ``x_ft`` (ft), linear between samples, held outside them."""
        if isinstance(x_ft, (float, int)) and not isinstance(x_ft, bool):
            xs, zs = self._x_list, self._z_list
            x = float(x_ft)
            if not x > xs[0]:  # also NaN: propagate below
                return zs[0] if x <= xs[0] else math.nan
            if x >= xs[-1]:
                return zs[-1]
            i = bisect.bisect_right(xs, x) - 1
            t = (x - xs[i]) / (xs[i + 1] - xs[i])
            return zs[i] + t * (zs[i + 1] - zs[i])
        return np.interp(np.asarray(x_ft, dtype=float), self.downrange_ft, self.elevation_ft)

    def content_hash(self) -> str:
        """SHA-256 (hex) of the samples' float64 bytes: the same ground gives the same hash."""
        digest = hashlib.sha256()
        digest.update(np.ascontiguousarray(self.downrange_ft, dtype="<f8").tobytes())
        digest.update(np.ascontiguousarray(self.elevation_ft, dtype="<f8").tobytes())
        return digest.hexdigest()


def check_ground_samples(x: npt.NDArray[np.float64], z: npt.NDArray[np.float64]) -> None:
    """Validate a ground profile: shapes, count, finite, strictly increasing, plausible elevations."""
    if x.ndim != 1 or z.shape != x.shape:
        raise _FieldError(
            "downrange_ft", f"expected two 1-D arrays of equal length, got shapes {x.shape} and {z.shape}"
        )
    if len(x) < MIN_SAMPLES:
        raise _FieldError("downrange_ft", f"{len(x)} samples; at least {MIN_SAMPLES} are required")
    for name, values in (("downrange_ft", x), ("elevation_ft", z)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            i = int(bad[0])
            where = f" (downrange {x[i]:g} ft)" if name == "elevation_ft" and math.isfinite(x[i]) else ""
            raise _FieldError(f"{name}[{i}]", f"{values[i]} is not finite{where}")
    bad = np.flatnonzero(np.diff(x) <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise _FieldError(
            f"downrange_ft[{i}]", f"{x[i]:g} must be > the previous value {x[i - 1]:g} (strictly increasing)"
        )
    bad = np.flatnonzero((z < LOWEST_ELEVATION_FT) | (z > HIGHEST_ELEVATION_FT))
    if bad.size:
        i = int(bad[0])
        raise _FieldError(
            f"elevation_ft[{i}]",
            f"{z[i]:g} ft at downrange {x[i]:g} ft is not an elevation on Earth: allowed range "
            f"[{LOWEST_ELEVATION_FT:g}, {HIGHEST_ELEVATION_FT:g}] ft (metres given as feet? an undeclared "
            f"nodata value?)",
        )


class PublishedTerrain:
    """The terrain of a recorded flight, rebuilt from what the reference node published.

    The raw ground is the ``/tf/terrain_path`` (linear between its poses, which hold every sample of a
    sampled ground); F is the reference itself (``h* = F``, with its slope and curvature from the
    table's interpolation); the clearance is the one the reference carries in its provenance.

    Parameters
    ----------
    ground : RawGround
    reference : ReferenceTable
    clearance_ft : float
    """

    def __init__(self, ground: RawGround, reference, clearance_ft: float) -> None:
        from ..units import LENGTH_SCALE_FT

        self.ground = ground
        self.reference = reference
        self.clearance_ft = float(clearance_ft)
        self.x_final_ft = float(reference.x_final * LENGTH_SCALE_FT)
        self._scale = LENGTH_SCALE_FT

    def __repr__(self) -> str:
        return f"PublishedTerrain({self.ground!r}, clearance_ft={self.clearance_ft!r})"

    def profile_ft(self, x_ft):
        """F (ft), dF/dx and d2F/dx2 (1/ft) from the reference table (held outside it)."""
        x = x_ft / self._scale if isinstance(x_ft, float) else np.asarray(x_ft, dtype=float) / self._scale
        p = self.reference.at(x)
        return p.h * self._scale, p.dh, p.d2h / self._scale

    def profile(self, X):
        p = self.reference.at(X)
        return p.h, p.dh, p.d2h

    def ground_ft(self, x_ft):
        """The published raw ground, ft."""
        return self.ground(x_ft)

    def content_hash(self) -> str:
        return self.ground.content_hash()
