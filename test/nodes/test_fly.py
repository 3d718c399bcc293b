"""tf-fly with the three nodes as separate processes: case 1 and case 2 lock-step, outputs, Ctrl-C."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node

pytestmark = pytest.mark.ros

FLY_TIMEOUT_S = 240
NODE_NAMES = {"tf_reference_node", "tf_controller_node", "tf_sim_node"}


def _fly(*args: str) -> tuple[subprocess.CompletedProcess, dict]:
    exe = shutil.which("tf-fly")
    assert exe is not None, "tf-fly is not on PATH (is the venv set up?)"
    proc = subprocess.run(
        [exe, "--json", *args], capture_output=True, text=True, timeout=FLY_TIMEOUT_S, check=False
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert len(lines) == 1, (proc.stdout, proc.stderr[-3000:])
    return proc, json.loads(lines[0])


def test_case1_lockstep_through_processes_reproduces_the_core(domain_id, tmp_path):
    out = tmp_path / "flight"
    proc, s = _fly("--scenario", "case1", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["ended"] == "x_final" and s["core_ended"] == "x_final"
    assert s["samples"] == s["core_samples"]
    assert s["max_rel_diff_vs_core"] < 1e-9
    assert s["node_exit_codes"] == {
        "tf_reference_node": 0,
        "tf_controller_node": 0,
        "tf_sim_node": 0,
        "tf_bag_recorder": 0,
    }
    assert s["crashed"] is False and s["rejected_messages"] == 0
    assert abs(s["dy_f_ft"]) < 5.0 and s["fp_not_converged"] == 0
    # Reported, never judged here: speed is the benchmark's business (benchmarks/bench_nodes.py).
    assert math.isfinite(s["real_time_factor"]) and s["real_time_factor"] > 0.0
    # model_code auto, with a C compiler on the machine (CI's has one): the compiled plant flew, and
    # the flight still equals the core's Python plant above
    assert s["sim_model_code"].startswith("compiled ("), s["sim_model_code"]
    assert s["fly_up_model_code"] == "compiled"
    for key in ("dv_f_fps", "dgamma_f_deg", "min_dh_ft", "min_ground_clearance_ft", "deadline_misses"):
        assert key in s
    assert json.loads((out / "summary.json").read_text()) == s
    assert (out / "flight.png").stat().st_size > 10_000
    header = (out / "flight.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,X,h,V,gamma,eta,alpha")
    assert len((out / "flight.csv").read_text().splitlines()) == s["samples"] + 1
    _check_bag(out / "bag", s)
    _check_regression(out / "bag", s)


def _check_bag(bag: Path, s: dict) -> None:
    """The flight's bag: every sample is in it (counted by rosbags, an independent reader), and
    ``tf-bag report`` scores it exactly as tf-fly scored the live flight."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/tf/state"] == s["samples"]
    assert counts["/tf/command"] == s["samples"]
    assert counts["/tf/controller/diagnostics"] == s["samples"]
    assert counts["/tf/reference"] == 1
    proc = subprocess.run(
        [shutil.which("tf-bag"), "report", str(bag), "--json"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout)
    for key in (
        "dy_f_ft",
        "dv_f_fps",
        "dgamma_f_deg",
        "min_dh_ft",
        "min_ground_clearance_ft",
        "fp_one_iteration_share",
        "fp_max_iterations",
        "samples",
        "crashed",
        "deadline_misses",
    ):
        assert report[key] == s[key], key


def test_case2_flies_on_through_ground_contact_to_x_final(domain_id):
    # The paper's law alone (the fly-up protection would keep case 2 off the ground: next test).
    proc, s = _fly("--scenario", "case2", "--fly-up", "off")
    assert proc.returncode == 0, proc.stderr[-3000:]
    # case2.yaml: ground_contact continue, so the contact is reported and the flight goes on to x_f.
    assert s["crashed"] is True and s["ground_contact"]["depth_ft"] > 0.0
    assert "ground_contact" in s["status_events"]
    assert s["ended"] == "x_final" and s["dy_f_ft"] is not None
    assert s["max_rel_diff_vs_core"] < 1e-9


def test_case2_with_fly_up_stays_off_the_ground_and_reproduces_the_core(domain_id, tmp_path):
    """On by default: the controller node's fly-up takes over in case 2's dive and hands back; the flight
    stays clear, reports the fly-up on the diagnostics and in the flight status, equals the core's
    sampled flight with the same monitor, and its bag report counts the same fly-ups."""
    out = tmp_path / "flight"
    proc, s = _fly("--scenario", "case2", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["crashed"] is False and s["min_ground_clearance_ft"] > 0.0
    assert s["fly_ups"] >= 1 and s["fly_up_samples"] > 0
    assert s["min_predicted_clearance_ft"] < 50.0 + 1e-6  # the trigger: below the 50 ft minimum
    assert "fly_up" in s["status_events"] and "fly_up_end" in s["status_events"]
    assert s["ended"] == "x_final" and s["max_rel_diff_vs_core"] < 1e-9
    assert (out / "flight.csv").read_text().splitlines()[0].endswith(",fly_up")
    proc = subprocess.run(
        [shutil.which("tf-bag"), "report", str(out / "bag"), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    report = json.loads(proc.stdout)
    for key in ("fly_ups", "fly_up_intervals_ft", "fly_up_samples", "crashed"):
        assert report[key] == s[key], key


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize(
    ("sig", "status", "parent_ignores_sigint", "repeats"),
    [
        (signal.SIGINT, 130, False, 1),
        (signal.SIGINT, 130, True, 1),
        (signal.SIGTERM, 143, False, 1),
        (signal.SIGINT, 130, False, 3),
    ],
    ids=["ctrl-c", "ctrl-c-sigint-ignored-by-parent", "sigterm", "ctrl-c-three-times"],
)
def test_signal_stops_every_node_and_exits_128_plus_signal(
    domain_id, sig, status, parent_ignores_sigint, repeats
):
    """Ctrl-C, or SIGTERM from a supervisor, stops the nodes before tf-fly exits; also when tf-fly was
    started as a shell's background job, which inherits SIGINT ignored, and when an impatient user
    presses Ctrl-C again while the nodes are being stopped."""
    exe = shutil.which("tf-fly")
    proc = subprocess.Popen(
        # Real time: the 70 s flight cannot end before the signal, however fast or slow the host (a
        # lock-step case 1 takes 4-8 s, so a fixed sleep could race its end).
        [exe, "--scenario", "case1", "--mode", "realtime"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_ignore_sigint if parent_ignores_sigint else None,
    )
    context = Context()
    rclpy.init(context=context)
    watcher = Node("tf_ctrl_c_watcher", context=context)
    try:
        # Past start-up (a Ctrl-C during a node's imports is Python's traceback, not the nodes'
        # shutdown): every node is in the graph.
        deadline = time.monotonic() + 60.0
        while not NODE_NAMES <= set(watcher.get_node_names()):
            assert proc.poll() is None and time.monotonic() < deadline, watcher.get_node_names()
            time.sleep(0.1)
        time.sleep(1.0)
        children = _children(proc.pid)
        assert len(children) == 3, children
        for _ in range(repeats):
            proc.send_signal(sig)
            time.sleep(0.2)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            for pid in _children(proc.pid):
                os.kill(pid, signal.SIGKILL)  # no orphaned nodes, even when the test fails
            proc.kill()
            proc.communicate()
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
    assert proc.returncode == status, err[-3000:]
    assert "Traceback" not in err, err[-3000:]
    assert not [pid for pid in children if Path(f"/proc/{pid}").exists() and _state(pid) != "Z"]


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d.name))
    return out


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def test_unknown_scenario_is_a_usage_error():
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--scenario", "nope"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2
    assert "no such scenario" in proc.stderr and "case1" in proc.stderr


def _check_regression(bag: Path, s: dict) -> None:
    """Issue 5's regression replay: the recorded states into a fresh controller node give the recorded
    commands bit for bit; a changed weight gives a clear difference (and exit status 1)."""
    exe = shutil.which("tf-bag")
    same = subprocess.run([exe, "regress", str(bag), "--json"], capture_output=True, text=True, timeout=180)
    assert same.returncode == 0, same.stderr[-3000:]
    r = json.loads(same.stdout)
    assert r["identical"] and r["compared"] == r["states"] == s["samples"]
    assert r["max_abs_diff_eta"] == 0.0 and r["max_abs_diff_alpha_rad"] == 0.0
    changed = subprocess.run(
        [exe, "regress", str(bag), "--json", "--max-states", "400", "-p", "q_h:=31000.0"],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert changed.returncode == 1, changed.stderr[-3000:]
    r = json.loads(changed.stdout)
    assert not r["identical"] and r["mismatches"] > 0 and r["max_abs_diff_alpha_rad"] > 1e-6
    assert r["first_mismatch"]["stamp_ns"] > 0


def test_existing_bag_is_never_overwritten(tmp_path):
    # Refused before any node starts (exit status 2), and the old bag is left as it was.
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "keep.txt").write_text("old flight")
    proc = subprocess.run(
        [shutil.which("tf-fly"), "--out", str(tmp_path)], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 2
    assert f"{tmp_path / 'bag'} exists" in proc.stderr
    assert (tmp_path / "bag" / "keep.txt").read_text() == "old flight"


def test_the_model_error_estimate_through_the_nodes_reproduces_the_core(domain_id, tmp_path):
    """An overlay's bias_time_constant_s reaches the controller node (a LAW parameter like the weights):
    the model-error flight through the processes equals the core's, without its terminal offset."""
    ov = tmp_path / "bias.yaml"
    from tf_core.overlay import overlay_text

    ov.write_text(overlay_text({"bias_time_constant_s": 0.1}, "test"), encoding="utf-8")
    proc, s = _fly("--scenario", "model_error", "--overlay", str(ov), "--fly-up", "off")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["ended"] == "x_final" and s["max_rel_diff_vs_core"] < 1e-9
    assert abs(s["dy_f_ft"]) < 0.05 and abs(s["dv_f_fps"]) < 1.0  # README: -6.94 ft, -30.7 ft/s without


def test_a_gain_schedule_through_the_nodes_reproduces_the_core(domain_id, tmp_path):
    """An overlay's gain schedule (tf_core.schedule: far weights and a band in ft, node parameters in m)
    reaches the controller node: wind600, the paper's wind weights near the reference and softer ones
    far from it, through the processes equals the core's flight, and it stays clear of the ground that
    the paper's weights alone hit 100 ft deep (README)."""
    from tf_core.overlay import overlay_text

    schedule = {"schedule_near_ft": 40.0, "schedule_far_ft": 120.0, "far_delta": 0.0075, "far_q_h": 2845.0}
    schedule.update(far_q_v=2.41, far_q_gamma=0.707, far_r_eta=3.7e-4, far_r_alpha=0.629)
    ov = tmp_path / "schedule.yaml"
    ov.write_text(overlay_text(schedule, "test"), encoding="utf-8")
    proc, s = _fly("--scenario", "wind600", "--overlay", str(ov), "--fly-up", "off")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert s["ended"] == "x_final" and s["max_rel_diff_vs_core"] < 1e-9
    assert s["crashed"] is False and s["min_dh_ft"] > -50.0
