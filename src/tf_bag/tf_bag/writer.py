"""Writing rosbag2-compatible bags: a directory with ``metadata.yaml`` and one ``.mcap``.

The MCAP file follows what rosbag2 Jazzy's ``rosbag2_storage_mcap`` writes: profile
``ros2``; one schema per type with encoding ``ros2msg`` and the full concatenated
definition; channels with message encoding ``cdr`` and metadata ``offered_qos_profiles``
(version-9 YAML string) and ``topic_type_hash``; log and publish times; zstd chunks; and a
``rosbag2`` metadata record holding the serialised bag metadata.

So that a recorder killed hard loses at most a small tail, the open chunk is closed and
flushed to the operating system when it reaches ``chunk_size`` bytes or when
``flush_interval_ns`` has passed since the last flush (checked on every write, and by
:meth:`Writer.flush`, which a recorder also calls from a timer). Everything flushed is
readable, and ``tf-bag reindex`` rebuilds ``metadata.yaml``.

The QoS records and their dump, the metadata schema and the message-definition parsing are
rosbags' (:mod:`tf_bag.qos`, :mod:`tf_bag.metadata`, :mod:`tf_bag.msgdef`). The file itself is
written with the ``mcap`` library rather than :class:`rosbags.rosbag2.Writer`, which has no timed
chunk flush (a chunk reaches the file only when it holds 1 MiB or the bag closes), takes one time per
message (no separate publish time), writes chunks without a CRC and channels without
``topic_type_hash``, and stamps the bag ``ros_distro: rosbags``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from tf_bag.errors import BagError
from tf_bag.metadata import ROS_DISTRO, BagMetadata, FileInfo, TopicInfo, dump_metadata, write_metadata
from tf_bag.msgdef import full_definition, split_type, type_description_hash
from tf_bag.qos import QosProfile, qos_to_yaml_string

LIBRARY = "tf_bag (rosbag2-compatible, mcap python)"


def message_type_name(msg: Any) -> str:
    """``pkg/msg/Type`` of an rclpy message object (from its generated module path), or
    ``pkg/srv/X_Event`` (``_Request``, ``_Response``) for a service's message."""
    cls = type(msg)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] not in ("msg", "srv"):
        raise BagError(f"{cls.__module__}.{cls.__name__} is not a generated ROS message class")
    return f"{parts[0]}/{parts[1]}/{cls.__name__}"


@dataclass
class _Topic:
    info: TopicInfo
    channel_id: int
    count: int = 0


class Writer:
    """Write one rosbag2 bag directory.

    Parameters
    ----------
    path
        The bag directory to create; it must not exist.
    chunk_size
        Uncompressed bytes after which a chunk is closed and written (default 256 KiB;
        rosbag2's default is 768 KiB, smaller loses less on a hard kill).
    flush_interval_ns
        Longest time, in nanoseconds, that written messages stay in memory (default 0.5 s).
    compression
        ``'zstd'`` (default, as rosbag2) or ``''`` for uncompressed chunks.
    custom_data
        String key/value pairs stored in ``metadata.yaml`` ``custom_data``.

    Raises
    ------
    BagError
        When ``path`` exists or an argument is out of range.

    Examples
    --------
    >>> with Writer(Path('out')) as bag:                       # doctest: +SKIP
    ...     bag.add_topic('/chatter', 'std_msgs/msg/String')
    ...     bag.write('/chatter', String(data='hi'), log_time_ns=1_000)
    """

    def __init__(
        self,
        path: Path | str,
        *,
        chunk_size: int = 256 * 1024,
        flush_interval_ns: int = 500_000_000,
        compression: str = "zstd",
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path}: refusing to overwrite an existing path")
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be > 0 bytes, got {chunk_size}")
        if flush_interval_ns <= 0:
            raise BagError(f"flush_interval_ns must be > 0, got {flush_interval_ns}")
        if compression not in ("zstd", ""):
            raise BagError(f"compression must be 'zstd' or '', got {compression!r}")
        self.chunk_size = chunk_size
        self.flush_interval_ns = flush_interval_ns
        self.compression = compression
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.mcap_name = f"{self.path.name}_0.mcap"
        self._mcap: McapWriter | None = None
        self._stream = None
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self._start: int | None = None
        self._end: int | None = None
        self._last_flush = 0
        self._closed = False

    # -- lifecycle --------------------------------------------------------------------------
    def open(self) -> None:
        """Create the directory and start the MCAP file."""
        if self._mcap is not None or self._closed:
            raise BagError(f"{self.path}: writer already opened")
        try:
            self.path.mkdir(parents=True)
            self._stream = (self.path / self.mcap_name).open("xb")
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create bag: {exc.strerror}") from None
        self._mcap = McapWriter(
            self._stream,
            chunk_size=self.chunk_size,
            compression=CompressionType.ZSTD if self.compression == "zstd" else CompressionType.NONE,
        )
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._last_flush = time.monotonic_ns()

    def close(self) -> None:
        """Finish the MCAP file (summary, ``rosbag2`` record) and write ``metadata.yaml``."""
        if self._mcap is None:
            return
        meta = self.metadata()
        try:
            self._mcap.add_metadata("rosbag2", {"serialized_metadata": dump_metadata(meta, top_level=False)})
            self._mcap.finish()
            self._stream.close()
        except OSError as exc:
            raise BagError(f"{self.path / self.mcap_name}: cannot finish: {exc.strerror}") from None
        finally:
            self._mcap = None
            self._closed = True
        write_metadata(self.path, meta)

    def __enter__(self) -> Writer:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _require_open(self) -> McapWriter:
        if self._mcap is None:
            raise BagError(f"{self.path}: writer is not open (call open() or use it as a context manager)")
        return self._mcap

    # -- topics and messages ------------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        msgtype: str,
        qos_profiles: Sequence[QosProfile] = (),
        serialization_format: str = "cdr",
        msgdef: str | None = None,
    ) -> None:
        """Declare a topic before writing to it.

        Parameters
        ----------
        name
            Topic name, e.g. ``/tf/state``.
        msgtype
            ``pkg/msg/Type``.
        qos_profiles
            The publishers' offered QoS (replayed by ``tf-bag play``).
        serialization_format
            Only ``'cdr'`` is written by this project.
        msgdef
            The full ``ros2msg`` definition; by default built from the installed ``.msg``
            files (:func:`tf_bag.msgdef.full_definition`).

        Raises
        ------
        BagError
            When the topic exists with another type, or the definition cannot be found.
        """
        mcap = self._require_open()
        if serialization_format != "cdr":
            raise BagError(f"topic {name}: serialization format {serialization_format!r} is not cdr")
        package, sub, type_name = split_type(msgtype)
        msgtype = f"{package}/{sub}/{type_name}"
        if name in self._topics:
            if self._topics[name].info.type != msgtype:
                raise BagError(
                    f"topic {name}: already added with type {self._topics[name].info.type}, not {msgtype}"
                )
            return
        if msgtype not in self._schemas:
            text = full_definition(msgtype) if msgdef is None else msgdef
            self._schemas[msgtype] = mcap.register_schema(msgtype, "ros2msg", text.encode("utf-8"))
        type_hash = type_description_hash(msgtype)
        profiles = tuple(qos_profiles)
        channel_id = mcap.register_channel(
            name,
            "cdr",
            self._schemas[msgtype],
            {"offered_qos_profiles": qos_to_yaml_string(list(profiles)), "topic_type_hash": type_hash},
        )
        self._topics[name] = _Topic(TopicInfo(name, msgtype, "cdr", profiles, type_hash, 0), channel_id)

    def write(self, topic: str, message: Any, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write one message.

        Parameters
        ----------
        topic
            A topic declared with :meth:`add_topic`.
        message
            CDR bytes (as received by a raw subscription) or an rclpy message object, which
            is serialised with ``rclpy.serialization.serialize_message``.
        log_time_ns
            Receive time, integer nanoseconds (the time ``play`` replays by).
        publish_time_ns
            Send time, integer nanoseconds; defaults to ``log_time_ns``.
        """
        mcap = self._require_open()
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f"{self.path}: topic {topic} was not added; call add_topic() first")
        if isinstance(message, (bytes, bytearray, memoryview)):
            data = bytes(message)
        else:
            actual = message_type_name(message)
            if actual != entry.info.type:
                raise BagError(f"topic {topic}: message of type {actual}, topic has {entry.info.type}")
            from rclpy.serialization import serialize_message

            data = serialize_message(message)
        if not isinstance(log_time_ns, int) or log_time_ns < 0:
            raise BagError(f"topic {topic}: log_time_ns must be a non-negative integer, got {log_time_ns!r}")
        publish = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        mcap.add_message(
            entry.channel_id, log_time=log_time_ns, data=data, publish_time=publish, sequence=entry.count
        )
        entry.count += 1
        self._start = log_time_ns if self._start is None else min(self._start, log_time_ns)
        self._end = log_time_ns if self._end is None else max(self._end, log_time_ns)
        if time.monotonic_ns() - self._last_flush >= self.flush_interval_ns:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the operating system."""
        mcap = self._require_open()
        try:
            mcap.flush()
        except OSError as exc:
            raise BagError(f"{self.path / self.mcap_name}: cannot flush: {exc.strerror}") from None
        self._last_flush = time.monotonic_ns()

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return sum(t.count for t in self._topics.values())

    def metadata(self) -> BagMetadata:
        """The bag metadata for what has been written so far."""
        start = self._start or 0
        duration = 0 if self._start is None else self._end - self._start
        count = self.message_count
        return BagMetadata(
            version=9,
            storage_identifier="mcap",
            relative_file_paths=(self.mcap_name,),
            starting_time_ns=start,
            duration_ns=duration,
            message_count=count,
            topics=tuple(
                TopicInfo(
                    t.info.name,
                    t.info.type,
                    "cdr",
                    t.info.offered_qos_profiles,
                    t.info.type_description_hash,
                    t.count,
                )
                for t in self._topics.values()
            ),
            files=(FileInfo(self.mcap_name, start, duration, count),),
            custom_data=self.custom_data,
            ros_distro=ROS_DISTRO,
        )
