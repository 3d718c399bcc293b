"""Configuration files: loading and validation in one place.

Every loader reads YAML (``yaml.safe_load``) through :class:`tf_core.schema.Section`, so a missing or
unknown key, a non-finite number or a value outside its range raises :class:`ConfigError` naming the
file, the dotted field and the allowed range. Files live in ``config/`` (see :func:`config_dir`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import yaml

from .aircraft import Aircraft, ThrustTable
from .atmosphere import ExponentialAtmosphere
from .errors import ConfigError, InputError
from .parameters import AIRCRAFT, ATMOSPHERE, PLANT_ERROR, REFERENCE, TERRAIN
from .reference import ReferenceProblem
from .schema import Section
from .terrain import AnalyticTerrain, Bump, EnvelopeTerrain, ProfileLimits, RawGround, SampledTerrain, Terrain
from .terrain.profile_csv import read_profile_csv
from .terrain.validation import _FieldError

AIRCRAFT_SUBSTITUTABLE = ("reference_area_ft2", "thrust")
"""Aircraft fields the paper leaves out; ``substitutes`` must list those taken from elsewhere."""


def config_dir() -> Path:
    """Directory of the default configuration files.

    ``$TF_CONFIG_DIR`` if set; else the package's own ``config/`` beside ``tf_core/`` (a source tree
    or an editable install; the repository's top-level ``config`` is a symlink to it); else the
    ``share/tf_core/config`` directory of an installed (colcon) package.
    """
    env = os.environ.get("TF_CONFIG_DIR")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[1] / "config"
    if (repo / "aircraft.yaml").is_file():
        return repo
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("tf_core")) / "config"
    except Exception as exc:  # ament raises its own lookup errors; say where we looked
        raise ConfigError(
            "tf_core", "config_dir", f"no config/ found at {repo} nor in the ament index"
        ) from exc


def read_yaml(path: str | Path) -> tuple[Any, str]:
    """Parse one YAML file; returns (document, source name). Syntax errors become ConfigError."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(source, "<file>", f"cannot read: {exc.strerror}") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(source, "<file>", f"not a YAML text file (byte {exc.start} is not UTF-8)") from None
    return parse_yaml(text, source), source


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses a mapping with a key twice (PyYAML keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            line = key_node.start_mark.line + 1
            try:
                first = seen.get(key)
                seen[key] = line
            except TypeError:  # an unhashable key: the base class says so
                break
            if first is not None:
                raise ConfigError(
                    self.name if self.name != "<unicode string>" else "<yaml>",
                    f"line {key_node.start_mark.line + 1}",
                    f"key {key!r} given twice (first on line {first})",
                )
        return super().construct_mapping(node, deep)


def parse_yaml(text: str, source: str) -> Any:
    """Parse YAML text (safe types only, no duplicate keys); errors become ConfigError naming ``source``."""
    try:
        loader = _UniqueKeyLoader(text)
        loader.name = source
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        why = " ".join(str(getattr(exc, "problem", None) or exc).split())
        if mark is not None and mark.index >= len(text):
            # The parser ran off the end: no line of the file is wrong, the document is unfinished.
            end = "at the end of the file (a bracket or quote left open?)"
            raise ConfigError(source, "<root>", f"not valid YAML: {why} {end}") from exc
        where = f"line {mark.line + 1}" if mark is not None else "<file>"
        raise ConfigError(source, where, f"not valid YAML: {why}") from exc
    except RecursionError:
        raise ConfigError(source, "<file>", "YAML nested too deeply") from None
    except ValueError as exc:  # e.g. an integer beyond Python's 4300-digit conversion limit
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(source, "<file>", f"not valid YAML: {exc}") from None


def aircraft_from_section(sec: Section) -> Aircraft:
    """Build an :class:`Aircraft` from a mapping (schema: ``config/aircraft.yaml``)."""
    # defaults, units and ranges: tf_core.parameters.AIRCRAFT, ATMOSPHERE, PLANT_ERROR (required here)
    weight = AIRCRAFT["weight_lbf"].read(sec, ...)
    area = AIRCRAFT["reference_area_ft2"].read(sec, ...)
    atm = sec.section("atmosphere")
    atmosphere = ExponentialAtmosphere(
        ATMOSPHERE["sea_level_density_slug_ft3"].read(atm, ...), ATMOSPHERE["scale_height_ft"].read(atm, ...)
    )
    atm.finish()
    aero = sec.section("aerodynamics")
    cla = aero.numbers("cl_alpha_per_rad_coeffs")
    cd0 = aero.numbers("cd0_coeffs")
    cla_factor = PLANT_ERROR["cl_alpha_factor"].read(aero)
    cd0_factor = PLANT_ERROR["cd0_factor"].read(aero)
    aero.finish()
    bounds = sec.section("bounds")
    a_min = AIRCRAFT["alpha_min_deg"].read(bounds, ...)
    a_max = AIRCRAFT["alpha_max_deg"].read(bounds, ...)
    if not a_min < a_max:
        raise bounds.error("alpha_max_deg", f"{a_max:g} must be greater than alpha_min_deg = {a_min:g}")
    e_min = AIRCRAFT["eta_min"].read(bounds, ...)
    e_max = AIRCRAFT["eta_max"].read(bounds, ...)
    if not e_min < e_max:
        raise bounds.error("eta_max", f"{e_max:g} must be greater than eta_min = {e_min:g}")
    bounds.finish()
    thrust = sec.section("thrust")
    mach = thrust.numbers("mach", min_len=2, increasing=True, lo=0.0, hi=10.0)
    alt = thrust.numbers("altitude_ft", min_len=2, increasing=True, lo=-2000.0, hi=3e5)
    rows = thrust.raw("max_thrust_klbf")
    if not isinstance(rows, list) or len(rows) != len(mach):
        raise thrust.error("max_thrust_klbf", f"expected {len(mach)} rows (one per Mach number)")
    table = []
    row_view = Section({f"max_thrust_klbf[{i}]": r for i, r in enumerate(rows)}, sec.source, thrust.path)
    for i in range(len(rows)):
        values = row_view.numbers(f"max_thrust_klbf[{i}]", min_len=1, lo=0.0, hi=1e4)
        if len(values) != len(alt):
            raise thrust.error(f"max_thrust_klbf[{i}]", f"expected {len(alt)} values (one per altitude)")
        table.append(tuple(1000.0 * v for v in values))
    thrust.finish()
    substitutes = sec.raw("substitutes", [])
    if not isinstance(substitutes, list) or any(s not in AIRCRAFT_SUBSTITUTABLE for s in substitutes):
        raise sec.error("substitutes", f"a list drawn from {', '.join(AIRCRAFT_SUBSTITUTABLE)}")
    sec.raw("description", "")
    sec.finish()
    try:
        return Aircraft(
            weight_lbf=weight,
            reference_area_ft2=area,
            atmosphere=atmosphere,
            thrust=ThrustTable(mach, alt, tuple(table)),
            cl_alpha_coeffs_per_rad=cla,
            cd0_coeffs=cd0,
            alpha_min_rad=math.radians(a_min),
            alpha_max_rad=math.radians(a_max),
            eta_min=e_min,
            eta_max=e_max,
            cl_alpha_factor=cla_factor,
            cd0_factor=cd0_factor,
        )
    except InputError as exc:
        raise ConfigError(sec.source, sec.path or "<root>", str(exc)) from exc


def load_aircraft(path: str | Path | None = None) -> Aircraft:
    """Load ``config/aircraft.yaml`` (or ``path``)."""
    doc, source = read_yaml(path or config_dir() / "aircraft.yaml")
    return aircraft_from_section(Section(doc, source))


def reference_problem_from_section(sec: Section) -> ReferenceProblem:
    """Build a :class:`ReferenceProblem` (schema: ``config/reference.yaml``)."""
    # An empty `initial:` (every boundary value left to the terrain and the speed missing) is {}, so the
    # error names the missing speed rather than the mapping.
    initial = Section(sec.raw("initial", expected="a mapping") or {}, sec.source, sec.field("initial"))
    final = Section(sec.raw("final", expected="a mapping") or {}, sec.source, sec.field("final"))
    throttle = sec.section("throttle_band")

    def terrain_default(sec: Section, name: str) -> float | None:
        # Left out (or `terrain`): the value is F or atan F' at that end (ReferenceProblem.resolved).
        key = name.split("_", 1)[1]
        if not sec.has(key) or sec.data[key] == "terrain":
            sec.raw(key, None)
            return None
        return REFERENCE[name].read(sec, ..., key=key)

    # units and ranges: tf_core.parameters.REFERENCE (every key but the step is required in the file)
    values = dict(
        initial_altitude_ft=terrain_default(initial, "initial_altitude_ft"),
        initial_gamma_deg=terrain_default(initial, "initial_gamma_deg"),
        initial_speed_fps=REFERENCE["initial_speed_fps"].read(initial, ..., key="speed_fps"),
        final_altitude_ft=terrain_default(final, "final_altitude_ft"),
        final_gamma_deg=terrain_default(final, "final_gamma_deg"),
        final_speed_fps=REFERENCE["final_speed_fps"].read(final, ..., key="speed_fps"),
        eta_low=REFERENCE["eta_low"].read(throttle, ...),
        eta_high=REFERENCE["eta_high"].read(throttle, ...),
        phi=REFERENCE["phi"].read(sec, ...),
        step=REFERENCE["step"].read(sec),
    )
    if not values["eta_low"] < values["eta_high"]:
        raise throttle.error(
            "eta_high", f"{values['eta_high']:g} must be greater than eta_low = {values['eta_low']:g}"
        )
    for s in (initial, final, throttle):
        s.finish()
    sec.raw("description", "")
    sec.finish()
    return ReferenceProblem(**values, source=sec.source)


def load_reference_problem(path: str | Path | None = None) -> ReferenceProblem:
    """Load ``config/reference.yaml`` (or ``path``)."""
    doc, source = read_yaml(path or config_dir() / "reference.yaml")
    return reference_problem_from_section(Section(doc, source))


# -- terrain (config/terrain.yaml) -----------------------------------------------------------------
TERRAIN_KINDS: tuple[str, ...] = ("analytic", "sampled", "profile")
"""Values of the configuration key ``kind``."""


def terrain_from_section(section: Section, base_dir: Path) -> Terrain:
    """Build a terrain from a validated configuration mapping.

    Keys (every one validated, unknown keys rejected by :meth:`Section.finish`, which this calls; the
    units, ranges and defaults are :data:`tf_core.parameters.TERRAIN`'s)::

        kind: analytic | sampled | profile
        x_final_ft                            # end of the profile, ft
        clearance_ft                          # set clearance included in F, ft
        analytic:                             # required when kind is analytic
          rise_ft
          bumps: list of {center_ft: [0, x_final_ft], half_width_ft: (0, min(c, x_final_ft - c)],
                          height_ft}
        sampled:                              # required when kind is sampled
          csv: path, relative to base_dir unless absolute
          max_slope_deg
          max_curvature_per_ft
          envelope_iterations                 # optional
        profile:                              # required when kind is profile
          csv, max_slope_deg, knot_spacing_ft (optional), and curvature {pull_up_per_ft,
          push_over_per_ft[, rate_per_ft2]} or load_factors {speed_fps, pull_up_g, push_over_g[,
          rate_g_per_s]}

    The section that ``kind`` does not select may be present; it is validated the same way (its CSV is
    not read), so a misspelt key there is still an error.

    Parameters
    ----------
    section : Section
        The terrain mapping.
    base_dir : Path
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
        x_final_ft = TERRAIN["x_final_ft"].read(section, ...)
    clearance_ft = TERRAIN["clearance_ft"].read(section, ...)
    analytic = sampled = profile = None
    if kind == "analytic" or section.has("analytic"):
        analytic = _analytic_params(section.section("analytic"), x_final_ft or TERRAIN["x_final_ft"].hi)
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
    rise_ft = TERRAIN["rise_ft"].read(sec, ...)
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
        height = TERRAIN["height_ft"].read(b)
        b.finish()
        bumps.append(Bump(center, half_width, height))
    sec.finish()
    return rise_ft, tuple(bumps)


def _sampled_params(sec: Section, base_dir: Path) -> tuple[Path, float, float, int]:
    csv_name = sec.string("csv")
    if not csv_name.strip():
        raise sec.error("csv", "expected a file name, got an empty string")
    max_slope_deg = TERRAIN["max_slope_deg"].read(sec, ...)
    max_curvature = TERRAIN["max_curvature_per_ft"].read(sec)
    envelope_iterations = TERRAIN["envelope_iterations"].read(sec)
    sec.finish()
    path = Path(csv_name)
    if not path.is_absolute():
        path = Path(base_dir) / path
    return path, max_slope_deg, max_curvature, envelope_iterations


def _profile_params(sec: Section, base_dir: Path, clearance_ft: float) -> tuple[Path, ProfileLimits, float]:
    csv_name = sec.string("csv")
    if not csv_name.strip():
        raise sec.error("csv", "expected a file name, got an empty string")
    max_slope_deg = TERRAIN["max_slope_deg"].read(sec, ...)
    knot_spacing = TERRAIN["knot_spacing_ft"].read(sec)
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
                pull_up_curvature_per_ft=TERRAIN["pull_up_per_ft"].read(c),
                push_over_curvature_per_ft=TERRAIN["push_over_per_ft"].read(c),
                curvature_rate_per_ft2=TERRAIN["rate_per_ft2"].read(c) if c.has("rate_per_ft2") else None,
            )
        else:
            c = sec.section("load_factors")
            limits = ProfileLimits.from_load_factors(
                clearance_ft=clearance_ft,
                max_slope_deg=max_slope_deg,
                speed_fps=TERRAIN["speed_fps"].read(c, ...),
                pull_up_load_factor=TERRAIN["pull_up_g"].read(c, ...),
                push_over_load_factor=TERRAIN["push_over_g"].read(c, ...),
                load_factor_rate_g_per_s=TERRAIN["rate_g_per_s"].read(c, ...)
                if c.has("rate_g_per_s")
                else None,
            )
    except _FieldError as exc:
        raise c.error(exc.field, exc.message) from exc
    c.finish()
    sec.finish()
    path = Path(csv_name)
    if not path.is_absolute():
        path = Path(base_dir) / path
    return path, limits, knot_spacing


def load_terrain(path: str | Path | None = None) -> Terrain:
    """Load ``config/terrain.yaml`` (or ``path``); a relative CSV path is resolved beside the file."""
    path = Path(path or config_dir() / "terrain.yaml")
    doc, source = read_yaml(path)
    return terrain_from_section(Section(doc, source), path.parent)
