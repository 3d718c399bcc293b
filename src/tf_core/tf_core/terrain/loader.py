"""Terrain configuration: ``kind: analytic | sampled | profile`` (see ``config/terrain.yaml``)."""

from __future__ import annotations

import pathlib

import yaml

from ..errors import ConfigError
from ..schema import Section
from .envelope import DEFAULT_KNOT_SPACING_FT, EnvelopeTerrain, ProfileLimits
from .ground import RawGround
from .profile import (
    MAX_ENVELOPE_ITERATIONS,
    AnalyticTerrain,
    Bump,
    SampledTerrain,
    Terrain,
    _FieldError,
    read_profile_csv,
)

TERRAIN_KINDS: tuple[str, ...] = ("analytic", "sampled", "profile")
"""Values of the configuration key ``kind``."""

_MAX_LENGTH_FT = 1.0e7
_MAX_CLEARANCE_FT = 1.0e5
_MAX_CURVATURE_PER_FT = 1.0e-2


def terrain_from_section(section: Section, base_dir: pathlib.Path) -> Terrain:
    """Build a terrain from a validated configuration mapping.

    Keys (every one validated, unknown keys rejected by :meth:`Section.finish`, which this calls)::

        kind: analytic | sampled
        x_final_ft: (0, 1e7]                  # end of the profile, ft
        clearance_ft: [0, 1e5]                # set clearance included in F, ft
        analytic:                             # required when kind is analytic
          rise_ft: [-1e5, 1e5]
          bumps: list of {center_ft: [0, x_final_ft], half_width_ft: (0, min(c, x_final_ft - c)],
                          height_ft: [-1e5, 1e5]}
        sampled:                              # required when kind is sampled
          csv: path, relative to base_dir unless absolute
          max_slope_deg: (0, 45)
          max_curvature_per_ft: (0, 1e-2]
          envelope_iterations: [0, 100]       # optional, default 10

    The section that ``kind`` does not select may be present; it is validated the same way (its CSV is
    not read), so a misspelt key there is still an error.

    Parameters
    ----------
    section : Section
        The terrain mapping.
    base_dir : pathlib.Path
        Directory that a relative ``sampled.csv`` is resolved against (normally the YAML file's).

    Returns
    -------
    Terrain
        An :class:`AnalyticTerrain` or a :class:`SampledTerrain`.

    Raises
    ------
    ConfigError
        Naming the source, the dotted field and the allowed range.
    """
    kind = section.string("kind", choices=TERRAIN_KINDS)
    if kind == "profile" and not section.has("x_final_ft"):
        x_final_ft = None  # the end of the samples
    else:
        x_final_ft = section.number("x_final_ft", lo=0.0, lo_open=True, hi=_MAX_LENGTH_FT)
    clearance_ft = section.number("clearance_ft", lo=0.0, hi=_MAX_CLEARANCE_FT)
    analytic = sampled = profile = None
    if kind == "analytic" or section.has("analytic"):
        analytic = _analytic_params(section.section("analytic"), x_final_ft or _MAX_LENGTH_FT)
    if kind == "sampled" or section.has("sampled"):
        sampled = _sampled_params(section.section("sampled"), base_dir)
    if kind == "profile" or section.has("profile"):
        profile = _profile_params(section.section("profile"), base_dir, clearance_ft)
    section.finish()
    if kind == "profile":
        csv_path, limits, knot_spacing = profile
        x, z = read_profile_csv(csv_path)
        try:
            return EnvelopeTerrain(
                RawGround(x, z, source=str(csv_path)),
                limits,
                x_final_ft=x_final_ft,
                knot_spacing_ft=knot_spacing,
            )
        except _FieldError as exc:
            raise ConfigError(str(csv_path), exc.field, exc.message) from exc
    if kind == "analytic":
        rise_ft, bumps = analytic
        return AnalyticTerrain(x_final_ft=x_final_ft, clearance_ft=clearance_ft, rise_ft=rise_ft, bumps=bumps)
    csv_path, max_slope_deg, max_curvature_per_ft, envelope_iterations = sampled
    return SampledTerrain.from_csv(
        csv_path,
        x_final_ft=x_final_ft,
        clearance_ft=clearance_ft,
        max_slope_deg=max_slope_deg,
        max_curvature_per_ft=max_curvature_per_ft,
        envelope_iterations=envelope_iterations,
    )


def _analytic_params(sec: Section, x_final_ft: float) -> tuple[float, tuple[Bump, ...]]:
    rise_ft = sec.number("rise_ft", lo=-_MAX_CLEARANCE_FT, hi=_MAX_CLEARANCE_FT)
    raw = sec.raw("bumps")
    if isinstance(raw, (str, bytes)) or not isinstance(raw, list):
        raise sec.error("bumps", f"expected a list of mappings, got {raw!r}")
    bumps = []
    for i, item in enumerate(raw):
        b = Section(item, sec.source, f"{sec.field('bumps')}[{i}]")
        center = b.number("center_ft", lo=0.0, hi=x_final_ft)
        widest = min(center, x_final_ft - center)
        if widest <= 0.0:
            raise b.error(
                "center_ft", f"{center:g} leaves no room for a bump; allowed range (0, {x_final_ft:g})"
            )
        half_width = b.number("half_width_ft", lo=0.0, lo_open=True, hi=widest)
        height = b.number("height_ft", lo=-_MAX_CLEARANCE_FT, hi=_MAX_CLEARANCE_FT)
        b.finish()
        bumps.append(Bump(center, half_width, height))
    sec.finish()
    return rise_ft, tuple(bumps)


def _sampled_params(sec: Section, base_dir: pathlib.Path) -> tuple[pathlib.Path, float, float, int]:
    csv_name = sec.string("csv")
    if not csv_name.strip():
        raise sec.error("csv", "expected a file name, got an empty string")
    max_slope_deg = sec.number("max_slope_deg", lo=0.0, hi=45.0, lo_open=True, hi_open=True)
    max_curvature = sec.number("max_curvature_per_ft", lo=0.0, lo_open=True, hi=_MAX_CURVATURE_PER_FT)
    envelope_iterations = sec.integer("envelope_iterations", 10, lo=0, hi=MAX_ENVELOPE_ITERATIONS)
    sec.finish()
    path = pathlib.Path(csv_name)
    if not path.is_absolute():
        path = pathlib.Path(base_dir) / path
    return path, max_slope_deg, max_curvature, envelope_iterations


def _profile_params(
    sec: Section, base_dir: pathlib.Path, clearance_ft: float
) -> tuple[pathlib.Path, ProfileLimits, float]:
    csv_name = sec.string("csv")
    if not csv_name.strip():
        raise sec.error("csv", "expected a file name, got an empty string")
    max_slope_deg = sec.number("max_slope_deg", lo=0.0, hi=45.0, lo_open=True, hi_open=True)
    knot_spacing = sec.number("knot_spacing_ft", DEFAULT_KNOT_SPACING_FT, lo=1.0, hi=1000.0)
    given = [k for k in ("curvature", "load_factors") if sec.has(k)]
    if len(given) != 1:
        raise sec.error(
            "curvature",
            "give exactly one of curvature {pull_up_per_ft, push_over_per_ft[, rate_per_ft2]} or "
            f"load_factors {{speed_fps, pull_up_g, push_over_g[, rate_g_per_s]}} (got {given or 'neither'})",
        )
    try:
        if given[0] == "curvature":
            c = sec.section("curvature")
            limits = ProfileLimits(
                clearance_ft=clearance_ft,
                max_slope_deg=max_slope_deg,
                pull_up_curvature_per_ft=c.number(
                    "pull_up_per_ft", lo=0.0, lo_open=True, hi=_MAX_CURVATURE_PER_FT
                ),
                push_over_curvature_per_ft=c.number(
                    "push_over_per_ft", lo=0.0, lo_open=True, hi=_MAX_CURVATURE_PER_FT
                ),
                curvature_rate_per_ft2=c.number("rate_per_ft2", None, lo=0.0, lo_open=True, hi=1e-3)
                if c.has("rate_per_ft2")
                else None,
            )
        else:
            c = sec.section("load_factors")
            limits = ProfileLimits.from_load_factors(
                clearance_ft=clearance_ft,
                max_slope_deg=max_slope_deg,
                speed_fps=c.number("speed_fps", lo=0.0, lo_open=True, hi=1e4),
                pull_up_load_factor=c.number("pull_up_g", lo=1.0, lo_open=True, hi=15.0),
                push_over_load_factor=c.number("push_over_g", lo=-10.0, hi=1.0, hi_open=True),
                load_factor_rate_g_per_s=c.number("rate_g_per_s", lo=0.0, lo_open=True, hi=100.0)
                if c.has("rate_g_per_s")
                else None,
            )
    except _FieldError as exc:
        raise c.error(exc.field, exc.message) from exc
    c.finish()
    sec.finish()
    path = pathlib.Path(csv_name)
    if not path.is_absolute():
        path = pathlib.Path(base_dir) / path
    return path, limits, knot_spacing


def load_terrain(path: str | pathlib.Path) -> Terrain:
    """Load a terrain YAML file (see :func:`terrain_from_section`); a relative CSV is beside the file.

    Raises
    ------
    ConfigError
        Unreadable or malformed YAML, or any invalid field (names the file, field and range).
    """
    path = pathlib.Path(path)
    source = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(source, "<file>", f"cannot read: {exc.strerror}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(source, "<root>", f"not valid YAML: {exc}") from exc
    return terrain_from_section(Section(data, source), path.parent)
