"""FlightRecord.missing: what tf-fly's monitor still waits for after the final status.

The sim publishes the state at t_0 and one after each of its ``steps`` periods; in lock-step each one
is answered by its command (the last one too when the flight ends normally). A short flight can end
before discovery has matched every writer with the monitor (CI saw a 21-sample NMPC flight scored
from no answered state); the monitor then waits for what ``missing`` names.
"""

from __future__ import annotations

from tf_core.events import FlightEvent
from tf_core.simulation import PlantState
from tf_ros.flight_record import FlightRecord
from tf_ros.messages import LEVEL_ERROR, LEVEL_OK, command_msg, reference_msg, stamp_ns, state_msg, status_msg

DT_S = 0.05


def _state(k: int) -> PlantState:
    return PlantState(X=0.01 * k, h=0.2, V=0.9, gamma=0.0, t_s=k * DT_S)


def _record(received_reference, states: int, commands: int, event: str, steps: int, mode="lockstep"):
    rec = FlightRecord()
    rec.add_reference(reference_msg(received_reference))
    for k in range(states):
        rec.add_state(state_msg(_state(k)))
    for k in range(commands):
        rec.add_command(command_msg(stamp_ns(k * DT_S), 0.5, 0.05))
    level = LEVEL_OK if event != FlightEvent.CONTROLLER_TIMEOUT else LEVEL_ERROR
    values = {"final": True, "mode": mode, "t_s": steps * DT_S, "steps": steps}
    rec.add_status(status_msg("tf_sim_node/flight", event, level, "end", values))
    return rec


def test_a_complete_lockstep_flight_lacks_nothing(received_reference):
    assert _record(received_reference, 21, 21, FlightEvent.TIME_LIMIT, 20).missing() == []


def test_states_and_commands_still_on_their_way_are_named_with_their_counts(received_reference):
    assert _record(received_reference, 21, 0, FlightEvent.TIME_LIMIT, 20).missing() == [
        "commands answering the states: 0 of 21"
    ]
    assert _record(received_reference, 5, 5, FlightEvent.X_FINAL, 20).missing() == [
        "states: 5 of 21",
        "commands answering the states: 5 of 21",
    ]


def test_a_controller_timeout_leaves_the_last_state_unanswered(received_reference):
    # The state after period 20 went out and was never answered: 21 states, 20 commands.
    assert _record(received_reference, 21, 20, FlightEvent.CONTROLLER_TIMEOUT, 20).missing() == []
    assert _record(received_reference, 21, 19, FlightEvent.CONTROLLER_TIMEOUT, 20).missing() == [
        "commands answering the states: 19 of 20"
    ]


def test_real_time_needs_the_states_only(received_reference):
    # Real time pairs each state with the newest command, not one with each.
    assert _record(received_reference, 21, 3, FlightEvent.TIME_LIMIT, 20, mode="realtime").missing() == []
    assert _record(received_reference, 20, 3, FlightEvent.TIME_LIMIT, 20, mode="realtime").missing() == [
        "states: 20 of 21"
    ]


def test_no_reference_and_no_final_status_are_named(received_reference):
    rec = _record(received_reference, 21, 21, FlightEvent.TIME_LIMIT, 20)
    rec.reference = None
    assert rec.missing() == ["the reference"]
    assert FlightRecord().missing() == ["the final status"]


def test_tf_fly_scores_no_flight_from_a_record_without_an_answered_state(received_reference):
    """The CI failure's record (states, no command yet) gives a failed flight that names what is
    missing, where it used to raise IndexError in the metrics."""
    import argparse

    from tf_bringup.launch import NodeRun
    from tf_bringup.summary import EXIT_FAILURE, summarise

    rec = _record(received_reference, 21, 0, FlightEvent.TIME_LIMIT, 20)
    codes = {"tf_sim_node": 0}
    args = argparse.Namespace(mode="lockstep", rate=20.0)
    scenario = argparse.Namespace(name="case1")
    summary, status = summarise(args, scenario, None, None, NodeRun(rec, codes, False, 0))
    assert status == EXIT_FAILURE
    assert summary["error"] == "the monitor's record lacks commands answering the states: 0 of 21"


def test_tf_fly_names_a_bag_that_holds_less_of_the_flight_than_its_final_status_counts(
    received_reference, tmp_path
):
    """The recorder's readers can match late as the monitor's can: tf-fly compares the bag's counts
    (from its summary) with the flight's and fails the flight on a shortfall."""
    from tf_bag import Writer
    from tf_bringup.summary import bag_gaps

    rec = _record(received_reference, 21, 21, FlightEvent.TIME_LIMIT, 20)
    bag = tmp_path / "bag"
    with Writer(bag) as w:
        w.add_topic("/tf/state", "nav_msgs/msg/Odometry")
        w.add_topic("/tf/command", "sensor_msgs/msg/JointState")
        for k in range(21):
            w.write("/tf/state", state_msg(_state(k)), 1_000 + k)
        for k in range(17):
            w.write("/tf/command", command_msg(stamp_ns(k * DT_S), 0.5, 0.05), 2_000 + k)
    assert bag_gaps(bag, rec) == [f"the bag {bag} holds 17 /tf/command messages of the flight's 21"]
    assert bag_gaps(tmp_path / "absent", rec)[0].startswith(f"the bag {tmp_path / 'absent'} cannot be read")


def test_the_drain_waits_for_what_is_missing_and_no_longer(monkeypatch):
    """tf_bringup.launch._drain: DRAIN_S always; on while the record lacks something, to DRAIN_MAX_S at
    most; not on once a node died or the deadline passed (watch.stop); not at all after a signal."""
    import time
    from types import SimpleNamespace

    import tf_bringup.launch as launch

    monkeypatch.setattr(launch, "DRAIN_S", 0.05)
    monkeypatch.setattr(launch, "DRAIN_MAX_S", 0.6)

    class Executor:
        spins = 0

        def spin_once(self, timeout_sec=None):
            self.spins += 1
            time.sleep(0.01)

    def drain(complete_after: float, stop=False, signals=()):
        ex = Executor()

        class Record:
            final = {"event": "time_limit"}

            def missing(self):
                return [] if ex.spins >= complete_after else ["states: 3 of 21"]

        monitor = SimpleNamespace(record=Record())
        t0 = time.monotonic()
        launch._drain(ex, monitor, SimpleNamespace(stop=stop), SimpleNamespace(received=list(signals)))
        return time.monotonic() - t0, ex.spins

    wall, spins = drain(complete_after=20)  # complete after ~0.2 s
    assert 0.15 < wall < 0.5 and spins >= 20
    wall, _ = drain(complete_after=10**9)  # never complete: DRAIN_MAX_S
    assert 0.55 < wall < 1.0
    wall, _ = drain(complete_after=10**9, stop=True)  # a node died: DRAIN_S only
    assert wall < 0.3
    wall, spins = drain(complete_after=10**9, signals=[2])  # Ctrl-C: at once
    assert spins == 0
