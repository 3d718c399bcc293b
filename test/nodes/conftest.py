"""Fixtures of the node tests: a private ROS domain per test, one reference table, core reference flights.

Isolation: inside the private network namespace of ``scripts/test`` (``TF_TEST_NETNS=1``) every test
gets its own ``ROS_DOMAIN_ID`` (for its rclpy context and, through the environment, for the processes
it starts), so latched data or a stray process of one test never reaches another. Outside it the
run's domain is used and the tests rely on tearing everything down.

The core flights are the independent reference of these tests: :func:`simulate_sampled` on the table
as the nodes receive it over ``/tf/reference`` (SI there and back), with the scenario's settings.
"""

from __future__ import annotations

import itertools
import os
import pathlib
import sys

import pytest
import rclpy
from rclpy.context import Context

from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.interface import reference_from_si, reference_to_si
from tf_core.reference import ReferenceGenerator, ReferenceTable

# pytest runs with --import-mode=importlib, which puts no test directory on sys.path; the helper
# module beside this file is shared by the test modules, so put this directory there.
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
_domains = itertools.count(1)


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "ros: needs rclpy and a working DDS on loopback")


@pytest.fixture
def domain_id(monkeypatch) -> int:
    """A ROS domain for this test alone (inside the private network namespace), exported to children."""
    base = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    if os.environ.get("TF_TEST_NETNS") == "1":
        domain = 1 + (base + next(_domains)) % 100
        monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
        return domain
    return base


@pytest.fixture
def context(domain_id):
    """An initialised rclpy Context of its own, shut down after the test."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id, args=[])
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture(scope="session")
def reference_csv(tmp_path_factory) -> pathlib.Path:
    """The default reference generated once and saved (nodes load it instead of generating, ~1 s each)."""
    table = ReferenceGenerator(load_aircraft(), load_terrain(), load_reference_problem()).generate()
    return table.save(tmp_path_factory.mktemp("reference") / "reference.csv")


@pytest.fixture(scope="session")
def received_reference(reference_csv) -> ReferenceTable:
    """The table as a subscriber of /tf/reference gets it (through SI and back)."""
    return reference_from_si(reference_to_si(ReferenceTable.load(reference_csv)))


@pytest.fixture(scope="session")
def core_case1(received_reference) -> dict:
    """Core sampled flight of case 1 at 100 Hz (the lock-step nodes must reproduce it)."""
    from node_test_support import core_flight

    return core_flight(received_reference, "case1")
