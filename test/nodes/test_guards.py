"""tf_ros.guards on their own: the stamp, envelope and single-writer rules (no DDS needed)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from tf_core.config import load_aircraft
from tf_core.errors import InputError
from tf_ros.guards import CommandEnvelope, StampGuard, WriterWatch
from tf_ros.messages import StateError

S = 1_000_000_000


class Wall:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def _kind(guard: StampGuard, ns: int, clock: int | None = None) -> str:
    try:
        guard.check(ns, clock)
    except StateError as exc:
        return exc.kind
    guard.accept(ns)
    return "ok"


def test_with_a_clock_a_stamp_far_ahead_of_it_is_implausible_and_never_moves_the_guard():
    g = StampGuard()
    assert _kind(g, S // 100, clock=S // 100) == "ok"
    assert _kind(g, 3000 * S, clock=S // 10) == "implausible"
    assert _kind(g, S // 50, clock=S // 10) == "ok"  # the real stream goes on
    assert _kind(g, S // 50, clock=S // 10) == "out_of_order"


def test_before_the_first_clock_a_restart_takes_history_then_the_newest_state():
    g = StampGuard()
    assert _kind(g, int(2.49 * S), clock=0) == "ok"
    assert _kind(g, int(5.02 * S), clock=0) == "ok"  # the waiting sim's newest state: must be answered
    # A forged stamp accepted before /clock is forgotten once /clock shows it was not the sim's.
    g = StampGuard()
    assert _kind(g, 3000 * S, clock=0) == "ok"
    assert _kind(g, int(5.03 * S), clock=int(5.0 * S)) == "ok"


def test_in_real_time_stamps_follow_the_wall_clock_and_the_stream_wins_over_one_odd_stamp():
    wall = Wall()
    g = StampGuard(now=wall)
    assert _kind(g, 1 * S) == "ok"
    wall.t += 0.01
    assert _kind(g, 3000 * S) == "implausible"
    wall.t += 0.01
    assert _kind(g, int(1.02 * S)) == "ok"
    # A stall: 5 s of wall time, 5 s of simulated time.
    wall.t += 5.0
    assert _kind(g, int(6.03 * S)) == "ok"
    # A restart that saw old history first: the next two states agree, so the stream moved.
    g = StampGuard(now=wall)
    assert _kind(g, int(2.49 * S)) == "ok"
    wall.t += 0.01
    assert _kind(g, int(5.02 * S)) == "implausible"
    wall.t += 0.01
    assert _kind(g, int(5.03 * S)) == "ok"
    assert g.last_ns == int(5.03 * S)
    # A forged first state: the real stream (older, but consistent with itself) takes over.
    g = StampGuard(now=wall)
    assert _kind(g, 3000 * S) == "ok"
    assert _kind(g, int(7.00 * S)) == "out_of_order"
    wall.t += 0.01
    assert _kind(g, int(7.01 * S)) == "ok"


def test_negative_stamps_are_implausible():
    assert _kind(StampGuard(), -1) == "implausible"


def test_the_envelope_is_the_aircrafts_limits_and_refuses_rather_than_clips():
    ac = load_aircraft()
    env = CommandEnvelope.from_aircraft(ac)
    env.check(ac.eta_max, ac.alpha_min_rad)  # the saturated law's own output is inside
    for eta, alpha in ((50.0, 0.0), (0.5, 1.2), (-0.1, 0.0), (math.nan, 0.0), (0.5, math.inf)):
        with pytest.raises(InputError):
            env.check(eta, alpha)


def _info(node: str, gid: int):
    return SimpleNamespace(node_name=node, node_namespace="/", endpoint_gid=[gid] + [0] * 15)


def test_writer_watch_names_each_writer_once_and_ignores_a_restart_under_the_same_name():
    graph = {"/tf/command": [_info("tf_controller_node", 1)]}
    node = SimpleNamespace(get_publishers_info_by_topic=lambda topic: graph.get(topic, []))
    watch = WriterWatch(node, topics=["/tf/command"])
    assert watch.check() == [] and not watch.compromised
    graph["/tf/command"].append(_info("tf_controller_node", 2))  # restarted; the old one lingers
    assert watch.check() == []
    graph["/tf/command"].append(_info("rogue", 3))
    (alarm,) = watch.check()
    assert "/tf/command has writers of 2 nodes" in alarm and "/rogue (gid 03)" in alarm
    assert "/tf_controller_node (gid 01)" in alarm
    assert watch.check() == [] and watch.compromised  # reported once


def test_writer_watch_check_next_asks_one_topic_at_a_time_in_turn():
    asked = []
    graph = {"/tf/state": [_info("tf_sim_node", 1)], "/tf/command": [_info("tf_controller_node", 2)]}

    def query(topic):
        asked.append(topic)
        return graph.get(topic, [])

    watch = WriterWatch(
        SimpleNamespace(get_publishers_info_by_topic=query), topics=["/tf/state", "/tf/command"]
    )
    assert watch.check_next() == [] and asked == ["/tf/state"]
    graph["/tf/state"].append(_info("rogue", 3))
    assert watch.check_next() == [] and asked == ["/tf/state", "/tf/command"]  # not its turn yet
    (alarm,) = watch.check_next()
    assert asked[-1] == "/tf/state" and "/tf/state has writers of 2 nodes" in alarm
    assert watch.compromised and watch.alarms == [alarm]


def test_writer_watch_counts_a_writer_of_unknown_node_only_after_the_lease_grace(monkeypatch):
    """A killed node's lingering endpoint, whose node rmw no longer knows, is not a second writer
    while a DDS lease could still hold it; one that stays longer is reported (measured: the restart
    test in test_faults.py saw such an endpoint beside the restarted controller)."""
    import tf_ros.guards as guards

    clock = [100.0]
    monkeypatch.setattr(guards.time, "monotonic", lambda: clock[0])
    ghost = SimpleNamespace(
        node_name="_NODE_NAME_UNKNOWN_",
        node_namespace="_NODE_NAMESPACE_UNKNOWN_",
        endpoint_gid=[9] + [0] * 15,
    )
    graph = {"/tf/command": [_info("tf_controller_node", 1), ghost]}
    node = SimpleNamespace(get_publishers_info_by_topic=lambda topic: graph.get(topic, []))
    watch = WriterWatch(node, topics=["/tf/command"], unknown_grace_s=25.0)
    assert watch.check() == []
    clock[0] += 24.9
    assert watch.check() == [] and not watch.compromised
    clock[0] += 0.2  # still there after the grace: not a lease ending, a writer of its own
    (alarm,) = watch.check()
    assert "/tf/command has writers of 2 nodes" in alarm and "gid 09" in alarm
    graph["/tf/command"] = [_info("tf_controller_node", 1)]
    assert watch.check() == [] and watch.compromised
