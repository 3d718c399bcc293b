"""Each node's console script starts a node that joins the ROS graph and stops cleanly on Ctrl-C."""

from __future__ import annotations

import shutil
import signal
import subprocess
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

pytestmark = pytest.mark.ros

EXECUTABLES = ["tf_sim_node", "tf_controller_node", "tf_reference_node"]
TIMEOUT_S = 30.0


@pytest.mark.parametrize("exe", EXECUTABLES)
def test_executable_joins_graph_and_exits_cleanly_on_sigint(exe: str) -> None:
    path = shutil.which(exe)
    assert path is not None, f"{exe} is not on PATH (is the venv set up?)"
    context = Context()
    rclpy.init(context=context)
    watcher = Node("tf_exe_watcher", context=context)
    proc = subprocess.Popen(
        [path, "--ros-args", "--log-level", "warn"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while exe not in watcher.get_node_names():
            assert proc.poll() is None, f"{exe} exited early: {proc.communicate()}"
            assert time.monotonic() < deadline, f"{exe} did not appear in the graph in {TIMEOUT_S} s"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == 0, f"{exe} exited with {proc.returncode}:\n{err}"
    assert "Traceback" not in err, err


def test_tf_fly_parses_its_command_line() -> None:
    path = shutil.which("tf-fly")
    assert path is not None
    proc = subprocess.run([path, "--help"], capture_output=True, text=True, timeout=TIMEOUT_S, check=False)
    assert proc.returncode == 0
    for option in ("--scenario", "--mode", "--rate", "--out", "--json"):
        assert option in proc.stdout
