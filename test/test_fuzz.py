"""Property-based fuzzing (hypothesis) of what reads outside input: the CDR decoders of the live
streams, the configuration loaders and the bag reader. Any input either parses or is refused with the
project's own error type (``InputError``/``StateError``/``CommandError``, ``ConfigError``,
``BagError``), never with anything else. Example counts are kept modest so the suite stays fast.
"""

from __future__ import annotations

import copy
import functools
import math
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from tf_core.config import (
    aircraft_from_section,
    config_dir,
    parse_yaml,
    read_yaml,
    reference_problem_from_section,
)
from tf_core.errors import InputError, TfCoreError
from tf_core.scenarios import scenario_from_section
from tf_core.schema import Section
from tf_core.simulation import PlantState

FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# --- CDR decoders -------------------------------------------------------------------------------------


@functools.cache
def _valid() -> tuple[bytes, bytes]:
    from tf_ros.wire import encode_command, encode_state

    return encode_state(PlantState(0.05, 0.01, 0.8, 0.01, 1.0)), encode_command(10_000_000, 0.5, 0.01)


def _mutated(data: bytes, edits: list[tuple[int, int]], cut: int | None) -> bytes:
    buf = bytearray(data)
    for pos, value in edits:
        buf[pos % len(buf)] = value
    return bytes(buf[:cut] if cut is not None else buf)


EDITS = st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), max_size=6)
CUTS = st.none() | st.integers(0, 800)


def _decode_both(data: bytes) -> None:
    from tf_ros.messages import CommandError, StateError
    from tf_ros.wire import decode_command, decode_state

    try:
        ns, state = decode_state(data)
        assert isinstance(ns, int) and all(math.isfinite(v) for v in state)
        assert state.V > 0 and abs(state.gamma) < math.pi / 2
    except StateError as exc:
        assert exc.kind in ("non_finite", "impossible", "malformed")
    try:
        ns, cmd = decode_command(data)
        assert ns >= 0 and math.isfinite(cmd.eta) and math.isfinite(cmd.alpha_rad)
    except CommandError as exc:
        assert exc.kind in ("malformed", "non_finite", "implausible")


@FAST
@given(st.binary(max_size=900))
def test_cdr_decoders_on_any_bytes(data):
    _decode_both(data)


@FAST
@given(st.sampled_from([0, 1]), st.sampled_from([0, 1]), EDITS, CUTS)
def test_cdr_decoders_on_damaged_valid_messages(which, big_endian, edits, cut):
    data = _valid()[which]
    if big_endian:
        data = b"\x00\x00" + data[2:]  # the same bytes declared big endian: rclpy's decoder path
    _decode_both(_mutated(data, edits, cut))


# --- configuration loaders ----------------------------------------------------------------------------

LEAVES = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8)
)
VALUES = st.recursive(
    LEAVES,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=6,
)

LOADERS = {
    "aircraft.yaml": aircraft_from_section,
    "reference.yaml": reference_problem_from_section,
    "scenarios/case1.yaml": scenario_from_section,
    "scenarios/wind600.yaml": scenario_from_section,
}


@functools.cache
def _doc(name: str):
    return read_yaml(config_dir() / name)[0]


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


def _replace(doc, path, value):
    if not path:
        return value
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@FAST
@given(st.sampled_from(sorted(LOADERS)), st.data())
def test_config_loaders_on_mutated_files(name, data):
    doc = _doc(name)
    paths = list(_paths(doc))
    path = data.draw(st.sampled_from(paths))
    mutated = _replace(doc, path, data.draw(VALUES))
    try:
        LOADERS[name](Section(mutated, f"fuzz/{name}"))
    except TfCoreError:
        pass  # ConfigError names the file and field; InputError the value and its range


@FAST
@given(st.text(max_size=300) | st.binary(max_size=300).map(lambda b: b.decode("latin-1")))
def test_yaml_parser_on_any_text(text):
    try:
        parse_yaml(text, "fuzz.yaml")
    except TfCoreError:
        pass


@SLOW
@given(st.binary(max_size=400))
def test_config_files_of_any_bytes(data):
    from tf_core.config import load_aircraft, load_terrain
    from tf_core.reference import ReferenceTable
    from tf_core.scenarios import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_bytes(data)
        for load in (load_aircraft, load_terrain, load_scenario, ReferenceTable.load):
            try:
                load(path)
            except TfCoreError:
                pass


# --- bag reader ---------------------------------------------------------------------------------------


@functools.cache
def _small_bag() -> bytes:
    """A small flight-like bag (states, commands, a status) written by tf_bag's Writer, as bytes."""
    from tf_bag.writer import Writer
    from tf_ros.messages import status_msg
    from tf_ros.wire import encode_command, encode_state

    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        with Writer(bag, chunk_size=2048) as w:
            w.add_topic("/tf/state", "nav_msgs/msg/Odometry")
            w.add_topic("/tf/command", "sensor_msgs/msg/JointState")
            w.add_topic("/tf/flight_status", "diagnostic_msgs/msg/DiagnosticStatus")
            for k in range(60):
                t = 0.01 * k
                w.write("/tf/state", encode_state(PlantState(0.001 * k, 0.01, 0.8, 0.0, t)), k * 10_000_000)
                w.write("/tf/command", encode_command(k * 10_000_000, 0.5, 0.01), k * 10_000_000 + 1)
            final = status_msg("sim/flight", "time_limit", 0, "end", {"final": True, "t_s": 0.59})
            w.write("/tf/flight_status", final, 600_000_000)
        (mcap,) = bag.glob("*.mcap")
        return mcap.read_bytes()


def _read_everything(path: Path) -> None:
    from tf_bag.errors import BagError
    from tf_bag.flight import read_flight
    from tf_bag.reader import Reader

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Reader(path) as reader:
                _ = reader.topics, reader.message_count, reader.duration_ns
                for _m in reader.decoded(recover=True):
                    pass
            read_flight(path)
    except BagError:
        pass


@SLOW
@given(EDITS, st.none() | st.integers(0, 20_000))
# found by CI (2026-12-24): a chunk header's uncompressed size past ssize_t made zstandard raise
# OverflowError instead of the reader reporting damage
@example(edits=[(93, 128)], cut=None)
def test_bag_reader_on_damaged_bags(edits, cut):
    data = _small_bag()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.mcap"
        path.write_bytes(_mutated(data, [(8 + p, v) for p, v in edits], cut))
        _read_everything(path)


@SLOW
@given(st.binary(max_size=600))
def test_bag_reader_on_any_bytes(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.mcap"
        path.write_bytes(b"\x89MCAP0\r\n" + data)
        _read_everything(path)


def test_the_fuzzed_bag_is_readable_when_intact(tmp_path):
    """The fuzzer's original is a real flight record: every message reads back."""
    from tf_bag.flight import read_flight

    path = tmp_path / "intact.mcap"
    path.write_bytes(_small_bag())
    flight = read_flight(path)
    assert len(flight.record.states) == 60 and len(flight.record.commands) == 60
    assert flight.record.final is not None and not flight.damage


def test_the_decoders_accept_the_valid_messages():
    from tf_ros.wire import decode_command, decode_state

    state, command = _valid()
    assert decode_state(state)[1].V == pytest.approx(0.8)
    assert decode_command(command)[1].eta == 0.5
    with pytest.raises(InputError):
        decode_command(b"\x00\x00" + command[2:8])
