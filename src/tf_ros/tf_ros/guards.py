"""Input guards of the node suite: what every node checks before it uses a message.

The Fast DDS wheels of this ROS installation are built without the DDS security plugins, so any
process on the machine that joins the domain can publish on the flight's topics, and rclpy does not
say which writer sent a given message. What stands in for authentication (README, "Security model"):

* every message is decoded defensively: any byte string is either a valid message or refused with a
  :class:`~tf_ros.messages.StateError` / :class:`~tf_core.errors.InputError`, never an exception of
  rclpy or ``struct`` (:mod:`tf_ros.wire`);
* a stamp must be plausible (:class:`StampGuard`): not older than the newest accepted one, and not far
  ahead of it (or of ``/clock``), so that one forged stamp cannot lock the real stream out;
* a command must lie in the aircraft's envelope (:class:`CommandEnvelope`); it is refused, never
  clipped: a command the controller cannot have sent is not the controller's;
* a stream has one writer (:class:`WriterWatch`): the ROS graph lists every endpoint with its GID,
  and a second node writing a flight topic raises an alarm that names both writers; the flight is
  then reported as compromised;
* the first reference is the flight's reference; any later, different one is refused
  (:func:`same_reference`).

These checks catch careless and most hostile input, but not a writer that impersonates the right node
name before the real one starts, nor one that sends plausible values with the awaited stamp between
two alarms: that needs DDS security (authenticated participants, signed or encrypted topics).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from tf_core.errors import InputError
from tf_core.interface import (
    TOPIC_CLOCK,
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
)

from .messages import NS_PER_S, StateError

STAMP_LEAD_S = 2.0
"""How far a stamp may run ahead of the newest accepted one (plus the wall time since), or of /clock, s.

Consecutive states are one control period apart (at most 1 s above 1 Hz); the sim's ``/clock`` lags
the newest state by at most ``clock_period_s`` (0.1 s by default)."""

STATE_REJECT_KINDS = ("non_finite", "impossible", "malformed", "out_of_order", "implausible")
"""Why a ``/tf/state`` message is refused (counted per kind by the controller)."""

COMMAND_REJECT_KINDS = ("malformed", "non_finite", "out_of_envelope", "out_of_order", "implausible")
"""Why a ``/tf/command`` message is refused (counted per kind by the sim)."""

SINGLE_WRITER_TOPICS = (
    TOPIC_STATE,
    TOPIC_COMMAND,
    TOPIC_REFERENCE,
    TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS,
)
"""Topics of a flight that exactly one node writes."""

WRITER_NODES = {**dict.fromkeys(SINGLE_WRITER_TOPICS, 1), TOPIC_FLIGHT_STATUS: 2}
"""How many nodes may write each flight topic: one, but two on ``/tf/flight_status`` (the sim's flight
events and the controller's fly-up events); one more than that raises the alarm."""


class StampGuard:
    """Out-of-order and implausible stamps of one stream (integer ns of simulated time).

    With a simulated clock (lock-step, ``use_sim_time``), ``/clock`` is the sim's own time: a stamp
    more than ``lead_s`` ahead of it is implausible, and a stamp accepted before the first ``/clock``
    came that turns out to be that far ahead is forgotten, so it cannot lock the real stream out.
    Until the first ``/clock`` nothing is judged but the order (a restarted controller gets the sim's
    history and then its newest state, which the waiting sim publishes no ``/clock`` after).

    Without one (real time), simulated time runs with the wall clock: a stamp more than ``lead_s``
    plus the wall time since the last accepted one ahead of it is implausible. The stream wins over
    one odd stamp: two consecutive refused stamps that agree with each other (the second newer than
    the first, by no more than the lead plus the wall time between them) show that the stream itself
    moved (a restart seeing old history first), and the second is accepted.

    Parameters
    ----------
    lead_s : float
        :data:`STAMP_LEAD_S` by default.
    now : callable
        Monotonic wall clock in s (a test may pass its own).
    """

    def __init__(self, lead_s: float = STAMP_LEAD_S, now: Callable[[], float] = time.monotonic) -> None:
        self.lead_ns = int(lead_s * NS_PER_S)
        self.now = now
        self.last_ns = -1
        self.last_wall = 0.0
        self._refused: tuple[int, float] | None = None

    def check(self, ns: int, clock_ns: int | None = None) -> None:
        """Raise :class:`StateError` (``out_of_order`` or ``implausible``) unless ``ns`` may be used.

        ``clock_ns``: the node's simulated time if it runs on ``/clock`` (0 before the first message),
        else None. Only :meth:`accept` moves the guard, so a refused stamp never does.
        """
        if ns < 0:
            raise StateError("implausible", f"stamp {ns} ns is before the start of the flight")
        if clock_ns is not None:
            if clock_ns > 0:
                if self.last_ns > clock_ns + self.lead_ns:
                    self.last_ns = -1  # accepted before /clock came, and not the sim's
                if ns > clock_ns + self.lead_ns:
                    raise StateError(
                        "implausible",
                        f"stamp {ns * 1e-9:.6f} s is more than {self.lead_ns * 1e-9:g} s ahead of "
                        f"/clock ({clock_ns * 1e-9:.6f} s)",
                    )
            if ns <= self.last_ns:
                raise StateError("out_of_order", f"stamp {ns} ns is not newer than {self.last_ns} ns")
            return
        if self.last_ns < 0:
            return
        now = self.now()
        wall_ns = int(max(now - self.last_wall, 0.0) * NS_PER_S)
        if self.last_ns < ns <= self.last_ns + self.lead_ns + wall_ns:
            return
        refused, self._refused = self._refused, (ns, now)
        if refused is not None:
            r_ns, r_wall = refused
            if r_ns < ns <= r_ns + self.lead_ns + int(max(now - r_wall, 0.0) * NS_PER_S):
                return  # two agreeing stamps: the stream moved, the last accepted one was the odd one
        if ns <= self.last_ns:
            raise StateError("out_of_order", f"stamp {ns} ns is not newer than {self.last_ns} ns")
        raise StateError(
            "implausible",
            f"stamp {ns * 1e-9:.6f} s is more than {self.lead_ns * 1e-9:g} s (plus the "
            f"{wall_ns * 1e-9:.3f} s of wall time since) ahead of the last accepted "
            f"{self.last_ns * 1e-9:.6f} s",
        )

    def accept(self, ns: int) -> None:
        self.last_ns = ns
        self.last_wall = self.now()
        self._refused = None


@dataclass(frozen=True)
class CommandEnvelope:
    """The aircraft's control limits: a command outside them is refused, never clipped or applied."""

    eta_min: float
    eta_max: float
    alpha_min_rad: float
    alpha_max_rad: float
    slack: float = 1e-9
    """Allowance for rounding in the law's saturation (dimensionless and rad)."""

    @classmethod
    def from_aircraft(cls, aircraft) -> CommandEnvelope:
        return cls(aircraft.eta_min, aircraft.eta_max, aircraft.alpha_min_rad, aircraft.alpha_max_rad)

    def check(self, eta: float, alpha_rad: float) -> None:
        """Raise :class:`InputError` naming the field and the allowed range unless inside."""
        if not (math.isfinite(eta) and math.isfinite(alpha_rad)):
            raise InputError(f"command position = ({eta!r}, {alpha_rad!r}) is not finite")
        s = self.slack
        if not self.eta_min - s <= eta <= self.eta_max + s:
            raise InputError(
                f"command throttle eta = {eta!r}: allowed range [{self.eta_min}, {self.eta_max}]"
            )
        if not self.alpha_min_rad - s <= alpha_rad <= self.alpha_max_rad + s:
            raise InputError(
                f"command angle_of_attack = {alpha_rad!r} rad: allowed range "
                f"[{self.alpha_min_rad:.6g}, {self.alpha_max_rad:.6g}] rad"
            )


def same_reference(a, b) -> bool:
    """Whether two reference tables hold the same numbers (a re-delivered latched sample)."""
    try:
        return all(
            np.array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)), equal_nan=True)
            for k in ("X", "t_s", "h", "V", "gamma", "eta", "alpha")
        )
    except (AttributeError, ValueError, TypeError):
        return False


@dataclass(frozen=True)
class Writer:
    """One publisher endpoint of the graph."""

    node: str
    gid: str

    def __str__(self) -> str:
        return f"{self.node} (gid {self.gid})"


UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
"""rmw's node name for an endpoint whose participant's node information it does not (or no longer) have."""


def writers(node, topic: str) -> list[Writer]:
    """Every publisher on ``topic`` in the graph (node name and endpoint GID)."""
    out = []
    for info in node.get_publishers_info_by_topic(topic):
        ns = info.node_namespace.rstrip("/")
        raw = bytes(info.endpoint_gid).rstrip(b"\x00")  # rmw pads the GID with zeros
        out.append(Writer(f"{ns}/{info.node_name}", raw.hex() or "00"))
    return sorted(out, key=lambda w: (w.node, w.gid))


class WriterWatch:
    """Raises an alarm when a flight topic gains a writer of more nodes than it has (one, mostly).

    A restarted node reappears under the same name, so writers are told apart by node name; the alarm
    names every writer with its endpoint GID. A killed node's endpoints linger in the graph until its
    DDS lease ends, and for part of that time rmw no longer knows whose they are (node
    ``_NODE_NAME_UNKNOWN_``): such a writer counts only once it has been in the graph for
    ``unknown_grace_s`` (longer than Fast DDS's 20 s participant lease), so a restart is not taken for
    a second writer, while a writer that is not a ROS node (raw DDS) is still reported, that much later.

    Parameters
    ----------
    node : rclpy Node
        Whose graph view is asked.
    topics : iterable of str, or mapping of str to int
        The topics watched, each written by one node, or a mapping of each topic to how many nodes
        may write it; :data:`WRITER_NODES` by default.
    unknown_grace_s : float
        How long a writer of unknown node may stand in the graph before it counts, s.
    """

    def __init__(
        self, node, topics: Iterable[str] | dict[str, int] = WRITER_NODES, unknown_grace_s: float = 25.0
    ) -> None:
        self.node = node
        self.limits = dict(topics) if isinstance(topics, dict) else dict.fromkeys(topics, 1)
        self.topics = tuple(self.limits)
        self.unknown_grace_s = unknown_grace_s
        self.alarms: list[str] = []
        self._seen: dict[str, frozenset[str]] = {}
        self._unknown_since: dict[str, float] = {}
        self._next = 0

    def check(self, topics: Iterable[str] | None = None) -> list[str]:
        """Ask the graph once about ``topics`` (default: every watched one); returns the new alarms
        (also appended to :attr:`alarms`)."""
        new = []
        for topic in self.topics if topics is None else topics:
            try:
                found = writers(self.node, topic)
            except Exception:  # noqa: BLE001 - a graph query during shutdown: nothing to judge
                return new
            now = time.monotonic()
            names = frozenset(
                w.node
                for w in found
                if UNKNOWN_NODE not in w.node
                or now - self._unknown_since.setdefault(w.gid, now) >= self.unknown_grace_s
            )
            if len(names) > self.limits[topic] and not names <= self._seen.get(topic, frozenset()):
                self._seen[topic] = names | self._seen.get(topic, frozenset())
                text = f"{topic} has writers of {len(names)} nodes: " + ", ".join(str(w) for w in found)
                new.append(text)
        self.alarms += new
        return new

    def check_next(self) -> list[str]:
        """:meth:`check` of the next watched topic only, in turn: a loop's thread pays a sixth of a
        whole check's 1-2 ms at a time (the graph query builds every endpoint's info in Python)."""
        topic = self.topics[self._next % len(self.topics)]
        self._next += 1
        return self.check((topic,))

    @property
    def compromised(self) -> bool:
        return bool(self.alarms)
