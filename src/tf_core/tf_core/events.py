"""The events of a flight, written once: why it ends, and what the nodes say on ``/tf/flight_status``.

One name for each, shared by the core's loops (:mod:`tf_core.simulation`, :mod:`tf_core.stepper`),
the nodes (``/tf/flight_status``, key ``event``, see :mod:`tf_core.interface`), the flight summaries
(``tf-fly``) and the bag reports (``tf-bag``). Three enums, each a :class:`enum.StrEnum`: a member is
a ``str``, compares equal to its value, formats as it (``str``, f-strings, ``repr``) and serialises
(JSON, Parquet, ROS string fields) as it, so files and topics carry the same text as before:

* :class:`FlightEvent`: the sim node's events; the status events (:data:`STATUS_EVENTS`, never final)
  and the flight-end events (:data:`END_EVENTS` of the core, and the node's ``controller_timeout``);
* :class:`ControllerEvent`: the controller node's fly-up events (never final);
* :class:`Unfinished`: what a flight record says instead when the flight has no end event.

Whether an event ends the flight is :func:`is_final` (the sim node's ``final`` flag); whether an end
is a normal one, not a failure, :data:`NORMAL_ENDS` (``tf-fly``'s exit status). ``test/test_events.py``
checks that no module under ``src/`` writes an event as a loose string.
"""

from __future__ import annotations

from enum import StrEnum


class _WireText(StrEnum):
    """A StrEnum whose ``repr`` is its value's (``'x_final'``), as the plain strings had in messages."""

    def __repr__(self) -> str:
        return repr(self._value_)


class FlightEvent(_WireText):
    """The sim node's events; the value is the text on ``/tf/flight_status`` and in every flight record."""

    WAITING = "waiting"
    """Status: the sim node waits for the reference (or for its subscribers) before the flight."""
    FLYING = "flying"
    """Status: the flight started or resumed (commands arriving again)."""
    STALE_COMMAND = "stale_command"
    """Status, real-time mode: no fresh command for a control period; the last one is held."""
    COMPROMISED = "compromised"
    """Status: a flight topic gained a writer of another node (the final status then has level ERROR)."""
    GROUND_CONTACT = "ground_contact"
    """First contact with the raw ground (a final event only when the flight stops on it)."""
    X_FINAL = "x_final"
    """End: the end of the reference, x_f, reached: the normal end."""
    TIME_LIMIT = "time_limit"
    """End: still flying at the maximum flight time."""
    DIVERGED = "diverged"
    """End: the plant left any meaningful state (non-finite, V <= 0 or |gamma| >= 90 deg)."""
    CONTROLLER_TIMEOUT = "controller_timeout"
    """End, sim node only: the controller did not answer in time (the core's loops have no timeout)."""


class ControllerEvent(_WireText):
    """The controller node's events on ``/tf/flight_status`` (never final: the sim ends the flight)."""

    FLY_UP = "fly_up"
    """The fly-up monitor took over (:class:`tf_core.protection.FlyUpMonitor`)."""
    FLY_UP_END = "fly_up_end"
    """The hand-back to the law completed."""


class Unfinished(_WireText):
    """What a flight's ``ended`` says when no end event came (never published on a topic)."""

    ABORTED = "aborted"
    """The sim node ended the flight before the core's end rules did (``controller_timeout``)."""
    INCOMPLETE = "incomplete"
    """A recording (bag, monitor) without the sim's final status."""
    UNKNOWN = "unknown"
    """A final status without an ``event`` value."""
    INTERRUPTED = "interrupted"
    """``tf-fly``: interrupted (Ctrl-C) before the final status."""
    TIMEOUT = "timeout"
    """``tf-fly``: no final status within its wall-clock limit, the nodes still running."""
    NODE_FAILURE = "node_failure"
    """``tf-fly``: a node died before the final status."""


STATUS_EVENTS = (FlightEvent.WAITING, FlightEvent.FLYING, FlightEvent.STALE_COMMAND, FlightEvent.COMPROMISED)
"""The sim node's events that never end the flight."""

END_EVENTS = (FlightEvent.X_FINAL, FlightEvent.GROUND_CONTACT, FlightEvent.TIME_LIMIT, FlightEvent.DIVERGED)
"""Why a flight of the core ends (``ground_contact`` only when stopping on it); the order of the end
rules is :data:`tf_core.stepper.END_ORDER`."""

FINAL_EVENTS = (
    FlightEvent.X_FINAL,
    FlightEvent.TIME_LIMIT,
    FlightEvent.DIVERGED,
    FlightEvent.CONTROLLER_TIMEOUT,
)
"""The events that always end the flight (``ground_contact`` too where the flight stops on it)."""

NORMAL_ENDS = (FlightEvent.X_FINAL, FlightEvent.TIME_LIMIT, FlightEvent.GROUND_CONTACT)
"""The final events that are not failures (``diverged`` and ``controller_timeout`` are)."""

WIRE_EVENTS = (*FlightEvent, *ControllerEvent)
"""Every event a node can publish on ``/tf/flight_status``."""


def is_final(event: str, stop_on_ground_contact: bool) -> bool:
    """Whether ``event`` ends the flight: :data:`FINAL_EVENTS`, and ``ground_contact`` when the flight
    stops on it (the scenario's or node's ``ground_contact: stop``)."""
    if event == FlightEvent.GROUND_CONTACT:
        return bool(stop_on_ground_contact)
    return event in FINAL_EVENTS
