"""Which aircraft, terrain and reference problem one flight uses, described once.

A flight's files come, in this order of precedence, from explicit choices (``--aircraft``,
``--terrain``, ``--reference`` on a command line; ``*_file`` parameters of a node), a *flight file*
(``--flight-file FILE``), the scenario's ``flight:`` entry, and last ``config/`` (the defaults). A flight
file, or the scenario's ``flight:`` mapping, is::

    aircraft: path/to/aircraft.yaml     # each optional; relative to the file that names it
    terrain: path/to/terrain.yaml
    reference: path/to/reference.yaml

and a scenario may instead name a flight file (``flight: my_flight.yaml``).

Every node of a flight must fly the same aircraft and terrain. The reference node publishes what it
built the reference from (:func:`provenance`: file and content hash of each) with the reference, and
the sim and the controller compare it with their own (:func:`mismatch`) and refuse to fly, naming
which node has which file, when they differ.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .errors import ConfigError
from .schema import Section

KEYS = ("aircraft", "terrain", "reference")
"""Keys of a flight file and of a scenario's ``flight:`` mapping."""

PROVENANCE_PREFIX = "rows "
"""The reference message's first dimension label: ``"rows"`` and, after a space, the JSON provenance."""


@dataclass(frozen=True)
class FlightFiles:
    """The files of one flight; None means the default in ``config/``."""

    aircraft: Path | None = None
    terrain: Path | None = None
    reference: Path | None = None

    def override(self, **files: str | Path | None) -> FlightFiles:
        """These files with every non-empty argument taking precedence (``aircraft=``, ...)."""
        given = {k: Path(v) for k, v in files.items() if v not in (None, "")}
        unknown = set(given) - set(KEYS)
        if unknown:
            raise ValueError(f"unknown flight file keys {sorted(unknown)}")
        return replace(self, **given)

    def load(self):
        """(aircraft, terrain, reference problem), each from its file or ``config/``."""
        from .config import load_aircraft, load_reference_problem, load_terrain

        return (
            load_aircraft(self.aircraft),
            load_terrain(self.terrain),
            load_reference_problem(self.reference),
        )

    def as_node_parameters(self) -> dict[str, str]:
        """The nodes' parameters for these files (``""``: the node's default)."""
        return {
            "aircraft_file": str(self.aircraft or ""),
            "terrain_file": str(self.terrain or ""),
            "reference_problem_file": str(self.reference or ""),
        }


def flight_files_from_value(value: Any, source: str, field: str, base_dir: Path) -> FlightFiles:
    """A scenario's ``flight:`` entry: a mapping of :data:`KEYS`, or the name of a flight file."""
    if value is None:
        return FlightFiles()
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute():
            path = base_dir / path
        if not path.is_file():
            raise ConfigError(source, field, f"flight file {str(path)!r} does not exist")
        return load_flight_file(path)
    sec = Section(value, source, field)
    files = {}
    for key in KEYS:
        if sec.has(key):
            name = sec.string(key)
            if not name.strip():
                raise sec.error(key, "expected a file name, got an empty string")
            path = Path(name)
            files[key] = path if path.is_absolute() else base_dir / path
            if not files[key].is_file():
                raise sec.error(key, f"{str(files[key])!r} does not exist")
    sec.finish()
    return FlightFiles(**files)


def load_flight_file(path: str | Path) -> FlightFiles:
    """Read a flight file (see the module docstring); paths in it are relative to it."""
    from .config import read_yaml

    path = Path(path)
    doc, source = read_yaml(path)
    if not isinstance(doc, dict):
        raise ConfigError(source, "<root>", f"expected a mapping of {', '.join(KEYS)}")
    return flight_files_from_value(doc, source, "", path.parent)


def resolve(
    scenario_files: FlightFiles | None = None,
    flight_file: str | Path | None = None,
    **explicit: str | Path | None,
) -> FlightFiles:
    """Explicit choices over the flight file over the scenario's files over the defaults."""
    files = scenario_files or FlightFiles()
    if flight_file:
        fl = load_flight_file(flight_file)
        files = files.override(**{k: getattr(fl, k) for k in KEYS})
    return files.override(**explicit)


def content_hash(obj) -> str:
    """SHA-256 (hex) of a terrain (its own ``content_hash``) or of any other object's ``repr``."""
    own = getattr(obj, "content_hash", None)
    if callable(own):
        return own()
    return hashlib.sha256(repr(obj).encode()).hexdigest()


def provenance(terrain, aircraft, terrain_file: str | Path | None, aircraft_file: str | Path | None) -> dict:
    """What a reference was built from: each file (``""`` for the default) and its content hash."""
    return {
        "terrain_file": str(terrain_file or ""),
        "terrain_sha256": content_hash(terrain),
        "aircraft_file": str(aircraft_file or ""),
        "aircraft_sha256": content_hash(aircraft),
        "clearance_ft": float(terrain.clearance_ft),
    }


def encode_label(prov: dict | None) -> str:
    """The reference message's first dimension label carrying ``prov`` (just ``"rows"`` without)."""
    return "rows" if not prov else PROVENANCE_PREFIX + json.dumps(prov, sort_keys=True)


def decode_label(label: str) -> dict | None:
    """Inverse of :func:`encode_label` (None for a plain ``"rows"`` or an unreadable label)."""
    if not label.startswith(PROVENANCE_PREFIX):
        return None
    try:
        prov = json.loads(label[len(PROVENANCE_PREFIX) :])
    except json.JSONDecodeError:
        return None
    return prov if isinstance(prov, dict) else None


def mismatch(
    published: dict | None, mine: dict, node: str, what: tuple[str, ...] = ("terrain", "aircraft")
) -> str:
    """Why ``node`` must not fly on a reference built from ``published`` ("" when they agree).

    A reference without provenance (an older publisher) is accepted: there is nothing to compare.
    """
    if not published:
        return ""
    problems = []
    for kind in what:
        theirs = published.get(f"{kind}_sha256")
        ours = mine.get(f"{kind}_sha256")
        if theirs and ours and theirs != ours:
            problems.append(
                f"{node} loaded {kind} {mine.get(f'{kind}_file') or 'config/ default'} "
                f"(sha256 {ours[:12]}) but tf_reference_node built the reference on "
                f"{published.get(f'{kind}_file') or 'the config/ default'} (sha256 {theirs[:12]})"
            )
    if not problems:
        return ""
    return (
        "; ".join(problems)
        + ": one flight needs one terrain and one aircraft; give every node the same files "
        "(tf-fly --terrain/--aircraft passes them to all)"
    )
