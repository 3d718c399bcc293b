"""Each parameter declared once (tf_core.parameters): the readers and config dataclasses enforce the
registry's ranges and defaults, and no reader accepts a key the registry does not declare.

Each check probes a reader at the registry's bounds (just inside accepted, just outside refused with
the file, the dotted field and the registry's range text), so a range written a second time anywhere
in a reader, differently, fails here.
"""

from __future__ import annotations

import math

import pytest
import yaml

from tf_core.campaign.spec import PARAM_BY_KEY, campaign_from_section, scenario_values
from tf_core.errors import ConfigError, InputError
from tf_core.nmpc import NmpcParameters
from tf_core.overlay import load_overlay
from tf_core.parameters import (
    CAMPAIGN,
    DISPERSION,
    FLIGHT,
    FLY_UP,
    LAW,
    NMPC,
    PLANT_ERROR,
    RUN,
    SIMULATION,
    THEOREM2,
    WIND,
    Field,
)
from tf_core.protection import SI_FIELDS, FlyUpParameters
from tf_core.scenarios import list_scenarios, load_scenario, scenario_from_section, scenario_path
from tf_core.schema import Section
from tf_core.stepper import check_rate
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
