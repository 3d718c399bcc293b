"""The shipped sample flight bags/case1_50hz: independent readers agree, the report reproduces.

The bag was written by tf-fly's recorder (scripts/make-sample-bag). Three readers see the same messages:
the project's Reader (tf_bag), rosbags' AnyReader and mcap + mcap_ros2's decoder.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "bags" / "case1_50hz"
BAG = SAMPLE / "bag"

pytestmark = pytest.mark.skipif(not BAG.is_dir(), reason="bags/case1_50hz not generated")


def _states_rosbags():
    from rosbags.highlevel import AnyReader

    with AnyReader([BAG]) as reader:
        conns = [c for c in reader.connections if c.topic == "/tf/state"]
        return [
            (
                m.header.stamp.sec,
                m.header.stamp.nanosec,
                m.pose.pose.position.x,
                m.pose.pose.position.z,
                m.twist.twist.linear.x,
                m.pose.pose.orientation.y,
            )
            for c, _, raw in reader.messages(connections=conns)
            for m in [reader.deserialize(raw, c.msgtype)]
        ]


def _states_mcap_ros2():
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    (mcap_file,) = BAG.glob("*.mcap")
    out = []
    with mcap_file.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, m in reader.iter_decoded_messages(topics=["/tf/state"]):
            out.append(
                (
                    m.header.stamp.sec,
                    m.header.stamp.nanosec,
                    m.pose.pose.position.x,
                    m.pose.pose.position.z,
                    m.twist.twist.linear.x,
                    m.pose.pose.orientation.y,
                )
            )
    return out


def test_three_readers_agree_on_every_state():
    from tf_bag.reader import Reader

    with Reader(BAG) as reader:
        ours = [
            (
                m.header.stamp.sec,
                m.header.stamp.nanosec,
                m.pose.pose.position.x,
                m.pose.pose.position.z,
                m.twist.twist.linear.x,
                m.pose.pose.orientation.y,
            )
            for m in (d.message for d in reader.decoded(["/tf/state"]))
        ]
    report = json.loads((SAMPLE / "report" / "report.json").read_text())
    assert len(ours) == report["samples"]
    assert ours == _states_rosbags() == _states_mcap_ros2()


def test_size_and_metadata():
    import yaml

    assert sum(p.stat().st_size for p in BAG.iterdir()) <= 2 * 1024 * 1024
    meta = yaml.safe_load((BAG / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/tf/reference"] == 1 and counts["/tf/state"] == counts["/tf/command"]


def test_report_reproduces_the_shipped_report(tmp_path):
    from tf_bag.flight import read_flight
    from tf_bag.report import flight_report
    from tf_core.config import load_terrain

    shipped = json.loads((SAMPLE / "report" / "report.json").read_text())
    report = flight_report(read_flight(BAG), load_terrain())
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
        "ended",
        "saturation_intervals_ft",
        "deadline_misses",
    ):
        assert report[key] == shipped[key], key
    # The case-1 numbers of the paper-mode reproduction (test_simulation) hold for the recorded flight too.
    assert abs(report["dy_f_ft"]) <= 0.1 and abs(report["dgamma_f_deg"]) <= 0.001
    assert report["ended"] == "x_final" and not report["crashed"]
    assert report["incomplete"] == []  # every state and command its final status counts


def test_truncated_sample_still_reports_what_it_holds(tmp_path):
    from tf_bag.flight import read_flight
    from tf_bag.report import flight_report
    from tf_core.config import load_terrain

    (mcap_file,) = BAG.glob("*.mcap")
    cut = tmp_path / "cut"
    cut.mkdir()
    data = mcap_file.read_bytes()
    # Keep the header, the schemas and the reference, and lose the last third of the chunks.
    (cut / mcap_file.name).write_bytes(data[: int(len(data) * 0.67)])
    with pytest.warns(UserWarning, match="damaged at byte offset"):
        flight = read_flight(cut)
    assert flight.damage
    report = flight_report(flight, load_terrain())
    shipped = json.loads((SAMPLE / "report" / "report.json").read_text())
    assert 0 < report["samples"] < shipped["samples"]
    assert report["dy_f_ft"] is None and report["ended"] == "incomplete"  # never reached x_f in the bag
    assert math.isfinite(report["min_dh_ft"])
    assert report["incomplete"] == ["the final status"]


def test_cli_info_and_report(tmp_path):
    import subprocess

    exe = shutil.which("tf-bag")
    info = subprocess.run([exe, "info", str(BAG)], capture_output=True, text=True, timeout=60)
    assert info.returncode == 0 and "/tf/state" in info.stdout and "nav_msgs/msg/Odometry" in info.stdout
    rep = subprocess.run(
        [exe, "report", str(BAG), "--json", "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert rep.returncode == 0, rep.stderr
    assert {p.name for p in (tmp_path / "r").iterdir()} >= {"report.json", "flight.png"}
