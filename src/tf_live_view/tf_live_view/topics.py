"""The topics of a flight that the live view serves, with their types (those tf-fly records)."""

from __future__ import annotations

from tf_core.interface import (
    TOPIC_COMMAND,
    TOPIC_DIAGNOSTICS,
    TOPIC_FLIGHT_STATUS,
    TOPIC_REFERENCE_PATH,
    TOPIC_STATE,
    TOPIC_TERRAIN_PATH,
)

STREAMS = {
    TOPIC_STATE: "nav_msgs/msg/Odometry",
    TOPIC_COMMAND: "sensor_msgs/msg/JointState",
    TOPIC_DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}
"""One message per control step each."""

LATCHED = {
    TOPIC_FLIGHT_STATUS: "diagnostic_msgs/msg/DiagnosticStatus",
    TOPIC_REFERENCE_PATH: "nav_msgs/msg/Path",
    TOPIC_TERRAIN_PATH: "nav_msgs/msg/Path",
}
"""The last value is what matters: sent again to every client that subscribes later."""

TOPICS = {**STREAMS, **LATCHED}
