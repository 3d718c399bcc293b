"""Where a lock-step control step's time goes (not a test): one ``tf-fly`` flight with per-step stamps.

Runs ``tf-fly --scenario case1`` (lock-step, 100 Hz, the arguments after ``--`` passed through) with
``TF_LOOP_TRACE`` set, so that the sim and the controller stamp every step on the shared monotonic
clock (``tf_ros.realtime.PeriodTrace``), then splits the round trip of each step into

* sim work: command taken -> plant stepped -> state published (plant step, encode, publish);
* hop to the controller: state published -> state taken by the controller (DDS, wake-up, take, decode,
  guards);
* controller work: state taken -> solved (law, fly-up) -> command published;
* hop back: command published -> command taken by the sim;

and prints the medians, 90th percentiles and the share of each, with the real-time factor::

    python benchmarks/profile_lockstep.py [--json] [-- --fly-up off ...]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HOP_STATE = "hop state -> controller (DDS, wake-up, take, decode, guards)"
HOP_COMMAND = "hop command -> sim (DDS, wake-up, take, decode, guards)"
SPIKE_NS = 300_000
"""A hop longer than this, ns, is counted as a spike (the node was in its executor, or off the CPU)."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    ap.add_argument("fly_args", nargs="*", help="after --: tf-fly arguments")
    args = ap.parse_args()
    exe = shutil.which("tf-fly")
    if exe is None:
        sys.exit("profile_lockstep: tf-fly is not on PATH; source scripts/env.sh first")
    trace = Path(tempfile.mkdtemp(prefix="tf-trace-"))
    env = {**os.environ, "TF_LOOP_TRACE": str(trace)}
    proc = subprocess.run(
        [exe, "--json", "--scenario", "case1", *args.fly_args], env=env, capture_output=True, text=True
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if not lines:
        sys.exit(f"profile_lockstep: tf-fly failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    summary = json.loads(lines[0])
    try:
        sim = np.load(trace / "tf_sim_node.npy")
        ctl = np.load(trace / "tf_controller_node.npy")
    except OSError as exc:
        sys.exit(f"profile_lockstep: no trace written ({exc})")
    finally:
        shutil.rmtree(trace, ignore_errors=True)
    # Columns: release (0 in lock-step), taken, worked, published, gc ns. Controller row j answers
    # state j; sim row j takes command j and publishes state j + 1 (state 0 is published untraced).
    n = min(len(sim), len(ctl)) - 1
    s_rx, s_step, s_pub, s_gc = sim[:n, 1], sim[:n, 2], sim[:n, 3], sim[:n, 4]
    c_rx, c_solve, c_pub, c_gc = ctl[1 : n + 1, 1], ctl[1 : n + 1, 2], ctl[1 : n + 1, 3], ctl[1 : n + 1, 4]
    c_rx0, c_pub0 = ctl[:n, 1], ctl[:n, 3]
    parts = {
        "sim plant step": s_step - s_rx,
        "sim encode+publish state": s_pub - s_step,
        HOP_STATE: c_rx - s_pub,
        "controller solve (law + fly-up)": c_solve - c_rx,
        "controller encode+publish command": c_pub - c_solve,
        HOP_COMMAND: s_rx[1:] - c_pub0[1:] if n > 1 else s_rx,
    }
    parts[HOP_COMMAND] = np.concatenate([parts[HOP_COMMAND], [0]])
    step = np.diff(s_rx)
    total = float(np.median(step))
    loop_s = float(step.sum()) / 1e9
    spikes = {}
    for name, hop in (("state -> controller", parts[HOP_STATE]), ("command -> sim", parts[HOP_COMMAND][:-1])):
        # A hop this long is a node that was elsewhere: in its executor, or off the CPU.
        big = hop > SPIKE_NS
        spikes[name] = {
            "count": int(big.sum()),
            "per_s": float(big.sum()) / loop_s,
            "excess_ms": float(np.sum(hop[big] - np.median(hop))) / 1e6,
        }
    out = {
        "real_time_factor": summary.get("real_time_factor"),
        "max_rel_diff_vs_core": summary.get("max_rel_diff_vs_core"),
        "steps": int(n),
        "step_median_us": total / 1e3,
        "step_p90_us": float(np.percentile(step, 90)) / 1e3,
        "parts_median_us": {k: float(np.median(v)) / 1e3 for k, v in parts.items()},
        "parts_p90_us": {k: float(np.percentile(v, 90)) / 1e3 for k, v in parts.items()},
        "gc_sim_total_ms": float(s_gc.sum()) / 1e6,
        "gc_controller_total_ms": float(c_gc.sum() + ctl[0, 4]) / 1e6,
        "controller_rx_to_rx_median_us": float(np.median(np.diff(c_rx0))) / 1e3,
        "load_average": list(os.getloadavg()),
        "step_mean_us": float(np.mean(step)) / 1e3,
        "loop_s": loop_s,
        "hop_spikes": spikes,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(
        f"lock-step case 1: real-time factor {out['real_time_factor']:.2f}x, {n} steps, one step "
        f"(command to command at the sim) median {out['step_median_us']:.0f} us, "
        f"p90 {out['step_p90_us']:.0f} us; "
        f"max rel. diff vs core {out['max_rel_diff_vs_core']}; load average {out['load_average'][0]:.2f}"
    )
    for k in parts:
        med, p90 = out["parts_median_us"][k], out["parts_p90_us"][k]
        print(f"  {k:62s} median {med:7.1f} us  p90 {p90:7.1f} us  ({100 * med / (total / 1e3):4.1f} %)")
    gc_s, gc_c = out["gc_sim_total_ms"], out["gc_controller_total_ms"]
    print(f"  gc inside the loop: sim {gc_s:.1f} ms, controller {gc_c:.1f} ms")
    print(f"  mean step {out['step_mean_us']:.0f} us over {loop_s:.2f} s of loop")
    for name, sp in spikes.items():
        print(
            f"  hops {name} over {SPIKE_NS / 1e3:.0f} us: {sp['count']} ({sp['per_s']:.1f}/s), "
            f"{sp['excess_ms']:.0f} ms over the hop's median"
        )


if __name__ == "__main__":
    main()
