"""tf_bringup's own fast tests (run by ``colcon test``): tf-fly's command line and the node commands."""

from __future__ import annotations

import pytest

from tf_bringup.fly import build_parser, main, node_commands


def test_the_flight_runs_the_three_nodes_and_the_recorder(tmp_path):
    args = build_parser().parse_args(["--scenario", "case2", "--rate", "50", "--out", str(tmp_path)])
    children = node_commands(args)
    names = [c.name for c in children]
    assert names == ["tf_bag_recorder", "tf_reference_node", "tf_controller_node", "tf_sim_node"]
    sim = children[-1].argv
    # The sim starts the flight once the controller, the monitor and the recorder subscribe.
    assert "wait_for_subscribers:=3" in sim and "scenario:=case2" in sim and "rate_hz:=50.0" in sim


def test_observers_leave_shared_memory_unless_a_transport_is_chosen(tmp_path, monkeypatch):
    # A SIGKILLed shared-memory reader can leave a port's mutex locked and freeze its writers
    # (tf_bringup.launch.Child): the recorder and the live view talk UDP, the flight's nodes do not.
    args = build_parser().parse_args(["--out", str(tmp_path), "--foxglove", "0"])
    monkeypatch.delenv("FASTDDS_BUILTIN_TRANSPORTS", raising=False)
    children = {c.name: c for c in node_commands(args)}
    for name in ("tf_bag_recorder", "tf_live_view"):
        assert children[name].environment()["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
    for name in ("tf_reference_node", "tf_controller_node", "tf_sim_node"):
        assert children[name].environment() is None
    monkeypatch.setenv("FASTDDS_BUILTIN_TRANSPORTS", "SHM")  # --dds-transport shm: all must share it
    assert all(c.environment() is None for c in children.values())


@pytest.mark.parametrize("rate", ["0", "-1", "nan", "20000"])
def test_a_bad_rate_exits_2_with_one_line(rate, capsys):
    assert main(["--rate", rate]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rate" in err[0] and "(0, 10000]" in err[0]
