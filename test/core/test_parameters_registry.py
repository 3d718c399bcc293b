"""Each parameter declared once (tf_core.parameters): the readers and config dataclasses enforce the
registry's ranges and defaults, and no reader accepts a key the registry does not declare.

Each check probes a reader at the registry's bounds (just inside accepted, just outside refused with
the file, the dotted field and the registry's range text), so a range written a second time anywhere
in a reader, differently, fails here.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from tf_core.aircraft import Aircraft
from tf_core.atmosphere import ExponentialAtmosphere
from tf_core.campaign.spec import PARAM_BY_KEY, campaign_from_section, scenario_values
from tf_core.cli import terrain_cli
from tf_core.config import (
    aircraft_from_section,
    config_dir,
    load_aircraft,
    reference_problem_from_section,
    terrain_from_section,
)
from tf_core.errors import ConfigError, InputError
from tf_core.nmpc import NmpcParameters
from tf_core.overlay import load_overlay
from tf_core.parameters import (
    AIRCRAFT,
    ATMOSPHERE,
    CAMPAIGN,
    DISPERSION,
    FLIGHT,
    FLY_UP,
    LAW,
    NMPC,
    PLANT_ERROR,
    REFERENCE,
    RUN,
    SIMULATION,
    TERRAIN,
    THEOREM2,
    WIND,
    Field,
)
from tf_core.protection import SI_FIELDS, FlyUpParameters
from tf_core.reference import ReferenceProblem
from tf_core.scenarios import list_scenarios, load_scenario, scenario_from_section, scenario_path
from tf_core.schema import Section
from tf_core.stepper import check_rate
from tf_core.terrain import AnalyticTerrain, EnvelopeTerrain, ProfileLimits, RawGround, SampledTerrain
from tf_core.terrain.envelope import DEFAULT_KNOT_SPACING_FT
from tf_core.terrain.sampled import MAX_ENVELOPE_ITERATIONS
from tf_core.tf_law import LawParameters
from tf_core.theorem2 import Theorem2Parameters

SECTIONS = {
    "initial_dispersion": DISPERSION,
    "plant": PLANT_ERROR,
    "controller": LAW,
    "simulation": SIMULATION,
}
"""The scenario sections whose keys are all registry fields."""


def _outside(f: Field) -> list:
    """Values just outside the field's range (or of the wrong kind)."""
    if f.kind == "bool":
        return [1]
    if f.kind == "str":
        return ["nope"] if f.choices else [1]
    out = []
    step = 1 if f.kind == "int" else None
    for end, sign, is_open in ((f.lo, -1, f.lo_open), (f.hi, +1, f.hi_open)):
        if end is None:
            continue
        if is_open:
            out.append(end)
        elif step:
            out.append(end + sign * step)
        else:
            out.append(end + sign * max(abs(end), 1.0) * 1e-9)
    return out


def _inside(f: Field) -> list:
    """Values at the closed ends (or just inside an open one)."""
    if f.kind in ("bool", "str"):
        return [f.default] if f.default is not None else []
    out = []
    for end, sign, is_open in ((f.lo, +1, f.lo_open), (f.hi, -1, f.hi_open)):
        if end is None:
            continue
        if is_open:
            out.append(end + sign * (1 if f.kind == "int" else max(abs(end), 1.0) * 1e-9))
        else:
            out.append(end)
    return out


def _scenario(**sections) -> dict:
    return {"name": "probe", **sections}


def _read(doc):
    return scenario_from_section(Section(doc, "probe.yaml"))


@pytest.mark.parametrize("name", list_scenarios())
def test_every_shipped_scenario_key_is_a_registry_field(name):
    doc = yaml.safe_load(scenario_path(name).read_text())
    for section, fields in SECTIONS.items():
        assert set(doc.get(section, {})) <= set(fields), (name, section)
    wind = doc.get("wind", {"kind": "none"})
    assert set(wind) - {"kind"} <= set(WIND), name
    assert "figures" not in doc.get("paper", {}), name  # paper.FIGURES is the one list


def test_paper_figures_is_refused_as_an_unknown_key():
    with pytest.raises(ConfigError, match=r"probe.yaml: paper.figures: unknown key \(allowed keys here: "):
        _read(_scenario(paper={"figures": [1, 2, 3]}))
    assert _read(_scenario(paper={"notes": "n"})).paper.notes == "n"


def test_scenario_defaults_are_the_registry_defaults():
    sc = _read(_scenario())
    assert sc.law.as_dict() == {k: f.default for k, f in LAW.items()}
    assert {k: getattr(sc.simulation, k) for k in SIMULATION} == {k: f.default for k, f in SIMULATION.items()}
    assert {k: getattr(sc.dispersion, k) for k in DISPERSION} == {k: f.default for k, f in DISPERSION.items()}
    assert (sc.cl_alpha_factor, sc.cd0_factor) == tuple(f.default for f in PLANT_ERROR.values())
    assert LawParameters() == sc.law
    assert {k: getattr(NmpcParameters(), k) for k in NMPC} == {k: f.default for k, f in NMPC.items()}


@pytest.mark.parametrize(
    ("section", "field"), [(s, f) for s, fields in SECTIONS.items() for f in fields.values()]
)
def test_scenario_reader_enforces_the_registry_range(section, field):
    for value in _inside(field):
        _read(_scenario(**{section: {field.name: value}}))
    for value in _outside(field):
        with pytest.raises(ConfigError) as err:
            _read(_scenario(**{section: {field.name: value}}))
        text = str(err.value)
        assert f"probe.yaml: {section}.{field.name}: " in text, text
        assert (field.range() if field.kind in ("float", "int") else "") in text, text


@pytest.mark.parametrize("field", list(WIND.values()))
def test_scenario_wind_enforces_the_registry_range(field):
    base = {"kind": "sinusoidal", "amplitude_fps": 60.0, "wavelength_ft": 3500.0}
    for value in _inside(field):
        _read(_scenario(wind={**base, field.name: value}))
    for value in _outside(field):
        with pytest.raises(ConfigError, match=rf"wind\.{field.name}: .*{_re(field.range())}"):
            _read(_scenario(wind={**base, field.name: value}))
    with pytest.raises(ConfigError, match=rf"wind\.{field.name}: missing required key"):
        _read(_scenario(wind={k: v for k, v in base.items() if k != field.name}))


def _re(text: str) -> str:
    import re

    return re.escape(text)


@pytest.mark.parametrize(
    ("cls", "fields", "label"),
    [
        (LawParameters, LAW, "controller"),
        (NmpcParameters, NMPC, "nmpc"),
        (FlyUpParameters, FLY_UP, "fly_up"),
        (Theorem2Parameters, THEOREM2, "Theorem 2"),
    ],
)
def test_config_dataclasses_enforce_the_registry_range(cls, fields, label):
    for f in fields.values():
        for value in _inside(f):
            cls(**{f.name: value})
        for value in _outside(f):
            with pytest.raises(InputError, match=rf"^{label} {f.name} = .*: allowed {_re(f.allowed())}$"):
                cls(**{f.name: value})


@pytest.mark.parametrize("field", list(LAW.values()))
def test_overlay_enforces_the_registry_range(tmp_path, field):
    path = tmp_path / "o.yaml"
    for value in _outside(field):
        path.write_text(yaml.safe_dump({"controller": {field.name: value}}))
        with pytest.raises(ConfigError, match=rf"controller\.{field.name}: .*{_re(field.range())}"):
            load_overlay(path)
    for value in _inside(field):
        path.write_text(yaml.safe_dump({"controller": {field.name: value}}))
        assert load_overlay(path) == {field.name: value}


def test_sampled_loop_rate_check_is_the_registry_range():
    rate, substeps = SIMULATION["rate_hz"], SIMULATION["substeps"]
    for value in _inside(rate):
        check_rate(value, substeps.default)
    for value in [*_outside(rate), math.nan]:
        with pytest.raises(InputError, match=rf"rate_hz = .*: allowed range {_re(rate.range())} Hz$"):
            check_rate(value, substeps.default)
    for value in _outside(substeps):
        with pytest.raises(InputError, match=rf"substeps = .*{_re(substeps.range())}"):
            check_rate(rate.default, value)


def test_campaign_shares_the_scenario_fields():
    for group, fields in (("initial", DISPERSION), ("plant", PLANT_ERROR), ("wind", WIND)):
        for name, f in fields.items():
            p = PARAM_BY_KEY[f"{group}.{name}"]
            assert (p.lo, p.hi, p.lo_open) == (f.lo, f.hi, f.lo_open), p.key
    values = scenario_values(load_scenario("nominal"))
    assert values == {k: p.field.default for k, p in PARAM_BY_KEY.items()}
    wind = scenario_values(load_scenario("wind600"))
    assert wind["wind.amplitude_fps"] == load_scenario("wind600").wind.amplitude_fps


def test_si_conversion_converts_name_range_and_default_together():
    alt = DISPERSION["altitude_ft"].si()
    assert (alt.name, alt.unit, alt.lo, alt.hi) == ("altitude_m", "m", -1e4 * 0.3048, 1e5 * 0.3048)
    gamma = DISPERSION["gamma_deg"].si()
    assert (gamma.name, gamma.unit) == ("gamma_rad", "rad")
    assert gamma.hi == pytest.approx(math.radians(89.0), rel=1e-15)
    speed = WIND["amplitude_fps"].si()
    assert (speed.name, speed.unit, speed.hi) == ("amplitude_mps", "m/s", 304.8)
    assert SIMULATION["rate_hz"].si() is SIMULATION["rate_hz"]  # Hz is SI already
    assert FLIGHT["max_flight_time_s"].si() is FLIGHT["max_flight_time_s"]
    assert NMPC["clearance_margin_ft"].si().name == "clearance_margin_m"
    for f in SI_FIELDS:  # the fly-up's node parameters: the registry's factor and SI description
        assert (f.to_si, f.description) == (FLY_UP[f.field].si_factor, FLY_UP[f.field].si().text), f.name


def test_a_default_outside_its_own_range_is_refused_at_declaration():
    with pytest.raises(ValueError, match="default 2.0 is not range"):
        Field("x", 2.0, lo=0.0, hi=1.0)


@pytest.mark.parametrize(
    ("key", "field"),
    [(k, f) for k, f in CAMPAIGN.items()]
    + [("max_flight_time_s", FLIGHT["max_flight_time_s"]), ("law", RUN["law"])],
)
def test_campaign_reader_enforces_the_registry_range(key, field):
    base = {"name": "c", "flights": 2, "seed": 1}
    for value in _inside(field):
        campaign_from_section(Section({**base, key: value}, "c.yaml"))
    for value in _outside(field):
        with pytest.raises(ConfigError) as err:
            campaign_from_section(Section({**base, key: value}, "c.yaml"))
        assert f"c.yaml: {key}: " in str(err.value)
        assert (field.range() if field.kind in ("float", "int") else "") in str(err.value)


# --- the aircraft, atmosphere, reference problem and terrain files: the same one source ---------------
AIRCRAFT_KEYS = {
    **{f"{name}": ("", AIRCRAFT[name]) for name in ("weight_lbf", "reference_area_ft2")},
    **{f"bounds.{name}": ("bounds", AIRCRAFT[name]) for name in ("alpha_min_deg", "alpha_max_deg")},
    **{f"bounds.{name}": ("bounds", AIRCRAFT[name]) for name in ("eta_min", "eta_max")},
    **{f"aerodynamics.{name}": ("aerodynamics", f) for name, f in PLANT_ERROR.items()},
    **{f"atmosphere.{name}": ("atmosphere", f) for name, f in ATMOSPHERE.items()},
}
"""config/aircraft.yaml's scalar keys (dotted) -> (section, registry field)."""

PAIRED = "must be greater than"
"""The refusal of a pair out of order (alpha_min < alpha_max, eta_min < eta_max, eta_low < eta_high),
which a value at one end of its own range may meet."""


def _with(doc: dict, section: str, key: str, value) -> dict:
    doc = copy.deepcopy(doc)
    (doc[section] if section else doc)[key] = value
    return doc


def _probe_reader(read, doc: dict, dotted: str, section: str, f: Field, key: str = "") -> None:
    """``read`` accepts each value inside ``f``'s range (or refuses it only as a pair out of order) and
    refuses each value outside naming the file, the dotted key and the registry's range."""
    key = key or f.name
    for value in _inside(f):
        try:
            read(_with(doc, section, key, value))
        except ConfigError as exc:
            assert PAIRED in str(exc), (dotted, value, str(exc))
    for value in _outside(f):
        with pytest.raises(ConfigError) as err:
            read(_with(doc, section, key, value))
        assert f"probe.yaml: {dotted}: " in str(err.value), str(err.value)
        assert f.range() in str(err.value), (dotted, str(err.value))


@pytest.mark.parametrize("dotted", list(AIRCRAFT_KEYS))
def test_aircraft_reader_enforces_the_registry_range(dotted):
    section, f = AIRCRAFT_KEYS[dotted]
    doc = yaml.safe_load((config_dir() / "aircraft.yaml").read_text())
    _probe_reader(lambda d: aircraft_from_section(Section(d, "probe.yaml")), doc, dotted, section, f)


@pytest.mark.parametrize("name", ["weight_lbf", "reference_area_ft2", *PLANT_ERROR])
def test_aircraft_dataclass_enforces_the_registry_range(name):
    f = AIRCRAFT.get(name) or PLANT_ERROR[name]
    for value in _inside(f):
        Aircraft(**{name: value})
    for value in _outside(f):
        with pytest.raises(InputError, match=rf"^{name} = .*: allowed {_re(f.allowed())}$"):
            Aircraft(**{name: value})


@pytest.mark.parametrize(
    ("attr", "key"), [("rho0_slug_ft3", "sea_level_density_slug_ft3"), ("scale_height_ft",) * 2]
)
def test_atmosphere_dataclass_enforces_the_registry_range(attr, key):
    f = ATMOSPHERE[key]
    for value in _inside(f):
        ExponentialAtmosphere(**{attr: value})
    for value in _outside(f):
        with pytest.raises(InputError, match=rf"^{attr} = .*: allowed {_re(f.allowed())}$"):
            ExponentialAtmosphere(**{attr: value})


def test_aircraft_and_reference_defaults_are_the_registry_defaults():
    aircraft, atmosphere = Aircraft(), ExponentialAtmosphere()
    for name in ("weight_lbf", "reference_area_ft2", "eta_min", "eta_max"):
        assert getattr(aircraft, name) == AIRCRAFT[name].default, name
    assert aircraft.alpha_min_rad == math.radians(AIRCRAFT["alpha_min_deg"].default)
    assert aircraft.alpha_max_rad == math.radians(AIRCRAFT["alpha_max_deg"].default)
    assert (aircraft.cl_alpha_factor, aircraft.cd0_factor) == tuple(f.default for f in PLANT_ERROR.values())
    assert atmosphere.rho0_slug_ft3 == ATMOSPHERE["sea_level_density_slug_ft3"].default
    assert atmosphere.scale_height_ft == ATMOSPHERE["scale_height_ft"].default
    problem = ReferenceProblem()
    assert {k: getattr(problem, k) for k in REFERENCE} == {k: f.default for k, f in REFERENCE.items()}
    # the reference's step is the paper mode's (one range for the reference, the loop and Theorem 2)
    assert REFERENCE["step"].range() == SIMULATION["step"].range() == "(0, 0.01]"
    # the shipped aircraft.yaml is the paper's aircraft: the file and the registry agree
    shipped = load_aircraft()
    assert shipped.weight_lbf == aircraft.weight_lbf and shipped.atmosphere == atmosphere


REFERENCE_KEYS = {
    "initial_altitude_ft": ("initial", "altitude_ft"),
    "final_altitude_ft": ("final", "altitude_ft"),
    "initial_gamma_deg": ("initial", "gamma_deg"),
    "final_gamma_deg": ("final", "gamma_deg"),
    "initial_speed_fps": ("initial", "speed_fps"),
    "final_speed_fps": ("final", "speed_fps"),
    "eta_low": ("throttle_band", "eta_low"),
    "eta_high": ("throttle_band", "eta_high"),
    "phi": ("", "phi"),
    "step": ("", "step"),
}
"""ReferenceProblem's fields -> (section, key) in config/reference.yaml (all but boundary_tolerance_ft)."""


@pytest.mark.parametrize("name", list(REFERENCE_KEYS))
def test_reference_reader_and_dataclass_enforce_the_registry_range(name):
    section, key = REFERENCE_KEYS[name]
    f = REFERENCE[name]
    doc = yaml.safe_load((config_dir() / "reference.yaml").read_text())
    dotted = f"{section}.{key}" if section else key

    def read(d):
        return reference_problem_from_section(Section(d, "probe.yaml"))

    _probe_reader(read, doc, dotted, section, f, key)
    for value in _outside(f):
        with pytest.raises(InputError, match=rf"^reference {name} = .*: allowed {_re(f.allowed())}"):
            ReferenceProblem(**{name: value})


def test_reference_boundary_tolerance_is_the_registry_range():
    f = REFERENCE["boundary_tolerance_ft"]
    for value in _inside(f):
        ReferenceProblem(boundary_tolerance_ft=value)
    for value in _outside(f):
        with pytest.raises(InputError, match=_re(f.range())):
            ReferenceProblem(boundary_tolerance_ft=value)


TERRAIN_DOC = {
    "kind": "analytic",
    "x_final_ft": 65000.0,
    "clearance_ft": 200.0,
    "analytic": {"rise_ft": 440.0, "bumps": []},
    # validated although kind is analytic (their CSVs are not read)
    "sampled": {
        "csv": "s.csv",
        "max_slope_deg": 8.0,
        "max_curvature_per_ft": 3e-5,
        "envelope_iterations": 10,
    },
    "profile": {
        "csv": "g.csv",
        "max_slope_deg": 8.0,
        "knot_spacing_ft": 50.0,
        "curvature": {"pull_up_per_ft": 1e-4, "push_over_per_ft": 1e-4, "rate_per_ft2": 1e-7},
    },
}
TERRAIN_KEYS = {
    "x_final_ft": "",
    "clearance_ft": "",
    "analytic.rise_ft": "analytic",
    "sampled.max_slope_deg": "sampled",
    "sampled.max_curvature_per_ft": "sampled",
    "sampled.envelope_iterations": "sampled",
    "profile.max_slope_deg": "profile",
    "profile.knot_spacing_ft": "profile",
    "profile.curvature.pull_up_per_ft": "profile.curvature",
    "profile.curvature.push_over_per_ft": "profile.curvature",
    "profile.curvature.rate_per_ft2": "profile.curvature",
    "profile.load_factors.speed_fps": "profile.load_factors",
    "profile.load_factors.pull_up_g": "profile.load_factors",
    "profile.load_factors.push_over_g": "profile.load_factors",
    "profile.load_factors.rate_g_per_s": "profile.load_factors",
}
"""config/terrain.yaml's keys (dotted) -> their section; the key's last part names the TERRAIN field."""


@pytest.mark.parametrize("dotted", list(TERRAIN_KEYS))
def test_terrain_reader_enforces_the_registry_range(dotted, tmp_path):
    section, key = TERRAIN_KEYS[dotted], dotted.rsplit(".", 1)[-1]
    f = TERRAIN[key]
    doc = copy.deepcopy(TERRAIN_DOC)
    if section == "profile.load_factors":
        doc["profile"].pop("curvature")
        doc["profile"]["load_factors"] = {
            "speed_fps": 1114.9,
            "pull_up_g": 3.0,
            "push_over_g": 0.0,
            "rate_g_per_s": 2.0,
        }

    def read(d):
        return terrain_from_section(Section(d, "probe.yaml"), tmp_path)

    # a nested section: write the value into it, then read the whole document
    parts = section.split(".") if section else []

    def read_with(value):
        d = copy.deepcopy(doc)
        target = d
        for p in parts:
            target = target[p]
        target[key] = value
        return read(d)

    for value in _inside(f):
        try:
            read_with(value)
        except ConfigError as exc:  # a crawl makes a curvature no aircraft flies: refused as that
            assert key == "speed_fps" and "pull_up_curvature_per_ft" in str(exc), str(exc)
    for value in _outside(f):
        with pytest.raises(ConfigError) as err:
            read_with(value)
        assert f"probe.yaml: {dotted}: " in str(err.value), str(err.value)
        assert f.range() in str(err.value), str(err.value)


def test_terrain_dataclasses_enforce_the_registry_range():
    x = np.linspace(0.0, 10000.0, 11)
    sampled = {"x_final_ft": 10000.0, "clearance_ft": 0.0, "max_slope_deg": 8.0, "max_curvature_per_ft": 1e-4}
    for name in sampled:
        for value in _outside(TERRAIN[name]):
            with pytest.raises(InputError, match=rf"{name}: .* allowed range {_re(TERRAIN[name].range())}"):
                SampledTerrain(x, np.zeros_like(x), **{**sampled, name: value})
    for name in ("x_final_ft", "clearance_ft", "rise_ft"):
        for value in _outside(TERRAIN[name]):
            with pytest.raises(
                InputError, match=rf"^{name}: .* allowed range {_re(TERRAIN[name].range())} ft$"
            ):
                AnalyticTerrain(**{name: value})
    limits = {
        "clearance_ft": 0.0,
        "max_slope_deg": 8.0,
        "pull_up_curvature_per_ft": 1e-4,
        "push_over_curvature_per_ft": 1e-4,
        "curvature_rate_per_ft2": 1e-7,
    }
    for name, key in zip(
        limits,
        ("clearance_ft", "max_slope_deg", "pull_up_per_ft", "push_over_per_ft", "rate_per_ft2"),
        strict=True,
    ):
        for value in _outside(TERRAIN[key]):
            with pytest.raises(InputError, match=rf"^{name}: .* allowed range {_re(TERRAIN[key].range())}"):
                ProfileLimits(**{**limits, name: value})
    factors = {
        "speed_fps": 1114.9,
        "pull_up_load_factor": 3.0,
        "push_over_load_factor": 0.0,
        "load_factor_rate_g_per_s": 2.0,
    }
    for name, key in zip(factors, ("speed_fps", "pull_up_g", "push_over_g", "rate_g_per_s"), strict=True):
        for value in _outside(TERRAIN[key]):
            with pytest.raises(InputError, match=rf"^{name}: .* allowed range {_re(TERRAIN[key].range())}"):
                ProfileLimits.from_load_factors(
                    clearance_ft=0.0, max_slope_deg=8.0, **{**factors, name: value}
                )
    ground = RawGround(x, np.zeros_like(x))
    for value in _outside(TERRAIN["knot_spacing_ft"]):
        with pytest.raises(InputError, match=_re(TERRAIN["knot_spacing_ft"].range())):
            EnvelopeTerrain(ground, ProfileLimits(**limits), knot_spacing_ft=value)


def test_terrain_defaults_are_the_registry_defaults():
    terrain = AnalyticTerrain()
    assert (terrain.x_final_ft, terrain.clearance_ft, terrain.rise_ft) == tuple(
        TERRAIN[k].default for k in ("x_final_ft", "clearance_ft", "rise_ft")
    )
    assert DEFAULT_KNOT_SPACING_FT == TERRAIN["knot_spacing_ft"].default
    assert MAX_ENVELOPE_ITERATIONS == TERRAIN["envelope_iterations"].hi
    args = terrain_cli.build_parser().parse_args(["profile", "--csv", "g.csv", "--out", "o"])
    for option, (key, _) in terrain_cli._OPTIONS.items():
        assert getattr(args, option[2:].replace("-", "_")) == TERRAIN[key].default, option


@pytest.mark.parametrize("option", list(terrain_cli._OPTIONS))
def test_tf_terrain_refuses_an_option_outside_the_registry_range(option, tmp_path, capsys):
    f = TERRAIN[terrain_cli._OPTIONS[option][0]]
    curvature = (
        ["--pull-up-curvature", "1e-4", "--push-over-curvature", "1e-4"] if "curvature" in option else []
    )
    for value in _outside(f):
        if option == "--load-factor-rate" and value == 0.0:
            continue  # 0: no rate limit
        argv = [
            "profile",
            "--csv",
            str(tmp_path / "g.csv"),
            "--out",
            str(tmp_path),
            *curvature,
            f"{option}={value!r}",
        ]
        assert terrain_cli.main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{option} {value!r}: allowed {f.allowed()}" in err, err
