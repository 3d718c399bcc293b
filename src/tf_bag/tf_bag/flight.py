"""A recorded flight read back from a bag.

The bag is the only input: its node-suite messages are fed, in log-time order, into the same
:class:`tf_ros.flight_record.FlightRecord` that ``tf-fly``'s monitor fills live, so a recorded flight
and a live one are turned into arrays (and scored) by one piece of code.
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
    path = Path(path)
    record = FlightRecord()
    with Reader(path) as reader:
        present = [t for t in TOPICS if t in reader.topics]
        if TOPICS[0] not in present:
            raise BagError(f"{path}: no {TOPICS[0]} messages: not a recorded flight of the node suite")
        for m in reader.decoded(present, recover=recover):
            record.add(m.topic, m.message)
        damage = list(reader.damage)
    return RecordedFlight(path, record, damage)
