"""tf_ros.realtime (loop hygiene), DirectWait's poll before blocking, and why tf-fly says a flight failed.

The stall classification is checked on constructed periods whose cause is known by construction; the
collector control against CPython's own counters; the OS settings against what the kernel reports
back (a refusal must be reported, never raised).
"""

from __future__ import annotations

import gc
import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tf_bringup.summary import _failure_reasons, _loop_timing
from tf_ros.polling import DirectWait
from tf_ros.realtime import (
    GcControl,
    GcWatch,
    LogThread,
    LoopHygiene,
    PeriodTrace,
    StallLog,
    configure_os,
    parse_cpus,
)
from tf_ros.timing import LoopStats

MS = 1_000_000


def test_stall_log_names_the_largest_cause_and_keeps_the_worst_five():
    log = StallLog(threshold_s=0.002, keep=5)
    # release, start, done, published; output within 2 ms of the release is no stall.
    assert log.period(0.01, 0, 1 * MS, 1 * MS + 500_000, 2 * MS, 0, -1, 0) is None
    assert log.period(0.02, 0, 4 * MS, 4 * MS + 100_000, 4 * MS + 200_000, 0, -1, 3) == "wake-up"
    assert log.period(0.03, 0, 4 * MS, 4 * MS, 4 * MS, 0, -1, 0) == "wake-up"
    assert log.period(0.04, 0, 100_000, 6 * MS, 6 * MS + 100_000, 5 * MS, 2, 0) == "gc"
    assert log.period(0.05, 0, 100_000, 3 * MS, 3 * MS + 50_000, 0, -1, 0) == "work"
    assert log.period(0.06, 0, 100_000, 200_000, 9 * MS, 0, -1, 1) == "publish"
    assert log.period(0.07, 0, 100_000, 3 * MS, 3 * MS, 0, -1, 0, log_ns=2 * MS) == "logging"
    worst = log.worst()
    assert len(worst) == 5 and worst[0].startswith("t=0.06s 9.00 ms: publish blocked 8.80 ms")
    texts = " | ".join(worst)
    assert "preempted" in texts and "gc generation 2" in texts
    # The second wake-up stall had no involuntary context switch: the executor's own delay.
    assert "t=0.03s 4.00 ms: wake-up 4.00 ms late (not preempted" in texts
    assert "t=0.02s 4.20 ms: wake-up 4.00 ms late (preempted, 3 involuntary" in texts
    s = log.summary()
    assert s["stalls"] == 6 and s["stalls_wake_up"] == 2 and s["stalls_gc"] == 1
    assert s["stalls_worst"].count(" | ") == 4
    # Six stalls: the mildest one (t=0.07 s, 3.00 ms) has left the five.
    assert "t=0.07s" not in s["stalls_worst"] and "t=0.05s 3.05 ms" in s["stalls_worst"]


def test_a_late_wake_up_is_put_down_to_other_work_or_to_the_host_by_what_was_measured():
    log = StallLog(threshold_s=0.002, keep=5)
    # 10 ms late, not preempted: the thread ran 9 ms since the last output (executor callbacks).
    assert log.period(0.1, 0, 10 * MS, 10 * MS, 10 * MS, 0, -1, 0, busy_ns=9 * MS, steal_ns=0) == "wake-up"
    # 18 ms late, the thread idle, 20 ms of steal: the hypervisor.
    assert log.period(0.2, 0, 18 * MS, 18 * MS, 18 * MS, 0, -1, 0, busy_ns=100_000, steal_ns=20 * MS)
    # 4 ms late, neither: the timer's own wake-up.
    assert log.period(0.3, 0, 4 * MS, 4 * MS, 4 * MS, 0, -1, 0, busy_ns=100_000, steal_ns=0)
    # Preempted wins over both.
    assert log.period(0.4, 0, 3 * MS, 3 * MS, 3 * MS, 0, -1, 2, busy_ns=3 * MS, steal_ns=10 * MS)
    texts = log.worst()
    assert texts[0].startswith(
        "t=0.20s 18.00 ms: wake-up 18.00 ms late (not preempted, slept late: the hypervisor"
    )
    assert "CPU steal 20 ms" in texts[0]
    assert texts[1].startswith("t=0.10s 10.00 ms: wake-up 10.00 ms late (not preempted, busy between periods")
    assert "thread ran 9.00 ms since the last output" in texts[1]
    assert (
        "t=0.30s 4.00 ms: wake-up 4.00 ms late (not preempted: executor/timer wake-up; thread ran 0.10"
        in texts[2]
    )
    assert "t=0.40s 3.00 ms: wake-up 3.00 ms late (preempted, 2 involuntary" in texts[3]


def test_steal_clock_reads_the_machines_steal_in_ns_and_none_without_the_file(tmp_path):
    from tf_ros.realtime import StealClock

    fake = tmp_path / "stat"
    fake.write_text("cpu  10 0 5 100 0 0 0 7 0 0\ncpu0 5 0 2 50 0 0 0 3 0 0\n")
    clock = StealClock(str(fake))
    assert clock.read() == 7 * clock.tick_ns
    fake.write_text("cpu  10 0 5 100 0 0 0 9 0 0\n")
    assert clock.read() == 9 * clock.tick_ns  # read again from the start of the file
    clock.close()
    assert clock.read() is None
    assert StealClock(str(tmp_path / "missing")).read() is None
    assert StealClock(str(tmp_path)).read() is None  # not a stat file


def test_gc_watch_times_every_pass_and_gc_control_idle_collects_only_when_called():
    watch = GcWatch()
    control = GcControl("idle")
    was = gc.isenabled()
    try:
        gc.collect(0)
        assert watch.passes >= 1 and watch.take()[1] >= 0
        control.start()
        watch.reset()
        assert not gc.isenabled() and watch.passes == 0
        threshold = gc.get_threshold()[0]
        junk = [[i] for i in range(3 * threshold)]  # containers: they count towards gen 0
        assert gc.get_count()[0] > threshold and watch.passes == 0  # no automatic pass on the path
        assert control.idle() == 0
        assert watch.passes == 1 and gc.get_count()[0] < threshold
        assert control.idle() == -1  # below the threshold: nothing to do between these periods
        del junk
    finally:
        control.stop()
        watch.close()
        gc.unfreeze()
    assert gc.isenabled() == was
    with pytest.raises(ValueError, match="gc mode"):
        GcControl("sometimes")


def _in_a_thread(fn):
    """``fn()`` on a thread of its own (scheduler settings are per thread: the test's stays as it was)."""
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join()
    return out[0]


def _own_slice_ns() -> int | None:
    """The calling thread's fair-scheduler slice from /proc (None where the kernel does not show it)."""
    for line in Path("/proc/thread-self/sched").read_text().splitlines():
        if line.startswith("se.slice"):
            return int(line.split(":")[1])
    return None


def test_a_loop_threads_fair_slice_is_set_and_read_back_or_reported_not_applied():
    report, slice_ns = _in_a_thread(lambda: (configure_os(0, "", 0.0005), _own_slice_ns()))
    (line,) = report
    assert line.startswith("sched_slice_s 0.0005 ")
    if "applied: slice" in line:  # Linux >= 6.12: the kernel's own view agrees
        assert line == "sched_slice_s 0.0005 applied: slice 0.5 ms"
        assert slice_ns in (None, 500_000)
    else:
        assert "not applied" in line or "refused" in line
    # Below the kernel's floor the slice is clamped to 0.1 ms, and the report says what it got.
    (low,) = _in_a_thread(lambda: configure_os(0, "", 0.00001))
    assert low in ("sched_slice_s 1e-05 applied: slice 0.1 ms",) or "not applied" in low
    assert _in_a_thread(lambda: configure_os(0, "", 0.0)) == []


def test_run_delay_reads_the_threads_own_schedstat():
    from tf_ros.realtime import RunDelay

    def reads():
        r = RunDelay()
        first = r.read()
        sum(range(200_000))
        second = r.read()
        r.close()
        return first, second, r.read()

    first, second, closed = _in_a_thread(reads)
    assert isinstance(first, int) and second >= first >= 0 and closed is None


def test_a_wake_up_kept_off_the_cpu_by_another_task_says_so():
    log = StallLog(threshold_s=0.002, keep=5)
    log.period(0.5, 0, 5 * MS, 5 * MS, 5 * MS, 0, -1, 0, busy_ns=200_000, steal_ns=0, queued_ns=4_900_000)
    (text,) = log.worst()
    assert text.startswith("t=0.50s 5.00 ms: wake-up 5.00 ms late (not preempted, woken but kept waiting")
    assert "waited runnable 4.90 ms" in text and "thread ran 0.20 ms" in text


def test_os_settings_are_applied_or_reported_refused_never_raised():
    assert configure_os(0, "") == []
    mine = os.sched_getaffinity(0)
    cpu = min(mine)
    report = configure_os(0, str(cpu))
    try:
        assert report == [f"cpu_affinity [{cpu}] applied"] and os.sched_getaffinity(0) == {cpu}
    finally:
        os.sched_setaffinity(0, mine)
    assert "refused" in configure_os(0, "4095")[0]
    report = configure_os(10, "")
    if os.sched_getscheduler(0) == os.SCHED_FIFO:  # the process may have CAP_SYS_NICE
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        assert report == ["rt_priority SCHED_FIFO 10 applied"]
    else:
        assert "refused" in report[0] and "CAP_SYS_NICE" in report[0]
    assert parse_cpus("0-2,5") == {0, 1, 2, 5}
    for bad in ("x", "3-1", "-1"):
        with pytest.raises(ValueError, match="cpu list"):
            parse_cpus(bad)


def test_period_trace_keeps_the_newest_rows_in_order(tmp_path):
    trace = PeriodTrace(("a", "b"), capacity=4)
    for i in range(6):
        trace.row(i, 10 * i)
    assert trace.rows()[:, 0].tolist() == [2, 3, 4, 5]
    trace.save(tmp_path / "n.npy")
    assert np.load(tmp_path / "n.npy")[:, 1].tolist() == [20, 30, 40, 50]
    assert (tmp_path / "n.columns").read_text().strip() == "a,b"


def test_loop_hygiene_records_a_collection_inside_a_period_as_its_stall(monkeypatch):
    monkeypatch.delenv("TF_LOOP_TRACE", raising=False)
    hyg = LoopHygiene("n", "freeze", 0.0005, ("r", "s", "d", "p", "g"))  # timed by gc.callbacks
    threshold = gc.get_threshold()
    try:
        hyg.start()
        gc.disable()
        junk = [[i] for i in range(200_000)]  # young objects for the collector to traverse
        hyg.gc_watch.reset()
        release = start = time.monotonic_ns()
        gc.collect()  # a full pass inside the period: all of its work
        done = time.monotonic_ns()
        del junk
        gc.set_threshold(100_000_000)  # no collection between periods here either
        hyg.period(1.0, release, start, done, done)
        s = hyg.summary()
        # The automatic collector is off: the one pass is the full one inside the period.
        assert s["gc_passes"] == 1 and s["gc_max_generation"] == 2 and s["gc_max_us"] > 0
        if done - release > 500_000:  # a pass over 200,000 lists takes longer on any machine here
            assert s["stalls"] == 1 and s["stalls_gc"] == 1 and "gc generation 2" in s["stalls_worst"]
    finally:
        gc.set_threshold(*threshold)
        gc.enable()
        hyg.close()
        gc.unfreeze()


def test_loop_stats_median_and_p999():
    stats = LoopStats(0.01, 0.0)
    for n in range(1, 1001):
        stats.start(n * 0.01 + (5e-3 if n == 500 else 1e-4))
        stats.finish(n * 0.01 + 2e-4)
    s = stats.summary()
    assert s["latency_p50_us"] == pytest.approx(110.0, abs=10.0)
    assert s["latency_p999_us"] == pytest.approx(110.0, abs=10.0)  # one in 1,000 is beyond p99.9
    assert s["latency_max_us"] == pytest.approx(5000.0, abs=1.0)
    assert s["jitter_p50_us"] <= 10.0


def test_every_failed_flight_says_why():
    ok = _failure_reasons({}, "x_final", {"level": "0"}, None, {"tf_sim_node": 0}, {}, [])
    assert ok == []
    # The case of the issue: x_final, and still exit 1: a node that did not exit cleanly.
    reasons = _failure_reasons(
        {}, "x_final", {"level": "0"}, None, {"tf_sim_node": 0, "tf_controller_node": -11}, {}, []
    )
    assert reasons == [
        "tf_controller_node was killed by signal 11 after the flight (expected 0 after SIGINT)"
    ]
    reasons = _failure_reasons({}, "x_final", {"level": "0"}, None, {"tf_sim_node": 1}, {}, ["bad CDR"])
    assert "tf_sim_node exited with status 1" in reasons[0] and "bad CDR" in reasons[1]
    reasons = _failure_reasons(
        {}, "controller_timeout", {"level": "2", "message": "no command"}, None, {}, {}, []
    )
    assert "controller_timeout" in reasons[0]
    reasons = _failure_reasons({}, "ground_contact", {"level": "2", "message": "hit"}, None, {}, {}, [])
    assert "level ERROR: hit" in reasons[0]


def test_loop_timing_reaches_the_summary_with_numbers_and_texts():
    diag = {"jitter_p999_us": "120.0", "stalls": "2", "stalls_worst": "t=1.00s 3 ms: gc", "iterations": "1"}
    final = {"loop_jitter_p50_us": "30.0", "loop_gc_mode": "idle", "os_scheduling": "x refused"}
    out = _loop_timing(diag, final)
    assert out == {
        "controller_jitter_p999_us": 120.0,
        "controller_stalls": 2.0,
        "controller_stalls_worst": "t=1.00s 3 ms: gc",
        "sim_loop_jitter_p50_us": 30.0,
        "sim_loop_gc_mode": "idle",
        "sim_os_scheduling": "x refused",
    }


@pytest.mark.ros
def test_direct_wait_polling_before_it_blocks_loses_nothing_and_keeps_its_timeout(context):
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=100,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    node = Node("direct_spin_test", context=context)
    sub = node.create_subscription(UInt32, "/direct_spin", lambda m: None, qos)
    pub = node.create_publisher(UInt32, "/direct_spin", qos)
    wait = DirectWait(sub, context, spin_s=0.05)
    try:
        t0 = time.monotonic()
        assert wait.take(0.2) is None  # polled 50 ms, then blocked for the rest: the whole timeout
        assert 0.15 < time.monotonic() - t0 < 5.0
        t0 = time.monotonic()
        assert wait.take(0.02) is None  # a timeout shorter than the poll ends the poll
        assert time.monotonic() - t0 < 5.0
        for i in range(30):
            pub.publish(UInt32(data=i))
        got = []
        assert wait.serve(lambda m: got.append(m.data), 10.0, lambda: len(got) < 30) == 30
        assert got == list(range(30))
    finally:
        wait.destroy()
        node.destroy_node()


def test_log_thread_keeps_the_order_and_writes_everything_out_on_close():
    class Slow:
        def __init__(self):
            self.got = []

        def _add(self, severity, text):
            time.sleep(0.01)  # a slow sink: the caller must not wait for it
            self.got.append((severity, text))

        def error(self, text):
            self._add("error", text)

        def warning(self, text):
            self._add("warning", text)

        def info(self, text):
            self._add("info", text)

    sink = Slow()
    logs = LogThread(sink)
    t0 = time.monotonic()
    for i, severity in enumerate(["info", "warning", "error"] * 10):
        logs.log(severity, f"m{i}")
    queued_s = time.monotonic() - t0
    logs.close(timeout_s=30.0)
    assert sink.got == [(sev, f"m{i}") for i, sev in enumerate(["info", "warning", "error"] * 10)]
    assert queued_s < 0.25  # the sink itself takes 0.3 s for the thirty
    logs.close()  # a second close is harmless


def test_a_start_periods_late_counts_from_the_release_after_the_previous_start(monkeypatch):
    monkeypatch.delenv("TF_LOOP_TRACE", raising=False)
    hyg = LoopHygiene("n", "auto", 0.002, ("r", "s", "d", "p", "g"))
    try:
        hyg.start()
        period = 10 * MS
        hyg.period(0.01, 100 * MS, 100 * MS, 100 * MS, 100 * MS, period)
        # rcl skipped 30 periods: the timer's own phase says 1 ms late, the gap says 300 ms.
        hyg.period(0.02, 409 * MS, 410 * MS, 410 * MS, 410 * MS, period)
        s = hyg.summary()
        assert s["stalls"] == 1 and "t=0.02s 300.00 ms: wake-up 300.00 ms late" in s["stalls_worst"]
    finally:
        hyg.close()


def test_idle_mode_times_its_own_collections_without_a_gc_callback():
    hyg = LoopHygiene("n", "idle", 0.002, ("r", "s", "d", "p", "g"))
    try:
        assert hyg.gc_watch._callback not in gc.callbacks  # a Ctrl-C can never land in one
        hyg.start()
        junk = [[i] for i in range(3 * gc.get_threshold()[0])]
        assert hyg.gc.idle() >= 0
        assert hyg.gc_watch.passes == 1 and hyg.gc_watch.take()[0] > 0
        del junk
    finally:
        hyg.close()
        gc.unfreeze()
    assert gc.isenabled()


@pytest.mark.ros
def test_realtime_periods_on_a_direct_wait_keep_the_schedule_take_every_input_and_let_the_executor_run(
    context, monkeypatch
):
    """NodeLoop.every with a direct input (a node with its executor to itself, as the sim and the
    controller run in their own processes): the periods start at their releases on the t0 + n T grid,
    every slot is either run or counted skipped, every message reaches the handler once and in order
    (between the periods on the direct wait, or from the executor in its turns), the executor gets a
    turn at least every REALTIME_BUDGET_S, and the timer's callback is entered about once per budget
    instead of once per period."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import UInt32

    from tf_ros.loop import REALTIME_BUDGET_S, FlightNode, NodeLoop
    from tf_ros.polling import has_executor_to_itself

    monkeypatch.delenv("TF_LOOP_TRACE", raising=False)
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    entries = []
    periods_of = NodeLoop._periods
    monkeypatch.setattr(NodeLoop, "_periods", lambda self: (entries.append(1), periods_of(self)))
    node = FlightNode("direct_loop_test", context=context)
    got, turns, runs = [], [], []
    sub = node.create_subscription(UInt32, "/direct_loop", lambda m: got.append(m.data), qos)
    node.create_timer(0.02, lambda: turns.append(time.monotonic()))
    feeder = Node("direct_loop_feeder", context=context)  # not on the executor
    pub = feeder.create_publisher(UInt32, "/direct_loop", qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    assert has_executor_to_itself(node)
    p = {"cpu_affinity": "", "gc_mode": "auto", "stall_threshold_s": 0.002, "rt_priority": 0}
    loop = NodeLoop(node, p, ("release", "taken", "worked", "published", "gc"))
    wait = DirectWait(sub, context)
    period_s, n_msgs = 0.01, 400

    def period() -> None:
        start_ns, release_ns = loop.release()
        runs.append((start_ns, release_ns, loop.stats._slot))
        loop.stats.finish(time.monotonic_ns() * 1e-9)

    try:
        end = time.monotonic() + 10.0
        while pub.get_subscription_count() < 1 and time.monotonic() < end:
            time.sleep(0.01)
        loop.every(period_s, period, None, None, (wait, lambda m: got.append(m.data)))

        def feed() -> None:  # another process's writer: a message every 2.5 ms, while the loop runs
            for i in range(n_msgs):
                pub.publish(UInt32(data=i))
                time.sleep(0.0025)

        feeding = threading.Thread(target=feed)
        feeding.start()
        t_end = time.monotonic() + 1.5
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
        feeding.join()
        loop.close()
        executor.spin_once(timeout_sec=0.05)  # a cancelled timer: the loop has returned, nothing runs
        n_runs = len(runs)
        executor.spin_once(timeout_sec=0.05)
        assert len(runs) == n_runs
        end = time.monotonic() + 10.0
        while len(got) < n_msgs and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert got == list(range(n_msgs))
        t0_ns = round(loop.stats.t0_s * 1e9)
        slots = [slot for _, _, slot in runs]
        assert slots == sorted(set(slots)) and slots[0] >= 1
        for start_ns, release_ns, slot in runs:
            assert release_ns <= start_ns
            assert abs(release_ns - (t0_ns + slot * round(period_s * 1e9))) < 1_000  # ns rounding only
        assert loop.stats.ticks == n_runs and loop.stats.ticks + loop.stats.skipped_periods == slots[-1]
        assert n_runs > 50  # 1.5 s at 100 Hz, from the first release on
        assert 1 <= len(entries) <= n_runs / 3  # about once per REALTIME_BUDGET_S, not once per period
        gaps = np.diff([t for t in turns if t < t_end - 0.2])
        assert len(gaps) > 3 and gaps.max() < REALTIME_BUDGET_S + 0.1  # the executor's turns come
    finally:
        wait.destroy()
        loop.close()
        executor.shutdown()
        feeder.destroy_node()
        node.destroy_node()


_NICE_PROBE = """
import os, sys, threading, time
os.setpriority(os.PRIO_PROCESS, 0, int(sys.argv[1]))  # the main thread, and all it starts from here
from pathlib import Path
from tf_ros.realtime import yield_to_loops
stop = threading.Event()
before = threading.Thread(target=stop.wait)
before.start()
report = yield_to_loops("probe", 10)
after = threading.Thread(target=stop.wait)
after.start()
time.sleep(0.05)
nice = [int(p.read_text().rsplit(")", 1)[1].split()[16]) for p in Path("/proc/self/task").glob("*/stat")]
stop.set()
print(report)
print(sorted(nice))
"""


@pytest.mark.parametrize("start", [0, 15])
def test_an_observer_yields_every_thread_and_never_raises_its_priority(start):
    """yield_to_loops in a process of its own: each thread, one started before and one after, ends at
    niceness 10 (read back from /proc), and one already nicer stays where it was."""
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-c", _NICE_PROBE, str(start)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    report, nice = proc.stdout.splitlines()
    nice = [int(v) for v in nice.strip("[]").split(",")]
    assert len(nice) >= 3  # main, before, after (and any the imports started)
    assert nice == [max(start, 10)] * len(nice), (report, nice)
    n = len(nice) - 1  # all but the one started after
    assert report == f"nice 10 ({n if start < 10 else 0} of {n} thread(s) lowered)"
