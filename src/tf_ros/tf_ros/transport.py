"""The DDS transport of an observer process (the bag recorder, the live view): no shared-memory reader.

Fast DDS's shared-memory ports are guarded by process-shared mutexes that a SIGKILLed reader can
leave locked; a writer that pushes to that port then blocks for good inside ``publish`` with the GIL
held. Seen here as a controller frozen after the recorder's SIGKILL (the flight ending
``controller_timeout``, the controller deaf to SIGINT): 3 of 10 flights at load 15-24
(eProsima/Fast-DDS#5469 reports the same effect of ``kill -9`` on other subscribers). A process the
flight must survive losing therefore receives over UDP only: a dead one holds no lock of a port
that the nodes write to. The flight's own nodes keep the middleware's default.

:func:`use_observer_transport`, called by the observer's entry point before ``rclpy.init``, sets
what Fast DDS reads when the participant is created (so the process's own environment is enough):

* ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` unless it is set. Fast DDS honours it wherever the
  participant keeps its builtin transports (``ROS_AUTOMATIC_DISCOVERY_RANGE`` SUBNET or
  SYSTEM_DEFAULT: with ``SHM`` a recorder holds no UDP socket at all).
* Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (every environment of this project) that is
  not enough: rmw_fastrtps then sets the participant's transports itself (UDPv4 on 127.0.0.1 and
  shared memory) and the variable is never read (measured with these wheels: ``UDPv4``, ``SHM``,
  ``NONE`` and a bogus value all gave the same shared-memory ports). So, where the transport is
  UDP, ``FASTRTPS_DEFAULT_PROFILES_FILE`` names :data:`OBSERVER_PROFILE` unless it is set: its
  default unicast locator is UDPv4 127.0.0.1, so the process opens no shared-memory input port and
  its readers announce UDP locators only. Measured: a publisher that the recorder records then
  maps none of the recorder's ``/dev/shm/fastrtps_port*`` segments (without the profile it maps
  two), and the messages still arrive. The observer keeps the shared-memory transport for what it
  writes itself (its log and parameter events go into the nodes' ports, rarely).

A transport or a profiles file set by the user (or ``tf-fly --dds-transport``) is an explicit
choice and is left as it is: ``FASTDDS_BUILTIN_TRANSPORTS=SHM`` or ``DEFAULT`` brings the risk back.
``test/nodes/test_observer_transport.py`` checks the real processes.
"""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

TRANSPORT_VARIABLE = "FASTDDS_BUILTIN_TRANSPORTS"
"""Fast DDS's environment variable for its builtin transports (``DEFAULT``, ``SHM``, ``UDPv4``, ...)."""

PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
"""Fast DDS 2.x's environment variable for the XML profiles file it loads at participant creation."""

OBSERVER_TRANSPORT = "UDPv4"
"""Transport of an observer unless one is chosen: UDP only, no shared-memory port to leave locked."""

OBSERVER_PROFILE = Path(__file__).with_name("observer_profile.xml")
"""Fast DDS profile of a UDP observer under LOCALHOST discovery (default unicast locator UDPv4 127.0.0.1)."""

UDP_TRANSPORTS = ("UDPv4", "UDPv6")


def localhost_only(environ: MutableMapping[str, str]) -> bool:
    """Whether rcl limits discovery to this host (ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_LOCALHOST_ONLY)."""
    if environ.get("ROS_LOCALHOST_ONLY", "") == "1":  # deprecated, and then it wins over the range
        return True
    return environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() == "LOCALHOST"


def use_observer_transport(environ: MutableMapping[str, str] | None = None) -> str:
    """Before ``rclpy.init`` in an observer: receive over UDP only unless a transport is chosen.

    Sets ``FASTDDS_BUILTIN_TRANSPORTS`` to :data:`OBSERVER_TRANSPORT` if it is unset; if the
    transport is then UDP and discovery is limited to this host, sets ``FASTRTPS_DEFAULT_PROFILES_FILE``
    to :data:`OBSERVER_PROFILE` if that is unset (module docstring: why both).

    Parameters
    ----------
    environ : mutable mapping, optional
        The environment to set them in; default ``os.environ`` (the process's own, which Fast DDS reads).

    Returns
    -------
    str
        The value of ``FASTDDS_BUILTIN_TRANSPORTS`` the observer's participant will see.
    """
    env = os.environ if environ is None else environ
    transport = env.setdefault(TRANSPORT_VARIABLE, OBSERVER_TRANSPORT)
    if transport in UDP_TRANSPORTS and localhost_only(env):
        env.setdefault(PROFILES_VARIABLE, str(OBSERVER_PROFILE))
    return transport
