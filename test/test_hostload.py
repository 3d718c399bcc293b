"""benchmarks/hostload.py's vCPU canaries and the soak's listing of the worst periods beside them."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))

from hostload import VcpuCanary  # noqa: E402
from soak_realtime import LOOPS, canary_figures  # noqa: E402

MS = 1_000_000


def test_canaries_wake_on_every_cpu_and_stop():
    canary = VcpuCanary(period_s=0.002).start()
    time.sleep(0.3)
    canary.stop()
    assert all(not t.is_alive() for t in canary._threads)
    n = canary.wakeups
    assert n >= 0.3 / 0.002 * len(canary.cpus) * 0.5  # every CPU's thread woke, about every 2 ms
    time.sleep(0.05)
    assert canary.wakeups == n  # stopped
    assert canary.scheduling.startswith(("SCHED_FIFO", "normal priority"))
    assert all(late > canary.late_ns for _cpu, _due, late in canary.late)


def test_late_within_takes_the_wakeups_due_or_woken_in_the_window():
    canary = VcpuCanary()
    cpu = canary.cpus[0]
    canary.late = [(cpu, 100 * MS, 4 * MS), (cpu, 200 * MS, 2 * MS)]
    assert canary.late_within(99 * MS, 101 * MS)[cpu] == 4.0  # due in the window
    assert canary.late_within(103 * MS, 110 * MS)[cpu] == 4.0  # woke in it
    assert canary.late_within(90 * MS, 250 * MS)[cpu] == 4.0  # the latest of both
    assert canary.late_within(110 * MS, 190 * MS)[cpu] == 0.0  # neither: on time
    assert set(canary.late_within(0, 1)) == set(canary.cpus)


def test_the_worst_periods_are_listed_with_the_canaries_of_their_window():
    canary = VcpuCanary()
    cpu = canary.cpus[0]
    period = 10 * MS
    traces = {}
    for _, name, _ in LOOPS:
        release = np.arange(100) * period + 1_000 * MS
        t = np.zeros((100, 5), dtype=np.int64)
        t[:, 0], t[:, 1], t[:, 2] = release, release + MS // 10, release + MS // 5
        t[:, 3] = release + MS // 2  # outputs 0.5 ms after their releases ...
        t[40, 3] = release[40] + 7 * MS  # ... but one 7 ms after
        traces[name] = [t]
    canary.late = [(cpu, 1_000 * MS + 40 * period + MS, 6 * MS)]
    figures = canary_figures(canary, traces, period)
    for key, _name, _ in LOOPS:
        lines = figures["worst_periods"][key]
        assert len(lines) == 5
        assert lines[0].startswith("flight 1, period 40: output 7.00 ms after its release")
        assert f"cpu{cpu} 6.0 ms late" in lines[0]
        assert all(f"cpu{cpu} on time" in line for line in lines[1:])
    assert figures["late_wakeups_over_1ms"] == 1 and figures["max_late_ms"] == 6.0
