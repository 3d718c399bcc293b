"""What the host was doing while a benchmark ran: the CPU time the hypervisor gave to other guests.

Shared by the benchmarks that report it beside their figures (``bench_nodes.py``, ``soak_realtime.py``,
``before_after.py``): a figure measured while steal or load was high is not one of a quiet host.
"""

from __future__ import annotations

import os
import threading
import time


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs from /proc/stat ((0, 0) where there is none)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    # user nice system idle iowait irq softirq steal [guest guest_nice: already in user]
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def steal_share(before: tuple[int, int], after: tuple[int, int]) -> float | None:
    """Share of CPU time the hypervisor gave to other guests between two :func:`cpu_times` readings."""
    total = after[1] - before[1]
    return (after[0] - before[0]) / total if total > 0 else None


class VcpuCanary:
    """One thread per CPU, pinned to it, at the highest SCHED_FIFO priority where the OS allows it,
    waking every ``period_s``: a wake-up late by L ms means that CPU ran nothing of this guest's for
    about L ms that a task could have preempted (the hypervisor did not run the virtual CPU, or the
    guest's kernel kept the CPU with preemption off). CPU steal does not always show the first: in a
    nested guest the outer hypervisor's pauses are nobody's steal here.

    Parameters
    ----------
    period_s : float
        Between two wake-ups, s (its cost: one wake-up per period per CPU).
    late_s : float
        Wake-ups later than this are kept, s.
    """

    def __init__(self, period_s: float = 0.005, late_s: float = 0.001) -> None:
        self.period_s, self.late_ns = period_s, int(late_s * 1e9)
        self.cpus = sorted(os.sched_getaffinity(0))
        self.late: list[tuple[int, int, int]] = []  # (cpu, expected wake-up ns, lateness ns)
        # Each thread writes only its own CPU's entries.
        self._wakeups = dict.fromkeys(self.cpus, 0)
        self._scheduling = dict.fromkeys(self.cpus, "not started")
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._run, args=(c,), daemon=True) for c in self.cpus]

    def _run(self, cpu: int) -> None:
        os.sched_setaffinity(0, {cpu})  # 0: this thread
        try:
            top = os.sched_get_priority_max(os.SCHED_FIFO)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(top))
            self._scheduling[cpu] = f"SCHED_FIFO {top}"
        except (OSError, AttributeError) as exc:
            self._scheduling[cpu] = f"normal priority (SCHED_FIFO refused: {exc})"
        period = int(self.period_s * 1e9)
        due = time.monotonic_ns() + period
        while not self._stop.is_set():
            left = due - time.monotonic_ns()
            if left > 0:
                time.sleep(left / 1e9)
            now = time.monotonic_ns()
            self._wakeups[cpu] += 1
            if now - due > self.late_ns:
                self.late.append((cpu, due, now - due))
            due = max(due + period, now)  # after a long pause: one record, not a burst of catch-ups

    @property
    def wakeups(self) -> int:
        return sum(self._wakeups.values())

    @property
    def scheduling(self) -> str:
        """How the canaries run (one text if all CPUs' agree)."""
        said = sorted(set(self._scheduling.values()))
        return said[0] if len(said) == 1 else "; ".join(f"cpu{c}: {v}" for c, v in self._scheduling.items())

    def start(self) -> VcpuCanary:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)

    def late_within(self, t0_ns: int, t1_ns: int) -> dict[int, float]:
        """Each CPU's latest wake-up, ms, among those due or woken in [t0_ns, t1_ns] (monotonic ns);
        0 if on time."""
        out = dict.fromkeys(self.cpus, 0.0)
        for cpu, due, late in self.late:
            if t0_ns <= due <= t1_ns or t0_ns <= due + late <= t1_ns:
                out[cpu] = max(out[cpu], late / 1e6)
        return out
