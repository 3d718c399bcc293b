"""QoS profiles as rosbag2 stores them, without importing ROS.

rosbag2 keeps the QoS offered by each publisher of a topic so that a replay can offer the
same (a latched topic replays latched). Two encodings exist:

* metadata versions 4-8 and the MCAP channel metadata of older bags: policies as integers
  (``history: 3``), the whole list serialised into one YAML *string*;
* version 9 (Jazzy): policies as lower-case rmw names (``history: keep_last``); in
  ``metadata.yaml`` the list is a YAML sequence, in the MCAP channel metadata it is still a
  YAML string (yaml-cpp's dump of the same sequence).

Durations are ``sec``/``nsec`` pairs; ``{9223372036, 854775807}`` is rmw's "infinite", and
the Foxy-era infinities (``{2147483647, 4294967295}`` and friends) are normalised to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import yaml

from tf_bag.errors import BagError

#: rmw's RMW_DURATION_INFINITE in nanoseconds.
INFINITE_NS = 0x7FFFFFFFFFFFFFFF
_FOXY_INFINITIES = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


class History(IntEnum):
    """rmw_qos_history_policy_t."""

    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2
    UNKNOWN = 3


class Reliability(IntEnum):
    """rmw_qos_reliability_policy_t."""

    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2
    UNKNOWN = 3
    BEST_AVAILABLE = 4


class Durability(IntEnum):
    """rmw_qos_durability_policy_t."""

    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2
    UNKNOWN = 3
    BEST_AVAILABLE = 4


class Liveliness(IntEnum):
    """rmw_qos_liveliness_policy_t."""

    SYSTEM_DEFAULT = 0
    AUTOMATIC = 1
    MANUAL_BY_NODE = 2
    MANUAL_BY_TOPIC = 3
    UNKNOWN = 4
    BEST_AVAILABLE = 5


@dataclass(frozen=True)
class QosProfile:
    """One publisher's offered QoS, as stored in a bag.

    Durations are integer nanoseconds; :data:`INFINITE_NS` means infinite and ``0`` means
    "unspecified" (rmw's default).
    """

    history: History = History.KEEP_LAST
    depth: int = 10
    reliability: Reliability = Reliability.RELIABLE
    durability: Durability = Durability.VOLATILE
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: Liveliness = Liveliness.AUTOMATIC
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    @property
    def latched(self) -> bool:
        """True when the publisher keeps its last messages for late joiners (transient local)."""
        return self.durability is Durability.TRANSIENT_LOCAL


_POLICIES: dict[str, type[IntEnum]] = {
    'history': History,
    'reliability': Reliability,
    'durability': Durability,
    'liveliness': Liveliness,
}


def _duration_ns(item: Any, key: str, where: str) -> int:
    try:
        sec = int(item[key]['sec'])
        nsec = int(item[key]['nsec'])
    except (KeyError, TypeError, ValueError):
        raise BagError(f'{where}: QoS field {key!r} must be a mapping with integer sec and nsec') from None
    if (sec, nsec) in _FOXY_INFINITIES:
        return INFINITE_NS
    return min(sec * 1_000_000_000 + nsec, INFINITE_NS)


def _policy(item: Any, key: str, where: str) -> IntEnum:
    enum = _POLICIES[key]
    value = item.get(key)
    try:
        if isinstance(value, bool):
            raise ValueError
        if isinstance(value, int):
            return enum(value)
        return enum[str(value).upper()]
    except (KeyError, ValueError):
        allowed = ', '.join(m.name.lower() for m in enum)
        raise BagError(f'{where}: QoS {key} {value!r} is not one of {allowed} (or their integers)') from None


def parse_qos_profiles(data: str | list | None, where: str) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` in any rosbag2 encoding.

    Parameters
    ----------
    data
        A YAML string (versions 4-8, MCAP channel metadata) or an already-parsed list
        (``metadata.yaml`` version 9); empty or None gives no profiles.
    where
        File and topic, used in error messages.

    Returns
    -------
    list of QosProfile

    Raises
    ------
    BagError
        When the YAML is malformed or a policy or duration is invalid.
    """
    if data is None or data == '' or data == []:
        return []
    if isinstance(data, str):
        try:
            data = yaml.safe_load(data)
        except yaml.YAMLError as exc:
            raise BagError(f'{where}: offered_qos_profiles is not valid YAML: {exc}') from None
        if data is None:
            return []
    if not isinstance(data, list):
        raise BagError(f'{where}: offered_qos_profiles must be a list, got {type(data).__name__}')
    profiles = []
    for item in data:
        if not isinstance(item, dict):
            raise BagError(f'{where}: each offered QoS profile must be a mapping')
        try:
            depth = int(item.get('depth', 0))
        except (TypeError, ValueError):
            raise BagError(f'{where}: QoS depth {item.get("depth")!r} is not an integer') from None
        profiles.append(QosProfile(
            history=_policy(item, 'history', where),
            depth=depth,
            reliability=_policy(item, 'reliability', where),
            durability=_policy(item, 'durability', where),
            deadline_ns=_duration_ns(item, 'deadline', where),
            lifespan_ns=_duration_ns(item, 'lifespan', where),
            liveliness=_policy(item, 'liveliness', where),
            liveliness_lease_duration_ns=_duration_ns(item, 'liveliness_lease_duration', where),
            avoid_ros_namespace_conventions=bool(item.get('avoid_ros_namespace_conventions', False)),
        ))
    return profiles


def _split(ns: int) -> dict[str, int]:
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def qos_to_dicts(profiles: list[QosProfile]) -> list[dict[str, Any]]:
    """Version-9 form: a list of mappings with rmw policy names, as in Jazzy's metadata.yaml."""
    return [
        {
            'history': p.history.name.lower(),
            'depth': p.depth,
            'reliability': p.reliability.name.lower(),
            'durability': p.durability.name.lower(),
            'deadline': _split(p.deadline_ns),
            'lifespan': _split(p.lifespan_ns),
            'liveliness': p.liveliness.name.lower(),
            'liveliness_lease_duration': _split(p.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': p.avoid_ros_namespace_conventions,
        }
        for p in profiles
    ]


def qos_to_yaml_string(profiles: list[QosProfile]) -> str:
    """Version-9 string form, laid out as yaml-cpp's ``YAML::Dump`` writes it for MCAP channels."""
    lines: list[str] = []
    for d in qos_to_dicts(profiles):
        first = True
        for key, value in d.items():
            prefix = '- ' if first else '  '
            first = False
            if isinstance(value, dict):
                lines.append(f'{prefix}{key}:')
                lines.extend(f'    {k}: {v}' for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f'{prefix}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{prefix}{key}: {value}')
    return '\n'.join(lines)


def qos_from_rclpy(profile: Any) -> QosProfile:
    """Convert an ``rclpy.qos.QoSProfile`` (e.g. from ``get_publishers_info_by_topic``)."""
    return QosProfile(
        history=History(int(profile.history)),
        depth=int(profile.depth),
        reliability=Reliability(int(profile.reliability)),
        durability=Durability(int(profile.durability)),
        deadline_ns=min(int(profile.deadline.nanoseconds), INFINITE_NS),
        lifespan_ns=min(int(profile.lifespan.nanoseconds), INFINITE_NS),
        liveliness=Liveliness(int(profile.liveliness)),
        liveliness_lease_duration_ns=min(int(profile.liveliness_lease_duration.nanoseconds), INFINITE_NS),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def replay_qos(profiles: list[QosProfile], depth: int = 10) -> Any:
    """The rclpy QoS a player offers for a topic recorded with ``profiles``.

    Follows rosbag2's ``adapt_offer_to_recorded_offers``: reliability and durability as
    recorded (so latched stays latched), a finite lifespan kept, history KEEP_LAST with at
    least ``depth``; with no (or unknown) profiles, reliable volatile.
    """
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    known = [p for p in profiles if p.reliability in (Reliability.RELIABLE, Reliability.BEST_EFFORT)]
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    lifespan = None
    keep = depth
    if known:
        if all(p.reliability is Reliability.BEST_EFFORT for p in known):
            reliability = ReliabilityPolicy.BEST_EFFORT
        if all(p.durability is Durability.TRANSIENT_LOCAL for p in known):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        spans = {p.lifespan_ns for p in known}
        if len(spans) == 1 and 0 < next(iter(spans)) < INFINITE_NS:
            lifespan = Duration(nanoseconds=next(iter(spans)))
        keep = max(depth, *(p.depth for p in known))
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=keep, reliability=reliability,
                     durability=durability)
    if lifespan is not None:
        qos.lifespan = lifespan
    return qos
