"""Where the live view serves (no ROS import, so ``tf-fly``'s command line can read it)."""

HOST = "127.0.0.1"
"""Only loopback: a flight's data never leaves the machine unless the user forwards the port."""
DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port."""
