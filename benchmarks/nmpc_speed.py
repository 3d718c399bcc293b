"""NMPC solve time, this tree against another (e.g. main's), in one run: median / p99 / max per solve.

Each tree flies the same flights (case 2, the first ``--seconds`` s, NMPC at 20 Hz, with and without
the clearance constraint) in its own interpreter (``--baseline-python``: another tree's venv python,
whose editable install imports that tree's tf_core), alternating A, B, A, B so that both see the same
host load. Solve time is :class:`tf_core.nmpc.NmpcController`'s own (wall time of a solve, building its
parameters and warm start included).

    python benchmarks/nmpc_speed.py --baseline-python ../other-tree/.venv/bin/python [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys
import numpy as np
from tf_core.config import load_aircraft, load_reference_problem, load_terrain
from tf_core.nmpc import NmpcController, NmpcParameters, NmpcProblem
from tf_core.reference import ReferenceGenerator
from tf_core.scenarios import load_scenario
from tf_core.simulation import simulate_sampled

seconds, jit = float(sys.argv[1]), sys.argv[2] == "1"
ac, terrain = load_aircraft(), load_terrain()
ref = ReferenceGenerator(ac, terrain, load_reference_problem()).generate()
sc = load_scenario("case2")
out = {}
for clr in (False, True):
    kw = {"jit": True} if jit else {}
    ctl = NmpcController(NmpcProblem(ac, NmpcParameters(clearance=clr, **kw), terrain), ref)
    log = simulate_sampled(sc.plant(ac), ctl, terrain, sc.initial_state(ref), 20.0, 50, True, seconds)
    out["nmpc+clr" if clr else "nmpc"] = {
        "times_s": ctl.solve_times_s, "h_end": float(log.arrays()["h"][-1]), "failures": ctl.failures,
        "iterations_mean": float(np.mean(ctl.iterations)),
    }
print(json.dumps(out))
"""


def main() -> int:
    import numpy as np

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-python", required=True, help="interpreter of the tree to compare with")
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds of case 2 per flight")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--jit", action="store_true", help="this tree with NmpcParameters(jit=True)")
    args = ap.parse_args()
    trees = {"baseline": (args.baseline_python, False), "this tree": (sys.executable, args.jit)}
    times: dict = {}
    ends: dict = {}
    for _ in range(args.rounds):
        for name, (exe, jit) in trees.items():
            cmd = [exe, "-c", CHILD, str(args.seconds), "1" if jit else "0"]
            res = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            for kind, r in res.items():
                times.setdefault((name, kind), []).extend(r["times_s"])
                ends[(name, kind)] = (r["h_end"], r["failures"], r["iterations_mean"])
    print(f"case 2, {args.seconds:g} s at 20 Hz, {args.rounds} rounds; load average {os.getloadavg()}")
    print(
        "| tree | NMPC | solves | median ms | p99 ms | max ms | mean iterations | h at the end | failures |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for (name, kind), t in times.items():
        t = np.asarray(t) * 1e3
        h, f, it = ends[(name, kind)]
        print(
            f"| {name} | {kind} | {t.size} | {np.median(t):.2f} | {np.percentile(t, 99):.2f} | "
            f"{t.max():.2f} | {it:.2f} | {h:.12f} | {f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
