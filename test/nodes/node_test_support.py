"""Helpers of the node tests (imported by the test modules; fixtures live in conftest.py)."""

from __future__ import annotations

import pathlib
import signal
import subprocess
import sys
import time

from rclpy.parameter import Parameter

from tf_core.config import load_aircraft, load_terrain
from tf_core.reference import ReferenceTable
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled

REPO = pathlib.Path(__file__).resolve().parents[2]


def core_flight(reference: ReferenceTable, scenario: str, max_time_s: float = 600.0) -> dict:
    """The core's sampled-mode flight of a scenario on ``reference`` (FlightLog arrays + ended)."""
    sc = load_scenario(scenario)
    ac = load_aircraft()
    log = simulate_sampled(
        sc.plant(ac),
        sc.controller(ac, reference),
        load_terrain(),
        sc.initial_state(reference),
        sc.simulation.rate_hz,
        sc.simulation.substeps,
        sc.stop_on_ground_contact,
        max_time_s=max_time_s,
    )
    return {**log.arrays(), "ended": log.ended}


def params(**values) -> list[Parameter]:
    """Parameter overrides for a node constructor."""
    return [Parameter(k, value=v) for k, v in values.items()]


def spin_until(executor, predicate, timeout_s: float, step_s: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout_s`` passes; returns the predicate."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step_s)
    return True


def spin_while_progressing(
    executor, done, progress, stall_s: float = 20.0, cap_s: float = 900.0, step_s: float = 0.05
) -> bool:
    """Spin until ``done()``; give up only when ``progress()`` (a count that grows while the work goes
    on, such as states received) has not grown for ``stall_s``, or after ``cap_s`` in all.

    A flight's length in wall time follows the host (2-3x over hours here), so a fixed timeout either
    fails a slow host or waits long on a hang; a stall is what a hang looks like at any speed.
    """
    start = time.monotonic()
    last, last_change = progress(), start
    while not done():
        now = time.monotonic()
        if now - start > cap_s or now - last_change > stall_s:
            return False
        executor.spin_once(timeout_sec=step_s)
        value = progress()
        if value != last:
            last, last_change = value, time.monotonic()
    return True


def start_node(module: str, *ros_args: str) -> subprocess.Popen:
    """Start a node module as a process (``python -m module --ros-args ...``), output captured."""
    return subprocess.Popen(
        [sys.executable, "-m", module, "--ros-args", "--log-level", "info", *ros_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def stop_process(proc: subprocess.Popen, timeout_s: float = 10.0) -> tuple[int, str]:
    """SIGINT (then SIGKILL) a node process; returns (exit status, stderr)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return proc.returncode, err


def wait_for_monitor_commands(executor, monitor, timeout_s: float = 20.0) -> bool:
    """After a controller restart, spin until the monitor has the commands up to the last state.

    The sim may match the new controller's writer before the monitor does; the monitor then gets the
    commands from the writer's transient_local history once it matches. A real-time command may lag
    its state by up to one 100 Hz period, hence the 0.1 s allowance.
    """
    return spin_until(
        executor,
        lambda: max(monitor.record.commands) >= max(monitor.record.states) - 100_000_000,
        timeout_s,
    )
