"""tf_ros.runner.run, the shared entry point of the node executables: exit statuses and interruptions.

Each case runs in its own interpreter, as a node executable does (run() owns rclpy's default context).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

PRELUDE = textwrap.dedent(
    """
    import sys
    import rclpy
    from rclpy.node import Node
    from rclpy.task import Future
    from std_msgs.msg import String
    from tf_ros.params import ParameterError
    from tf_ros.runner import run


    class Done(Node):
        def __init__(self, status):
            super().__init__("tf_runner_test")
            self.done = Future()
            self.create_timer(0.05, lambda: self.done.done() or self.done.set_result(status))
    """
)


def _run(body: str) -> subprocess.CompletedProcess:
    code = PRELUDE + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("status", [0, 1])
def test_the_status_the_node_asks_for_is_the_exit_status(domain_id, status):
    proc = _run(f"sys.exit(run(lambda: Done({status}), 'tf_runner_test', []))")
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_bad_parameter_is_status_2_with_the_message(domain_id):
    proc = _run(
        """
        def bad():
            raise ParameterError("rate_hz = -1.0: allowed range (0, 10000] Hz")
        sys.exit(run(bad, 'tf_runner_test', []))
        """
    )
    assert proc.returncode == 2
    assert "tf_runner_test: rate_hz = -1.0: allowed range (0, 10000] Hz" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_shutdown_during_construction_is_an_interruption_not_a_crash(domain_id):
    """A SIGINT that lands while the constructor creates its publishers shuts the context down under
    it (rclpy's handler), and create_publisher fails with "context is invalid": a clean exit."""
    proc = _run(
        """
        def interrupted():
            node = Node("tf_runner_test")
            rclpy.shutdown()  # what rclpy's SIGINT handler does to the context
            node.create_publisher(String, "/x", 1)
        sys.exit(run(interrupted, 'tf_runner_test', []))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_real_error_in_the_constructor_is_not_hidden(domain_id):
    proc = _run(
        """
        def broken():
            raise ValueError("terrain file has no points")
        sys.exit(run(broken, 'tf_runner_test', []))
        """
    )
    assert proc.returncode == 1
    assert "ValueError: terrain file has no points" in proc.stderr


def test_after_ctrl_c_the_node_is_destroyed_only_once_rclpy_has_shut_the_context_down(domain_id):
    """The cause of a SIGSEGV at Ctrl-C under load: KeyboardInterrupt reaches the main thread before
    rclpy's signal thread has shut the context down, and the node's teardown raced with it."""
    proc = _run(
        """
        import os, signal

        class Spy(Node):
            def __init__(self):
                super().__init__("tf_runner_test")
                self.done = Future()  # never done: only the Ctrl-C ends it
                self.create_publisher(String, "/tf_runner_test", 10)
                self.create_subscription(String, "/tf_runner_test", lambda _m: None, 10)
                self.create_timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))

            def destroy_node(self):
                print(f"context ok at destroy: {rclpy.ok()}", flush=True)
                super().destroy_node()

        sys.exit(run(Spy, 'tf_runner_test', []))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert "context ok at destroy: False" in proc.stdout, proc.stdout
    assert "Traceback" not in proc.stderr


def test_a_destroy_node_that_hangs_after_ctrl_c_does_not_keep_the_process(domain_id):
    """rclpy's destroy_node can wait forever for a node handle the interrupted wait left in use (once
    in about 50 flights tf-fly had to SIGKILL a node): the runner gives it DESTROY_TIMEOUT_S, then
    says so and exits with the interruption's status, 0."""
    import time

    proc_start = time.monotonic()
    proc = _run(
        """
        import os, signal, threading

        class Stuck(Node):
            def __init__(self):
                super().__init__("tf_runner_test")
                self.done = Future()
                self.create_timer(0.2, lambda: os.kill(os.getpid(), signal.SIGINT))

            def destroy_node(self):
                threading.Event().wait()  # as rclpy's destroy_when_not_in_use did

        sys.exit(run(Stuck, 'tf_runner_test', []))
        """
    )
    took = time.monotonic() - proc_start
    assert proc.returncode == 0, proc.stderr
    assert "tf_runner_test: destroy_node did not return within 3 s of the interruption" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert took < 30.0


HUNG_CHILD = textwrap.dedent(
    """
    import faulthandler, signal, threading, time
    from tf_ros.runner import STACKS_SIGNAL
    faulthandler.register(STACKS_SIGNAL, all_threads=True, chain=False)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    def deep_NAME(n):  # a node's dump is long: several threads, deep stacks
        return deep_NAME(n - 1) if n else time.sleep(60)
    for _ in range(4):
        threading.Thread(target=deep_NAME, args=(30,), daemon=True).start()
    def hung_in_NAME():
        print("ready", flush=True)
        time.sleep(60)
    hung_in_NAME()
    """
)
"""A child that ignores SIGINT and SIGTERM and prints its stacks on the stacks signal; NAME names
its functions."""


def _hung_children(launch, names, stderr) -> list:
    children = [
        launch.Child(f"tf_hung_{n}", [sys.executable, "-c", HUNG_CHILD.replace("NAME", n)]) for n in names
    ]
    for child in children:
        child.proc = subprocess.Popen(child.argv, stdout=subprocess.PIPE, stderr=stderr, text=True)
    for child in children:
        assert child.proc.stdout.readline().strip() == "ready"
    return children


def test_a_child_that_ignores_sigint_and_sigterm_prints_its_stacks_before_sigkill(monkeypatch):
    """tf-fly's stop sequence: SIGINT, SIGTERM, then the stacks signal (tf_ros.runner.STACKS_SIGNAL,
    which run() registers with faulthandler) and SIGKILL, so that a hung node's log says where it hung."""
    import tf_bringup.launch as launch

    monkeypatch.setattr(launch, "SIGINT_GRACE_S", 0.5)
    monkeypatch.setattr(launch, "SIGTERM_GRACE_S", 0.5)
    (child,) = _hung_children(launch, ["here"], subprocess.PIPE)
    codes = launch._stop([child])
    assert codes == {"tf_hung_here": -9}
    assert "in hung_in_here" in child.proc.stderr.read()


def test_hung_children_print_their_stacks_one_after_the_other(monkeypatch, tmp_path):
    """Children share tf-fly's stderr: each one's dump comes whole, after the previous one's (three
    hung nodes signalled at once wrote their dumps interleaved line by line)."""
    import tf_bringup.launch as launch

    monkeypatch.setattr(launch, "SIGINT_GRACE_S", 0.2)
    monkeypatch.setattr(launch, "SIGTERM_GRACE_S", 0.2)
    names = ("alpha", "bravo", "charlie")
    shared = tmp_path / "stderr.txt"
    with shared.open("wb") as err:  # one open file, as tf-fly's stderr is for its children
        children = _hung_children(launch, names, err)
        codes = launch._stop(children)
    assert codes == {c.name: -9 for c in children}
    lines = [line for line in shared.read_text().splitlines() if line.strip()]
    text = "\n".join(lines)
    for line in lines:  # no line broken into by another dump
        assert line.startswith('  File "') or line.endswith("(most recent call first):"), text
    owners = [n for line in lines for n in names if f"_{n}" in line]
    grouped = [n for k, n in enumerate(owners) if k == 0 or owners[k - 1] != n]
    assert grouped == list(names), text  # whole dumps, in the order the children were signalled
    assert all(f"in hung_in_{n}" in text for n in names)


def test_a_node_run_by_the_runner_prints_its_stacks_on_the_stacks_signal(domain_id):
    import signal
    import time

    from tf_ros.runner import STACKS_SIGNAL

    body = """
        class Never(Node):
            def __init__(self):
                super().__init__("tf_runner_stacks")
                self.done = Future()
                self.create_timer(0.05, lambda: print("ready", flush=True))

        sys.exit(run(Never, "tf_runner_stacks"))
    """
    code = PRELUDE + textwrap.dedent(body)
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(STACKS_SIGNAL)
        time.sleep(0.5)
        assert proc.poll() is None  # the stacks, and the node runs on
        proc.send_signal(signal.SIGINT)
        _out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert "(most recent call first)" in err and "in run" in err
