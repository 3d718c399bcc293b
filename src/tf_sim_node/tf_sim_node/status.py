"""What the sim node says on ``/tf/flight_status`` about the flight itself (SI units).

:func:`flight_values` is the flight's part of every status; :func:`event_status` the level and text
of the events :meth:`tf_sim_node.flight.Flight.step` returns.
"""

from __future__ import annotations

from tf_core.events import FlightEvent as Ev
from tf_core.interface import LENGTH_M
from tf_core.units import ft_to_m
from tf_ros.messages import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN


def flight_values(flight) -> dict:
    """Time, position and steps of the flight, and its first ground contact if there was one."""
    s = flight.state
    out = {"t_s": s.t_s, "x_m": s.X * LENGTH_M, "y_m": s.h * LENGTH_M, "steps": flight.steps}
    contact = flight.ground.contact
    out["ground_contact"] = contact is not None
    if contact is not None:
        out.update(
            contact_x_m=ft_to_m(contact["x_ft"]),
            contact_t_s=contact["t_s"],
            contact_depth_m=ft_to_m(contact["depth_ft"]),
        )
    return out


def event_status(event: str, flight, p) -> tuple[int, str] | None:
    """(level, message) of a flight event (``ground_contact``, ``x_final``, ``time_limit``,
    ``diverged``; None for another); ``p`` are the node's parameters (``max_flight_time_s``)."""
    if event == Ev.GROUND_CONTACT:
        c = flight.ground.contact
        stop = flight.stop_on_ground_contact
        return (
            LEVEL_ERROR if stop else LEVEL_WARN,
            f"ground contact at x = {ft_to_m(c['x_ft']):.1f} m, t = {c['t_s']:.2f} s, "
            f"{ft_to_m(c['depth_ft']):.2f} m below ground" + ("" if stop else "; flying on to x_f"),
        )
    if event == Ev.X_FINAL:
        return LEVEL_OK, f"x_f reached at t = {flight.state.t_s:.3f} s"
    if event == Ev.TIME_LIMIT:
        return LEVEL_OK, f"max_flight_time_s = {p['max_flight_time_s']} s reached"
    if event == Ev.DIVERGED:
        return LEVEL_ERROR, f"the plant state diverged: {flight.state}"
    return None
