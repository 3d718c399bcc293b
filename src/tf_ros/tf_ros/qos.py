"""QoS profiles of the node suite's topics, chosen once so that every publisher and subscriber agrees.

All topics are reliable. The streams (/tf/state, /tf/command, /tf/controller/diagnostics) are also
transient_local, which solves two start-up races without any handshake:

* a controller that starts (or restarts) after the sim has published a state still receives the
  newest state when its subscription matches, so lock-step resumes instead of waiting for a state
  that was sent into the void;
* a command published before the controller's writer has matched the sim's reader is delivered on
  matching instead of being lost.

Writers keep :data:`STREAM_HISTORY` samples in lock-step so that a slow reader (the tf-fly monitor, a
recorder) can fall that far behind without losing a sample; readers that only want the newest value
(the controller's state, the sim's command) keep :data:`LATEST_HISTORY`, so a late joiner does not
replay a long history.

In real time the writers keep :data:`REALTIME_HISTORY_S` of periods instead (:func:`stream_pub`): a
reader that matches while the flight runs (a recorder or a live view started late, ``ros2 topic
echo``) is sent the writer's whole history at once, and Fast DDS does it holding the writer's lock,
so the loop's next ``publish`` waits for it: tens of ms, deadline misses, with a few thousand samples
kept (``benchmarks/late_joiner.py``; the figures in docs/measurements/late_joiner.md).
"""

from __future__ import annotations

import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from tf_core.parameters import TimeMode

STREAM_HISTORY = 10_000
"""Writer history of the streams in lock-step: 100 s at 100 Hz (a whole flight) of slack for slow readers."""
REALTIME_HISTORY_S = 2.0
"""Writer history of the streams in real time, s of periods (200 samples at 100 Hz): a slow reader
may fall 2 s behind, and a late joiner's replay holds the writer for a few ms at most."""
LATEST_HISTORY = 10
"""Reader history of the consumers that act on the newest sample (room for a few injected faults)."""
RECORD_HISTORY = 10_000
"""Reader history of monitors and recorders that must see every sample."""
STATUS_HISTORY = 1_000
"""History of /tf/flight_status, writers and readers: a flight's events (a handful; a flight with
faults a few per fault), so that a fly-up's start is not replaced by its end before a busy reader takes
it, and a late joiner gets the flight's events, newest last."""


def _profile(depth: int, durability: DurabilityPolicy) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=durability,
    )


LATCHED = _profile(1, DurabilityPolicy.TRANSIENT_LOCAL)
"""/tf/reference, /tf/reference_path, /tf/terrain_path: the last value, kept."""
STATUS = _profile(STATUS_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
"""/tf/flight_status, publishers and subscriptions: events, each of which counts, kept for late joiners."""
STREAM_PUB = _profile(STREAM_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
"""Publishers of /tf/state, /tf/command and /tf/controller/diagnostics in lock-step (and of tools and
tests that feed them)."""
STREAM_LATEST_SUB = _profile(LATEST_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions that act on the newest sample (controller on /tf/state, sim on /tf/command)."""
STREAM_RECORD_SUB = _profile(RECORD_HISTORY, DurabilityPolicy.TRANSIENT_LOCAL)
"""Subscriptions that need every sample (tf-fly monitor, tests)."""
CLOCK = _profile(10, DurabilityPolicy.VOLATILE)
"""/clock (rclpy's time source subscribes best effort, depth 1, which is compatible)."""


def stream_pub(mode: str, rate_hz: float) -> QoSProfile:
    """Publisher QoS of a flight node's stream in time mode ``mode`` at ``rate_hz`` (Hz):
    :data:`STREAM_PUB` in lock-step; in real time :data:`REALTIME_HISTORY_S` of periods, at least
    :data:`LATEST_HISTORY` samples (module docstring: why)."""
    if mode != TimeMode.REALTIME:
        return STREAM_PUB
    depth = max(LATEST_HISTORY, math.ceil(REALTIME_HISTORY_S * rate_hz))
    return _profile(depth, DurabilityPolicy.TRANSIENT_LOCAL)
