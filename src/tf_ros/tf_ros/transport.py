"""The DDS transport of an observer process (the bag recorder, the live view): UDP loopback, no shared memory.

Fast DDS's shared-memory ports are guarded by process-shared mutexes that a SIGKILLed reader can
leave locked; a writer that pushes to that port then blocks for good inside ``publish`` with the GIL
held. Seen here as a controller frozen after the recorder's SIGKILL (the flight ending
``controller_timeout``, the controller deaf to SIGINT): 3 of 10 flights at load 15-24
(eProsima/Fast-DDS#5469 reports the same effect of ``kill -9`` on other subscribers). A process the
flight must survive losing therefore talks UDP only: a dead one holds no lock of a shared-memory
port. The flight's own nodes keep the middleware's default.

:func:`use_observer_transport`, called by the observer's entry point before ``rclpy.init``, sets
what Fast DDS reads when the participant is created (so the process's own environment is enough):

* ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` unless it is set. Fast DDS honours it wherever the
  participant keeps its builtin transports (``ROS_AUTOMATIC_DISCOVERY_RANGE`` SUBNET or
  SYSTEM_DEFAULT: with ``SHM`` a recorder holds no UDP socket at all).
* Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (every environment of this project) that is
  not enough: rmw_fastrtps then sets the participant's transports itself (UDPv4 on 127.0.0.1 and
  shared memory) and the variable is never read (measured with these wheels: ``UDPv4``, ``SHM``,
  ``NONE`` and a bogus value all gave the same shared-memory ports; an XML profile's transports are
  overridden too). A profile can still keep the observer's input locators off shared memory, but
  that was not enough: with it, what the observer still sent over shared memory (its readers'
  acknowledgements, its graph and log messages, into the nodes' ports) was enough for a SIGKILLed
  recorder to end a flight ``controller_timeout`` (2 of 12 flights; no node blocked in
  ``publish``, the sim and the controller each waiting for the other's sample). So, where the
  transport is UDP and discovery is limited to this host, the observer takes
  :data:`OBSERVER_PROFILE` (``FASTRTPS_DEFAULT_PROFILES_FILE``, unless set): one UDPv4 transport
  whitelisted to 127.0.0.1, no builtin transports, discovery by unicast to 127.0.0.1 as
  rmw_fastrtps's LOCALHOST does; and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT`` for this
  process, the range in which rmw_fastrtps leaves the participant to the profile. DDS stays on
  loopback (the profile's whitelist; every socket of the process is bound to 127.0.0.1) and the
  process maps no ``/dev/shm/fastrtps_*`` segment at all. With it, 20 of 20 tf-fly flights whose
  recorder was SIGKILLed mid-flight reached ``x_final`` (load 6-13). ``ROS_STATIC_PEERS`` does not reach such
  an observer (SYSTEM_DEFAULT ignores it): it hears this host only.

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

RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
"""rcl's discovery range (LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT)."""

OBSERVER_PROFILE = Path(__file__).with_name("observer_profile.xml")
"""Fast DDS profile of a UDP observer on this host: UDPv4 on 127.0.0.1 only, no shared memory."""

UDP_TRANSPORTS = ("UDPv4", "UDPv6")


def localhost_only(environ: MutableMapping[str, str]) -> bool:
    """Whether rcl limits discovery to this host (ROS_AUTOMATIC_DISCOVERY_RANGE or ROS_LOCALHOST_ONLY)."""
    if environ.get("ROS_LOCALHOST_ONLY", "") == "1":  # deprecated, and then it wins over the range
        return True
    return environ.get(RANGE_VARIABLE, "").strip().upper() == "LOCALHOST"


def use_observer_transport(environ: MutableMapping[str, str] | None = None) -> str:
    """Before ``rclpy.init`` in an observer: receive and send over UDP loopback only unless chosen.

    Sets ``FASTDDS_BUILTIN_TRANSPORTS`` to :data:`OBSERVER_TRANSPORT` if it is unset. If the
    transport is then UDP, discovery is limited to this host and no ``FASTRTPS_DEFAULT_PROFILES_FILE``
    is set, sets that to :data:`OBSERVER_PROFILE` and the discovery range to SYSTEM_DEFAULT (the
    profile keeps it on 127.0.0.1; module docstring: why).

    Parameters
    ----------
    environ : mutable mapping, optional
        The environment to set them in; default ``os.environ`` (the process's own, which rcl and
        Fast DDS read at ``rclpy.init`` and at the participant's creation).

    Returns
    -------
    str
        The value of ``FASTDDS_BUILTIN_TRANSPORTS`` the observer's participant will see.
    """
    env = os.environ if environ is None else environ
    transport = env.setdefault(TRANSPORT_VARIABLE, OBSERVER_TRANSPORT)
    if transport in UDP_TRANSPORTS and localhost_only(env) and PROFILES_VARIABLE not in env:
        if not OBSERVER_PROFILE.is_file():
            raise FileNotFoundError(f"{OBSERVER_PROFILE}: the observers' Fast DDS profile is not installed")
        env[PROFILES_VARIABLE] = str(OBSERVER_PROFILE)
        env[RANGE_VARIABLE] = "SYSTEM_DEFAULT"
        env.pop("ROS_LOCALHOST_ONLY", None)
    return transport
