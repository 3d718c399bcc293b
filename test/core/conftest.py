"""Shared fixtures of the core tests: the default configuration and one generated reference table.

Generating the default reference takes about 1 s, so the table is built once per session and shared
(read-only) by test_reference.py and test_reference_cli.py.
"""

from __future__ import annotations

import pathlib
import sys

import pytest

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.reference import ReferenceGenerator

REPO = pathlib.Path(__file__).resolve().parents[2]
CONFIG_DIR = REPO / "config"
# pytest runs with --import-mode=importlib, which puts no test directory on sys.path; the helper
# module beside this file (batch_support) is shared by the test modules, so put this directory there.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))


def pytest_configure(config: pytest.Config) -> None:
    # pyproject.toml registers the marker; repeat it here so these tests also run from another rootdir.
    config.addinivalue_line("markers", "slow: long runs (deselect with -m 'not slow')")


@pytest.fixture(scope="session")
def config_dir() -> pathlib.Path:
    """The repository's config/ directory."""
    return CONFIG_DIR


@pytest.fixture(scope="session")
def aircraft():
    """The aircraft of config/aircraft.yaml (NOTES.md data)."""
    return load_aircraft(CONFIG_DIR / "aircraft.yaml")


@pytest.fixture(scope="session")
def terrain():
    """The default analytic terrain of config/terrain.yaml (NOTES.md)."""
    return load_terrain(CONFIG_DIR / "terrain.yaml")


@pytest.fixture(scope="session")
def problem():
    """The reference problem of config/reference.yaml (Eqs. 45-46, band 0.3-0.7, phi = 0.5)."""
    return load_reference_problem(CONFIG_DIR / "reference.yaml")


@pytest.fixture(scope="session")
def generator(aircraft, terrain, problem) -> ReferenceGenerator:
    return ReferenceGenerator(aircraft, terrain, problem)


@pytest.fixture(scope="session")
def reference_table(generator):
    """The default reference table, generated once per session (do not mutate)."""
    return generator.generate()
