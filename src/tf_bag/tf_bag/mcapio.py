"""Low-level MCAP reading that survives damage.

The ``mcap`` package reads intact files well but, on a truncated or corrupt file, fails
without saying where and without the messages before the damage. This module walks the
records itself (``opcode:u8, length:u64, content``), parses each with ``mcap.records`` and
reports the first damaged record by byte offset, after every message before it.

Messages come out in log-time order: sorted within a chunk and merged across chunks, which
is exact when chunks are written in time order (as rosbag2 and :class:`tf_bag.Writer` do).
"""

from __future__ import annotations

import heapq
import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Header, Message, Metadata, Schema

from tf_bag.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = struct.Struct("<BQ")


class Damage(NamedTuple):
    """Where a file stops being readable."""

    path: str
    offset: int
    reason: str

    def message(self) -> str:
        """A one-line description naming the file and the byte offset."""
        return f"{self.path}: damaged at byte offset {self.offset}: {self.reason}"


class RawRecord(NamedTuple):
    """One message as stored: channel id, times in integer nanoseconds, CDR bytes."""

    channel_id: int
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass
class McapContents:
    """What an MCAP file declares: schemas, channels, counts and times (integer ns)."""

    path: str
    profile: str = ""
    library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    channel_counts: dict[int, int] = field(default_factory=dict)
    start_time_ns: int | None = None
    end_time_ns: int | None = None
    metadata: list[Metadata] = field(default_factory=list)
    damage: Damage | None = None
    skipped: list[Damage] = field(default_factory=list)
    """Damaged chunks that were skipped (only when scanning with ``skip_bad_chunks``)."""
    from_summary: bool = False

    @property
    def message_count(self) -> int:
        """Number of messages in the file (readable part only, if damaged)."""
        return sum(self.channel_counts.values())


class _Damaged(Exception):
    def __init__(self, offset: int, reason: str) -> None:
        super().__init__(reason)
        self.offset = offset
        self.reason = reason


MAX_CHUNK_BYTES = 1 << 32
"""The largest uncompressed chunk a header may announce (4 GiB; rosbag2's chunks are about 768 KiB
and mcap's writer's 1 MiB): a larger size is damage, not an allocation to attempt."""


def _decompress(chunk: Chunk, offset: int) -> bytes:
    if not 0 <= chunk.uncompressed_size <= MAX_CHUNK_BYTES:
        raise _Damaged(
            offset,
            f"chunk header announces {chunk.uncompressed_size} uncompressed bytes: allowed range "
            f"[0, {MAX_CHUNK_BYTES}]",
        )
    if chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "zstd":
        try:
            data = zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size
            )
        except zstandard.ZstdError as exc:
            raise _Damaged(offset, f"zstd chunk does not decompress: {exc}") from None
    elif chunk.compression == "lz4":
        try:
            import lz4.frame

            data = lz4.frame.decompress(chunk.data)
        except ImportError:
            raise _Damaged(offset, "lz4-compressed chunk but the lz4 package is not installed") from None
        except RuntimeError as exc:
            raise _Damaged(offset, f"lz4 chunk does not decompress: {exc}") from None
    else:
        raise _Damaged(offset, f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise _Damaged(
            offset, f"chunk decompresses to {len(data)} bytes, header says {chunk.uncompressed_size}"
        )
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise _Damaged(offset, "chunk CRC mismatch")
    return data


def _parse(opcode: int, content: bytes, offset: int):
    stream = ReadDataStream(io.BytesIO(content))
    try:
        if opcode == Opcode.MESSAGE:
            return Message.read(stream, len(content))
        if opcode == Opcode.SCHEMA:
            return Schema.read(stream)
        if opcode == Opcode.CHANNEL:
            return Channel.read(stream)
        if opcode == Opcode.CHUNK:
            return Chunk.read(stream)
        if opcode == Opcode.METADATA:
            return Metadata.read(stream)
        if opcode == Opcode.HEADER:
            return Header.read(stream)
    except Exception as exc:  # noqa: BLE001 - any parse failure of a record is damage at its offset
        raise _Damaged(offset, f"record opcode 0x{opcode:02x} does not parse: {exc!r}") from None
    return None


def _walk(buf: bytes, base: int, end_ok: bool) -> Iterator[tuple[int, int, bytes]]:
    """Yield (offset, opcode, content) for the records in ``buf`` (offsets relative to ``base``)."""
    pos = 0
    size = len(buf)
    while pos < size:
        if size - pos < _RECORD_HEADER.size:
            raise _Damaged(base + pos, f"record header cut short ({size - pos} of 9 bytes)")
        opcode, length = _RECORD_HEADER.unpack_from(buf, pos)
        start = pos + _RECORD_HEADER.size
        if length > size - start:
            raise _Damaged(
                base + pos,
                f"record opcode 0x{opcode:02x} declares {length} bytes, only {size - start} remain",
            )
        yield base + pos, opcode, buf[start : start + length]
        pos = start + length
        if opcode == Opcode.FOOTER and end_ok:
            return


class McapScanner:
    """Sequential, damage-tolerant reader of one MCAP file.

    Parameters
    ----------
    path
        The ``.mcap`` file.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)

    def _data(self) -> bytes:
        try:
            return self.path.read_bytes()
        except OSError as exc:
            raise BagError(f"{self.path}: cannot read: {exc.strerror}") from None

    def contents(self) -> McapContents:
        """Schemas, channels, counts and times: from the summary if intact, else by a scan."""
        summary = self._from_summary()
        if summary is not None:
            return summary
        return self.scan()

    def scan(self, skip_bad_chunks: bool = False) -> McapContents:
        """Schemas, channels, counts and times from reading every record (every chunk's CRC checked).

        With ``skip_bad_chunks`` a chunk that fails its CRC or does not decompress or parse is skipped
        (listed in ``skipped``) and the scan goes on; its messages are not counted.
        """
        contents = McapContents(path=str(self.path))
        for _ in self._scan(contents, None, None, None, count=True, skip_bad_chunks=skip_bad_chunks):
            pass
        return contents

    def _from_summary(self) -> McapContents | None:
        try:
            with self.path.open("rb") as fh:
                reader = make_reader(fh)
                header = reader.get_header()
                summary = reader.get_summary()
                if summary is None or summary.statistics is None:
                    return None
                metadata = list(reader.iter_metadata())
        except Exception:  # noqa: BLE001 - any failure here means "use the sequential scan"
            return None
        stats = summary.statistics
        empty = stats.message_count == 0
        return McapContents(
            path=str(self.path),
            profile=header.profile,
            library=header.library,
            schemas=dict(summary.schemas),
            channels=dict(summary.channels),
            channel_counts={cid: int(stats.channel_message_counts.get(cid, 0)) for cid in summary.channels},
            start_time_ns=None if empty else stats.message_start_time,
            end_time_ns=None if empty else stats.message_end_time,
            metadata=metadata,
            from_summary=True,
        )

    def messages(
        self,
        contents: McapContents,
        channel_ids: set[int] | None = None,
        start_ns: int | None = None,
        stop_ns: int | None = None,
        skip_bad_chunks: bool = False,
    ) -> Iterator[RawRecord]:
        """Yield messages in log-time order with ``start_ns <= log_time < stop_ns``.

        Damage found on the way is stored in ``contents.damage`` after every readable
        message has been yielded; the caller decides whether it is an error. With
        ``skip_bad_chunks`` a damaged chunk is skipped (``contents.skipped``) and reading goes on.
        """
        yield from self._scan(
            contents, channel_ids, start_ns, stop_ns, count=False, skip_bad_chunks=skip_bad_chunks
        )

    def _scan(
        self,
        contents: McapContents,
        channel_ids: set[int] | None,
        start_ns: int | None,
        stop_ns: int | None,
        count: bool,
        skip_bad_chunks: bool = False,
    ) -> Iterator[RawRecord]:
        buf = self._data()
        heap: list[tuple[int, int, RawRecord]] = []
        serial = 0

        def wanted(msg: Message) -> bool:
            return (
                (channel_ids is None or msg.channel_id in channel_ids)
                and (start_ns is None or msg.log_time >= start_ns)
                and (stop_ns is None or msg.log_time < stop_ns)
            )

        def note(msg: Message) -> None:
            if count:
                cid = msg.channel_id
                contents.channel_counts[cid] = contents.channel_counts.get(cid, 0) + 1
                t = msg.log_time
                first, last = contents.start_time_ns, contents.end_time_ns
                contents.start_time_ns = t if first is None else min(t, first)
                contents.end_time_ns = t if last is None else max(t, last)

        data_ended = False
        try:
            if buf[:8] != MAGIC:
                raise _Damaged(0, "does not start with the MCAP magic bytes")
            for offset, opcode, content in _walk(buf[8:], 8, end_ok=True):
                if opcode == Opcode.FOOTER:
                    break
                if opcode == Opcode.DATA_END:
                    data_ended = True
                if data_ended:
                    # Summary records repeat what the data section declared; walking them
                    # only checks that the file is complete.
                    continue
                if opcode == Opcode.CHUNK:
                    try:
                        chunk = _parse(opcode, content, offset)
                        skip = (
                            not count
                            and contents.from_summary
                            and (
                                (start_ns is not None and chunk.message_end_time < start_ns)
                                or (stop_ns is not None and chunk.message_start_time >= stop_ns)
                            )
                        )
                        if skip:
                            continue
                        inner = _decompress(chunk, offset)
                        records = [
                            _parse(iop, icontent, offset)
                            for _, iop, icontent in _walk(inner, offset, end_ok=False)
                        ]
                    except _Damaged as exc:
                        if not skip_bad_chunks:
                            raise
                        # The record's own length frames it, so the next record is still found.
                        contents.skipped.append(
                            Damage(
                                str(self.path), exc.offset, f"{exc.reason}; chunk skipped, reading went on"
                            )
                        )
                        continue
                    batch = []
                    for record in records:
                        if isinstance(record, Message):
                            note(record)
                            if wanted(record):
                                batch.append(record)
                        else:
                            self._declare(contents, record)
                    batch.sort(key=lambda m: m.log_time)
                    # Everything already pending that is not later than this chunk's first
                    # message can go out: later chunks start later still.
                    first = batch[0].log_time if batch else chunk.message_start_time
                    while heap and heap[0][0] <= first:
                        yield heapq.heappop(heap)[2]
                    for msg in batch:
                        serial += 1
                        record = RawRecord(msg.channel_id, msg.log_time, msg.publish_time, msg.data)
                        heapq.heappush(heap, (msg.log_time, serial, record))
                else:
                    record = _parse(opcode, content, offset)
                    if isinstance(record, Message):
                        note(record)
                        if wanted(record):
                            serial += 1
                            heapq.heappush(
                                heap,
                                (
                                    record.log_time,
                                    serial,
                                    RawRecord(
                                        record.channel_id, record.log_time, record.publish_time, record.data
                                    ),
                                ),
                            )
                    elif isinstance(record, Header):
                        contents.profile, contents.library = record.profile, record.library
                    elif isinstance(record, Metadata):
                        if count:
                            contents.metadata.append(record)
                    else:
                        self._declare(contents, record)
            else:
                if data_ended:
                    raise _Damaged(
                        len(buf),
                        "file ends inside the summary section (no Footer record); all messages were read",
                    )
                raise _Damaged(
                    len(buf),
                    "file ends before the data section is closed (no DataEnd record); "
                    "the writer was probably interrupted",
                )
        except _Damaged as exc:
            reason = exc.reason
            if data_ended and "summary section" not in reason:
                reason = f"in the summary section (all messages were read): {reason}"
            contents.damage = Damage(str(self.path), exc.offset, reason)
        while heap:
            yield heapq.heappop(heap)[2]

    @staticmethod
    def _declare(contents: McapContents, record: object) -> None:
        if isinstance(record, Schema):
            contents.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            contents.channels.setdefault(record.id, record)
            contents.channel_counts.setdefault(record.id, 0)
