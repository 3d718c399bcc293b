"""QoS profiles as rosbag2 stores them, on rosbags' QoS model, without importing ROS.

rosbag2 keeps the QoS offered by each publisher of a topic so that a replay can offer the
same (a latched topic replays latched). Two encodings exist:

* metadata versions 4-8 and the MCAP channel metadata of older bags: policies as integers
  (``history: 3``), the whole list serialised into one YAML *string*;
* version 9 (Jazzy): policies as lower-case rmw names (``history: keep_last``); in
  ``metadata.yaml`` the list is a YAML sequence, in the MCAP channel metadata it is still a
  YAML string (yaml-cpp's dump of the same sequence).

What rosbags provides is used as is: the record and its policy enums
(:class:`rosbags.interfaces.Qos`, ``QosHistory``, ``QosReliability``, ``QosDurability``,
``QosLiveliness``, ``QosTime``), the policy conversion of a checked profile
(:func:`rosbags.rosbag2.metadata.parse_qos`) and the version-9 mapping
(:func:`rosbags.rosbag2.metadata.dump_qos_v9`). A :class:`QosProfile` *is* a rosbags ``Qos`` (a
subclass that only adds defaults), so profiles pass to and from rosbags unchanged.

Kept here, because rosbags does not do it:

* strict validation (:func:`parse_qos_profiles`): rosbags turns an unknown policy into ``UNKNOWN``
  and a missing key into a bare ``KeyError``; a bag of ours names the file, the topic and the field,
  and the allowed values;
* the Foxy-era infinities (``{2147483647, 4294967295}`` and friends) normalised to rmw's
  ``{9223372036, 854775807}`` (rosbags keeps them as stored);
* the yaml-cpp layout of the channel-metadata string (:func:`qos_to_yaml_string`): rosbags dumps it
  with ruamel, keys sorted alphabetically, where rosbag2 Jazzy writes them in declaration order;
* rclpy conversions (:func:`qos_from_rclpy`, :func:`replay_qos`): rosbags has no rclpy.

Durations are ``sec``/``nsec`` pairs (:class:`~rosbags.interfaces.QosTime`); :data:`INFINITE` is rmw's
"infinite" and ``QosTime(0, 0)`` "unspecified" (rmw's default).
"""

from __future__ import annotations

from typing import Any

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from tf_bag._yaml import safe_load
from tf_bag.errors import BagError

#: rmw's RMW_DURATION_INFINITE in nanoseconds.
INFINITE_NS = 0x7FFFFFFFFFFFFFFF
#: rmw's RMW_DURATION_INFINITE as rosbag2 stores it.
INFINITE = QosTime(INFINITE_NS // 1_000_000_000, INFINITE_NS % 1_000_000_000)
_FOXY_INFINITIES = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}

# The policy enums are rosbags' (rmw's values); the short names are this package's API.
History = QosHistory
Reliability = QosReliability
Durability = QosDurability
Liveliness = QosLiveliness


class QosProfile(Qos):
    """One publisher's offered QoS, as stored in a bag: a rosbags :class:`~rosbags.interfaces.Qos`
    with rclpy's defaults (keep last 10, reliable, volatile, automatic liveliness, infinite times)."""

    __slots__ = ()

    def __new__(
        cls,
        history: QosHistory = QosHistory.KEEP_LAST,
        depth: int = 10,
        reliability: QosReliability = QosReliability.RELIABLE,
        durability: QosDurability = QosDurability.VOLATILE,
        deadline: QosTime = INFINITE,
        lifespan: QosTime = INFINITE,
        liveliness: QosLiveliness = QosLiveliness.AUTOMATIC,
        liveliness_lease_duration: QosTime = INFINITE,
        avoid_ros_namespace_conventions: bool = False,
    ) -> QosProfile:
        return super().__new__(
            cls,
            history,
            depth,
            reliability,
            durability,
            deadline,
            lifespan,
            liveliness,
            liveliness_lease_duration,
            avoid_ros_namespace_conventions,
        )

    @property
    def latched(self) -> bool:
        """True when the publisher keeps its last messages for late joiners (transient local)."""
        return self.durability is QosDurability.TRANSIENT_LOCAL


def duration_ns(time: QosTime) -> int:
    """A QoS duration in integer nanoseconds, capped at :data:`INFINITE_NS`."""
    return min(time.sec * 1_000_000_000 + time.nsec, INFINITE_NS)


_POLICIES: dict[str, type] = {
    "history": QosHistory,
    "reliability": QosReliability,
    "durability": QosDurability,
    "liveliness": QosLiveliness,
}
_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def _qos_time(ns: int) -> QosTime:
    """Integer nanoseconds (capped at infinite) as the sec/nsec pair rosbag2 stores."""
    ns = min(int(ns), INFINITE_NS)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def _checked_duration(item: dict, key: str, where: str) -> QosTime:
    try:
        sec, nsec = int(item[key]["sec"]), int(item[key]["nsec"])
    except (KeyError, TypeError, ValueError):
        raise BagError(f"{where}: QoS field {key!r} must be a mapping with integer sec and nsec") from None
    return INFINITE if (sec, nsec) in _FOXY_INFINITIES else _qos_time(sec * 1_000_000_000 + nsec)


def _checked_policy(item: dict, key: str, where: str) -> int | str:
    enum = _POLICIES[key]
    value = item.get(key)
    if isinstance(value, int) and not isinstance(value, bool) and value in {m.value for m in enum}:
        return value
    if isinstance(value, str) and value.upper() in enum.__members__:
        return value.upper()
    allowed = ", ".join(m.name.lower() for m in enum)
    raise BagError(f"{where}: QoS {key} {value!r} is not one of {allowed} (or their integers)")


def parse_qos_profiles(data: str | list | None, where: str) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` in any rosbag2 encoding, strictly.

    Each profile is checked field by field (a policy must be one of rmw's names or integers, a
    duration a mapping of integer ``sec`` and ``nsec``, ``depth`` an integer), the Foxy-era
    infinities are normalised, and the checked mapping is converted by rosbags' ``parse_qos``.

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
        When the YAML is malformed or a policy or duration is invalid; the message names
        ``where`` and the field.
    """
    if data is None or data == "" or data == []:
        return []
    if isinstance(data, str):
        try:
            data = safe_load(data)
        except yaml.YAMLError as exc:
            raise BagError(f"{where}: offered_qos_profiles is not valid YAML: {exc}") from None
        if data is None:
            return []
    if not isinstance(data, list):
        raise BagError(f"{where}: offered_qos_profiles must be a list, got {type(data).__name__}")
    checked = []
    for item in data:
        if not isinstance(item, dict):
            raise BagError(f"{where}: each offered QoS profile must be a mapping")
        try:
            depth = int(item.get("depth", 0))
        except (TypeError, ValueError):
            raise BagError(f"{where}: QoS depth {item.get('depth')!r} is not an integer") from None
        entry: dict[str, Any] = {key: _checked_policy(item, key, where) for key in _POLICIES}
        # rosbags' parse_qos reads durations from sec/nsec mappings.
        entry.update({key: _checked_duration(item, key, where)._asdict() for key in _DURATIONS})
        entry["depth"] = depth
        entry["avoid_ros_namespace_conventions"] = bool(item.get("avoid_ros_namespace_conventions", False))
        checked.append(entry)
    return [QosProfile._make(q) for q in parse_qos(checked)]


def qos_to_dicts(profiles: list[Qos]) -> list[dict[str, Any]]:
    """Version-9 form: a list of mappings with rmw policy names, as in Jazzy's metadata.yaml
    (rosbags' ``dump_qos_v9``)."""
    return [dict(d) for d in dump_qos_v9(list(profiles))]


def qos_to_yaml_string(profiles: list[Qos]) -> str:
    """Version-9 string form, laid out as yaml-cpp's ``YAML::Dump`` writes it for MCAP channels.

    Kept beside rosbags: its writer dumps this string with ruamel, keys sorted alphabetically; rosbag2
    Jazzy (yaml-cpp) keeps the declaration order, and so does this.
    """
    lines: list[str] = []
    for d in qos_to_dicts(profiles):
        first = True
        for key, value in d.items():
            prefix = "- " if first else "  "
            first = False
            if isinstance(value, dict):
                lines.append(f"{prefix}{key}:")
                lines.extend(f"    {k}: {v}" for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f"{prefix}{key}: {'true' if value else 'false'}")
            else:
                lines.append(f"{prefix}{key}: {value}")
    return "\n".join(lines)


def qos_from_rclpy(profile: Any) -> QosProfile:
    """Convert an ``rclpy.qos.QoSProfile`` (e.g. from ``get_publishers_info_by_topic``)."""
    return QosProfile(
        history=QosHistory(int(profile.history)),
        depth=int(profile.depth),
        reliability=QosReliability(int(profile.reliability)),
        durability=QosDurability(int(profile.durability)),
        deadline=_qos_time(profile.deadline.nanoseconds),
        lifespan=_qos_time(profile.lifespan.nanoseconds),
        liveliness=QosLiveliness(int(profile.liveliness)),
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def replay_qos(profiles: list[Qos], depth: int = 10) -> Any:
    """The rclpy QoS a player offers for a topic recorded with ``profiles``.

    Follows rosbag2's ``adapt_offer_to_recorded_offers``: reliability and durability as
    recorded (so latched stays latched), a finite lifespan kept, history KEEP_LAST with at
    least ``depth``; with no (or unknown) profiles, reliable volatile.
    """
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    known = [p for p in profiles if p.reliability in (QosReliability.RELIABLE, QosReliability.BEST_EFFORT)]
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    lifespan = None
    keep = depth
    if known:
        if all(p.reliability is QosReliability.BEST_EFFORT for p in known):
            reliability = ReliabilityPolicy.BEST_EFFORT
        if all(p.durability is QosDurability.TRANSIENT_LOCAL for p in known):
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        spans = {duration_ns(p.lifespan) for p in known}
        if len(spans) == 1 and 0 < next(iter(spans)) < INFINITE_NS:
            lifespan = Duration(nanoseconds=next(iter(spans)))
        keep = max(depth, *(p.depth for p in known))
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=keep, reliability=reliability, durability=durability
    )
    if lifespan is not None:
        qos.lifespan = lifespan
    return qos
