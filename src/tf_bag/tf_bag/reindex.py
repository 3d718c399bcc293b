"""Rebuild ``metadata.yaml`` of a bag directory from its ``.mcap`` files.

Needed after a writer was killed before :meth:`tf_bag.Writer.close`: the MCAP file then has
no summary and the directory no ``metadata.yaml``, but every flushed chunk is readable.

Every chunk is read and its CRC checked (the summary of an intact-looking file is not trusted); a
damaged chunk is skipped and reported, and the messages after it are counted. A file that is not
MCAP at all is refused before anything is written, and an existing ``metadata.yaml`` that the new
one would change is kept as ``metadata.yaml.bak`` (``.bak1``, ... if that exists).
"""

from __future__ import annotations

import warnings
from pathlib import Path

from tf_bag.errors import BagDamageWarning, BagError
from tf_bag.mcapio import Damage, McapScanner
from tf_bag.metadata import METADATA_FILE, ROS_DISTRO, BagMetadata, FileInfo, TopicInfo, write_metadata
from tf_bag.qos import parse_qos_profiles
from tf_bag.reader import _normal_type


def reindex(bag: Path | str) -> tuple[BagMetadata, list[Damage]]:
    """Scan every ``*.mcap`` in ``bag`` and (re)write ``bag/metadata.yaml`` (version 9).

    Parameters
    ----------
    bag
        A bag directory.

    Returns
    -------
    metadata, damage
        What was written, and the damage found (messages after a damage point are not
        counted; a warning is issued for each).

    Raises
    ------
    BagError
        When ``bag`` is not a directory or holds no ``.mcap`` file.
    """
    bag = Path(bag)
    if not bag.is_dir():
        raise BagError(f"{bag}: not a bag directory")
    files = sorted(bag.glob("*.mcap"))
    if not files:
        raise BagError(f"{bag}: no .mcap file to reindex")
    topics: dict[str, TopicInfo] = {}
    counts: dict[str, int] = {}
    file_infos = []
    damage = []
    scans = []
    for path in files:
        c = McapScanner(path).scan(skip_bad_chunks=True)
        if c.damage is not None and c.damage.offset == 0:
            raise BagError(
                f"{path}: not an MCAP file ({path.stat().st_size} bytes, {c.damage.reason}); nothing written"
            )
        scans.append((path, c))
    for path, c in scans:
        for d in c.skipped:
            damage.append(d)
            warnings.warn(d.message(), BagDamageWarning, stacklevel=2)
        if c.damage is not None:
            damage.append(c.damage)
            warnings.warn(
                f"{c.damage.message()}; indexing the {c.message_count} messages before it",
                BagDamageWarning,
                stacklevel=2,
            )
        for cid, ch in c.channels.items():
            schema = c.schemas.get(ch.schema_id)
            counts[ch.topic] = counts.get(ch.topic, 0) + c.channel_counts.get(cid, 0)
            topics.setdefault(
                ch.topic,
                TopicInfo(
                    name=ch.topic,
                    type=_normal_type(schema.name) if schema else "",
                    serialization_format=ch.message_encoding,
                    offered_qos_profiles=tuple(
                        parse_qos_profiles(
                            ch.metadata.get("offered_qos_profiles"), f"{path}: channel {ch.topic}"
                        )
                    ),
                    type_description_hash=ch.metadata.get("topic_type_hash", ""),
                    message_count=0,
                ),
            )
        start = c.start_time_ns or 0
        duration = 0 if c.start_time_ns is None else c.end_time_ns - c.start_time_ns
        file_infos.append(FileInfo(path.name, start, duration, c.message_count))
    counted = [f for f in file_infos if f.message_count]
    start = min((f.starting_time_ns for f in counted), default=0)
    end = max((f.starting_time_ns + f.duration_ns for f in counted), default=0)
    meta = BagMetadata(
        version=9,
        storage_identifier="mcap",
        relative_file_paths=tuple(f.path for f in file_infos),
        starting_time_ns=start,
        duration_ns=end - start,
        message_count=sum(f.message_count for f in file_infos),
        topics=tuple(
            TopicInfo(
                t.name,
                t.type,
                t.serialization_format,
                t.offered_qos_profiles,
                t.type_description_hash,
                counts[t.name],
            )
            for t in topics.values()
        ),
        files=tuple(file_infos),
        ros_distro=ROS_DISTRO,
    )
    old = bag / METADATA_FILE
    if old.is_file():
        before = old.read_bytes()
        write_metadata(bag, meta)
        if old.read_bytes() != before:
            backup = bag / f"{METADATA_FILE}.bak"
            n = 0
            while backup.exists():
                n += 1
                backup = bag / f"{METADATA_FILE}.bak{n}"
            backup.write_bytes(before)
    else:
        write_metadata(bag, meta)
    return meta, damage


__all__ = ["METADATA_FILE", "reindex"]
