"""Fixtures for the tf_bag tests: ROS environment, fixture bags, a small written bag."""

import os
from pathlib import Path

import pytest

# Message definitions are looked up under AMENT_PREFIX_PATH; DDS stays on loopback in a
# private domain so parallel test runs do not see each other.
os.environ.setdefault("AMENT_PREFIX_PATH", str(Path(__file__).resolve().parents[2] / ".venv"))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "21")

# rosbag2's own bags, in shared/ beside the repository (CI always has them).
FIXTURES = Path(__file__).resolve().parents[2].parent / "shared" / "fixtures" / "rosbag2"


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    if not FIXTURES.is_dir():
        pytest.fail(f"{FIXTURES} is missing: the rosbag2 fixtures live in shared/ beside the repository")
    return FIXTURES


@pytest.fixture
def ros_context():
    """An initialised rclpy context, shut down afterwards."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    context.try_shutdown()
