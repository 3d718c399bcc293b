"""Reading rosbag2 MCAP bags: a directory (``metadata.yaml`` v4-9, or none) or a bare ``.mcap``.

Topic facts (type, QoS, counts) come from ``metadata.yaml`` when present and from the MCAP
files otherwise (summary section, or a record-by-record scan of a damaged file). Messages
are read from the MCAP files; a damaged file yields every message before the damage, then
raises :class:`BagError` naming the file and byte offset (or, with ``recover=True``, skips a
chunk that fails its CRC or does not decompress and reads on, stops at a cut, warns with
:class:`~tf_bag.errors.BagDamageWarning` and records the damage in :attr:`Reader.damage`).

``metadata.yaml`` is not believed blindly: its topics' types and counts are cross-checked against
the MCAP's own schemas, channels and statistics; a disagreement is listed in
:attr:`Reader.disagreements`, and the MCAP's type (the one its bytes were written with) is used.
A file that is not MCAP at all (wrong magic, empty) is refused with :class:`BagError`.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from tf_bag.errors import BagDamageWarning, BagError
from tf_bag.mcapio import Damage, McapContents, McapScanner
from tf_bag.metadata import METADATA_FILE, BagMetadata, TopicInfo, parse_metadata, read_metadata
from tf_bag.msgdef import split_type
from tf_bag.qos import parse_qos_profiles


class BagMessage(NamedTuple):
    """One message as stored: times in integer nanoseconds, payload as CDR bytes."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class DecodedMessage(NamedTuple):
    """One message with its payload deserialised to an rclpy object, or raw bytes if unknown."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    message: Any


@dataclass(frozen=True)
class _Source:
    path: Path
    contents: McapContents


def message_class(msgtype: str) -> type | None:
    """The generated rclpy class for ``pkg/msg/Type`` (or ``pkg/Type``), or None if not installed."""
    try:
        package, sub, name = split_type(msgtype)
        module = importlib.import_module(f"{package}.{sub}")
        return getattr(module, name)
    except (BagError, ImportError, AttributeError):
        return None


class Reader:
    """Read one rosbag2 bag.

    Parameters
    ----------
    path
        A bag directory or a ``.mcap`` file.

    Raises
    ------
    BagError
        When ``path`` does not exist or is neither a directory nor an ``.mcap`` file.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"{self.path}: no such bag directory or file")
        if not self.path.is_dir() and self.path.suffix != ".mcap":
            raise BagError(f"{self.path}: not a bag directory or an .mcap file")
        self._metadata: BagMetadata | None = None
        self._sources: list[_Source] | None = None
        self._topics: dict[str, TopicInfo] = {}
        self.damage: list[Damage] = []
        self.disagreements: list[str] = []
        """Where ``metadata.yaml`` and the MCAP files disagree (the MCAP's facts are used)."""
        self.unusable: list[str] = []
        """Messages skipped by :meth:`decoded` with ``recover=True`` because their bytes do not decode."""

    # -- lifecycle ------------------------------------------------------------------------------
    def open(self) -> None:
        """Read the metadata and each MCAP file's declarations."""
        files: list[Path]
        if self.path.is_dir():
            meta_path = self.path / METADATA_FILE
            if meta_path.is_file():
                self._metadata = read_metadata(meta_path)
                if self._metadata.storage_identifier != "mcap":
                    raise BagError(_not_mcap(self.path, self._metadata.storage_identifier))
                files = [self.path / name for name in self._metadata.relative_file_paths]
                missing = [str(f) for f in files if not f.is_file()]
                if missing:
                    raise BagError(f"{meta_path}: listed storage files missing: {', '.join(missing)}")
            else:
                files = sorted(self.path.glob("*.mcap"))
                if not files:
                    raise BagError(f"{self.path}: no {METADATA_FILE} and no .mcap file")
        else:
            files = [self.path]
        self._sources = [_Source(f, McapScanner(f).contents()) for f in files]
        for src in self._sources:
            d = src.contents.damage
            if d is not None and d.offset == 0:
                size = src.path.stat().st_size
                raise BagError(f"{src.path}: not an MCAP file ({size} bytes, {d.reason})")
            if d is not None:
                self.damage.append(d)
        self._topics = self._collect_topics()

    def close(self) -> None:
        """Forget the opened state."""
        self._sources = None

    def __enter__(self) -> Reader:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _require_open(self) -> list[_Source]:
        if self._sources is None:
            raise BagError(f"{self.path}: reader is not open (call open() or use it as a context manager)")
        return self._sources

    # -- facts ------------------------------------------------------------------------------------
    def _collect_topics(self) -> dict[str, TopicInfo]:
        counts: dict[str, int] = {}
        from_mcap: dict[str, TopicInfo] = {}
        for src in self._sources or []:
            c = src.contents
            for cid, ch in c.channels.items():
                schema = c.schemas.get(ch.schema_id)
                msgtype = _normal_type(schema.name) if schema else ""
                counts[ch.topic] = counts.get(ch.topic, 0) + c.channel_counts.get(cid, 0)
                if ch.topic not in from_mcap:
                    from_mcap[ch.topic] = TopicInfo(
                        name=ch.topic,
                        type=msgtype,
                        serialization_format=ch.message_encoding,
                        offered_qos_profiles=tuple(
                            parse_qos_profiles(
                                ch.metadata.get("offered_qos_profiles"), f"{src.path}: channel {ch.topic}"
                            )
                        ),
                        type_description_hash=ch.metadata.get("topic_type_hash", ""),
                        message_count=0,
                    )
        topics: dict[str, TopicInfo] = {}
        if self._metadata is not None:
            complete = all(s.contents.from_summary for s in self._sources or [])
            for t in self._metadata.topics:
                mc = from_mcap.get(t.name)
                if mc is None:
                    if complete:
                        self.disagreements.append(
                            f"metadata.yaml lists topic {t.name}, the MCAP has no channel"
                        )
                    topics[t.name] = t
                    continue
                if mc.type and _normal_type(t.type) != mc.type:
                    self.disagreements.append(
                        f"topic {t.name}: metadata.yaml says type {t.type}, the MCAP "
                        f"schema says {mc.type} (used)"
                    )
                    t = TopicInfo(
                        t.name,
                        mc.type,
                        t.serialization_format,
                        t.offered_qos_profiles,
                        t.type_description_hash,
                        t.message_count,
                    )
                if complete and t.message_count != counts.get(t.name, 0):
                    self.disagreements.append(
                        f"topic {t.name}: metadata.yaml says {t.message_count} messages, "
                        f"the MCAP statistics say {counts.get(t.name, 0)} (used)"
                    )
                    t = TopicInfo(
                        t.name,
                        t.type,
                        t.serialization_format,
                        t.offered_qos_profiles,
                        t.type_description_hash,
                        counts.get(t.name, 0),
                    )
                topics[t.name] = t
            listed = sum(t.message_count for t in self._metadata.topics)
            if listed != self._metadata.message_count:
                self.disagreements.append(
                    f"metadata.yaml: message_count {self._metadata.message_count} is not "
                    f"the sum of its topics' counts ({listed})"
                )
        for name, t in from_mcap.items():
            if name not in topics:
                topics[name] = TopicInfo(
                    t.name,
                    t.type,
                    t.serialization_format,
                    t.offered_qos_profiles,
                    t.type_description_hash,
                    counts.get(name, 0),
                )
        return topics

    @property
    def metadata(self) -> BagMetadata | None:
        """The parsed ``metadata.yaml``, or None when the bag has none."""
        self._require_open()
        return self._metadata

    @property
    def files(self) -> list[Path]:
        """The storage files, in reading order."""
        return [s.path for s in self._require_open()]

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics by name (type, serialization format, offered QoS, message count)."""
        self._require_open()
        return dict(self._topics)

    @property
    def message_count(self) -> int:
        """Total number of messages."""
        self._require_open()
        if self._metadata is not None and not all(s.contents.from_summary for s in self._sources):
            return self._metadata.message_count
        return sum(s.contents.message_count for s in self._sources)

    @property
    def start_time_ns(self) -> int | None:
        """Log time of the first message, integer nanoseconds since the epoch (None if empty)."""
        sources = self._require_open()
        if self._metadata is not None:
            return self._metadata.starting_time_ns if self._metadata.message_count else None
        times = [s.contents.start_time_ns for s in sources if s.contents.start_time_ns is not None]
        return min(times) if times else None

    @property
    def end_time_ns(self) -> int | None:
        """Log time of the last message, integer nanoseconds since the epoch (None if empty)."""
        sources = self._require_open()
        if self._metadata is not None:
            if not self._metadata.message_count:
                return None
            return self._metadata.starting_time_ns + self._metadata.duration_ns
        times = [s.contents.end_time_ns for s in sources if s.contents.end_time_ns is not None]
        return max(times) if times else None

    @property
    def duration_ns(self) -> int:
        """End minus start, integer nanoseconds (0 for an empty bag)."""
        start, end = self.start_time_ns, self.end_time_ns
        return 0 if start is None or end is None else end - start

    def definition(self, topic: str) -> tuple[str, str]:
        """Schema encoding and text stored for ``topic`` (e.g. ``('ros2msg', '...')``)."""
        for src in self._require_open():
            for ch in src.contents.channels.values():
                if ch.topic == topic:
                    schema = src.contents.schemas.get(ch.schema_id)
                    if schema is not None:
                        return schema.encoding, schema.data.decode("utf-8", errors="replace")
        raise BagError(f"{self.path}: no schema stored for topic {topic}")

    # -- messages ---------------------------------------------------------------------------------
    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        *,
        recover: bool = False,
    ) -> Iterator[BagMessage]:
        """Iterate stored messages in log-time order.

        Parameters
        ----------
        topics
            Only these topics (default all).
        start_ns, stop_ns
            Only messages with ``start_ns <= log_time_ns < stop_ns`` (integer nanoseconds).
        recover
            On damage, warn and stop instead of raising; the damage is appended to
            :attr:`damage`.

        Raises
        ------
        BagError
            After the last readable message of a damaged file (unless ``recover``), naming
            the file and the byte offset.
        """
        sources = self._require_open()
        wanted = None if topics is None else set(topics)
        if wanted is not None:
            unknown = wanted - set(self._topics)
            if unknown:
                raise BagError(f"{self.path}: no topic(s) {', '.join(sorted(unknown))} in bag")
        for src in sources:
            c = src.contents
            ids = None if wanted is None else {cid for cid, ch in c.channels.items() if ch.topic in wanted}
            fresh = McapContents(
                path=c.path, schemas=dict(c.schemas), channels=dict(c.channels), from_summary=c.from_summary
            )
            scanner = McapScanner(src.path)
            for raw in scanner.messages(fresh, ids, start_ns, stop_ns, skip_bad_chunks=recover):
                ch = fresh.channels.get(raw.channel_id)
                if ch is None:
                    raise BagError(
                        f"{src.path}: message at log time {raw.log_time_ns} ns refers to "
                        f"undeclared channel {raw.channel_id}"
                    )
                if wanted is not None and ch.topic not in wanted:
                    continue
                yield BagMessage(
                    ch.topic,
                    self._topics[ch.topic].type if ch.topic in self._topics else "",
                    raw.log_time_ns,
                    raw.publish_time_ns,
                    raw.data,
                )
            for d in fresh.skipped:
                if d not in self.damage:
                    self.damage.append(d)
                warnings.warn(d.message(), BagDamageWarning, stacklevel=2)
            if fresh.damage is not None:
                if fresh.damage not in self.damage:
                    self.damage.append(fresh.damage)
                if not recover:
                    raise BagError(fresh.damage.message())
                warnings.warn(
                    f"{fresh.damage.message()}; stopped reading this file there",
                    BagDamageWarning,
                    stacklevel=2,
                )

    def decoded(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        *,
        unknown: str = "skip",
        recover: bool = False,
    ) -> Iterator[DecodedMessage]:
        """Like :meth:`messages`, deserialised with ``rclpy.serialization.deserialize_message``.

        Parameters
        ----------
        unknown
            For a type with no installed rclpy class: ``'skip'`` (default; one warning per
            topic) or ``'raw'`` (yield the CDR bytes as the message).
        """
        if unknown not in ("skip", "raw"):
            raise BagError(f"unknown must be 'skip' or 'raw', got {unknown!r}")
        from rclpy.serialization import deserialize_message

        classes: dict[str, type | None] = {}
        for msg in self.messages(topics, start_ns, stop_ns, recover=recover):
            if msg.type not in classes:
                classes[msg.type] = message_class(msg.type)
                if classes[msg.type] is None and unknown == "skip":
                    warnings.warn(
                        f"{self.path}: message type {msg.type} (topic {msg.topic}) is not "
                        "installed; skipping its messages",
                        stacklevel=2,
                    )
            cls = classes[msg.type]
            if cls is None:
                if unknown == "raw":
                    yield DecodedMessage(msg.topic, msg.type, msg.log_time_ns, msg.publish_time_ns, msg.data)
                continue
            try:
                obj = deserialize_message(msg.data, cls)
            except Exception as exc:  # noqa: BLE001 - rclpy raises bare exceptions on bad CDR
                text = (
                    f"{self.path}: topic {msg.topic} at log time {msg.log_time_ns} ns: "
                    f"CDR does not deserialise as {msg.type}: {exc}"
                )
                if not recover:
                    raise BagError(text) from None
                self.unusable.append(text)
                warnings.warn(f"{text}; message skipped", BagDamageWarning, stacklevel=2)
                continue
            yield DecodedMessage(msg.topic, msg.type, msg.log_time_ns, msg.publish_time_ns, obj)


def _not_mcap(bag: Path, storage: str) -> str:
    """Why a bag of another storage is not read, and how to convert it (rosbags-convert, in the venv)."""
    what = "a sqlite3 bag (.db3)" if storage == "sqlite3" else f"a bag in storage {storage!r}"
    return (
        f"{bag}: {what}, not read: tf-bag reads MCAP bags only. Convert it to MCAP with "
        f"rosbags-convert --src {bag} --dst {bag}-mcap --dst-storage mcap (or with rosbag2: "
        "ros2 bag convert -i BAG -o OPTIONS.yaml, storage_id: mcap)"
    )


def _normal_type(name: str) -> str:
    """``pkg/Type`` -> ``pkg/msg/Type`` (older bags store the short form)."""
    try:
        package, sub, type_name = split_type(name)
    except BagError:
        return name
    return f"{package}/{sub}/{type_name}"


__all__ = ["BagMessage", "DecodedMessage", "Reader", "message_class", "parse_metadata"]
