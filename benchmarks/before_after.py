"""Benchmark (not a test): the existing benchmarks on a base commit and on this checkout, alternately.

Builds a git worktree of ``--base`` (default 0906d97, the commit before the #9 restructuring) in a
temporary directory and runs the chosen benchmarks on it and on this checkout (its working tree, as
installed in the current ``.venv``), base and head alternately for ``--rounds`` rounds in one run, so
that a shared host's changing load falls on both sides alike (the side that goes first alternates
too). Prints, per figure, the base median, the head median and head / base (every figure is a time:
above 1 is slower), with the range of each side, the load average seen at each run and the CPU time
the hypervisor gave to other guests (steal, /proc/stat) over each side's runs.

The base runs in the current ``.venv``: every ``src/*`` package is installed there in editable mode
(a ``.pth`` path, or setuptools' finder, both searched after ``PYTHONPATH``), so putting the base's
``src/<pkg>`` directories first on ``PYTHONPATH`` makes the base's code the one imported, in the
benchmark's process and in every process it starts (node executables, ``python -m``). Each side's
imported module files are printed before the first round, and the run stops if one is not from that
side's tree. Each side runs its own copy of a benchmark script; a script the base does not have
(``bench_wire.py``) runs from this checkout against the base's code, and the table says so.

    python benchmarks/before_after.py [--base REV] [--rounds 3] [--only NAME ...] [--skip NAME ...]
    python benchmarks/before_after.py --list

Run it in the environment of ``scripts/env.sh`` (``tf-fly``, ``tf-bag``, ROS_DOMAIN_ID). Timing
figures on a shared 2-core host move by several per cent between runs; read a ratio within the two
sides' ranges as no difference.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hostload import cpu_times, steal_share  # benchmarks/hostload.py, beside this script

REPO = Path(__file__).resolve().parents[1]
DEFAULT_BASE = "0906d97"
SAMPLE_BAG = Path("bags") / "case1_50hz" / "bag"
PROBE_MODULES = ("tf_core", "tf_ros", "tf_bag", "tf_bringup", "tf_controller_node", "tf_sim_node")


@dataclass(frozen=True)
class Metric:
    """One figure a benchmark prints: ``pattern``'s first group (a number) times ``scale``."""

    label: str
    unit: str
    pattern: str | None = None
    scale: float = 1.0
    json_key: str | None = None
    """Read from the last JSON object line of the output instead of a pattern."""
    wall: bool = False
    """The benchmark process's own wall time (start-up included), measured here."""


@dataclass(frozen=True)
class Bench:
    name: str
    argv: Callable[[Path, Path], list[str]]
    """(side's tree, this checkout) -> command line; a script path is resolved by :func:`script`."""
    metrics: tuple[Metric, ...]
    about: str
    timeout_s: float = 900.0


def script(name: str) -> Callable[[Path, Path], list[str]]:
    def argv(tree: Path, repo: Path, *extra: str) -> list[str]:
        path = tree / "benchmarks" / name
        if not path.is_file():
            path = repo / "benchmarks" / name
        return [sys.executable, str(path), *extra]

    return argv


def _with(base: Callable[..., list[str]], *extra: str) -> Callable[[Path, Path], list[str]]:
    return lambda tree, repo: base(tree, repo, *extra)


NUM = r"([0-9]+(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?)"

BENCHES: dict[str, Bench] = {
    b.name: b
    for b in (
        Bench(
            "controller",
            _with(script("bench_controller.py"), "--repeat", "1"),
            (
                Metric("paper-mode case 1", "s", rf"paper-mode case 1: {NUM} s"),
                Metric("one control solve (median)", "us", rf"one control solve: median {NUM} us"),
            ),
            "bench_controller.py --repeat 1",
        ),
        Bench(
            "reference",
            _with(script("bench_reference.py"), "--repeat", "1"),
            (Metric("reference generation", "s", rf"median\s+{NUM} s"),),
            "bench_reference.py --repeat 1",
        ),
        Bench(
            "campaign",
            _with(
                script("bench_campaign.py"),
                *("--flights", "200", "--batch", "200", "--scalar-flights", "1"),
                *("--workers", "0", "--max-time", "10"),
            ),
            (
                Metric("campaign scalar, per flight-step", "us", rf"scalar simulate_sampled:\s+{NUM} us"),
                Metric(
                    "campaign batched 200, per flight-step", "us", rf"batched \(\d+ flights\):\s+{NUM} us"
                ),
            ),
            "bench_campaign.py --flights 200 --batch 200 --scalar-flights 1 --workers 0 --max-time 10",
        ),
        Bench(
            "fly_up",
            _with(script("bench_fly_up.py"), "--part", "core", "batch", "--core-seconds", "10"),
            (
                Metric(
                    "fly-up core case1, solve+monitor (median)",
                    "ms",
                    rf"core case1 .*\n(?:.*\n)*?\s+fly-up, fast path\s+{NUM} /",
                ),
                Metric(
                    "fly-up core case2, solve+monitor (median)",
                    "ms",
                    rf"core case2 .*\n(?:.*\n)*?\s+fly-up, fast path\s+{NUM} /",
                ),
                Metric("batch 25 x 3 s, law alone", "us", rf"law alone\s*:\s+{NUM} us per flight-step"),
                Metric("batch 25 x 3 s, fly-up fast", "us", rf"fly-up, fast\s*:\s+{NUM} us per flight-step"),
                Metric(
                    "batch 25 x 3 s, fly-up generic", "us", rf"fly-up, generic\s*:\s+{NUM} us per flight-step"
                ),
            ),
            "bench_fly_up.py --part core batch --core-seconds 10",
        ),
        Bench(
            "wire",
            _with(script("bench_wire.py"), "--number", "5000"),
            (
                Metric("wire encode state", "us", rf"encode state\s+wire\s+{NUM} us"),
                Metric("wire decode state", "us", rf"decode state\s+wire\s+{NUM} us"),
                Metric("wire encode command", "us", rf"encode command\s+wire\s+{NUM} us"),
                Metric("wire decode command", "us", rf"decode command\s+wire\s+{NUM} us"),
            ),
            "bench_wire.py --number 5000",
        ),
        Bench(
            "bag_report",
            lambda tree, repo: script("bench_bag_report.py")(tree, repo, "--bag", str(repo / SAMPLE_BAG)),
            (
                Metric("tf-bag report metrics, sample bag", "s", rf"metrics \(--json\): {NUM} s"),
                Metric("tf-bag report with figures", "s", rf"with figures \(--out\): {NUM} s"),
            ),
            f"bench_bag_report.py --bag {SAMPLE_BAG}",
        ),
        Bench(
            "regress",
            lambda tree, repo: ["tf-bag", "regress", str(repo / SAMPLE_BAG), "--json"],
            (
                Metric("tf-bag regress, process wall", "s", wall=True),
                Metric("tf-bag regress, wall_time_s", "s", json_key="wall_time_s"),
            ),
            f"tf-bag regress {SAMPLE_BAG} --json",
        ),
        Bench(
            "lockstep",
            lambda tree, repo: [
                "tf-fly",
                "--scenario",
                "case1",
                "--mode",
                "lockstep",
                "--rate",
                "100",
                "--json",
            ],
            (
                Metric("tf-fly lock-step case 1, process wall", "s", wall=True),
                Metric("tf-fly lock-step case 1, flight wall", "s", json_key="flight_wall_time_s"),
            ),
            "tf-fly --scenario case1 --mode lockstep --rate 100 --json",
        ),
    )
}


def parse(bench: Bench, out: str, wall_s: float) -> dict[str, float]:
    """The figures of one run's output; raises ValueError naming the figure that is missing."""
    values: dict[str, float] = {}
    obj = None
    for metric in bench.metrics:
        if metric.wall:
            values[metric.label] = wall_s
        elif metric.json_key is not None:
            if obj is None:
                lines = [ln for ln in out.splitlines() if ln.startswith("{")]
                if not lines:
                    raise ValueError(f"{bench.name}: no JSON object in the output")
                obj = json.loads(lines[-1])
            if metric.json_key not in obj:
                raise ValueError(f"{bench.name}: no {metric.json_key!r} in the JSON output")
            values[metric.label] = float(obj[metric.json_key]) * metric.scale
        else:
            m = re.search(metric.pattern, out)
            if m is None:
                raise ValueError(f"{bench.name}: no {metric.label!r} ({metric.pattern!r}) in the output")
            values[metric.label] = float(m.group(1)) * metric.scale
    return values


@dataclass
class Side:
    label: str
    tree: Path
    env: dict[str, str]
    runs: dict[str, list[float]] = field(default_factory=dict)
    steal: int = 0
    total: int = 0
    loads: list[float] = field(default_factory=list)

    def steal_share(self) -> float | None:
        return self.steal / self.total if self.total else None


def base_env(tree: Path) -> dict[str, str]:
    """This environment with the base's src/* packages first on PYTHONPATH."""
    dirs = [
        str(d)
        for d in sorted((tree / "src").iterdir())
        if (d / "setup.py").is_file() or (d / "setup.cfg").is_file()
    ]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([*dirs, *filter(None, [env.get("PYTHONPATH")])])
    env["TF_ROOT"] = str(tree)
    return env


def probe(side: Side) -> list[str]:
    """Where each package is imported from on this side; raises SystemExit if one is not in its tree."""
    code = (
        "import importlib, json, sys\n"
        "print(json.dumps({m: importlib.import_module(m).__file__ for m in sys.argv[1:]}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, *PROBE_MODULES],
        env=side.env,
        capture_output=True,
        text=True,
        check=True,
        cwd=side.tree,
    )
    files = json.loads(out.stdout)
    lines, tree = [], side.tree.resolve()
    for mod, path in files.items():
        inside = Path(path).resolve().is_relative_to(tree)
        lines.append(f"  {side.label}: {mod:20s} {path}")
        if not inside:
            raise SystemExit(
                f"before_after: on the {side.label} side {mod} is imported from {path}, not from {tree}"
            )
    return lines


def run_one(bench: Bench, side: Side, repo: Path) -> dict[str, float]:
    argv = bench.argv(side.tree, repo)
    if argv[0] != sys.executable:
        exe = shutil.which(argv[0], path=side.env.get("PATH"))
        if exe is None:
            raise SystemExit(f"before_after: {argv[0]} is not on PATH; source scripts/env.sh first")
        argv = [exe, *argv[1:]]
    side.loads.append(os.getloadavg()[0])
    s0, t0_j = cpu_times()
    t0 = time.perf_counter()
    proc = subprocess.run(
        argv,
        env=side.env,
        cwd=side.tree,
        capture_output=True,
        text=True,
        timeout=bench.timeout_s,
        check=False,
    )
    wall = time.perf_counter() - t0
    s1, t1_j = cpu_times()
    side.steal += s1 - s0
    side.total += t1_j - t0_j
    if proc.returncode != 0:
        raise RuntimeError(
            f"{bench.name} on {side.label} exited {proc.returncode}: {' '.join(argv)}\n{proc.stderr[-3000:]}"
        )
    return parse(bench, proc.stdout + "\n" + proc.stderr, wall)


def table(benches: list[Bench], base: Side, head: Side) -> str:
    """The before/after table (markdown) of the figures both sides have."""
    rows = [
        "| benchmark | figure | base median | head median | head/base | base range | head range | n |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for bench in benches:
        for metric in bench.metrics:
            b, h = base.runs.get(metric.label, []), head.runs.get(metric.label, [])
            if not b or not h:
                continue
            mb, mh = statistics.median(b), statistics.median(h)
            ratio = mh / mb if mb else float("nan")
            rows.append(
                f"| {bench.name} | {metric.label} | {_fmt(mb)} {metric.unit} | {_fmt(mh)} {metric.unit} | "
                f"{ratio:.3f} | {_fmt(min(b))}-{_fmt(max(b))} | {_fmt(min(h))}-{_fmt(max(h))} | "
                f"{min(len(b), len(h))} |"
            )
    return "\n".join(rows)


def _fmt(v: float) -> str:
    return f"{v:.3g}" if abs(v) < 100 else f"{v:.0f}"


def _share(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def load_line(side: Side) -> str:
    ld = side.loads
    if not ld:
        return f"{side.label}: no runs"
    return (
        f"{side.label}: 1-min load average at the runs' starts {min(ld):.2f}-{max(ld):.2f} "
        f"(median {statistics.median(ld):.2f}), CPU steal {_share(side.steal_share())}"
    )


def worktree(rev: str, parent: Path) -> Path:
    path = parent / "base"
    subprocess.run(
        ["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(path), rev],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    # Compile it now, so that no base run pays for writing its .pyc files (this checkout's exist).
    subprocess.run(
        [sys.executable, "-m", "compileall", "-q", str(path / "src"), str(path / "benchmarks")],
        check=False,
        stdout=subprocess.DEVNULL,
    )
    return path


def describe(repo: Path, rev: str = "HEAD") -> str:
    out = subprocess.run(
        ["git", "-C", str(repo), "log", "-1", "--format=%h %s", rev],
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.strip()[:90]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", default=DEFAULT_BASE, help=f"base commit (default {DEFAULT_BASE})")
    p.add_argument("--rounds", type=int, default=3, help="base/head pairs of each benchmark (default 3)")
    p.add_argument("--only", nargs="+", choices=sorted(BENCHES), help="run these benchmarks only")
    p.add_argument("--skip", nargs="+", choices=sorted(BENCHES), default=[], help="leave these out")
    p.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    p.add_argument("--json", type=Path, help="also write every run's figures to this JSON file")
    args = p.parse_args(argv)
    if args.list:
        for b in BENCHES.values():
            print(f"{b.name:12s} {b.about}")
        return 0
    if args.rounds < 1:
        p.error(f"--rounds {args.rounds}: allowed range [1, inf)")
    names = [n for n in (args.only or BENCHES) if n not in args.skip]
    benches = [BENCHES[n] for n in names]
    from tqdm import tqdm

    with tempfile.TemporaryDirectory(prefix="tf-before-after-") as tmp:
        base_tree = worktree(args.base, Path(tmp))
        try:
            base = Side("base", base_tree, base_env(base_tree))
            head = Side("head", REPO, dict(os.environ))
            dirty = subprocess.run(
                ["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                check=True,
            ).stdout.strip()
            print(f"base: {describe(REPO, args.base)} (worktree {base_tree})")
            print(f"head: {describe(REPO)}{' + uncommitted changes' if dirty else ''} ({REPO})")
            print("imported from:")
            for line in probe(base) + probe(head):
                print(line)
            for b in benches:
                cmd = b.argv(base_tree, REPO)
                if cmd[0] == sys.executable and not Path(cmd[1]).is_relative_to(base_tree):
                    print(f"note: the base has no {Path(cmd[1]).name}: it runs this checkout's copy")
            print(
                f"load average at the start: {' '.join(f'{v:.2f}' for v in os.getloadavg())}; "
                f"{os.cpu_count()} CPUs"
            )
            steal0 = cpu_times()
            t_start = time.perf_counter()
            with tqdm(total=2 * args.rounds * len(benches), unit="run", file=sys.stderr) as bar:
                for r in range(args.rounds):
                    for i, bench in enumerate(benches):
                        order = (base, head) if (r + i) % 2 == 0 else (head, base)
                        for side in order:
                            bar.set_description(f"round {r + 1}/{args.rounds} {bench.name} {side.label}")
                            values = run_one(bench, side, REPO)
                            for k, v in values.items():
                                side.runs.setdefault(k, []).append(v)
                            bar.write(
                                f"round {r + 1} {bench.name:10s} {side.label}: "
                                + ", ".join(f"{k} {_fmt(v)}" for k, v in values.items())
                            )
                            bar.update()
            steal1 = cpu_times()
        finally:
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "remove", "--force", str(base_tree)],
                check=False,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], check=False)
    print()
    print(
        f"{args.rounds} round(s), base and head alternately, {time.perf_counter() - t_start:.0f} s; "
        f"load average at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}; CPU steal over the run "
        f"{_share(steal_share(steal0, steal1))}"
    )
    print(load_line(base))
    print(load_line(head))
    print()
    print(table(benches, base, head))
    if args.json:
        args.json.write_text(
            json.dumps(
                {"base": args.base, "rounds": args.rounds, "base_runs": base.runs, "head_runs": head.runs},
                indent=1,
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
