"""rosbag2 ``metadata.yaml``: parse versions 4-9, write version 9 (Jazzy).

The schema is rosbag2's ``BagMetadata`` (``rosbag2_storage/yaml.hpp``), typed as rosbags types it
(:class:`rosbags.rosbag2.metadata.Metadata` and its TypedDicts); the QoS lists in it are converted by
rosbags (:mod:`tf_bag.qos`). Times are integer nanoseconds: ``starting_time.nanoseconds_since_epoch``
and ``duration.nanoseconds``.

Kept here, because rosbags does not offer it apart from its own reader and writer:

* :func:`parse_metadata`: rosbags' reader checks only the version and reports a missing key as
  ``A metadata key is missing KeyError(...)``, without the entry; this parser checks every field's
  presence and type and names the file, the entry (``topics_with_message_count[3]``) and the field;
* :func:`dump_metadata`: rosbags' ``Writer`` writes the document only when it closes its own bag, with
  ``ros_distro: rosbags`` and the keys sorted; a bag of ours (and ``tf-bag reindex``) writes the record
  in rosbag2 Jazzy's key order, with ``ros_distro: jazzy``, also into the MCAP ``rosbag2`` record.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2.metadata import Metadata

from tf_bag._yaml import safe_load
from tf_bag.errors import BagError
from tf_bag.qos import QosProfile, parse_qos_profiles, qos_to_dicts

METADATA_FILE = "metadata.yaml"
WRITE_VERSION = 9
READ_VERSIONS = range(4, 10)
ROS_DISTRO = "jazzy"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: tuple[QosProfile, ...]
    type_description_hash: str
    message_count: int


@dataclass(frozen=True)
class FileInfo:
    """One storage file of a bag (times in integer nanoseconds)."""

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int


@dataclass(frozen=True)
class BagMetadata:
    """The content of ``metadata.yaml`` (times in integer nanoseconds)."""

    version: int
    storage_identifier: str
    relative_file_paths: tuple[str, ...]
    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    files: tuple[FileInfo, ...] = ()
    compression_format: str = ""
    compression_mode: str = ""
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ""


def _get(node: Any, key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if not isinstance(node, dict) or key not in node:
        raise BagError(f"{where}: missing field {key!r}")
    value = node[key]
    if kind is int and isinstance(value, bool) or not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise BagError(f"{where}: field {key!r} must be {names}, got {value!r}")
    return value


def parse_metadata(text: str, where: str) -> BagMetadata:
    """Parse a ``metadata.yaml`` document of version 4 to 9.

    Parameters
    ----------
    text
        The YAML text.
    where
        The file name, for error messages.

    Raises
    ------
    BagError
        On invalid YAML, an unsupported version, a missing field or a wrong type; the
        message names the file and the field.
    """
    try:
        doc = safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f"{where}: not valid YAML: {exc}") from None
    info = _get(doc, "rosbag2_bagfile_information", dict, where)
    version = _get(info, "version", int, where)
    if version not in READ_VERSIONS:
        raise BagError(f"{where}: metadata version {version} is not supported (4 to 9)")
    topics = []
    for i, entry in enumerate(_get(info, "topics_with_message_count", list, where)):
        here = f"{where}: topics_with_message_count[{i}]"
        meta = _get(entry, "topic_metadata", dict, here)
        name = _get(meta, "name", str, here)
        topics.append(
            TopicInfo(
                name=name,
                type=_get(meta, "type", str, here),
                serialization_format=_get(meta, "serialization_format", str, here),
                offered_qos_profiles=tuple(
                    parse_qos_profiles(meta.get("offered_qos_profiles"), f"{where}: topic {name}")
                ),
                type_description_hash=str(meta.get("type_description_hash") or ""),
                message_count=_get(entry, "message_count", int, here),
            )
        )
    files = []
    if version >= 5:
        for i, entry in enumerate(info.get("files") or []):
            here = f"{where}: files[{i}]"
            files.append(
                FileInfo(
                    path=_get(entry, "path", str, here),
                    starting_time_ns=_get(
                        _get(entry, "starting_time", dict, here), "nanoseconds_since_epoch", int, here
                    ),
                    duration_ns=_get(_get(entry, "duration", dict, here), "nanoseconds", int, here),
                    message_count=_get(entry, "message_count", int, here),
                )
            )
    custom = info.get("custom_data") or {}
    if not isinstance(custom, dict):
        raise BagError(f"{where}: field custom_data must be a mapping")
    return BagMetadata(
        version=version,
        storage_identifier=_get(info, "storage_identifier", str, where),
        relative_file_paths=tuple(_get(info, "relative_file_paths", list, where)),
        starting_time_ns=_get(
            _get(info, "starting_time", dict, where), "nanoseconds_since_epoch", int, where
        ),
        duration_ns=_get(_get(info, "duration", dict, where), "nanoseconds", int, where),
        message_count=_get(info, "message_count", int, where),
        topics=tuple(topics),
        files=tuple(files),
        compression_format=str(info.get("compression_format") or ""),
        compression_mode=str(info.get("compression_mode") or ""),
        custom_data={str(k): str(v) for k, v in custom.items()},
        ros_distro=str(info.get("ros_distro") or ""),
    )


def read_metadata(path: Path) -> BagMetadata:
    """Read and parse ``path`` (a ``metadata.yaml``); errors name the file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise BagError(f"{path}: cannot read metadata: {exc.strerror}") from None
    return parse_metadata(text, str(path))


def metadata_dict(meta: BagMetadata) -> Metadata:
    """The version-9 mapping (without the top-level key) that rosbag2 Jazzy serialises, in its key
    order (rosbags' :class:`~rosbags.rosbag2.metadata.Metadata` schema)."""
    return {
        "version": WRITE_VERSION,
        "storage_identifier": meta.storage_identifier,
        "duration": {"nanoseconds": meta.duration_ns},
        "starting_time": {"nanoseconds_since_epoch": meta.starting_time_ns},
        "message_count": meta.message_count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": qos_to_dicts(list(t.offered_qos_profiles)),
                    "type_description_hash": t.type_description_hash,
                },
                "message_count": t.message_count,
            }
            for t in meta.topics
        ],
        "compression_format": meta.compression_format,
        "compression_mode": meta.compression_mode,
        "relative_file_paths": list(meta.relative_file_paths),
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.starting_time_ns},
                "duration": {"nanoseconds": f.duration_ns},
                "message_count": f.message_count,
            }
            for f in meta.files
        ],
        "custom_data": dict(meta.custom_data) or None,
        "ros_distro": meta.ros_distro or ROS_DISTRO,
    }


def dump_metadata(meta: BagMetadata, *, top_level: bool = True) -> str:
    """Serialise ``meta`` as version-9 YAML.

    With ``top_level`` the document is wrapped in ``rosbag2_bagfile_information`` (the
    ``metadata.yaml`` form); without, it is the form rosbag2 stores in the MCAP ``rosbag2``
    metadata record under ``serialized_metadata``.
    """
    body = metadata_dict(meta)
    doc = {"rosbag2_bagfile_information": body} if top_level else body
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False, width=1_000_000)


def write_metadata(directory: Path, meta: BagMetadata) -> Path:
    """Write ``directory/metadata.yaml`` atomically (a crash never leaves half a file)."""
    target = directory / METADATA_FILE
    tmp = directory / (METADATA_FILE + ".tmp")
    try:
        tmp.write_text(dump_metadata(meta), encoding="utf-8")
        tmp.replace(target)
    except OSError as exc:
        raise BagError(f"{target}: cannot write metadata: {exc.strerror}") from None
    return target
