"""The events of a flight: why it ends, and the flight status the sim node publishes.

One name for each, shared by the core's loops (:mod:`tf_core.simulation`, :mod:`tf_core.stepper`),
the nodes (``/tf/flight_status``, key ``event``, see :mod:`tf_core.interface`) and the flight reports.
A :class:`FlightEvent` is a ``str`` (:class:`enum.StrEnum`): it compares equal to its value, formats
as it and serialises (JSON, Parquet, ROS string fields) as it, so files and topics carry the same
text as before.
"""

from __future__ import annotations

from enum import StrEnum


class FlightEvent(StrEnum):
    """Flight events; the value is the text on ``/tf/flight_status`` and in every flight record."""

    WAITING = "waiting"
    """The sim node waits for the reference (or for its subscribers) before the flight."""
    FLYING = "flying"
    """The flight started or resumed (commands arriving again)."""
    STALE_COMMAND = "stale_command"
    """Real-time mode: no fresh command for a control period; the last one is held."""
    GROUND_CONTACT = "ground_contact"
    """First contact with the raw ground (a final event only when the flight stops on it)."""
    X_FINAL = "x_final"
    """The end of the reference, x_f, reached: the normal end."""
    TIME_LIMIT = "time_limit"
    """Still flying at the maximum flight time."""
    DIVERGED = "diverged"
    """The plant left any meaningful state (non-finite, V <= 0 or |gamma| >= 90 deg)."""
    CONTROLLER_TIMEOUT = "controller_timeout"
    """Lock-step: the controller did not answer in time."""


END_EVENTS = (FlightEvent.X_FINAL, FlightEvent.GROUND_CONTACT, FlightEvent.TIME_LIMIT, FlightEvent.DIVERGED)
"""Why a flight of the core ends (``ground_contact`` only when stopping on it)."""
