"""The packages stand alone: ``src/`` copied into a fresh workspace builds with colcon, every node runs
from the install, and ``colcon test`` runs each package's own tests.

This is what a ROS user does with the packages: copy them into ``<ws>/src``, ``colcon build``,
``source install/setup.bash``, ``ros2 run <pkg> <exe>`` (here: the executable at
``install/<pkg>/lib/<pkg>/<exe>``, where ``ros2 run`` looks). Nothing of the repository but ``src/`` is
copied: no top-level ``config/``, no ``../shared``. The underlay is the venv (``AMENT_PREFIX_PATH`` from
``scripts/env.sh``), as ``/opt/ros/jazzy`` would be.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tf_bag.reader import Reader
from tf_bringup.launch import STACKS_WAIT_S
from tf_ros.runner import STACKS_SIGNAL

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.slow, pytest.mark.ros]
PACKAGES = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))
BUILD_TIMEOUT_S = 600.0
FLIGHT_TIMEOUT_S = 240.0


def _colcon(ws: Path, *args: str, timeout: float = BUILD_TIMEOUT_S) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["colcon", "--log-base", str(ws / "log"), *args],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


WORKSPACE_ARGS = (
    "--base-paths",
    "src",
    "--build-base",
    "build",
    "--install-base",
    "install",
    "--event-handlers",
    "console_cohesion+",
)
"""The workspace layout that colcon build and colcon test both take."""


def _build(ws: Path) -> subprocess.CompletedProcess:
    return _colcon(ws, "build", *WORKSPACE_ARGS)


def _sourced(ws: Path, command: list[str]) -> list[str]:
    """``command`` run by bash after ``source install/setup.bash`` of the workspace."""
    quoted = " ".join(_quote(c) for c in command)
    return ["bash", "-c", f'. "{ws}/install/setup.bash" && exec {quoted}']


def _quote(s: str) -> str:
    return "'" + s.replace("'", "'\\''") + "'"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("TF_CONFIG_DIR", None)
    env["ROS_LOG_DIR"] = env.get("ROS_LOG_DIR", str(ROOT / "log" / "ros"))
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as /proc/net/tcp shows them) listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text(encoding="ascii").splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            addr, p = local.rsplit(":", 1)
            if int(p, 16) == port and state == "0A":  # LISTEN
                found.add(addr)
    return found


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(
        ROOT / "src", ws / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", ".pytest_cache")
    )
    done = _build(ws)
    assert done.returncode == 0, f"colcon build failed:\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    return ws


def test_the_install_is_what_python_finds(workspace):
    code = (
        "import importlib, sys\n"
        f"for m in {PACKAGES!r}: print(importlib.import_module(m).__file__)\n"
        "from tf_core.config import config_dir\n"
        "print(config_dir().resolve())\n"
    )
    done = subprocess.run(
        _sourced(workspace, [sys.executable, "-c", code]),
        capture_output=True,
        text=True,
        timeout=120,
        env=_env(),
        check=False,
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.split()
    install = (workspace / "install").resolve()
    for path in lines[:-1]:
        assert Path(path).resolve().is_relative_to(install), f"{path} is not from the workspace's install"
    assert Path(lines[-1]) == install / "tf_core" / "share" / "tf_core" / "config"
    assert (Path(lines[-1]) / "scenarios" / "case1.yaml").is_file()


def test_every_node_runs_from_the_install(workspace, tmp_path):
    """A short case-1 flight: reference, controller and sim nodes plus the recorder, each started as
    ``install/<pkg>/lib/<pkg>/<exe>`` with the installed ``share/tf_core/config/nodes.yaml``."""
    install = workspace / "install"
    params = str(install / "tf_core" / "share" / "tf_core" / "config" / "nodes.yaml")
    ros = ["--ros-args", "--log-level", "warn", "--params-file", params]
    bag = tmp_path / "bag"
    port = _free_port()
    lib = {pkg: install / pkg / "lib" / pkg for pkg in PACKAGES}
    commands = {
        "recorder": [
            str(lib["tf_bag"] / "tf-bag"),
            "record",
            "--out",
            str(bag),
            "--topics",
            "/tf/state",
            "/tf/command",
            "/tf/flight_status",
        ],
        "reference": [str(lib["tf_reference_node"] / "tf_reference_node"), *ros],
        "controller": [
            str(lib["tf_controller_node"] / "tf_controller_node"),
            *ros,
            "-p",
            "use_sim_time:=true",
        ],
        "live_view": [str(lib["tf_live_view"] / "tf_live_view"), *ros, "-p", f"port:={port}"],
        # The flight starts once the controller, the recorder and the live view subscribe to /tf/state.
        "sim": [
            str(lib["tf_sim_node"] / "tf_sim_node"),
            *ros,
            "-p",
            "exit_on_end:=true",
            "-p",
            "max_flight_time_s:=5.0",
            "-p",
            "wait_for_subscribers:=3",
        ],
    }
    for name, argv in commands.items():
        assert Path(argv[0]).is_file() and os.access(argv[0], os.X_OK), f"{name}: {argv[0]} not installed"
    procs: dict[str, subprocess.Popen] = {}
    logs = {name: tmp_path / f"{name}.log" for name in commands}
    try:
        for name, argv in commands.items():
            procs[name] = subprocess.Popen(
                _sourced(workspace, argv), stdout=logs[name].open("w"), stderr=subprocess.STDOUT, env=_env()
            )
        listened = False
        deadline = time.monotonic() + FLIGHT_TIMEOUT_S
        while procs["sim"].poll() is None and time.monotonic() < deadline:
            listened = listened or _listening(port) == {"0100007F"}
            time.sleep(0.05)
        sim_status = procs["sim"].wait(timeout=5)
        time.sleep(1.0)  # the recorder's last poll
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        codes = {}
        for name, proc in procs.items():
            try:
                codes[name] = proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                # Where it hung, into its log (the assertion below shows the log's end).
                proc.send_signal(STACKS_SIGNAL)
                time.sleep(STACKS_WAIT_S)
                proc.kill()
                codes[name] = proc.wait()
    out = {name: path.read_text(errors="replace")[-6000:] for name, path in logs.items()}
    assert sim_status == 0, f"the installed sim ended with status {sim_status}:\n{out}"
    assert listened, f"the installed live view never listened on 127.0.0.1:{port} (and only there)"
    assert codes == dict.fromkeys(commands, 0), f"exit codes {codes}:\n{out}"
    with Reader(bag) as reader:
        topics = reader.topics
        statuses = [m.message for m in reader.decoded(["/tf/flight_status"])]
    # 5 s of simulated time at 100 Hz: the states at t = 0, 0.01, ..., 5.0 s and a command for each.
    assert topics["/tf/state"].message_count == 501
    assert topics["/tf/command"].message_count >= 500
    final = {kv.key: kv.value for kv in statuses[-1].values}
    assert final["event"] == "time_limit" and final["final"] == "true"


def test_colcon_test_runs_every_packages_own_tests(workspace):
    done = _colcon(workspace, "test", *WORKSPACE_ARGS)
    assert done.returncode == 0, done.stdout[-4000:]
    result = _colcon(workspace, "test-result", "--test-result-base", "build", "--all", timeout=60)
    summary = re.search(r"Summary: (\d+) tests, (\d+) errors, (\d+) failures, (\d+) skipped", result.stdout)
    assert summary, result.stdout
    tests, errors, failures, _skipped = map(int, summary.groups())
    assert (errors, failures) == (0, 0), f"{result.stdout}\n{done.stdout[-6000:]}"
    for pkg in PACKAGES:
        line = re.search(rf"build/{pkg}/pytest.xml: (\d+) tests", result.stdout)
        assert line and int(line.group(1)) > 0, f"colcon test ran no test of {pkg}:\n{result.stdout}"
    assert tests >= 2 * len(PACKAGES)


def test_a_package_copied_without_its_configuration_is_refused(tmp_path):
    ws = tmp_path / "ws"
    shutil.copytree(
        ROOT / "src" / "tf_core",
        ws / "src" / "tf_core",
        ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "config"),
    )
    done = _build(ws)
    assert done.returncode != 0
    log = (
        done.stdout
        + done.stderr
        + "".join(p.read_text(errors="replace") for p in (ws / "log").rglob("*.log"))
    )
    assert "configuration directory" in log and "missing or incomplete" in log
