"""Soak benchmark of the real-time loops (not a test): long real-time flight at 100 Hz through the nodes.

Flies case 1 in real time (``tf-fly --mode realtime``) through the three node processes, flight after
flight (a looping scenario: the reference's bang-bang speed profile cannot be generated over a
terrain hundreds of km long, its backward pass diverges), until ``--duration-s`` seconds (default
600) of real-time flight are done. Every period of both loops, the controller's timer and the sim's,
is stamped by the nodes themselves (``TF_LOOP_TRACE``, :class:`tf_ros.realtime.PeriodTrace`), so the
figures are over every period of every flight: deadline misses and skipped periods, p50/p99/p99.9/max
of the jitter (start-to-start interval minus the period) and of the latency (start after the timer's
release), the stalls (output more than ``stall_threshold_s`` after the release) with the worst five of
each loop and what each was (``tf_ros.realtime``: wake-up late with or without preemption, a
garbage-collector pass, the work itself, a blocked publish, logging), and the collector's figures. The
load average before and after and the CPU share stolen by the hypervisor are part of the result: a
figure measured on a loaded host is not one of a quiet host. Beside the flights, one thread per CPU
at the highest SCHED_FIFO priority wakes every 5 ms (``hostload.VcpuCanary``; ``--no-canary``: none):
the worst periods of each loop are listed with how late each CPU's canary woke in their window, so a
stall in which a CPU ran nothing of the guest's (the hypervisor, which a nested guest's steal does not
show) is told from one that a task or the guest's kernel caused.

Run from a shell with the environment set (``. scripts/env.sh``)::

    python benchmarks/soak_realtime.py [--duration-s 600] [--out DIR] [--fly-up on|off]
                                       [-p NODE:NAME:=VALUE ...] [--json]

``--out DIR`` keeps ``soak.json`` and ``soak.md`` (the README table). Target on a quiet host (issue 16):
0 misses, p99.9 jitter <= 2 ms, max <= 5 ms, for both loops.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from hostload import VcpuCanary, cpu_times, steal_share  # benchmarks/hostload.py, beside this script

TARGET_P999_MS = 2.0
TARGET_MAX_MS = 5.0
LOOPS = (("controller", "tf_controller_node", "controller_"), ("sim", "tf_sim_node", "sim_loop_"))


def _f(value) -> float | None:
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def _pct(values: np.ndarray) -> dict[str, float | None]:
    if len(values) == 0:
        return {"p50_ms": None, "p99_ms": None, "p999_ms": None, "max_ms": None}
    q = np.percentile(values, [50.0, 99.0, 99.9]) / 1e6
    return {
        "p50_ms": float(q[0]),
        "p99_ms": float(q[1]),
        "p999_ms": float(q[2]),
        "max_ms": float(values.max() / 1e6),
    }


_DELAY = re.compile(r"t=[0-9.]+s ([0-9.]+) ms:")


def loop_figures(flights: list[dict], traces: list[np.ndarray], prefix: str, period_ns: int) -> dict:
    """One loop over every flight: counts from the summaries, percentiles from the traces."""
    jitter, latency, delay = [], [], []
    for t in traces:
        if len(t) < 2:
            continue
        start = t[:, 1]
        jitter.append(np.abs(np.diff(start) - period_ns))
        latency.append(start - t[:, 0])
        delay.append(t[:, 3] - t[:, 0])
    cat = lambda xs: np.concatenate(xs) if xs else np.zeros(0)  # noqa: E731
    worst = []
    for k, s in enumerate(flights):
        for w in (s.get(prefix + "stalls_worst") or "").split(" | "):
            m = _DELAY.match(w.strip())
            if m:
                worst.append((float(m.group(1)), f"flight {k + 1}, {w.strip()}"))
    worst.sort(reverse=True)

    def total(key):
        vals = [_f(s.get(key)) for s in flights]
        return sum(v for v in vals if v is not None) if any(v is not None for v in vals) else None

    causes = {}
    for s in flights:
        for k, v in s.items():
            if k.startswith(prefix + "stalls_") and k != prefix + "stalls_worst" and _f(v) is not None:
                name = k.removeprefix(prefix + "stalls_")
                causes[name] = causes.get(name, 0) + _f(v)
    misses_key = "deadline_misses" if prefix == "controller_" else "sim_loop_deadline_misses"
    gc_max = [_f(s.get(prefix + "gc_max_us")) for s in flights]
    gc_max = [v for v in gc_max if v is not None]
    return {
        "periods": int(sum(len(t) for t in traces)),
        "deadline_misses": total(misses_key),
        "skipped_periods": total(prefix + "skipped_periods"),
        "jitter": _pct(cat(jitter)),
        "latency": _pct(cat(latency)),
        "output_delay": _pct(cat(delay)),
        "stalls": total(prefix + "stalls"),
        "stalls_by_cause": causes,
        "worst_stalls": [w for _, w in worst[:5]],
        "gc_mode": flights[0].get(prefix + "gc_mode") if flights else None,
        "gc_passes": total(prefix + "gc_passes"),
        "gc_max_ms": max(gc_max) / 1000.0 if gc_max else None,
        "os_scheduling": flights[0].get(prefix.removesuffix("loop_") + "os_scheduling") if flights else None,
    }


def canary_figures(canary: VcpuCanary, traces: dict[str, list[np.ndarray]], period_ns: int) -> dict:
    """The canaries' record, and beside each loop's five worst periods (output after release, from
    the traces) how late each CPU's canary woke in that period's window."""
    worst = {}
    for key, name, _ in LOOPS:
        rows = []
        for k, t in enumerate(traces[name]):
            if len(t):
                delay = t[:, 3] - t[:, 0]
                for i in np.argsort(delay)[-5:]:
                    rows.append((int(delay[i]), k, int(i), int(t[i, 0]), int(t[i, 3])))
        rows.sort(reverse=True)
        lines = []
        for delay, k, i, release, published in rows[:5]:
            late = canary.late_within(release - period_ns, published)
            said = ", ".join(f"cpu{c} {v:.1f} ms late" if v else f"cpu{c} on time" for c, v in late.items())
            lines.append(
                f"flight {k + 1}, period {i}: output {delay / 1e6:.2f} ms after its release; canaries: {said}"
            )
        worst[key] = lines
    lates = [late for _, _, late in canary.late]
    return {
        "scheduling": canary.scheduling,
        "period_s": canary.period_s,
        "wakeups": canary.wakeups,
        "late_wakeups_over_1ms": len(lates),
        "max_late_ms": max(lates) / 1e6 if lates else 0.0,
        "worst_periods": worst,
    }


def markdown(result: dict) -> str:
    """The README table of one soak."""

    def v(x, fmt="{:.3f}"):
        return "n/a" if x is None else fmt.format(x)

    c = result["controller"]
    steal = result["cpu_steal_share"]
    head = (
        f"Soak, real time at {result['rate_hz']:g} Hz: {result['flight_time_s']:.0f} s of flight in "
        f"{result['flights']} case-1 flight(s) (fly-up {result['fly_up']}, gc_mode {c['gc_mode']}), "
        f"load average {result['load_before'][0]:.1f} before, {result['load_after'][0]:.1f} after "
        f"(1 min), CPU steal {v(steal and 100 * steal, '{:.1f}')} %, {result['date']}:\n\n"
    )
    rows = [
        "| loop | periods | deadline misses | jitter p50 / p99 / p99.9 / max ms "
        "| latency p99 / p99.9 / max ms | stalls (> 2 ms) | gc passes, worst ms |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name in ("controller", "sim"):
        x = result[name]
        j, lat = x["jitter"], x["latency"]
        rows.append(
            f"| {name} | {x['periods']} | {v(x['deadline_misses'], '{:.0f}')} | "
            f"{v(j['p50_ms'])} / {v(j['p99_ms'])} / {v(j['p999_ms'])} / {v(j['max_ms'])} | "
            f"{v(lat['p99_ms'])} / {v(lat['p999_ms'])} / {v(lat['max_ms'])} | {v(x['stalls'], '{:.0f}')} | "
            f"{v(x['gc_passes'], '{:.0f}')}, {v(x['gc_max_ms'])} |"
        )
    worst = [
        "",
        "Worst stalls (flight, flight time, delay of the period's output after its release: cause):",
        "",
    ]
    for name in ("controller", "sim"):
        for w in result[name]["worst_stalls"] or ["none"]:
            worst.append(f"- {name}: {w}")
    can = result.get("canary")
    if can:
        worst += [
            "",
            f"vCPU canaries ({can['scheduling']}, one per CPU, every {can['period_s'] * 1e3:g} ms; "
            f"hostload.VcpuCanary): {can['late_wakeups_over_1ms']} of {can['wakeups']} wake-ups more "
            f"than 1 ms late, the latest {can['max_late_ms']:.1f} ms. The worst periods beside them:",
            "",
        ]
        for name in ("controller", "sim"):
            worst += [f"- {name}: {w}" for w in can["worst_periods"][name]]
    verdict = [
        "",
        f"Targets (quiet host): 0 misses, p99.9 jitter <= {TARGET_P999_MS:g} ms, "
        f"max <= {TARGET_MAX_MS:g} ms: "
        + ", ".join(f"{k} {'met' if ok else 'not met'}" for k, ok in result["targets_met"].items()),
    ]
    return head + "\n".join(rows + worst + verdict) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=600.0, help="real-time flight to fly in all, s")
    ap.add_argument("--rate", type=float, default=100.0, help="control rate, Hz")
    ap.add_argument("--fly-up", choices=("on", "off"), default="on", help="the controller's fly-up")
    ap.add_argument("--out", help="directory for soak.json and soak.md")
    ap.add_argument("-p", dest="params", action="append", default=[], help="tf-fly -p pass-through")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ap.add_argument(
        "--no-canary", action="store_true", help="no vCPU canaries (hostload.VcpuCanary) beside the flights"
    )
    args = ap.parse_args()
    if not 1.0 <= args.duration_s <= 86_400.0:
        sys.exit(f"soak_realtime: --duration-s {args.duration_s}: allowed range [1, 86400] s")
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("soak_realtime: tf-fly is not on PATH; source scripts/env.sh first")
    work = Path(tempfile.mkdtemp(prefix="tf-soak-"))
    load_before, steal0 = os.getloadavg(), cpu_times()
    canary = None if args.no_canary else VcpuCanary().start()
    flights, traces, failures = [], {name: [] for _, name, _ in LOOPS}, []
    flown = 0.0
    t0 = time.monotonic()
    try:
        from tqdm import tqdm

        bar = tqdm(total=round(args.duration_s), unit="s flown", file=sys.stderr)
    except ImportError:  # pragma: no cover - tqdm is pinned
        bar = None
    while flown < args.duration_s - 0.5 and len(failures) < 3:
        where = work / f"flight{len(flights) + len(failures)}"
        cmd = [exe, "--json", "--mode", "realtime", "--rate", repr(args.rate), "--fly-up", args.fly_up,
               "--max-flight-time", repr(max(args.duration_s - flown, 1.0))]  # fmt: skip
        for p in args.params:
            cmd += ["-p", p]
        env = {**os.environ, "TF_LOOP_TRACE": str(where)}
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        s = json.loads(lines[0]) if lines else {}
        if proc.returncode != 0 or not s:
            failures.append(f"tf-fly exit {proc.returncode}: {s.get('error') or proc.stderr[-500:]}")
            print(f"soak_realtime: a flight failed: {failures[-1]}", file=sys.stderr)
            continue
        flights.append(s)
        for _, name, _ in LOOPS:
            try:
                traces[name].append(np.load(where / f"{name}.npy"))
            except OSError:
                traces[name].append(np.zeros((0, 5), dtype=np.int64))
        step = float(s.get("flight_time_s") or 0.0)
        flown += step
        if bar is not None:
            bar.update(round(step))
    if bar is not None:
        bar.close()
    wall = time.monotonic() - t0
    load_after, steal1 = os.getloadavg(), cpu_times()
    if canary is not None:
        canary.stop()
    shutil.rmtree(work, ignore_errors=True)
    period_ns = round(1e9 / args.rate)
    figures = {key: loop_figures(flights, traces[name], prefix, period_ns) for key, name, prefix in LOOPS}

    def met(x):
        j = x["jitter"]
        return (
            x["deadline_misses"] == 0
            and j["p999_ms"] is not None
            and j["p999_ms"] <= TARGET_P999_MS
            and j["max_ms"] <= TARGET_MAX_MS
        )

    result = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "scenario": "case1",
        "rate_hz": args.rate,
        "fly_up": args.fly_up,
        "duration_s": args.duration_s,
        "flights": len(flights),
        "flight_time_s": flown,
        "wall_time_s": wall,
        "failed_flights": failures,
        "load_before": list(load_before),
        "load_after": list(load_after),
        "cpu_steal_share": steal_share(steal0, steal1),
        **figures,
        "stale_events": sum(int(s.get("stale_events") or 0) for s in flights),
        "targets_met": {k: met(x) for k, x in figures.items()},
        "canary": None if canary is None else canary_figures(canary, traces, period_ns),
    }
    table = markdown(result)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "soak.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        (out / "soak.md").write_text(table, encoding="utf-8")
    print(json.dumps(result) if args.json else table)
    if failures:
        sys.exit(f"soak_realtime: {len(failures)} flight(s) failed: {failures[0]}")


if __name__ == "__main__":
    main()
