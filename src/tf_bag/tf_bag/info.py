"""Human-readable summary of a bag, laid out like ``ros2 bag info``."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from tf_bag.reader import Reader
from tf_bag.services import is_service_event_topic, service_name, service_type


def _human_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "(no messages)"
    when = dt.datetime.fromtimestamp(ns / 1e9, tz=dt.UTC)
    sec, nsec = divmod(ns, 1_000_000_000)
    return f"{when:%b %d %Y %H:%M:%S}.{nsec:09d} ({sec}.{nsec:09d})"


def _qos_summary(profiles) -> str:
    if not profiles:
        return "none recorded"
    return "; ".join(
        f"{p.reliability.name.lower()}/{p.durability.name.lower()}/{p.history.name.lower()}({p.depth})"
        for p in profiles
    )


def format_info(path: Path | str) -> str:
    """The ``tf-bag info`` text for the bag at ``path`` (a directory or an ``.mcap`` file)."""
    with Reader(path) as reader:
        files = reader.files
        size = sum(f.stat().st_size for f in files)
        meta = reader.metadata
        lines = [
            f"Files:             {', '.join(f.name for f in files)}",
            f"Bag size:          {_human_size(size)}",
            "Storage id:        mcap",
            f"Metadata:          {f'version {meta.version}' if meta else 'none (read from the .mcap)'}",
            f"ROS Distro:        {(meta.ros_distro if meta else '') or 'unknown'}",
            f"Duration:          {reader.duration_ns / 1e9:.9f}s",
            f"Start:             {_stamp(reader.start_time_ns)}",
            f"End:               {_stamp(reader.end_time_ns)}",
        ]
        # As ros2 bag info (Jazzy): service events are listed as services with their event count,
        # and not counted as topic messages.
        everything = sorted(reader.topics.values(), key=lambda t: t.name)
        services = [t for t in everything if is_service_event_topic(t.name, t.type)]
        topics = [t for t in everything if t not in services]
        events = sum(t.message_count for t in services)
        lines.append(f"Messages:          {reader.message_count - events}")
        lines.append(f"Topic information: {len(topics)} topics")
        for t in topics:
            qos = _qos_summary(t.offered_qos_profiles)
            lines.append(
                f"  Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | "
                f"Serialization Format: {t.serialization_format} | QoS: {qos}"
            )
        lines.append(f"Service:           {len(services)}")
        lines.append(f"Service information: {len(services)} services" if services else "Service information:")
        for t in services:
            lines.append(
                f"  Service: {service_name(t.name)} | Type: {service_type(t.type)} | "
                f"Event Count: {t.message_count} | Serialization Format: {t.serialization_format}"
            )
        for d in reader.damage:
            lines.append(f"DAMAGE: {d.message()}")
        for text in reader.disagreements:
            lines.append(f"DISAGREEMENT: {text}")
    return "\n".join(lines)
