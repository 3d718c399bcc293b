"""tf_bringup's own fast tests (run by ``colcon test``): tf-fly's command line and the node commands."""

from __future__ import annotations

import os

import pytest

from tf_bringup.fly import build_parser, main, node_commands
from tf_bringup.launch import dds_transport
from tf_ros.transport import TRANSPORT_VARIABLE


def test_the_flight_runs_the_three_nodes_and_the_recorder(tmp_path):
    args = build_parser().parse_args(["--scenario", "case2", "--rate", "50", "--out", str(tmp_path)])
    children = node_commands(args)
    names = [c.name for c in children]
    assert names == ["tf_bag_recorder", "tf_reference_node", "tf_controller_node", "tf_sim_node"]
    sim = children[-1].argv
    # The sim starts the flight once the controller, the monitor and the recorder subscribe.
    assert "wait_for_subscribers:=3" in sim and "scenario:=case2" in sim and "rate_hz:=50.0" in sim


def test_the_children_inherit_the_flight_transport_and_the_observers_choose_their_own(tmp_path, monkeypatch):
    # A SIGKILLed shared-memory reader can leave a port's mutex locked and freeze its writers
    # (tf_ros.transport): the recorder and the live view talk UDP, chosen in their own entry points
    # (test/nodes/test_observer_transport.py), so tf-fly sets nothing for them and only hands
    # --dds-transport down to every process alike.
    args = build_parser().parse_args(["--out", str(tmp_path), "--foxglove", "0"])
    children = {c.name: c for c in node_commands(args)}
    assert children["tf_bag_recorder"].argv[1:4] == ["-m", "tf_bag.cli", "record"]
    assert children["tf_live_view"].argv[1:3] == ["-m", "tf_live_view.live_view_node"]
    monkeypatch.setenv(TRANSPORT_VARIABLE, "unset below")
    monkeypatch.delenv(TRANSPORT_VARIABLE)
    with dds_transport("default"):
        assert TRANSPORT_VARIABLE not in os.environ  # each observer picks UDPv4 itself
    for choice, value in (("shm", "SHM"), ("udp", "UDPv4")):
        with dds_transport(choice):
            assert os.environ[TRANSPORT_VARIABLE] == value  # the monitor's, every child's (Popen env)
        assert TRANSPORT_VARIABLE not in os.environ
    monkeypatch.setenv(TRANSPORT_VARIABLE, "SHM")  # the caller's own choice stays
    with dds_transport("default"):
        assert os.environ[TRANSPORT_VARIABLE] == "SHM"
    with dds_transport("udp"):
        assert os.environ[TRANSPORT_VARIABLE] == "UDPv4"
    assert os.environ[TRANSPORT_VARIABLE] == "SHM"


@pytest.mark.parametrize("rate", ["0", "-1", "nan", "20000"])
def test_a_bad_rate_exits_2_with_one_line(rate, capsys):
    assert main(["--rate", rate]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--rate" in err[0] and "(0, 10000]" in err[0]
