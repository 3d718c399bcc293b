"""Damaged and lying bags (issue 10): CRCs checked, a bad chunk skipped and reported, reading goes on;
metadata.yaml cross-checked against the MCAP; non-MCAP files refused; nothing overwritten or lost.

The shipped sample flight (bags/case1_50hz, lock-step case 1 at 50 Hz, 3,299 states in about 30 zstd
chunks) is the intact original of every damaged copy.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader

from tf_bag.errors import BagDamageWarning, BagError
from tf_bag.flight import read_flight
from tf_bag.reader import Reader

ROOT = Path(__file__).resolve().parents[2]
BAG = ROOT / "bags" / "case1_50hz" / "bag"
STATES = 3299


def _tf_bag(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tf_bag.cli", *args], capture_output=True, text=True, timeout=300
    )


def _copy(tmp_path: Path, name: str = "bag") -> Path:
    bag = tmp_path / name
    shutil.copytree(BAG, bag)
    return bag


def _flip_bit_in_chunk(bag: Path, index: int) -> tuple[int, int]:
    """Flip one bit in the middle of chunk ``index``'s payload; (chunk offset, its /tf/state count)."""
    mcap_file = bag / "bag_0.mcap"
    with mcap_file.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        ci = summary.chunk_indexes[index]
        state_ids = {cid for cid, ch in summary.channels.items() if ch.topic == "/tf/state"}
    with mcap_file.open("rb") as fh:
        # The chunk's messages, by decoding the intact chunk with mcap's own reader.
        reader = make_reader(fh)
        states_in_chunk = sum(
            1
            for _, ch, msg in reader.iter_messages()
            if ch.id in state_ids and ci.message_start_time <= msg.log_time <= ci.message_end_time
        )
    data = bytearray(mcap_file.read_bytes())
    data[ci.chunk_start_offset + ci.chunk_length // 2] ^= 0x10
    mcap_file.write_bytes(bytes(data))
    return ci.chunk_start_offset, states_in_chunk


def test_one_flipped_bit_skips_only_its_chunk_and_reading_goes_on(tmp_path):
    assert BAG.is_dir(), "bags/case1_50hz is missing"
    bag = _copy(tmp_path)
    offset, lost = _flip_bit_in_chunk(bag, 3)
    assert 0 < lost < STATES
    with pytest.warns(BagDamageWarning, match=f"damaged at byte offset {offset}.*chunk skipped"):
        flight = read_flight(bag)
    rec = flight.record
    # Everything after the bad chunk is there, the final status included.
    assert len(rec.states) == STATES - lost
    assert rec.final is not None and rec.ended == "x_final"
    assert any(str(offset) in d.message() for d in flight.damage)
    # Strict reading still stops at the damage (the library's contract for recover=False).
    with Reader(bag) as reader, pytest.raises(BagError, match=f"byte offset {offset}"):
        for _ in reader.messages():
            pass


def test_reindex_checks_crcs_reports_the_chunk_and_keeps_the_old_metadata(tmp_path):
    bag = _copy(tmp_path)
    before = (bag / "metadata.yaml").read_text()
    offset, _ = _flip_bit_in_chunk(bag, 5)
    proc = _tf_bag("reindex", str(bag))
    assert proc.returncode == 1, proc.stderr
    assert f"damaged at byte offset {offset}" in proc.stderr and "chunk skipped" in proc.stderr
    assert "UserWarning" not in proc.stderr and "Traceback" not in proc.stderr
    assert "damaged chunk(s) skipped" in proc.stdout
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert doc["message_count"] < 10565
    assert (bag / "metadata.yaml.bak").read_text() == before  # nothing lost


def test_report_of_a_damaged_bag_is_one_line_warnings_and_success(tmp_path):
    bag = _copy(tmp_path)
    _flip_bit_in_chunk(bag, 7)
    proc = _tf_bag("report", str(bag), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["ended"] == "x_final" and report["damage"]
    warnings = [line for line in proc.stderr.splitlines() if line.strip()]
    assert warnings and all(line.startswith("tf-bag report: warning: ") for line in warnings), warnings


def test_regress_recovers_what_report_recovers(tmp_path):
    from tf_bag.regress import regress

    bag = _copy(tmp_path)
    _flip_bit_in_chunk(bag, 2)
    with pytest.warns(BagDamageWarning):
        result = regress(bag, "case1", max_states=50)
    assert result["compared"] == 50 and result["identical"], result


def test_regress_refuses_a_misspelt_parameter():
    from tf_bag.regress import regress

    with pytest.raises(BagError, match="q_hh: no such controller parameter"):
        regress(BAG, "case1", {"q_hh": 1.0}, max_states=5)
    proc = _tf_bag("regress", str(BAG), "-p", "q_hh:=3")
    assert proc.returncode == 2 and "q_hh" in proc.stderr and "Traceback" not in proc.stderr


def test_lying_metadata_is_cross_checked_against_the_mcap(tmp_path):
    bag = _copy(tmp_path)
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    for t in info["topics_with_message_count"]:
        if t["topic_metadata"]["name"] == "/tf/state":
            t["topic_metadata"]["type"] = "sensor_msgs/msg/JointState"
            t["message_count"] = 7
    (bag / "metadata.yaml").write_text(yaml.safe_dump(doc))
    with Reader(bag) as reader:
        state = reader.topics["/tf/state"]
        assert state.type == "nav_msgs/msg/Odometry" and state.message_count == STATES
        text = " ".join(reader.disagreements)
    assert "sensor_msgs/msg/JointState" in text and "7 messages" in text
    proc = _tf_bag("info", str(bag))
    assert proc.returncode == 0
    assert "DISAGREEMENT: topic /tf/state: metadata.yaml says type sensor_msgs/msg/JointState" in proc.stdout
    assert "Type: nav_msgs/msg/Odometry | Count: 3299" in proc.stdout


@pytest.mark.parametrize("content", [b"", b"this is not an MCAP file at all\n" * 10])
def test_info_and_reindex_refuse_a_non_mcap_file_and_write_nothing(tmp_path, content):
    bare = tmp_path / "x.mcap"
    bare.write_bytes(content)
    proc = _tf_bag("info", str(bare))
    assert proc.returncode == 2 and "not an MCAP file" in proc.stderr and len(proc.stderr.splitlines()) == 1
    bag = _copy(tmp_path)
    before = (bag / "metadata.yaml").read_bytes()
    (bag / "bag_0.mcap").write_bytes(content)
    proc = _tf_bag("reindex", str(bag))
    assert proc.returncode == 2 and "nothing written" in proc.stderr, proc.stderr
    assert (bag / "metadata.yaml").read_bytes() == before


def test_a_garbage_message_in_the_bag_is_counted_and_the_rest_reported(tmp_path):
    """The bag of a flight in which a rogue sent garbage CDR on /tf/state: tf-bag report counts it."""
    from tf_bag.writer import Writer

    src = tmp_path / "src"
    out = tmp_path / "with_garbage"
    with Reader(BAG) as reader, Writer(out) as writer:
        for t in reader.topics.values():
            writer.add_topic(t.name, t.type, t.offered_qos_profiles)
        for i, m in enumerate(reader.messages()):
            writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
            if i == 500:
                writer.write("/tf/state", b"\x00\x01\x00\x00" + b"\xff" * 60, m.log_time_ns)
    del src
    proc = _tf_bag("report", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["ended"] == "x_final" and report["samples"] == STATES
    assert report["rejected_by_kind"] == {"tf_state_malformed": 1}, report["rejected_by_kind"]
