"""``tf-paper``: reproduce the numerical experiments of Sec. IV in paper mode.

    tf-paper --out DIR [--json] [--scenario NAME ...] [--aircraft FILE] [--terrain FILE] [--reference FILE]
             [--flight-file FILE] [--overlay FILE] [--law predictive|nmpc [--nmpc-rate HZ] [--nmpc-clearance]]

runs the scenarios (default: all six of Sec. IV), and writes into DIR the PNG figures matching
Figs. 1-9, ``report.md`` (tables beside the paper's values, and every difference explained) and
``summary.json``. ``--law nmpc`` flies the same scenarios with the NMPC peer (:mod:`tf_core.nmpc`) in
sampled mode instead of the paper's law in paper mode, reported the same way (plus its solve times).
Progress goes to stderr; with ``--json`` stdout carries one JSON object keyed by scenario and nothing
else. Exit code 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from ..errors import TfCoreError
from ..flight_files import resolve
from ..paper import PAPER_SCENARIOS, run_scenarios, summary, write_outputs
from ..parameters import NMPC, RUN, SIMULATION, Law
from ..reference import ReferenceGenerator
from ..scenarios import list_scenarios

RATE = SIMULATION["rate_hz"]
MARGIN = NMPC["clearance_margin_ft"]


class _Progress:
    """One status line per scenario on stderr: rewritten in place on a terminal, every 25 % otherwise."""

    def __init__(self, names, stream=None) -> None:
        self.names = list(names)
        self.stream = sys.stderr if stream is None else stream  # looked up now: tests swap sys.stderr
        self.tty = self.stream.isatty()
        self.last: tuple[int, int] = (-1, -1)
        self.t0 = time.perf_counter()

    def __call__(self, name: str, index: int, fraction: float) -> None:
        pct = int(100 * fraction)
        step = pct if self.tty else pct // 25 * 25
        if (index, step) == self.last:
            return
        self.last = (index, step)
        text = (
            f"[{index + 1}/{len(self.names)}] {name:<12} {step:3d}%  ({time.perf_counter() - self.t0:5.1f} s)"
        )
        if self.tty:
            self.stream.write("\r" + text + ("\n" if pct >= 100 else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    names = args.scenario or list(PAPER_SCENARIOS)
    # The controller's options first, so a bad combination costs nothing and prints one line.
    law = {}
    if args.law == Law.NMPC:
        from ..nmpc import NmpcParameters

        if args.overlay:
            raise TfCoreError("--overlay: sets the paper's law's weights; not with --law nmpc")
        if args.nmpc_rate is not None:
            SIMULATION["rate_hz"].check_option("--nmpc-rate", args.nmpc_rate)
        nmpc = NmpcParameters(clearance=args.nmpc_clearance)
        law = {"law": Law.NMPC.value, "nmpc": nmpc, "nmpc_rate_hz": args.nmpc_rate}
    elif args.nmpc_clearance or args.nmpc_rate is not None:
        raise TfCoreError("--nmpc-rate / --nmpc-clearance: only with --law nmpc")
    known = list_scenarios()
    for n in names:
        if n not in known:
            raise TfCoreError(f"--scenario {n!r}: unknown; choose from {', '.join(known)}")
    from ..outdir import prepare_out_dir

    prepare_out_dir(args.out)
    files = resolve(
        None, args.flight_file, aircraft=args.aircraft, terrain=args.terrain, reference=args.reference
    )
    aircraft, terrain, problem = files.load()
    print("tf-paper: generating the reference trajectory ...", file=sys.stderr)
    reference = ReferenceGenerator(aircraft, terrain, problem).generate()
    scenarios = names
    if args.overlay:
        from ..overlay import apply_overlay, load_overlay
        from ..scenarios import load_scenario

        scenarios = [apply_overlay(load_scenario(n), load_overlay(args.overlay, n)) for n in names]
    runs = run_scenarios(scenarios, aircraft, terrain, reference, _Progress(names), **law)
    print("tf-paper: writing figures and report ...", file=sys.stderr)
    paths = write_outputs(runs, reference, terrain, aircraft, Path(args.out))
    result = summary(runs)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{'scenario':<12} {'dy_f ft':>10} {'dv_f ft/s':>10} {'dgam_f deg':>11} {'min dh ft':>10} "
            f"{'clear ft':>9} {'1-iter':>7} {'max it':>6}  crashed"
        )
        for n, e in result.items():

            def f(v, spec):
                return format(v, spec) if v is not None else "-"

            print(
                f"{n:<12} {f(e['dy_f_ft'], '10.3g')} {f(e['dv_f_fps'], '10.3g')} "
                f"{f(e['dgamma_f_deg'], '11.2g')} {e['min_dh_ft']:10.1f} {e['min_ground_clearance_ft']:9.1f} "
                f"{e['fp_one_iteration_share']:7.1%} "
                f"{e['fp_max_iterations']:6d}  {e['crashed']}"
            )
        print(f"report: {paths['report']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tf-paper", description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output directory (created if missing)")
    parser.add_argument("--json", action="store_true", help="print one JSON object keyed by scenario")
    parser.add_argument(
        "--scenario",
        action="extend",
        nargs="+",
        metavar="NAME",
        help=f"scenarios to run (one or more, repeatable; default: all of {', '.join(PAPER_SCENARIOS)})",
    )
    parser.add_argument("--aircraft", help="aircraft YAML (default config/aircraft.yaml)")
    parser.add_argument("--terrain", help="terrain YAML (default config/terrain.yaml)")
    parser.add_argument("--reference", help="reference problem YAML (default config/reference.yaml)")
    parser.add_argument(
        "--flight-file",
        dest="flight_file",
        help="flight file naming aircraft, terrain and reference (see tf-fly)",
    )
    parser.add_argument(
        "--overlay",
        help="scenario overlay YAML (e.g. tf-tune's tuned.yaml): controller weights for every scenario "
        "(a scenario named under its scenarios: gets its own)",
    )
    parser.add_argument(
        "--law",
        choices=RUN["law"].choices,
        default=RUN["law"].default,
        help="the paper's law in paper mode (default) or the NMPC peer in sampled mode",
    )
    parser.add_argument(
        "--nmpc-rate",
        type=float,
        default=None,
        metavar="HZ",
        help=f"--law nmpc: control rate, {RATE.range()} {RATE.unit} (default the scenario's, "
        f"{RATE.default:g}; the plant step stays)",
    )
    parser.add_argument(
        "--nmpc-clearance",
        action="store_true",
        help=f"--law nmpc: impose h >= ground + {MARGIN.default:g} {MARGIN.unit} over the horizon",
    )
    args = parser.parse_args(argv)
    try:
        return run(args)
    except (TfCoreError, ValueError) as exc:
        print(f"tf-paper: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
