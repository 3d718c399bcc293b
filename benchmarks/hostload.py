"""What the host was doing while a benchmark ran: the CPU time the hypervisor gave to other guests.

Shared by the benchmarks that report it beside their figures (``bench_nodes.py``, ``soak_realtime.py``,
``before_after.py``): a figure measured while steal or load was high is not one of a quiet host.
"""

from __future__ import annotations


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
