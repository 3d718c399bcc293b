"""Scenario overlays: controller weights laid over any scenario (the output of ``tf-tune``).

An overlay file replaces some or all of a scenario's ``controller`` weights and keeps everything
else (dispersion, model error, wind, simulation settings)::

    format: tf-overlay/1
    description: str                    # optional
    controller: {delta, q_h, q_v, q_gamma, r_eta, r_alpha, tolerance, max_iterations}   # any subset
    # anything under `tuning:` is provenance (study, trials, score) and is not applied

Each value is validated with the range of :class:`tf_core.tf_law.LawParameters`; errors name the file
and the dotted field. ``tf-paper --overlay``, ``tf-fly --overlay`` (and a campaign runner through
:func:`apply_overlay`) accept it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .config import read_yaml
from .errors import ConfigError, InputError
from .scenarios import Scenario
from .schema import Section
from .tf_law import LawParameters

FORMAT = "tf-overlay/1"
_FLOAT_LIMITS = {
    "delta": (0.0, 1.0, True),
    "q_h": (0.0, 1e12, False),
    "q_v": (0.0, 1e12, False),
    "q_gamma": (0.0, 1e12, False),
    "r_eta": (0.0, 1e12, True),
    "r_alpha": (0.0, 1e12, True),
    "tolerance": (0.0, 1.0, True),
}


def load_overlay(path: str | Path) -> dict:
    """The validated ``controller`` mapping of an overlay file (only the keys it sets)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "<file>", "no such overlay file")
    doc, source = read_yaml(path)
    sec = Section(doc, source)
    fmt = sec.string("format", FORMAT, choices=(FORMAT,))
    del fmt
    sec.string("description", "")
    sec.raw("tuning", {})
    c = sec.section("controller", {})
    out = {}
    for name, (lo, hi, lo_open) in _FLOAT_LIMITS.items():
        if c.has(name):
            out[name] = c.number(name, lo=lo, lo_open=lo_open, hi=hi)
    if c.has("max_iterations"):
        out["max_iterations"] = c.integer("max_iterations", lo=1, hi=10_000)
    c.finish()
    sec.finish()
    try:
        LawParameters(**out)
    except InputError as exc:
        raise ConfigError(source, "controller", str(exc)) from exc
    return out


def apply_overlay(scenario: Scenario, controller: dict | None) -> Scenario:
    """The scenario with the overlay's controller weights (None or {}: the scenario itself)."""
    if not controller:
        return scenario
    return dataclasses.replace(scenario, law=LawParameters(**{**scenario.law.as_dict(), **controller}))


def overlay_text(controller: dict, description: str, tuning: dict | None = None) -> str:
    """An overlay file's text (YAML) for these weights."""
    import yaml

    doc = {"format": FORMAT, "description": description, "controller": dict(controller)}
    if tuning:
        doc["tuning"] = tuning
    return "# Scenario overlay (tf_core.overlay): controller weights for any scenario.\n" + yaml.safe_dump(
        doc, sort_keys=False
    )
