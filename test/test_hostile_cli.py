"""Careless command lines and files (issue 10): every one is refused with one line naming the option
or file and exit status 2, before any work is done, and nothing of an earlier run is overwritten."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tf_core.config import config_dir, load_aircraft, parse_yaml
from tf_core.errors import ConfigError, InputError

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "case1_50hz" / "bag"


def _run(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout)


def _one_line_usage_error(proc: subprocess.CompletedProcess, *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip() and not line.startswith("[ERROR]")]
    assert len(lines) == 1, lines
    for needle in needles:
        assert needle in lines[0], lines[0]


def test_duplicate_yaml_keys_are_refused_with_the_line():
    with pytest.raises(ConfigError, match="line 3: key 'a' given twice \\(first on line 1\\)"):
        parse_yaml("a: 1\nb: 2\na: 3\n", "f.yaml")


def test_a_400_digit_integer_names_the_file_and_field(tmp_path):
    text = (config_dir() / "aircraft.yaml").read_text()
    lines = [ln for ln in text.splitlines() if ln.startswith("weight_lbf:")]
    assert lines
    bad = tmp_path / "aircraft.yaml"
    bad.write_text(text.replace(lines[0], "weight_lbf: " + "9" * 400))
    with pytest.raises(ConfigError, match=f"{bad}: weight_lbf: integer of .* bits is too large"):
        load_aircraft(bad)


def test_a_binary_config_file_names_the_file(tmp_path):
    binary = tmp_path / "scenario.yaml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(ConfigError, match="not a YAML text file"):
        load_aircraft(binary)
    _one_line_usage_error(_run(shutil.which("tf-fly"), "--scenario", str(binary)), str(binary))
    from tf_core.reference import ReferenceTable

    with pytest.raises(InputError, match="not a text file"):
        ReferenceTable.load(binary)


def test_a_reference_step_too_fine_for_memory_is_refused_before_generating():
    from tf_core.config import load_reference_problem, load_terrain
    from tf_core.reference import ReferenceGenerator, ReferenceProblem

    problem = ReferenceProblem(**{**load_reference_problem().__dict__, "step": 1e-6})
    with pytest.raises(InputError, match="reference step = 1e-06: .* GB of memory .* allowed range"):
        ReferenceGenerator(load_aircraft(), load_terrain(), problem)


@pytest.mark.parametrize(
    "argv",
    [
        ("tf-reference", "generate", "--out", "{file}"),
        ("tf-paper", "--scenario", "nominal", "--out", "{file}"),
        ("tf-bag", "report", str(BAG), "--out", "{file}"),
        ("tf-fly", "--no-record", "--out", "{file}"),
    ],
)
def test_out_naming_a_file_is_refused_before_any_work(tmp_path, argv):
    file = tmp_path / "a_file"
    file.write_text("keep")
    proc = _run(shutil.which(argv[0]), *(a.replace("{file}", str(file)) for a in argv[1:]))
    _one_line_usage_error(proc, str(file), "not a directory")
    assert file.read_text() == "keep"


def test_tf_fly_never_overwrites_another_flights_summary(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    proc = _run(shutil.which("tf-fly"), "--no-record", "--out", str(tmp_path))
    _one_line_usage_error(proc, "summary.json exists")
    assert (tmp_path / "summary.json").read_text() == "{}"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--timeout", "nan"), "--timeout nan: allowed range [1, 86400] s"),
        (("--timeout", "0"), "--timeout 0.0: allowed range"),
        (("--max-flight-time", "0"), "--max-flight-time 0.0: allowed range (0, 3600] s"),
        (("--max-flight-time", "inf"), "--max-flight-time inf"),
        (("--rate", "nan"), "--rate nan"),
    ],
)
def test_tf_fly_refuses_bad_numbers_before_launching(args, needle):
    _one_line_usage_error(_run(shutil.which("tf-fly"), *args), needle)


def test_tf_fly_refuses_a_bogus_log_level():
    proc = _run(shutil.which("tf-fly"), "--log-level", "bogus")
    assert (
        proc.returncode == 2 and "invalid choice: 'bogus'" in proc.stderr and "Traceback" not in proc.stderr
    )


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("play", str(BAG), "--clock", "1e-300"), "--clock 1e-300: allowed range"),
        (("play", str(BAG), "--start-offset", "1e300"), "--start-offset 1e+300: allowed range"),
        (("play", str(BAG), "--rate", "0"), "--rate 0.0: allowed range"),
        (("play", str(BAG), "--remap", "a:=bad//name"), "'bad//name' is not a valid ROS topic name"),
        (("record", "--out", "{tmp}/r", "--topics", "/a", "--duration", "nan"), "--duration nan"),
        (("record", "--out", "{tmp}/r", "--topics", "/a", "--duration", "inf"), "--duration inf"),
        (("record", "--out", "{tmp}/r", "--topics", "bad//topic"), "'bad//topic' is not a valid ROS topic"),
    ],
)
def test_tf_bag_refuses_bad_play_and_record_arguments(tmp_path, args, needle):
    proc = _run(sys.executable, "-m", "tf_bag.cli", *(a.replace("{tmp}", str(tmp_path)) for a in args))
    _one_line_usage_error(proc, needle)
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("content", [b"garbage: [\n", b"\x00\xff\xfe"])
def test_a_node_with_a_bad_params_file_exits_2_with_one_line(tmp_path, content):
    params = tmp_path / "params.yaml"
    params.write_bytes(content)
    proc = _run(
        sys.executable, "-m", "tf_controller_node.controller_node", "--ros-args", "--params-file", str(params)
    )
    _one_line_usage_error(proc, "tf_controller_node: bad ROS arguments", str(params))
