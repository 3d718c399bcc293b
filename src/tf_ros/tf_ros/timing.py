"""Timing of a periodic loop against its ideal release times (ROS-free, so it is tested on its own).

A wall-clock timer at period T should start its n-th callback at ``t0 + n T``. For each callback,
:class:`LoopStats` records

* the **latency**: start time minus the ideal release time of the period it runs in;
* the **jitter**: how far the interval since the previous start is from T;
* a **deadline miss** when the work of a period ends after the next release, or when whole periods
  were skipped (rcl timers skip missed periods rather than bunching calls up).

Latency and jitter go into fixed 10 us histograms, so percentiles cost O(bins) and memory is constant
however long the flight.
"""

from __future__ import annotations

import math

import numpy as np

BIN_S = 10e-6
"""Histogram bin width, s."""
HIST_MAX_S = 0.2
"""Values above this land in the last bin, s."""


class _Histogram:
    def __init__(self) -> None:
        self.counts = np.zeros(int(HIST_MAX_S / BIN_S) + 1, dtype=np.int64)
        self.n = 0
        self.max_s = 0.0

    def add(self, value_s: float) -> None:
        i = min(max(int(value_s / BIN_S), 0), len(self.counts) - 1)
        self.counts[i] += 1
        self.n += 1
        self.max_s = max(self.max_s, value_s)

    def quantile(self, q: float) -> float | None:
        """Upper edge of the bin holding the q-quantile, s (None before the first value)."""
        if self.n == 0:
            return None
        k = int(np.searchsorted(np.cumsum(self.counts), math.ceil(q * self.n)))
        return min((k + 1) * BIN_S, self.max_s)


class LoopStats:
    """Latency, jitter and deadline misses of a loop of period ``period_s`` released at ``t0_s + n T``.

    Parameters
    ----------
    period_s : float
        Loop period T, s.
    t0_s : float
        Time the timer was started (its first release is at ``t0_s + T``), s, on the clock passed to
        :meth:`start` and :meth:`finish` (``time.monotonic``, like rcl's steady clock).
    """

    def __init__(self, period_s: float, t0_s: float) -> None:
        self.period_s = period_s
        self.t0_s = t0_s
        self.latency = _Histogram()
        self.jitter = _Histogram()
        self.deadline_misses = 0
        self.skipped_periods = 0
        self.ticks = 0
        self._slot = 0
        self._last_start: float | None = None
        self.last_latency_s = 0.0

    def start(self, now_s: float) -> float:
        """Register the start of a callback; returns its latency, s."""
        slot = max(int(math.floor((now_s - self.t0_s) / self.period_s)), self._slot + 1 if self.ticks else 1)
        if self.ticks and slot > self._slot + 1:
            skipped = slot - self._slot - 1
            self.skipped_periods += skipped
            self.deadline_misses += skipped
        self._slot = slot
        self.last_latency_s = max(now_s - (self.t0_s + slot * self.period_s), 0.0)
        self.latency.add(self.last_latency_s)
        if self._last_start is not None:
            self.jitter.add(abs(now_s - self._last_start - self.period_s))
        self._last_start = now_s
        self.ticks += 1
        return self.last_latency_s

    def next_release_s(self) -> float:
        """The release after the last started period (the first: ``t0_s + T``), s."""
        return self.t0_s + (self._slot + 1) * self.period_s

    def finish(self, now_s: float) -> bool:
        """Register the end of the callback's work; True (and counted) if it ran past the next release."""
        missed = now_s > self.next_release_s()
        if missed:
            self.deadline_misses += 1
        return missed

    def summary(self) -> dict[str, float | int | None]:
        """Counts and percentiles in microseconds (None before the first tick)."""

        def us(v):
            return None if v is None else round(v * 1e6, 1)

        return {
            "ticks": self.ticks,
            "deadline_misses": self.deadline_misses,
            "skipped_periods": self.skipped_periods,
            "latency_us": us(self.last_latency_s),
            "latency_p50_us": us(self.latency.quantile(0.5)),
            "latency_p99_us": us(self.latency.quantile(0.99)),
            "latency_p999_us": us(self.latency.quantile(0.999)),
            "latency_max_us": us(self.latency.max_s if self.latency.n else None),
            "jitter_p50_us": us(self.jitter.quantile(0.5)),
            "jitter_p99_us": us(self.jitter.quantile(0.99)),
            "jitter_p999_us": us(self.jitter.quantile(0.999)),
            "jitter_max_us": us(self.jitter.max_s if self.jitter.n else None),
        }
