"""Soak benchmark of the real-time loops (not a test): a long real-time flight at 100 Hz through the nodes.

Flies ``tf-fly --mode realtime`` for ``--duration-s`` seconds (default 600) over a long terrain made for
the purpose (the default terrain's rise and bumps, repeated, so that x_f lies beyond what the flight can
reach: it ends with ``time_limit``), then reports for both loops, the controller's timer and the sim's
timer: deadline misses, skipped periods, p50/p99/p99.9/max jitter and latency, the stalls (periods
whose output came more than ``stall_threshold_s`` after their release) with the worst five of each
and what each was (``tf_ros.realtime``: wake-up late with or without preemption, a garbage-collector
pass, the work itself, a blocked publish, logging), and the collector's figures. The machine's load
average before and after, and the CPU share the hypervisor stole, are part of the result: a figure
measured on a loaded host is not one of a quiet host.

Run from a shell with the environment set (``. scripts/env.sh``)::

    python benchmarks/soak_realtime.py [--duration-s 600] [--out DIR] [--fly-up on|off]
                                       [-p NODE:NAME:=VALUE ...] [--json]

``--out DIR`` keeps ``soak.json``, ``soak.md`` (the README table) and the flight's own output (summary,
figure, bag with ``--record``). Target on a quiet host (issue 16): 0 misses, p99.9 jitter <= 2 ms,
max <= 5 ms, for both loops.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

TARGET_P999_MS = 2.0
TARGET_MAX_MS = 5.0
LEG_FT = 65_000.0
"""Length of one leg of the soak terrain (the default terrain's), ft."""
SPEED_MARGIN = 1.3
"""x_f of the soak terrain: this times the fastest speed the reference can reach times the duration."""
TOP_SPEED_FPS = 1800.0
"""Over hundreds of km the throttle band's terminal speeds are reached; above both, ft/s."""


def cpu_times() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs from /proc/stat ((0, 0) where there is none)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def soak_files(where: Path, duration_s: float) -> tuple[Path, Path]:
    """A terrain whose x_f the flight cannot reach in ``duration_s``, and a reference problem for it.

    The default terrain's bumps repeat every leg on its rise (analytic, so slopes and curvatures stay
    the default's); the reference's RK4 step grows with the length so that the reference table keeps
    the default's ~16,700 rows (one /tf/reference message of ~1.2 MB). Over that length the aircraft
    reaches its terminal speed at either end of the throttle band, so the final speed of the
    reference problem is set half-way between the two (the default's Mach 1 is not reachable).
    """
    from tf_core.config import config_dir, load_aircraft, load_reference_problem, load_terrain
    from tf_core.reference import ReferenceGenerator
    from tf_core.units import SPEED_OF_SOUND_FTPS

    base_t = yaml.safe_load((config_dir() / "terrain.yaml").read_text(encoding="utf-8"))
    base_r = yaml.safe_load((config_dir() / "reference.yaml").read_text(encoding="utf-8"))
    final_fps = float(base_r["final"]["speed_fps"])
    x_final = max(LEG_FT, SPEED_MARGIN * max(final_fps, TOP_SPEED_FPS) * duration_s)
    legs = int(x_final // LEG_FT) + 1
    x_final = legs * LEG_FT
    bumps = [
        {**b, "center_ft": b["center_ft"] + k * LEG_FT}
        for k in range(legs)
        for b in base_t["analytic"]["bumps"]
    ]
    terrain = {
        "kind": "analytic",
        "x_final_ft": x_final,
        "clearance_ft": base_t["clearance_ft"],
        "analytic": {"rise_ft": base_t["analytic"]["rise_ft"], "bumps": bumps},
    }
    if "sampled" in base_t:
        sampled = dict(base_t["sampled"])
        sampled["csv"] = str((config_dir() / sampled["csv"]).resolve())
        terrain["sampled"] = sampled
    reference = dict(base_r)
    reference["step"] = min(float(base_r.get("step", 1e-4)) * x_final / LEG_FT, 0.01)
    where.mkdir(parents=True, exist_ok=True)
    t_path, r_path = where / "soak_terrain.yaml", where / "soak_reference.yaml"
    t_path.write_text(yaml.safe_dump(terrain, sort_keys=False), encoding="utf-8")
    r_path.write_text(yaml.safe_dump(reference, sort_keys=False), encoding="utf-8")
    gen = ReferenceGenerator(load_aircraft(), load_terrain(t_path), load_reference_problem(r_path))
    _, passes = gen.candidates(np.linspace(0.0, gen.x_final, 2001))
    ends = sorted(float(p.V[-1]) * SPEED_OF_SOUND_FTPS for p in passes["forward"].values())
    reference["final"] = {**base_r["final"], "speed_fps": round(0.5 * (ends[0] + ends[1]), 1)}
    r_path.write_text(yaml.safe_dump(reference, sort_keys=False), encoding="utf-8")
    return t_path, r_path


def _f(value) -> float | None:
    try:
        return None if value is None else float(value)
    except (TypeError, ValueError):
        return None


def loop_figures(s: dict, prefix: str) -> dict:
    """One loop's figures from tf-fly's summary (``controller_`` or ``sim_loop_`` keys), ms."""

    def ms(key):
        v = _f(s.get(prefix + key))
        return None if v is None else v / 1000.0

    worst = s.get(prefix + "stalls_worst") or ""
    return {
        "ticks": _f(s.get(prefix + "ticks")),
        "deadline_misses": (
            s.get("deadline_misses") if prefix == "controller_" else _f(s.get("sim_loop_deadline_misses"))
        ),
        "skipped_periods": _f(s.get(prefix + "skipped_periods")),
        "jitter_p50_ms": ms("jitter_p50_us"),
        "jitter_p99_ms": ms("jitter_p99_us"),
        "jitter_p999_ms": ms("jitter_p999_us"),
        "jitter_max_ms": ms("jitter_max_us"),
        "latency_p50_ms": ms("latency_p50_us"),
        "latency_p99_ms": ms("latency_p99_us"),
        "latency_p999_ms": ms("latency_p999_us"),
        "latency_max_ms": ms("latency_max_us"),
        "stalls": _f(s.get(prefix + "stalls")),
        "stalls_by_cause": {
            k.removeprefix(prefix + "stalls_"): _f(v)
            for k, v in s.items()
            if k.startswith(prefix + "stalls_") and k != prefix + "stalls_worst"
        },
        "worst_stalls": [w.strip() for w in worst.split(" | ") if w.strip()],
        "gc_mode": s.get(prefix + "gc_mode"),
        "gc_passes": _f(s.get(prefix + "gc_passes")),
        "gc_max_ms": ms("gc_max_us"),
        "os_scheduling": s.get(
            "controller_os_scheduling" if prefix == "controller_" else "sim_os_scheduling"
        ),
    }


def markdown(result: dict) -> str:
    """The README table of one soak."""
    c, m = result["controller"], result["sim"]

    def v(x, fmt="{:.3f}"):
        return "n/a" if x is None else fmt.format(x)

    head = (
        f"Soak, real time at {result['rate_hz']:g} Hz, {result['flight_time_s']:.0f} s of flight "
        f"({result['scenario']} law, fly-up {result['fly_up']}, gc_mode {c['gc_mode']}), load average "
        f"{result['load_before'][0]:.2f} before, {result['load_after'][0]:.2f} after (1 min), "
        f"CPU steal {v(result['cpu_steal_share'] and 100 * result['cpu_steal_share'], '{:.1f}')} %, "
        f"{result['date']}:\n\n"
    )
    rows = [
        "| loop | periods | deadline misses | jitter p50 / p99 / p99.9 / max ms "
        "| latency p99 / p99.9 / max ms | stalls (> 2 ms) | gc passes, worst ms |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, x in (("controller", c), ("sim", m)):
        rows.append(
            f"| {name} | {v(x['ticks'], '{:.0f}')} | {v(x['deadline_misses'], '{:.0f}')} | "
            f"{v(x['jitter_p50_ms'])} / {v(x['jitter_p99_ms'])} / {v(x['jitter_p999_ms'])} / "
            f"{v(x['jitter_max_ms'])} | {v(x['latency_p99_ms'])} / {v(x['latency_p999_ms'])} / "
            f"{v(x['latency_max_ms'])} | {v(x['stalls'], '{:.0f}')} | {v(x['gc_passes'], '{:.0f}')}, "
            f"{v(x['gc_max_ms'])} |"
        )
    worst = ["", "Worst stalls (flight time, delay of the period's output after its release: cause):", ""]
    for name, x in (("controller", c), ("sim", m)):
        for w in x["worst_stalls"] or ["none"]:
            worst.append(f"- {name}: {w}")
    verdict = [
        "",
        f"Targets (quiet host): 0 misses, p99.9 jitter <= {TARGET_P999_MS:g} ms, "
        f"max <= {TARGET_MAX_MS:g} ms: "
        + ", ".join(f"{k} {'met' if ok else 'not met'}" for k, ok in result["targets_met"].items()),
    ]
    return head + "\n".join(rows + worst + verdict) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration-s", type=float, default=600.0, help="simulated (= wall) flight time, s")
    ap.add_argument("--rate", type=float, default=100.0, help="control rate, Hz")
    ap.add_argument("--fly-up", choices=("on", "off"), default="on", help="the controller's fly-up")
    ap.add_argument("--out", help="directory for soak.json, soak.md and the flight's output")
    ap.add_argument("--record", action="store_true", help="with --out, record the bag too")
    ap.add_argument("-p", dest="params", action="append", default=[], help="tf-fly -p pass-through")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON object")
    args = ap.parse_args()
    if not 1.0 <= args.duration_s <= 3600.0:
        sys.exit(f"soak_realtime: --duration-s {args.duration_s}: allowed range [1, 3600] s")
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("soak_realtime: tf-fly is not on PATH; source scripts/env.sh first")
    out = Path(args.out) if args.out else None
    work = Path(tempfile.mkdtemp(prefix="tf-soak-"))
    terrain, reference = soak_files(out or work, args.duration_s)
    cmd = [exe, "--json", "--mode", "realtime", "--rate", repr(args.rate), "--terrain", str(terrain),
           "--reference", str(reference), "--max-flight-time", repr(args.duration_s),
           "--timeout", repr(args.duration_s + 300.0), "--fly-up", args.fly_up]  # fmt: skip
    if out is not None:
        cmd += ["--out", str(out / "flight")] + ([] if args.record else ["--no-record"])
    for p in args.params:
        cmd += ["-p", p]
    print(f"soak_realtime: {args.duration_s:g} s real-time flight: {' '.join(cmd)}", file=sys.stderr)
    load_before, steal0 = os.getloadavg(), cpu_times()
    t0 = time.monotonic()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, text=True, check=False)
    wall = time.monotonic() - t0
    load_after, steal1 = os.getloadavg(), cpu_times()
    shutil.rmtree(work, ignore_errors=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        sys.exit(f"soak_realtime: tf-fly printed no summary (exit {proc.returncode})")
    s = json.loads(lines[0])
    total = steal1[1] - steal0[1]
    c, m = loop_figures(s, "controller_"), loop_figures(s, "sim_loop_")

    def met(x):
        return (
            x["deadline_misses"] == 0
            and x["jitter_p999_ms"] is not None
            and x["jitter_p999_ms"] <= TARGET_P999_MS
            and x["jitter_max_ms"] is not None
            and x["jitter_max_ms"] <= TARGET_MAX_MS
        )

    result = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "scenario": "case1",
        "rate_hz": args.rate,
        "fly_up": args.fly_up,
        "duration_s": args.duration_s,
        "flight_time_s": float(s.get("flight_time_s") or 0.0),
        "wall_time_s": wall,
        "ended": s.get("ended"),
        "tf_fly_exit": proc.returncode,
        "error": s.get("error"),
        "load_before": list(load_before),
        "load_after": list(load_after),
        "cpu_steal_share": (steal1[0] - steal0[0]) / total if total > 0 else None,
        "controller": c,
        "sim": m,
        "stale_events": s.get("stale_events"),
        "targets_met": {"controller": met(c), "sim": met(m)},
    }
    table = markdown(result)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "soak.json").write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
        (out / "soak.md").write_text(table, encoding="utf-8")
    if args.json:
        print(json.dumps(result))
    else:
        print(table)
    if proc.returncode != 0:
        print(
            f"soak_realtime: the flight failed (tf-fly exit {proc.returncode}): {s.get('error')}",
            file=sys.stderr,
        )
        sys.exit(1)


if __name__ == "__main__":
    main()
