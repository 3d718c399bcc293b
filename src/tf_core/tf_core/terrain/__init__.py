"""Terrain for terrain following (Lu & Pierson 1995, Sec. III): the ground and the profile F flown.

The paper's reference altitude is the terrain plus a set clearance, ``h* = F(X)`` (Eqs. 24-27). This
package keeps the two apart: the *raw ground* a user supplies (:mod:`.ground`), which clearance and
ground contact are measured against, and the smooth profile F that the reference follows:

* :mod:`.base`: the :class:`Terrain` protocol, the scalar and array evaluation paths, the shared
  bases (dimensionless views, piecewise-cubic evaluation);
* :mod:`.analytic`: the analytic default of NOTES.md (:class:`AnalyticTerrain`, ground = F - clearance
  exactly);
* :mod:`.sampled`: the smoothing-spline :class:`SampledTerrain`, fitted to slope and curvature limits;
* :mod:`.ground`: the raw ground samples (:class:`RawGround`) and their validation;
* :mod:`.profile_csv`: the profile CSV reader (:func:`read_profile_csv`);
* :mod:`.validation`: the constructors' argument checks (errors name the field and the range);
* :mod:`.envelope`: the lowest safe profile over a raw ground (:class:`EnvelopeTerrain`: a linear
  programme on a C^2 B-spline) and the independent point-value LP optimum (:func:`lp_optimum`);
* :mod:`.dem`: a downrange profile cut from a GeoTIFF along a geodesic ground track;
* ``config/terrain.yaml`` (``kind: analytic | sampled | profile``) is read by
  :func:`tf_core.config.load_terrain` (:func:`tf_core.config.terrain_from_section`).
"""

from .analytic import DEFAULT_BUMPS, AnalyticTerrain, Bump
from .base import FloatOrArray, Terrain
from .envelope import EnvelopeTerrain, ProfileLimits, lp_optimum
from .ground import HIGHEST_ELEVATION_FT, LOWEST_ELEVATION_FT, MIN_SAMPLES, PublishedTerrain, RawGround
from .profile_csv import CSV_HEADER, CSV_HEADER_M, read_profile_csv
from .sampled import MAX_ENVELOPE_ITERATIONS, SampledTerrain


def is_default_terrain(terrain) -> bool:
    """True for the analytic default of NOTES.md (config/terrain.yaml as shipped)."""
    return isinstance(terrain, AnalyticTerrain) and repr(terrain) == repr(AnalyticTerrain())


def describe_terrain(terrain) -> str:
    """One phrase naming the terrain a flight used, for reports (raw ground and profile)."""
    if terrain is None or is_default_terrain(terrain):
        return "the analytic terrain of NOTES.md (three cos^4 bumps on a 440 ft rise, 200 ft clearance)"
    if isinstance(terrain, AnalyticTerrain):
        return (
            f"an analytic terrain ({len(terrain.bumps)} cos^4 bumps on a {terrain.rise_ft:g} ft rise over "
            f"{terrain.x_final_ft:,.0f} ft, {terrain.clearance_ft:g} ft clearance)"
        )
    ground = terrain.ground
    text = (
        f"the ground profile {ground.source or '(in memory)'} ({len(ground.downrange_ft)} samples, "
        f"{ground.elevation_ft.min():,.0f} to {ground.elevation_ft.max():,.0f} ft, over "
        f"{terrain.x_final_ft:,.0f} ft) with {terrain.clearance_ft:g} ft clearance, flown on "
    )
    if isinstance(terrain, EnvelopeTerrain):
        cost = terrain.smoothing_cost()
        lim = terrain.limits
        return text + (
            f"its lowest safe profile (slope <= {lim.max_slope_deg:g} deg, pull-up curvature <= "
            f"{lim.pull_up_curvature_per_ft:.3g} 1/ft, push-over <= {lim.push_over_curvature_per_ft:.3g} "
            f"1/ft; mean extra height over ground + clearance {cost['mean_extra_ft']:.1f} ft, max "
            f"{cost['max_extra_ft']:.1f} ft); clearance and contact are measured over the raw ground"
        )
    if isinstance(terrain, PublishedTerrain):
        return text + "the reference it published (h* = F); clearance and contact over that raw ground"
    return text + (
        "a smoothing spline (mean extra height over ground + clearance "
        f"{terrain.mean_extra_clearance_ft:.1f} ft); clearance and contact are measured over the raw ground"
    )


def terrain_summary(terrain, step_ft: float = 5.0) -> dict:
    """JSON-ready facts of the terrain a flight used, with the cost of smoothing (ft).

    ``mean_extra_ft`` / ``max_extra_ft``: of ``F - (ground + clearance)`` on a ``step_ft`` grid (0 for
    the analytic default, whose ground is F - clearance exactly); for a lowest safe profile also where
    its limits bind (``binding_ft``) and how much of the track rides on ground + clearance.
    """
    import numpy as np

    if isinstance(terrain, EnvelopeTerrain):
        cost = terrain.smoothing_cost(step_ft)
    else:
        x = np.linspace(0.0, terrain.x_final_ft, max(2, int(terrain.x_final_ft / step_ft) + 1))
        extra = terrain.profile_ft(x)[0] - terrain.ground_ft(x) - terrain.clearance_ft
        cost = {
            "mean_extra_ft": float(extra.mean()),
            "max_extra_ft": float(extra.max()),
            "max_extra_x_ft": float(x[int(np.argmax(extra))]),
            "min_clearance_ft": float((extra + terrain.clearance_ft).min()),
        }
    kind = {
        AnalyticTerrain: "analytic",
        SampledTerrain: "sampled",
        EnvelopeTerrain: "profile",
        PublishedTerrain: "published",
    }.get(type(terrain), type(terrain).__name__)
    ground = getattr(terrain, "ground", None)
    return {
        "kind": kind,
        "description": describe_terrain(terrain),
        "source": getattr(ground, "source", "") if ground is not None else "",
        "content_sha256": terrain.content_hash(),
        "x_final_ft": float(terrain.x_final_ft),
        "clearance_ft": float(terrain.clearance_ft),
        "smoothing_cost": cost,
    }


__all__ = [
    "describe_terrain",
    "terrain_summary",
    "is_default_terrain",
    "CSV_HEADER",
    "CSV_HEADER_M",
    "DEFAULT_BUMPS",
    "HIGHEST_ELEVATION_FT",
    "LOWEST_ELEVATION_FT",
    "MAX_ENVELOPE_ITERATIONS",
    "MIN_SAMPLES",
    "AnalyticTerrain",
    "Bump",
    "EnvelopeTerrain",
    "FloatOrArray",
    "ProfileLimits",
    "PublishedTerrain",
    "RawGround",
    "SampledTerrain",
    "Terrain",
    "lp_optimum",
    "read_profile_csv",
]
