"""Scenario overlays: controller weights laid over any scenario (the output of ``tf-tune``).

An overlay file replaces some or all of a scenario's ``controller`` weights and keeps everything
else (dispersion, model error, wind, simulation settings)::

    format: tf-overlay/1
    description: str                    # optional
    controller: {delta, q_h, q_v, q_gamma, r_eta, r_alpha, ...}   # any subset of tf_core.parameters.LAW
    # (also tolerance, max_iterations, bias_time_constant_s, and a gain schedule's schedule_near_ft,
    # schedule_far_ft and far_* weights, tf_core.schedule)
    scenarios:                          # optional: weights of one scenario (class), over `controller`
      model_error: {q_gamma: 4.0, ...}  # same keys as controller
    # anything under `tuning:` is provenance (study, trials, score) and is not applied

The paper itself flies different weights per scenario class (Eq. 52 for nominal and cases 1-2,
Q_γ = 2 for the model error, Q_h = 5e5 and δ = 0.0025 for the wind), so an overlay may carry one set
per scenario name under ``scenarios:``; a scenario not named there gets ``controller:``. Each value is
validated with the range of :class:`tf_core.tf_law.LawParameters`; errors name the file and the
dotted field. ``tf-paper --overlay``, ``tf-fly --overlay`` and ``tf-campaign run --overlay`` (the
entry of the campaign's base scenario) accept it, through :func:`load_overlay` and :func:`apply_overlay`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .config import read_yaml
from .errors import ConfigError, InputError
from .parameters import LAW
from .scenarios import Scenario
from .schema import Section
from .tf_law import LawParameters

FORMAT = "tf-overlay/1"


def _weights(c: Section) -> dict:
    out = {name: f.read(c) for name, f in LAW.items() if c.has(name)}  # ranges: tf_core.parameters.LAW
    c.finish()
    return out


def load_overlay(path: str | Path, scenario: str | None = None) -> dict:
    """The validated weights of an overlay file (only the keys it sets) for ``scenario`` (a scenario
    name: its ``scenarios:`` entry laid over ``controller:``; None: ``controller:`` alone)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "<file>", "no such overlay file")
    doc, source = read_yaml(path)
    sec = Section(doc, source)
    fmt = sec.string("format", FORMAT, choices=(FORMAT,))
    del fmt
    sec.string("description", "")
    sec.raw("tuning", {})
    base = _weights(sec.section("controller", {}))
    per = sec.section("scenarios", {})
    classes = {}
    for name in list(per.data):
        if not isinstance(name, str):
            raise per.error(str(name), "a scenario name (string) is expected")
        classes[name] = {**base, **_weights(per.section(name))}
    per.finish()
    sec.finish()
    for field, weights in [("controller", base)] + [(f"scenarios.{n}", w) for n, w in classes.items()]:
        try:
            LawParameters(**weights)
        except InputError as exc:
            raise ConfigError(source, field, str(exc)) from exc
    return classes.get(scenario, base) if scenario is not None else base


def apply_overlay(scenario: Scenario, controller: dict | None) -> Scenario:
    """The scenario with the overlay's controller weights (None or {}: the scenario itself)."""
    if not controller:
        return scenario
    return dataclasses.replace(scenario, law=LawParameters(**{**scenario.law.as_dict(), **controller}))


def overlay_text(
    controller: dict, description: str, tuning: dict | None = None, scenarios: dict | None = None
) -> str:
    """An overlay file's text (YAML) for these weights (``scenarios``: name -> that scenario's own)."""
    import yaml

    doc = {"format": FORMAT, "description": description, "controller": dict(controller)}
    if scenarios:
        doc["scenarios"] = {n: dict(w) for n, w in scenarios.items()}
    if tuning:
        doc["tuning"] = tuning
    return "# Scenario overlay (tf_core.overlay): controller weights for any scenario.\n" + yaml.safe_dump(
        doc, sort_keys=False
    )
