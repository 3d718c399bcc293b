"""Truncated and corrupt bags: a clear error naming file and offset, after the readable messages."""

import re
import shutil
import warnings
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tf_bag import BagError, Writer
from tf_bag.reader import Reader

N = 400


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> Path:
    bag = tmp_path_factory.mktemp("d") / "bag"
    with Writer(bag, chunk_size=1500) as w:
        w.add_topic("/n", "std_msgs/msg/UInt32")
        for i in range(N):
            # std_msgs/UInt32 CDR: 4-byte encapsulation header, then the little-endian value.
            w.write("/n", b"\x00\x01\x00\x00" + i.to_bytes(4, "little"), 1_000 + i)
    return bag


def _values(messages) -> list[int]:
    return [int.from_bytes(m.data[4:8], "little") for m in messages]


def _chunk_ends(mcap: Path) -> list[int]:
    return [end for end, _ in _chunks(mcap)]


def _chunks(mcap: Path) -> list[tuple[int, int]]:
    """(byte offset where each chunk ends, last log time in it) from the intact file's index."""
    with mcap.open("rb") as fh:
        idx = make_reader(fh).get_summary().chunk_indexes
    return [(c.chunk_start_offset + c.chunk_length, c.message_end_time) for c in idx]


def _truncated(intact: Path, tmp_path: Path, cut: int) -> Path:
    data = (intact / "bag_0.mcap").read_bytes()[:cut]
    bag = tmp_path / "cut"
    bag.mkdir()
    (bag / "bag_0.mcap").write_bytes(data)  # no metadata.yaml: the reader falls back to the .mcap
    return bag


@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.33, 0.5, 0.77, 0.999])
def test_truncation_yields_prefix_then_error(intact: Path, tmp_path: Path, fraction: float):
    size = (intact / "bag_0.mcap").stat().st_size
    cut = max(9, int(size * fraction))
    bag = _truncated(intact, tmp_path, cut)
    got = []
    with Reader(bag) as reader:
        with pytest.raises(BagError) as err:
            for m in reader.messages():
                got.append(m)
    values = _values(got)
    assert values == list(range(len(values)))  # a clean prefix, nothing invented or reordered
    # Every chunk that ends before the cut is complete, so its messages must be there.
    last_complete = max((t for end, t in _chunks(intact / "bag_0.mcap") if end <= cut), default=None)
    if last_complete is not None:
        assert len(values) >= last_complete - 1_000 + 1
    if fraction >= 0.33:
        assert len(values) > 0
    offset = int(re.search(r"damaged at byte offset (\d+)", str(err.value)).group(1))
    assert str(bag / "bag_0.mcap") in str(err.value)
    assert 0 <= offset <= cut


def test_truncation_in_summary_keeps_every_message(intact: Path, tmp_path: Path):
    size = (intact / "bag_0.mcap").stat().st_size
    bag = _truncated(intact, tmp_path, size - 30)
    with Reader(bag) as reader:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            values = _values(reader.messages(recover=True))
        assert values == list(range(N))
        assert any("summary section" in str(w.message) for w in caught)
        assert reader.damage and reader.damage[0].path.endswith("bag_0.mcap")


def test_corrupt_chunk_reports_its_offset(intact: Path, tmp_path: Path):
    src = intact / "bag_0.mcap"
    data = bytearray(src.read_bytes())
    ends = _chunk_ends(src)
    with src.open("rb") as fh:
        third = make_reader(fh).get_summary().chunk_indexes[2]
    # Flip bytes inside the third chunk's compressed payload.
    for k in range(40, 60):
        data[third.chunk_start_offset + k] ^= 0xFF
    bag = tmp_path / "corrupt"
    shutil.copytree(intact, bag)
    (bag / "bag_0.mcap").write_bytes(bytes(data))
    with Reader(bag) as reader:
        got = []
        with pytest.raises(BagError, match=f"damaged at byte offset {third.chunk_start_offset}"):
            for m in reader.messages():
                got.append(m)
    assert len(ends) > 3
    assert _values(got) == list(range(len(got))) and len(got) > 0


def test_reader_bad_paths(tmp_path: Path):
    with pytest.raises(BagError, match="no such bag"):
        Reader(tmp_path / "missing")
    (tmp_path / "x.txt").write_text("hi")
    with pytest.raises(BagError, match="not a bag directory or an .mcap"):
        Reader(tmp_path / "x.txt")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no metadata.yaml and no .mcap"):
        Reader(tmp_path / "empty").open()
    with pytest.raises(BagError, match="not open"):
        _ = Reader(tmp_path / "empty").topics


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("rosbag2_bagfile_information: {version: 3}", "version 3 is not supported"),
        ("rosbag2_bagfile_information: {version: 9}", "missing field 'topics_with_message_count'"),
        ("[unclosed", "not valid YAML"),
        ("other: 1", "missing field 'rosbag2_bagfile_information'"),
    ],
)
def test_bad_metadata_names_file_and_field(intact: Path, tmp_path: Path, text: str, match: str):
    bag = tmp_path / "meta"
    shutil.copytree(intact, bag)
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(BagError, match=match) as err:
        Reader(bag).open()
    assert "metadata.yaml" in str(err.value)
