"""Real-time hygiene of a node's control loop: garbage collector, OS scheduling, and stall records.

ROS-free, so that it is tested on its own. A 100 Hz loop in Python stalls for a handful of reasons,
and each leaves a different trace, so every period is stamped and a stall says which one it was:

* **garbage collection**: CPython's automatic collector runs inside whatever allocation crosses its
  threshold, in the middle of a solve; a generation-2 pass over the tens of thousands of objects a
  ROS node holds after start-up takes milliseconds. :class:`GcControl` freezes the start-up objects
  (``gc.freeze``: never traversed again) and, in mode ``idle``, turns the automatic collector off and
  runs the collections its thresholds would have run *between* periods, after the period's output is
  published; :class:`GcWatch` times every pass through ``gc.callbacks``.
* **wake-up**: the period's callback starts late. The traces tell why: the thread was preempted
  (its involuntary context switches, ``getrusage(RUSAGE_THREAD)``, went up); it ran other work
  between the periods (its CPU time since the previous period's output, ``time.thread_time_ns``,
  covers most of the delay: the executor's other callbacks); or it slept past its release without
  either, and then its time runnable without a CPU (:class:`RunDelay`: another task held the core)
  or the machine's CPU steal since the previous period (``/proc/stat``, :class:`StealClock`: the
  hypervisor had taken the virtual CPU away) says which;
* **work**: the solve or the plant step itself took long (minus any collection inside it);
* **publish**: ``publish`` blocked on the writer's lock, which the middleware holds e.g. while it
  sends a reader that matched late the writer's kept history (bounded in real time, :mod:`tf_ros.qos`);
* **logging**: a log call in the period (rcutils writes to stderr, the log file and /rosout
  synchronously; behind a slow stderr pipe one call took 0.6-0.9 s in the soak on a loaded host).
  :class:`LogThread` takes the loop's event messages off the loop's thread (rclpy's logging call
  releases the GIL while it writes, so the loop runs on meanwhile).

:class:`StallLog` keeps the counts and the worst few stalls with their causes; ``TF_LOOP_TRACE=DIR``
in a node's environment also writes every period's stamps to ``DIR/<node>.npy`` at the end
(:class:`PeriodTrace`), for the profile of where a lock-step step's time goes.

:func:`configure_os` applies the optional real-time priority (``SCHED_FIFO``) and CPU affinity; a
refusal (no ``CAP_SYS_NICE``, a CPU that does not exist) is returned as text for the node to report,
never raised: the loop then runs as it would have without.
"""

from __future__ import annotations

import ctypes
import gc
import heapq
import os
import platform
import queue
import resource
import sys
import threading
import time
from pathlib import Path

import numpy as np

GC_MODES = ("auto", "freeze", "idle")
"""auto: CPython's own collector; freeze: start-up objects frozen, collector automatic; idle: frozen,
and the collections run between periods only."""
STALL_THRESHOLD_S = 0.002
"""Default: a period whose output is published this late after its release is a stall, s."""
WORST_STALLS = 5
SCHED_SLICE_S = 0.0005
"""Default fair-scheduler slice of a loop's thread at normal priority, s (:func:`set_fair_slice`)."""
LOCKSTEP_SPIN_S = 0.0
"""Default of the sim's poll before a blocking wait for the command in lock-step, s: none."""
CONTROLLER_LOCKSTEP_SPIN_S = 0.0003
"""Default of the controller's poll before a blocking wait for the state in lock-step, s. With it the
state reaches the controller in 40-60 us (median) instead of 70-120 us: a blocked controller's virtual
CPU halts, and the state's writer and hop pay for waking it (case 1 with the fly-up, 2026-12-25: median
23.5, 23.7 and 22.8x against 21.0, 22.5 and 21.8x in three sittings of 8-10 rotating rounds,
docs/measurements/lockstep_compiled/controller_poll.md). The sim does not poll: with both polling, the
two cores leave the listener threads and the monitor no room (the steps' p90 over 700 us)."""
TRACE_ENV = "TF_LOOP_TRACE"
TRACE_CAPACITY = 1 << 17
"""Periods a trace holds (about 22 minutes at 100 Hz); later periods overwrite the oldest."""


class GcWatch:
    """Every collector pass, timed through ``gc.callbacks``; :meth:`take` gives the ones since the last.

    With ``hooked=False`` nothing is registered and only the passes given to :meth:`record` count
    (mode ``idle``, whose only collections are its own: a Ctrl-C that lands in a Python gc callback,
    even on its first line, is printed and dropped by CPython, so the default mode has none).
    """

    def __init__(self, hooked: bool = True) -> None:
        self.passes = 0
        self.total_ns = 0
        self.max_ns = 0
        self.max_generation = -1
        self._since_ns = 0
        self._since_gen = -1
        self._t0 = 0
        self.interrupted = False
        self.hooked = hooked
        if hooked:
            gc.callbacks.append(self._callback)

    def _callback(self, phase: str, info: dict) -> None:
        # A Ctrl-C raised in here would be printed and dropped by CPython ("Exception ignored in"):
        # it is kept, and re-raised by the loop after the collection (LoopHygiene.check_interrupt).
        try:
            if phase == "start":
                self._t0 = time.perf_counter_ns()
                return
            self.record(info.get("generation", -1), time.perf_counter_ns() - self._t0)
        except KeyboardInterrupt:
            self.interrupted = True

    def record(self, gen: int, took: int) -> None:
        """One pass of generation ``gen`` that took ``took`` ns."""
        self.passes += 1
        self.total_ns += took
        if took > self.max_ns:
            self.max_ns, self.max_generation = took, gen
        self._since_ns += took
        self._since_gen = max(self._since_gen, gen)

    def reset(self) -> None:
        """Forget every pass so far (the deliberate full collection at start-up is not the loop's)."""
        self.passes = self.total_ns = self.max_ns = self._since_ns = 0
        self.max_generation = self._since_gen = -1

    def take(self) -> tuple[int, int]:
        """(ns spent collecting, highest generation collected or -1) since the previous take."""
        out = (self._since_ns, self._since_gen)
        self._since_ns, self._since_gen = 0, -1
        return out

    def close(self) -> None:
        if self._callback in gc.callbacks:
            gc.callbacks.remove(self._callback)


class GcControl:
    """The collector's mode on a node's hot path (see the module docstring).

    Parameters
    ----------
    mode : str
        One of :data:`GC_MODES`.
    """

    def __init__(self, mode: str, watch: GcWatch | None = None) -> None:
        self.watch = watch
        if mode not in GC_MODES:
            raise ValueError(f"gc mode {mode!r}: one of {', '.join(GC_MODES)}")
        self.mode = mode
        self.active = False
        self.idle_collections = 0
        self._was_enabled = gc.isenabled()

    def start(self) -> None:
        """After start-up, before the first period: freeze what exists; ``idle`` stops the automatic one."""
        if self.mode == "auto" or self.active:
            return
        self.active = True
        gc.collect()
        gc.freeze()
        if self.mode == "idle":
            self._was_enabled = gc.isenabled()
            gc.disable()

    def idle(self) -> int:
        """Between periods: the collection the thresholds call for, if any (-1: none); ``idle`` mode only."""
        if not self.active or self.mode != "idle":
            return -1
        c0, c1, c2 = gc.get_count()
        t0, t1, t2 = gc.get_threshold()
        if t0 == 0 or c0 <= t0:
            return -1
        # CPython's own choice (gc_collect_generations): the oldest generation over its threshold.
        gen = 2 if c2 > t2 else 1 if c1 > t1 else 0
        t0 = time.perf_counter_ns()
        gc.collect(gen)
        if self.watch is not None and not self.watch.hooked:
            self.watch.record(gen, time.perf_counter_ns() - t0)
        self.idle_collections += 1
        return gen

    def stop(self) -> None:
        """The flight is over: the collector back as it was."""
        if self.active and self.mode == "idle" and self._was_enabled:
            gc.enable()
        self.active = False


def parse_cpus(text: str) -> set[int]:
    """``"1"``, ``"0,1"`` or ``"0-3"`` to a CPU set; ValueError naming the text."""
    cpus: set[int] = set()
    for part in text.replace(" ", "").split(","):
        if not part:
            continue
        lo, sep, hi = part.partition("-")
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise ValueError(f"cpu list {text!r}: expected e.g. 1, 0,1 or 0-3") from None
        if a < 0 or b < a:
            raise ValueError(f"cpu list {text!r}: {part!r} is not a range of CPU numbers >= 0")
        cpus.update(range(a, b + 1))
    return cpus


OBSERVER_NICE = 10
"""Niceness of the observer processes (tf-fly's monitor, the bag recorder, the live view): they must
see every sample but act on none within a period, so when they and a loop want the same core, the
loop goes first. Measured with ``perf sched`` during a real-time flight: tf-fly's monitor ran for
1.2-1.4 ms every 0.5 s (its graph check for second writers) and up to 5.8 ms at the start of the
flight, once while the controller, woken on the same core, waited 2.8 ms for it."""


def yield_to_loops(who: str, nice: int = OBSERVER_NICE) -> str:
    """Lower every thread of this process to niceness ``nice`` (never raise one: that would need
    CAP_SYS_NICE); threads made later inherit it from their creator. On Linux the niceness is a
    thread's own, so each of ``/proc/self/task`` is set (the DDS threads already started too).
    Returns what was done; a refusal is also printed to stderr after ``who``. Never raises."""
    tasks = Path("/proc/self/task")
    tids = [int(t.name) for t in tasks.iterdir()] if tasks.is_dir() else [0]
    changed, failed = 0, []
    for tid in tids:
        try:
            if os.getpriority(os.PRIO_PROCESS, tid) < nice:
                os.setpriority(os.PRIO_PROCESS, tid, nice)
                changed += 1
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
        except OSError as exc:
            failed.append(f"{tid}: {exc.strerror}")
    if failed:
        report = f"nice {nice} refused for thread(s) {', '.join(failed)}"
        print(f"{who}: {report}", file=sys.stderr)
        return report
    return f"nice {nice} ({changed} of {len(tids)} thread(s) lowered)"


class _SchedAttr(ctypes.Structure):
    """Linux ``struct sched_attr`` (include/uapi/linux/sched/types.h)."""

    _fields_ = [
        ("size", ctypes.c_uint32),
        ("sched_policy", ctypes.c_uint32),
        ("sched_flags", ctypes.c_uint64),
        ("sched_nice", ctypes.c_int32),
        ("sched_priority", ctypes.c_uint32),
        ("sched_runtime", ctypes.c_uint64),
        ("sched_deadline", ctypes.c_uint64),
        ("sched_period", ctypes.c_uint64),
        ("sched_util_min", ctypes.c_uint32),
        ("sched_util_max", ctypes.c_uint32),
    ]


_SCHED_ATTR_CALLS = {"x86_64": (314, 315), "aarch64": (274, 275)}
"""(sched_setattr, sched_getattr) system call numbers by machine; glibc has no wrapper."""


def set_fair_slice(slice_s: float) -> str:
    """Ask the kernel's fair scheduler (EEVDF, Linux >= 6.12) for a time slice of ``slice_s`` for the
    calling thread, and read it back; returns what was done. Never raises.

    Why: a thread whose slice is shorter than the running task's may preempt it when it wakes
    (EEVDF's PREEMPT_SHORT), so a loop woken on a core that a longer-slice task holds (the kernel
    thread ``kdamond.0`` here, 3.4-4.2 ms every 0.51 s, slice 1.4 ms) runs at once instead of after
    that task's slice. Unprivileged: no capability is needed for a fair thread's own slice. The
    kernel clamps the slice to [0.1, 100] ms; an older kernel ignores the request, which the read-back
    shows.
    """
    calls = _SCHED_ATTR_CALLS.get(platform.machine())
    if calls is None or not sys.platform.startswith("linux"):
        return (
            f"sched_slice_s {slice_s:g} not applied: no sched_setattr on {sys.platform}/{platform.machine()}"
        )
    libc = ctypes.CDLL(None, use_errno=True)
    attr = _SchedAttr(
        size=ctypes.sizeof(_SchedAttr),
        sched_policy=os.SCHED_OTHER,
        sched_nice=os.getpriority(os.PRIO_PROCESS, 0),
        sched_runtime=round(slice_s * 1e9),
    )
    if libc.syscall(calls[0], 0, ctypes.byref(attr), 0) != 0:
        return f"sched_slice_s {slice_s:g} refused: {os.strerror(ctypes.get_errno())}"
    got = _SchedAttr()
    if libc.syscall(calls[1], 0, ctypes.byref(got), ctypes.sizeof(got), 0) != 0:
        return f"sched_slice_s {slice_s:g} asked; not read back: {os.strerror(ctypes.get_errno())}"
    if got.sched_runtime == 0:
        return f"sched_slice_s {slice_s:g} not applied: this kernel has no custom fair slices (Linux < 6.12)"
    return f"sched_slice_s {slice_s:g} applied: slice {got.sched_runtime / 1e6:g} ms"


def configure_os(priority: int, cpus: str, slice_s: float = 0.0) -> list[str]:
    """SCHED_FIFO at ``priority`` (0: leave the scheduler alone), the CPU affinity ``cpus`` ("" none),
    and, at normal priority, the fair scheduler's slice ``slice_s`` (0: the kernel's;
    :func:`set_fair_slice`) for the calling thread.

    Returns what was applied and what was refused, one line each (empty if nothing was asked).
    """
    report: list[str] = []
    if cpus:
        try:
            cpu_set = parse_cpus(cpus)
            os.sched_setaffinity(0, cpu_set)
            report.append(f"cpu_affinity {sorted(cpu_set)} applied")
        except (ValueError, OSError) as exc:
            report.append(f"cpu_affinity {cpus!r} refused: {exc}")
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            report.append(f"rt_priority SCHED_FIFO {priority} applied")
        except PermissionError as exc:
            report.append(
                f"rt_priority SCHED_FIFO {priority} refused: {exc.strerror} (needs CAP_SYS_NICE or an "
                "RLIMIT_RTPRIO >= the priority); running at normal priority"
            )
        except OSError as exc:
            report.append(f"rt_priority SCHED_FIFO {priority} refused: {exc}; running at normal priority")
    if slice_s > 0.0 and os.sched_getscheduler(0) not in (os.SCHED_FIFO, os.SCHED_RR):
        report.append(set_fair_slice(slice_s))
    return report


class _ProcCounter:
    """A counter of one ``/proc`` file, read through a descriptor kept open: opened at the first read
    (so by the thread that reads it, for a per-thread file), closed for good at the first read that
    fails. :meth:`read` is the subclass's :meth:`_parse` of the file's first bytes, or None."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._fd: int | None = None
        self._done = False

    def read(self) -> int | None:
        if self._done:
            return None
        try:
            if self._fd is None:
                self._fd = os.open(self.path, os.O_RDONLY)
            return self._parse(os.pread(self._fd, 256, 0))
        except (OSError, ValueError, IndexError):
            self.close()
            return None

    def _parse(self, data: bytes) -> int:
        raise NotImplementedError

    def close(self) -> None:
        self._done = True
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


class StealClock(_ProcCounter):
    """CPU time the hypervisor gave to other guests ("steal", all CPUs of the machine) so far, ns.

    Read from the ``cpu`` line of ``/proc/stat`` (about 10 us a read). The kernel counts in ns but
    shows ticks of ``1 / SC_CLK_TCK`` s (10 ms), so a difference of k ticks means between (k - 1) and
    (k + 1) ticks of steal. :meth:`read` is None where there is no such file (then no stall is put
    down to the host).
    """

    def __init__(self, path: str = "/proc/stat") -> None:
        super().__init__(path)
        self.tick_ns = round(1e9 / os.sysconf("SC_CLK_TCK"))

    def _parse(self, data: bytes) -> int:
        head = data.split(b"\n", 1)[0].split()
        if head[0] != b"cpu":  # cpu user nice system idle iowait irq softirq steal ...
            raise ValueError(f"{self.path}: no cpu line first")
        return int(head[8]) * self.tick_ns


class RunDelay(_ProcCounter):
    """The calling thread's time spent runnable but waiting for a CPU so far, ns (the second field of
    its ``schedstat``: the run queue's delay), for the thread that first reads it. :meth:`read` is
    None where the kernel has no schedstat."""

    def __init__(self) -> None:
        super().__init__("")

    def read(self) -> int | None:
        if not self.path:  # the file of the thread that reads first
            self.path = f"/proc/self/task/{threading.get_native_id()}/schedstat"
        return super().read()

    def _parse(self, data: bytes) -> int:
        return int(data.split()[1])


def involuntary_switches() -> int:
    """Involuntary context switches of the calling thread so far (preemptions)."""
    return resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw


def log_at(logger, severity: str, text: str) -> None:
    """``logger.error``, ``.warning`` or ``.info`` by ``severity`` (error, warning, anything else: info)."""
    # One call site per severity: rclpy's logger refuses a call site whose severity changes.
    if severity == "error":
        logger.error(text)
    elif severity == "warning":
        logger.warning(text)
    else:
        logger.info(text)


class LogThread:
    """Log calls made from a loop, run on a thread of their own, in order.

    Parameters
    ----------
    logger : rclpy logger (``node.get_logger()``)
    """

    def __init__(self, logger) -> None:
        self.logger = logger
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None

    def log(self, severity: str, text: str) -> None:
        """Queue one message (``severity``: error, warning or info); starts the thread on first use."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="tf-loop-log", daemon=True)
            self._thread.start()
        self._queue.put((severity, text))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            log_at(self.logger, *item)

    def close(self, timeout_s: float = 2.0) -> None:
        """Write out what is queued (waiting at most ``timeout_s``), then stop the thread."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join(timeout_s)
            self._thread = None


class PeriodTrace:
    """Per-period stamps (ns, ``time.monotonic_ns``) in a preallocated ring, written out at the end.

    Parameters
    ----------
    columns : tuple of str
        Names of the stamps of one period, in the order they are taken.
    capacity : int
    """

    def __init__(self, columns: tuple[str, ...], capacity: int = TRACE_CAPACITY) -> None:
        self.columns = columns
        self.data = np.zeros((capacity, len(columns)), dtype=np.int64)
        self.n = 0

    def row(self, *stamps: int) -> None:
        self.data[self.n % len(self.data)] = stamps
        self.n += 1

    def rows(self) -> np.ndarray:
        """The periods held, oldest first."""
        cap = len(self.data)
        if self.n <= cap:
            return self.data[: self.n].copy()
        k = self.n % cap
        return np.concatenate([self.data[k:], self.data[:k]])

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path, self.rows())
        path.with_suffix(".columns").write_text(",".join(self.columns) + "\n", encoding="utf-8")


def trace_from_env(node_name: str, columns: tuple[str, ...]) -> tuple[PeriodTrace | None, Path | None]:
    """A :class:`PeriodTrace` and its file if ``TF_LOOP_TRACE`` names a directory, else (None, None)."""
    where = os.environ.get(TRACE_ENV)
    if not where:
        return None, None
    return PeriodTrace(columns), Path(where) / f"{node_name.strip('/').replace('/', '_')}.npy"


class StallLog:
    """Stalls of a periodic loop and what each was (see the module docstring).

    Parameters
    ----------
    threshold_s : float
        A period whose output was published more than this after its release is a stall.
    keep : int
        How many of the worst stalls to keep.
    """

    def __init__(self, threshold_s: float = STALL_THRESHOLD_S, keep: int = WORST_STALLS) -> None:
        self.threshold_ns = int(threshold_s * 1e9)
        self.keep = keep
        self.stalls = 0
        self.by_cause: dict[str, int] = {}
        self._worst: list[tuple[int, int, str]] = []  # min-heap of (delay ns, sequence, text)
        self._seq = 0

    def period(
        self,
        t_s: float,
        release_ns: int,
        start_ns: int,
        done_ns: int,
        published_ns: int,
        gc_ns: int,
        gc_generation: int,
        preemptions: int,
        log_ns: int = 0,
        busy_ns: int | None = None,
        steal_ns: int | None = None,
        queued_ns: int | None = None,
    ) -> str | None:
        """Register one period; returns the cause if it was a stall.

        ``t_s`` is the flight time of the period (to find it in a bag); ``gc_ns`` the collection time
        inside it, ``preemptions`` the thread's involuntary context switches during it and the wait
        before it, ``log_ns`` the time spent logging in it. For a late wake-up, ``busy_ns`` is the
        thread's CPU time between the previous period's output and this period's start, and
        ``steal_ns`` the machine's CPU steal and ``queued_ns`` its time runnable waiting for a CPU over
        the same span (None: not measured).
        """
        delay = published_ns - release_ns
        if delay <= self.threshold_ns:
            return None
        wake = max(start_ns - release_ns, 0)
        work = max(done_ns - start_ns - gc_ns - log_ns, 0)
        publish = max(published_ns - done_ns, 0)
        parts = {"wake-up": wake, "gc": gc_ns, "work": work, "publish": publish, "logging": log_ns}
        cause = max(parts, key=parts.get)
        if cause == "wake-up":
            how = _late_wake_up(wake, preemptions, busy_ns, steal_ns, queued_ns)
            detail = f"wake-up {wake / 1e6:.2f} ms late ({how})"
        elif cause == "gc":
            detail = f"gc generation {gc_generation} pass(es) {gc_ns / 1e6:.2f} ms"
        elif cause == "work":
            detail = f"work (solve/step) {work / 1e6:.2f} ms" + (
                f", preempted {preemptions}x" if preemptions else ""
            )
        elif cause == "publish":
            detail = f"publish blocked {publish / 1e6:.2f} ms" + (
                f", preempted {preemptions}x" if preemptions else ""
            )
        else:
            detail = f"logging {log_ns / 1e6:.2f} ms"
        text = f"t={t_s:.2f}s {delay / 1e6:.2f} ms: {detail}"
        self.stalls += 1
        self.by_cause[cause] = self.by_cause.get(cause, 0) + 1
        self._seq += 1
        item = (delay, self._seq, text)
        if len(self._worst) < self.keep:
            heapq.heappush(self._worst, item)
        elif delay > self._worst[0][0]:
            heapq.heapreplace(self._worst, item)
        return cause

    def worst(self) -> list[str]:
        """The worst stalls, worst first."""
        return [text for _, _, text in sorted(self._worst, reverse=True)]

    def summary(self) -> dict[str, object]:
        """Counts and the worst stalls as flat values (for a diagnostics or status message)."""
        out: dict[str, object] = {"stalls": self.stalls}
        out.update({f"stalls_{k.replace('-', '_')}": v for k, v in sorted(self.by_cause.items())})
        out["stalls_worst"] = " | ".join(self.worst())
        return out


def _late_wake_up(
    wake_ns: int, preemptions: int, busy_ns: int | None, steal_ns: int | None, queued_ns: int | None = None
) -> str:
    """Why a period started ``wake_ns`` late: preempted, busy with other work, runnable but kept off
    the CPU, or the host (see :meth:`StallLog.period`); the measured figures come with the verdict."""
    if preemptions:
        return f"preempted, {preemptions} involuntary context switch(es)"
    figures = []
    if busy_ns is not None:
        figures.append(f"thread ran {busy_ns / 1e6:.2f} ms since the last output")
    if queued_ns is not None:
        figures.append(f"waited runnable {queued_ns / 1e6:.2f} ms")
    if steal_ns is not None:
        figures.append(f"CPU steal {steal_ns / 1e6:.0f} ms")
    seen = "; ".join(figures)
    if busy_ns is not None and 2 * busy_ns >= wake_ns:
        return f"not preempted, busy between periods: executor callbacks; {seen}"
    if queued_ns is not None and 2 * queued_ns >= wake_ns:
        return f"not preempted, woken but kept waiting for a CPU another task held; {seen}"
    if steal_ns is not None and 2 * steal_ns >= wake_ns:
        return f"not preempted, slept late: the hypervisor ran another guest; {seen}"
    return "not preempted: executor/timer wake-up" + (f"; {seen}" if seen else "")


class LoopHygiene:
    """What a node's loop does per period for all of the above: one object per node.

    Parameters
    ----------
    node_name : str
    gc_mode : str
    stall_threshold_s : float
    trace_columns : tuple of str
        Columns of the ``TF_LOOP_TRACE`` file, if that is set.
    """

    def __init__(
        self, node_name: str, gc_mode: str, stall_threshold_s: float, trace_columns: tuple[str, ...]
    ) -> None:
        self.gc_watch = GcWatch(hooked=gc_mode != "idle")
        self.gc = GcControl(gc_mode, self.gc_watch)
        self.stalls = StallLog(stall_threshold_s)
        self.trace, self.trace_path = trace_from_env(node_name, trace_columns)
        self._switches = involuntary_switches()
        self.log_ns = 0
        self._prev_start_ns = 0
        self.steal = StealClock()
        self.run_delay = RunDelay()
        self._out_cpu_ns = time.thread_time_ns()  # thread CPU time, steal, run delay at the last output
        self._out_steal_ns = self.steal.read()
        self._out_queued_ns: int | None = None

    def start(self) -> None:
        self.gc.start()
        self.gc_watch.reset()
        self._switches = involuntary_switches()
        self.check_interrupt()

    def check_interrupt(self) -> None:
        """Raise the Ctrl-C that landed inside a collection (see GcWatch._callback)."""
        if self.gc_watch.interrupted:
            self.gc_watch.interrupted = False
            raise KeyboardInterrupt

    def period(
        self,
        t_s: float,
        release_ns: int,
        start_ns: int,
        done_ns: int,
        published_ns: int,
        period_ns: int = 0,
        start_cpu_ns: int | None = None,
    ) -> None:
        """After a real-time period's output is out: classify it, then collect in the idle time.

        With ``period_ns``, a start more than a period after the previous one (rcl skipped the
        periods in between) counts from the release that followed the previous start, so a stall of
        several periods is not taken for one of a fraction of a period. ``start_cpu_ns``: the
        thread's CPU time (``time.thread_time_ns``) at the period's start, for a late wake-up.
        """
        if period_ns and self._prev_start_ns:
            release_ns = min(release_ns, self._prev_start_ns + period_ns)
        self._prev_start_ns = start_ns
        gc_ns, gen = self.gc_watch.take()
        switches = involuntary_switches()
        steal = self.steal.read()
        prev_steal = self._out_steal_ns
        queued, prev_queued = self.run_delay.read(), self._out_queued_ns
        self.stalls.period(
            t_s,
            release_ns,
            start_ns,
            done_ns,
            published_ns,
            gc_ns,
            gen,
            switches - self._switches,
            self.log_ns,
            None if start_cpu_ns is None else start_cpu_ns - self._out_cpu_ns,
            None if steal is None or prev_steal is None else steal - prev_steal,
            None if queued is None or prev_queued is None else queued - prev_queued,
        )
        self._switches = switches
        self.log_ns = 0
        self._out_steal_ns = steal
        self._out_queued_ns = queued
        if self.trace is not None:
            self.trace.row(release_ns, start_ns, done_ns, published_ns, gc_ns)
        self.gc.idle()
        self._out_cpu_ns = time.thread_time_ns()
        self.check_interrupt()

    def summary(self) -> dict[str, object]:
        w = self.gc_watch
        return {
            "gc_mode": self.gc.mode,
            "gc_passes": w.passes,
            "gc_max_us": round(w.max_ns / 1e3, 1),
            "gc_max_generation": w.max_generation,
            "gc_total_ms": round(w.total_ns / 1e6, 3),
            **self.stalls.summary(),
        }

    def close(self) -> None:
        self.gc.stop()
        self.gc_watch.close()
        self.steal.close()
        self.run_delay.close()
        if self.trace is not None and self.trace_path is not None:
            self.trace.save(self.trace_path)
            self.trace = None


def loop_specs(default_gc_mode: str = "idle", lockstep_spin_s: float = LOCKSTEP_SPIN_S) -> list:
    """The loop-hygiene parameters both loop nodes declare (one place for their ranges; the defaults
    that differ between the nodes are passed in)."""
    from .params import ParamSpec

    return [
        ParamSpec(
            "gc_mode",
            default_gc_mode,
            "garbage collector on the loop: auto (CPython's), freeze (start-up objects frozen), idle "
            "(frozen, and collections only between periods, after the output is published)",
            choices=GC_MODES,
            read_only=True,
        ),
        ParamSpec(
            "rt_priority",
            0,
            "SCHED_FIFO priority of the process from the start of the flight (0: normal scheduling); "
            "needs CAP_SYS_NICE, refused otherwise and reported",
            lo=0,
            hi=99,
            read_only=True,
        ),
        ParamSpec(
            "sched_slice_s",
            SCHED_SLICE_S,
            "normal priority: the loop thread's time slice in the kernel's fair scheduler (EEVDF, "
            "Linux >= 6.12; shorter than another task's, a wake-up preempts it), s (0: the kernel's "
            "default); reported as applied or not",
            lo=0.0,
            hi=0.1,
            read_only=True,
        ),
        ParamSpec(
            "cpu_affinity",
            "",
            "CPUs the process runs on from the start of the flight, e.g. 1, 0,1 or 0-3 (empty: any)",
            read_only=True,
            integer_as_text=True,  # -p cpu_affinity:=1 arrives as an integer
        ),
        ParamSpec(
            "lockstep_spin_s",
            lockstep_spin_s,
            "lock-step, own process: poll for the answer this long before blocking in the wait, "
            "while the answers come within it (tf_ros.polling.DirectWait), s (0: block at once)",
            lo=0.0,
            hi=0.1,
            read_only=True,
        ),
        ParamSpec(
            "stall_threshold_s",
            STALL_THRESHOLD_S,
            "real time: a period whose output is published this late after its release is a stall, "
            "recorded with its cause, s",
            lo=0.0,
            hi=10.0,
            lo_open=True,
            read_only=True,
        ),
    ]


def check_cpus_parameter(text: str) -> None:
    """Refuse a bad ``cpu_affinity`` at start (ValueError naming the parameter)."""
    try:
        parse_cpus(text)
    except ValueError as exc:
        raise ValueError(f"parameter cpu_affinity: {exc}") from None
