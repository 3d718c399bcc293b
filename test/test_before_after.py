"""benchmarks/before_after.py: its parsing and table (no timing is asserted: it is a benchmark).

The figures are read from the benchmarks' real output lines (the formats of the scripts in
benchmarks/), and one real run of the cheapest benchmark, HEAD against this checkout for one round,
checks that the base side imports the base worktree's code and that the table comes out.
"""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


sys.path.insert(0, str(REPO / "benchmarks"))  # before_after imports its sibling hostload.py


def _module():
    spec = importlib.util.spec_from_file_location("before_after", REPO / "benchmarks" / "before_after.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["before_after"] = mod
    spec.loader.exec_module(mod)
    return mod


ba = _module()

OUTPUTS = {
    "controller": (
        "paper-mode case 1: 2.893 s for 16826 RK4 steps and 67305 solves (best of 1); "
        "target 2.0 s -> ratio 1.45\n"
        "one control solve: median 21.87 us over 50481 solves; target 20 us -> ratio 1.09\n",
        {"paper-mode case 1": 2.893, "one control solve (median)": 21.87},
    ),
    "reference": (
        "reference generation (default data, 1403 rows, flight time 70.180 s)\n"
        "  runs      1.305 s\n"
        "  median    1.305 s   target 2.0 s   ratio 0.65 (meets the target)\n",
        {"reference generation": 1.305},
    ),
    "campaign": (
        "host: 2 cores, load average 2.5\n"
        "scalar simulate_sampled:    374.2 us per flight-step (1 flights, 1001 steps, 0.4 s CPU) "
        "-> 0.267 flights/s/core\n"
        "batched (200 flights):       46.1 us per flight-step (200200 steps, 9.2 s CPU) "
        "-> 2.166 flights/s/core\n",
        {"campaign scalar, per flight-step": 374.2, "campaign batched 200, per flight-step": 46.1},
    ),
    "fly_up": (
        "load average before: (2.5, 2.0, 1.7)\n"
        "core case1 (10 s at 100 Hz), solve + monitor per period, ms (median / max):\n"
        "  fly-up, fast path        0.259 /   3.000  (1000 periods)\n"
        "  fly-up, generic path     0.700 /   4.000  (1000 periods)\n"
        "  law alone                0.030 /   1.000  (1000 periods)\n"
        "  fast/generic median ratio 0.37; fast/law-alone median ratio 8.6; "
        "commands of the two paths identical: True\n"
        "core case2 (10 s at 100 Hz), solve + monitor per period, ms (median / max):\n"
        "  fly-up, fast path        1.180 /   9.000  (1000 periods)\n"
        "  fly-up, generic path     2.000 /   9.500  (1000 periods)\n"
        "  law alone                0.040 /   1.000  (1000 periods)\n"
        "batch 25 flights x 3 s, law alone       :    402.0 us per flight-step, fly-ups 0\n"
        "batch 25 flights x 3 s, fly-up, fast    :   1530.0 us per flight-step, fly-ups 14\n"
        "batch 25 flights x 3 s, fly-up, generic :   1624.0 us per flight-step, fly-ups 14\n",
        {
            "fly-up core case1, solve+monitor (median)": 0.259,
            "fly-up core case2, solve+monitor (median)": 1.18,
            "batch 25 x 3 s, law alone": 402.0,
            "batch 25 x 3 s, fly-up fast": 1530.0,
            "batch 25 x 3 s, fly-up generic": 1624.0,
        },
    ),
    "wire": (
        "encode state    wire   2.39 us   rosbags  60.00 us   rosbags/wire  25.1x   rclpy  110.0 us (46x)\n"
        "decode state    wire  11.00 us   rosbags  40.00 us   rosbags/wire   3.6x   rclpy  300.0 us (27x)\n"
        "encode command  wire   0.59 us   rosbags  20.00 us   rosbags/wire  33.9x\n"
        "decode command  wire  10.50 us   rosbags  30.00 us   rosbags/wire   2.9x\n",
        {
            "wire encode state": 2.39,
            "wire decode state": 11.0,
            "wire encode command": 0.59,
            "wire decode command": 10.5,
        },
    ),
    "bag_report": (
        "bag bags/case1_50hz/bag: 3500 states over 70.2 s of flight\n"
        "tf-bag report, metrics (--json): 0.92 s; target 2.0 s -> ratio 0.46\n"
        "tf-bag report, with figures (--out): 1.84 s; target 2.0 s -> ratio 0.92\n",
        {"tf-bag report metrics, sample bag": 0.92, "tf-bag report with figures": 1.84},
    ),
    "regress": (
        'warning line\n{"bag": "b", "identical": true, "wall_time_s": 10.25}\n',
        {"tf-bag regress, process wall": 12.5, "tf-bag regress, wall_time_s": 10.25},
    ),
    "lockstep": (
        '{"real_time_factor": 4.2, "flight_wall_time_s": 16.5}\n',
        {"tf-fly lock-step case 1, process wall": 12.5, "tf-fly lock-step case 1, flight wall": 16.5},
    ),
}


def test_every_benchmark_has_a_sample_output():
    assert set(OUTPUTS) == set(ba.BENCHES)


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_figures_are_read_from_each_benchmarks_output(name):
    out, want = OUTPUTS[name]
    assert ba.parse(ba.BENCHES[name], out, 12.5) == pytest.approx(want, rel=0, abs=0)


def test_a_missing_figure_is_an_error_naming_it():
    with pytest.raises(ValueError, match="paper-mode case 1"):
        ba.parse(ba.BENCHES["controller"], "one control solve: median 21.87 us\n", 1.0)
    with pytest.raises(ValueError, match="no JSON object"):
        ba.parse(ba.BENCHES["regress"], "Traceback ...\n", 1.0)


def test_table_gives_medians_ratio_and_ranges():
    base = ba.Side("base", REPO, {}, runs={"reference generation": [2.0, 1.0, 3.0]})
    head = ba.Side("head", REPO, {}, runs={"reference generation": [2.2, 2.4, 1.8]})
    text = ba.table([ba.BENCHES["reference"]], base, head)
    row = next(line for line in text.splitlines() if "reference generation" in line)
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["reference", "reference generation", "2 s", "2.2 s", "1.100", "1-3", "1.8-2.4", "3"]


def test_steal_share_and_load_line():
    side = ba.Side("base", REPO, {}, steal=5, total=200, loads=[1.0, 3.0, 2.0])
    assert side.steal_share() == 0.025
    assert ba.load_line(side) == (
        "base: 1-min load average at the runs' starts 1.00-3.00 (median 2.00), CPU steal 2.5 %"
    )


def test_one_round_of_head_against_this_checkout_imports_the_base_worktree(tmp_path):
    out_json = tmp_path / "runs.json"
    proc = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "before_after.py"), "--base", "HEAD"]
        + ["--only", "reference", "--rounds", "1", "--json", str(out_json)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    base_core = re.search(r"^  base: tf_core\s+(\S+)$", proc.stdout, re.MULTILINE)
    head_core = re.search(r"^  head: tf_core\s+(\S+)$", proc.stdout, re.MULTILINE)
    assert base_core and head_core, proc.stdout
    base_file, head_file = Path(base_core.group(1)), Path(head_core.group(1))
    assert "tf-before-after-" in str(base_file) and base_file.name == "__init__.py"
    assert head_file == REPO / "src" / "tf_core" / "tf_core" / "__init__.py"
    row = next(line for line in proc.stdout.splitlines() if line.startswith("| reference |"))
    ratio = float(row.split("|")[5])
    assert ratio > 0.0
    assert "CPU steal" in proc.stdout
    # The worktree is gone afterwards.
    listed = subprocess.run(["git", "-C", str(REPO), "worktree", "list"], capture_output=True, text=True)
    assert str(base_file.parents[3]) not in listed.stdout
    assert not base_file.exists()
