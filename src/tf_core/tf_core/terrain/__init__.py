"""Terrain for terrain following (Lu & Pierson 1995, Sec. III): the ground and the profile F flown.

The paper's reference altitude is the terrain plus a set clearance, ``h* = F(X)`` (Eqs. 24-27). This
package keeps the two apart: the *raw ground* a user supplies (:mod:`.ground`), which clearance and
ground contact are measured against, and the smooth profile F that the reference follows:

* :mod:`.profile`: the :class:`Terrain` protocol, the analytic default of NOTES.md
  (:class:`AnalyticTerrain`, ground = F - clearance exactly) and the smoothing-spline
  :class:`SampledTerrain`; the profile CSV reader;
* :mod:`.envelope`: the lowest safe profile over a raw ground (:class:`EnvelopeTerrain`: a linear
  programme on a C^2 B-spline) and the independent point-value LP optimum (:func:`lp_optimum`);
* :mod:`.dem`: a downrange profile cut from a GeoTIFF along a geodesic ground track;
* :mod:`.loader`: ``config/terrain.yaml`` (``kind: analytic | sampled | profile``).
"""

from .envelope import EnvelopeTerrain, ProfileLimits, lp_optimum
from .ground import HIGHEST_ELEVATION_FT, LOWEST_ELEVATION_FT, RawGround
from .loader import TERRAIN_KINDS, load_terrain, terrain_from_section
from .profile import (
    CSV_HEADER,
    CSV_HEADER_M,
    DEFAULT_BUMPS,
    MAX_ENVELOPE_ITERATIONS,
    MIN_SAMPLES,
    AnalyticTerrain,
    Bump,
    FloatOrArray,
    SampledTerrain,
    Terrain,
    read_profile_csv,
)

__all__ = [
    "CSV_HEADER",
    "CSV_HEADER_M",
    "DEFAULT_BUMPS",
    "HIGHEST_ELEVATION_FT",
    "LOWEST_ELEVATION_FT",
    "MAX_ENVELOPE_ITERATIONS",
    "MIN_SAMPLES",
    "TERRAIN_KINDS",
    "AnalyticTerrain",
    "Bump",
    "EnvelopeTerrain",
    "FloatOrArray",
    "ProfileLimits",
    "RawGround",
    "SampledTerrain",
    "Terrain",
    "load_terrain",
    "lp_optimum",
    "read_profile_csv",
    "terrain_from_section",
]
