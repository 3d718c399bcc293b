"""Tests of the ``tf-reference`` CLI (tf_core.cli.reference_cli), run as ``python -m`` in a subprocess."""

from __future__ import annotations

import json
import math
import os
import pathlib
import re
import struct
import subprocess
import sys

import numpy as np
import pytest

from tf_core.reference import ReferenceTable

REPO = pathlib.Path(__file__).resolve().parents[2]
L_FT = 1114.9**2 / 32.174
SUMMARY_KEYS = {
    "flight_time_s",
    "switch_points_ft",
    "final_mach",
    "alpha_range_deg",
    "max_dynamics_residual",
    "max_altitude_error_ft",
}


def _run(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "src" / "tf_core"), env.get("PYTHONPATH", "")]).rstrip(
        os.pathsep
    )
    env["MPLBACKEND"] = "Agg"
    return subprocess.run(
        [sys.executable, "-m", "tf_core.cli.reference_cli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=REPO,
    )


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "out"
    proc = _run("generate", "--out", str(out), "--json")
    return proc, out


def test_generate_json_prints_one_object_with_the_summary(generated):
    proc, _ = generated
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1  # one JSON object, nothing else on stdout
    summary = json.loads(lines[0])
    assert isinstance(summary, dict)
    assert SUMMARY_KEYS <= set(summary)
    # The numbers of issue 2 "What it must show" (measured: 70.178 s, 13,793.1 ft, 1.0, 0.04..4.10 deg,
    # 3.0e-10, 1.2e-12 ft).
    assert summary["flight_time_s"] == pytest.approx(70.0, rel=0.02)
    assert len(summary["switch_points_ft"]) == 1
    assert summary["switch_points_ft"][0] == pytest.approx(13_800.0, abs=300.0)
    assert abs(summary["final_mach"] - 1.0) <= 1e-6
    lo, hi = summary["alpha_range_deg"]
    assert -10.0 <= lo < hi <= 20.0
    assert summary["max_dynamics_residual"] <= 1e-8
    assert 0.0 <= summary["max_altitude_error_ft"] <= 1e-9


def test_generate_writes_table_equal_to_the_library_result(generated, reference_table):
    proc, out = generated
    assert proc.returncode == 0, proc.stderr
    table = ReferenceTable.load(out / "reference.csv")
    # Same inputs, same deterministic algorithm: the CLI's table is the library's, bit for bit.
    for name in ("X", "t_s", "h", "V", "gamma", "eta", "alpha", "dV", "dgamma"):
        assert np.array_equal(getattr(table, name), getattr(reference_table, name)), name
    summary = json.loads(proc.stdout)
    assert summary["flight_time_s"] == table.flight_time_s
    assert summary["switch_points_ft"] == pytest.approx([table.switch_points[0] * L_FT], rel=1e-15)
    assert json.loads((out / "summary.json").read_text()) == summary


def test_generate_writes_a_valid_png(generated):
    proc, out = generated
    assert proc.returncode == 0, proc.stderr
    data = (out / "reference.png").read_bytes()
    # PNG signature, then the IHDR chunk: length 13, type, width, height (big-endian).
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    length, kind, width, height = struct.unpack(">I4sII", data[8:24])
    assert (length, kind) == (13, b"IHDR")
    assert width >= 400 and height >= 300
    assert data[-12:] == b"\x00\x00\x00\x00IEND\xaeB`\x82"  # the fixed IEND chunk: file complete
    import matplotlib.image

    image = matplotlib.image.imread(out / "reference.png")
    assert image.shape[:2] == (height, width)
    assert float(np.ptp(image[..., :3])) > 0.5  # not a blank canvas


@pytest.mark.slow  # a second full generation in a subprocess (~3.7 s)
def test_generate_human_summary(tmp_path):
    proc = _run("generate", "--out", str(tmp_path / "h"))
    assert proc.returncode == 0, proc.stderr
    assert "flight time" in proc.stdout and "70.1" in proc.stdout
    assert (tmp_path / "h" / "reference.csv").is_file()


@pytest.mark.parametrize(
    ("flag", "file", "old", "new", "expected"),
    [
        pytest.param(
            "--aircraft",
            "aircraft.yaml",
            "weight_lbf: 34000.0",
            "weight_lbf: -1.0",
            r"weight_lbf: -1 is outside the allowed range \(0, 1e\+07\]",
            id="aircraft-range",
        ),
        pytest.param(
            "--reference",
            "reference.yaml",
            "phi: 0.5 ",
            "phi: 2.0 ",
            r"phi: 2 is outside the allowed range \(0, 1\)",
            id="reference-range",
        ),
        pytest.param(
            "--reference",
            "reference.yaml",
            "phi: 0.5 ",
            "phi: [0.5 ",
            r"line \d+: not valid YAML",
            id="reference-syntax",
        ),
    ],
)
def test_bad_config_exits_2_with_message_on_stderr(tmp_path, flag, file, old, new, expected):
    text = (REPO / "config" / file).read_text(encoding="utf-8")
    assert text.count(old) == 1
    bad = tmp_path / file
    bad.write_text(text.replace(old, new), encoding="utf-8")
    proc = _run("generate", "--out", str(tmp_path / "out"), "--json", flag, str(bad))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert re.search(r"^tf-reference: error: " + re.escape(str(bad)) + ": " + expected, proc.stderr, re.M)
    assert not (tmp_path / "out" / "reference.csv").exists()


def test_missing_subcommand_is_a_usage_error():
    proc = _run()
    assert proc.returncode == 2
    assert "usage: tf-reference" in proc.stderr


def test_summary_function_matches_table(reference_table, terrain, aircraft):
    # The in-process summary (what --json prints) against the table, without a subprocess.
    from tf_core.cli.reference_cli import summarize

    s = summarize(reference_table, terrain, aircraft, elapsed_s=0.0)
    assert s["final_mach"] == float(reference_table.V[-1])
    assert s["alpha_range_deg"] == pytest.approx(
        [math.degrees(reference_table.alpha.min()), math.degrees(reference_table.alpha.max())], rel=1e-15
    )
    assert s["rows"] == len(reference_table.X)
    assert s["max_dynamics_residual"] == reference_table.dynamics_residual(aircraft)
