"""A recorded flight read back from a bag.

The bag is the only input: its node-suite messages are fed, in log-time order, into the same
:class:`tf_ros.flight_record.FlightRecord` that ``tf-fly``'s monitor fills live, so a recorded flight
and a live one are turned into arrays (and scored) by one piece of code.

The CDR payloads are decoded by the ``rosbags`` type store (Jazzy), whose message objects carry the
same field names as rclpy's: it is about twice as fast as rclpy's deserializer on these messages
(dominated by the diagnostics' key-value lists), and it keeps the report independent of rclpy's
decoder. The project's own :class:`~tf_bag.reader.Reader` still does the reading, so a truncated bag
yields its readable messages.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from tf_bag.errors import BagError
from tf_bag.reader import Reader
from tf_ros.flight_record import TOPICS, FlightRecord


@dataclass
class RecordedFlight:
    """One flight from a bag: the collected messages, and any damage the reader met."""

    path: Path
    record: FlightRecord
    damage: list = field(default_factory=list)
    disagreements: list = field(default_factory=list)


def read_flight(path: str | Path, recover: bool = True) -> RecordedFlight:
    """Read a flight recorded by ``tf-fly --out`` (or ``tf-bag record`` of the node suite's topics).

    Parameters
    ----------
    path : str or Path
        Bag directory or ``.mcap`` file.
    recover : bool
        On a truncated or damaged bag, use the messages before the damage (the reader warns and records
        it in ``damage``) instead of raising :class:`BagError`.

    Raises
    ------
    BagError
        If the bag holds no ``/tf/state`` messages.
    """
    from rosbags.typesys import Stores, get_typestore

    from tf_core.config import load_aircraft
    from tf_ros.guards import CommandEnvelope

    store = get_typestore(Stores.ROS2_JAZZY)
    path = Path(path)
    record = FlightRecord(CommandEnvelope.from_aircraft(load_aircraft()))
    with Reader(path) as reader:
        present = [t for t in TOPICS if t in reader.topics]
        if TOPICS[0] not in present:
            raise BagError(f"{path}: no {TOPICS[0]} messages: not a recorded flight of the node suite")
        for m in reader.messages(present, recover=recover):
            msgtype = m.type if "/msg/" in m.type else m.type.replace("/", "/msg/", 1)
            try:
                msg = store.deserialize_cdr(m.data, msgtype)
            except Exception as exc:  # noqa: BLE001 - rosbags raises its own types; say which message
                if not recover:
                    raise BagError(
                        f"{path}: {m.topic} at {m.log_time_ns} ns: cannot decode {msgtype}: {exc}"
                    ) from exc
                # Counted and never used, as the live monitor does; the rest of the bag is read on.
                record.reject(m.topic, "malformed", f"at log time {m.log_time_ns} ns: {exc}")
                continue
            record.add(m.topic, msg)
        damage = list(reader.damage)
        disagreements = list(reader.disagreements)
    return RecordedFlight(path, record, damage, disagreements)
