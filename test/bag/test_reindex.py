"""A writer killed with SIGKILL leaves a readable bag; ``tf-bag reindex`` rebuilds metadata.yaml."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import yaml

from tf_bag import Writer
from tf_bag.cli import main
from tf_bag.reader import Reader

# The child writes std_msgs/UInt32 counts as fast as it can (with a short sleep so the
# rate stays near 2 kHz) and reports, after each message, how many it has written.
CHILD = textwrap.dedent("""
    import sys, time
    from tf_bag import Writer
    w = Writer(sys.argv[1], flush_interval_ns=100_000_000)
    w.open()
    w.add_topic('/n', 'std_msgs/msg/UInt32')
    i = 0
    while True:
        w.write('/n', b'\\x00\\x01\\x00\\x00' + i.to_bytes(4, 'little'), 1_000_000 + i * 1_000)
        i += 1
        if i % 50 == 0:
            print(i, flush=True)
            time.sleep(0.02)
""")


def test_sigkill_loses_only_a_small_tail(tmp_path: Path, capsys):
    bag = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(bag)], stdout=subprocess.PIPE, text=True, env=os.environ.copy()
    )
    written = 0
    deadline = time.monotonic() + 20
    while written < 1500 and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        written = int(line)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert written >= 1500, "child did not start writing"
    # The child went on writing while this process read and signalled (later for a busy host): its
    # last report, still in the pipe, is the count at most 49 messages before the kill.
    for line in proc.stdout.read().split():
        written = int(line)
    proc.stdout.close()
    assert not (bag / "metadata.yaml").exists()

    assert main(["reindex", str(bag)]) == 0
    assert "messages on 1 topics" in capsys.readouterr().out
    doc = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with Reader(bag) as reader:
        values = [int.from_bytes(m.data[4:8], "little") for m in reader.messages(recover=True)]
    assert values == list(range(len(values)))
    # Flushes happen every 0.1 s; the child writes about 2,500 msg/s, so at most a few
    # hundred messages (one flush interval plus the unreported batch) may be lost.
    assert written - 600 <= len(values) <= written + 49
    assert doc["message_count"] == len(values)
    assert doc["topics_with_message_count"][0]["message_count"] == len(values)
    assert doc["duration"]["nanoseconds"] == (len(values) - 1) * 1_000


def test_reindex_of_intact_bag_reproduces_metadata(tmp_path: Path):
    bag = tmp_path / "ok"
    with Writer(bag) as w:
        w.add_topic("/n", "std_msgs/msg/UInt32")
        for i in range(10):
            w.write("/n", b"\x00\x01\x00\x00" + i.to_bytes(4, "little"), 5 + i)
    before = yaml.safe_load((bag / "metadata.yaml").read_text())
    (bag / "metadata.yaml").unlink()
    assert main(["reindex", str(bag)]) == 0
    assert yaml.safe_load((bag / "metadata.yaml").read_text()) == before
