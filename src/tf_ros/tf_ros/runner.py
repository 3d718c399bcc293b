"""Entry-point runner shared by the node executables: init, spin until done, clean shutdown, exit status.

Each node exposes ``done``, an rclpy ``Future`` whose result is the exit status the node asks for (a
controller whose reference never came sets 1; a sim told to ``exit_on_end`` sets 0 or 1 at the end of
the flight). Until then, or until Ctrl-C or an external shutdown, the node spins. A
:class:`~tf_ros.params.ParameterError` from the constructor is printed and gives status 2, the
status of a usage error.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .params import ParameterError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_PARAMETER = 2
SIGNAL_SHUTDOWN_WAIT_S = 3.0
"""Longest wait for rclpy's signal thread to finish shutting the context down after a Ctrl-C, s."""
STACKS_SIGNAL = signal.SIGUSR1
"""A node's threads print their stacks to stderr on this signal (tf-fly sends it to a node that does
not stop on SIGINT and SIGTERM, before SIGKILL, so that a hang can be diagnosed from its log)."""


def register_stacks_signal() -> None:
    """Print every thread's stack to the process's stderr on :data:`STACKS_SIGNAL` (faulthandler).

    Written to the original stderr (file descriptor 2), which a test's capture may have replaced in
    ``sys.stderr``; a process without one goes without."""
    stream = sys.__stderr__
    try:
        faulthandler.register(STACKS_SIGNAL, file=stream, all_threads=True, chain=False)
    except (AttributeError, ValueError, OSError):  # no stderr, or one without a file descriptor
        pass


def is_interrupted_take(exc: BaseException) -> bool:
    """Whether ``exc`` is rclpy's RuntimeError for a Ctrl-C that arrived inside a message take."""
    return isinstance(exc, RuntimeError) and "Unable to convert call argument" in str(exc)


def await_signal_shutdown(timeout_s: float = SIGNAL_SHUTDOWN_WAIT_S) -> None:
    """After a Ctrl-C: wait until rclpy's signal handler has shut the default context down.

    rclpy's SIGINT handler raises KeyboardInterrupt in the main thread and shuts the contexts down
    from its own deferred thread, which may run later: under CPU load the main thread was already
    destroying the node's publishers and subscriptions while that thread tore the middleware down,
    and the process died with SIGSEGV (seen once in the lock-step controller-restart test with two
    busy loops). Teardown therefore waits for the shutdown first; destroying entities after it is clean.
    """
    from rclpy.signals import SignalHandlerOptions, get_current_signal_handlers_options

    if get_current_signal_handlers_options() == SignalHandlerOptions.NO:
        return  # nobody else will shut the context down
    end = time.monotonic() + timeout_s
    try:
        while rclpy.ok() and time.monotonic() < end:
            time.sleep(0.002)
    except KeyboardInterrupt:  # a second Ctrl-C: go on with the teardown at once
        pass


def run(make_node: Callable[[], Node], name: str, args: list[str] | None = None) -> int:
    """Run one node in its own process; returns the exit status.

    Parameters
    ----------
    make_node : callable
        Builds the node (after ``rclpy.init``).
    name : str
        Executable name, for messages printed before the node exists.
    args : list of str, optional
        Command line (``--ros-args`` ...); default ``sys.argv``.
    """
    register_stacks_signal()
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - rcl's errors for a bad --params-file, remap, log level
        text = " ".join(str(exc).split())
        print(f"{name}: bad ROS arguments (--ros-args ...): {text}", file=sys.stderr)
        return EXIT_BAD_PARAMETER
    node = None
    status = EXIT_OK
    interrupted = False
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # spin_once without a timeout: a timeout costs a new rcl timer per callback, and
        # spin_until_future_complete adds a done-callback per call; a Ctrl-C still wakes the wait.
        while node.context.ok() and not node.done.done():
            executor.spin_once()
        if node.done.done():
            status = int(node.done.result())
    except ParameterError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        status = EXIT_BAD_PARAMETER
    except (KeyboardInterrupt, ExternalShutdownException):
        interrupted = True
    except Exception as exc:
        # A SIGINT that lands while pybind11 converts the arguments of a take surfaces as a
        # RuntimeError instead of KeyboardInterrupt; one that lands while the constructor creates
        # publishers shuts the context down under it (RCLError "context is invalid"). Both are the
        # same interruption, not a node failure; anything else while the context is fine is.
        if not (is_interrupted_take(exc) or not rclpy.ok()):
            raise
        interrupted = True
    finally:
        if interrupted:
            await_signal_shutdown()
        # Otherwise destroy the node before shutting the context down (the reverse order logs errors).
        if node is not None:
            if not interrupted:
                node.destroy_node()
            elif not destroy_within(node, DESTROY_TIMEOUT_S):
                print(
                    f"{name}: destroy_node did not return within {DESTROY_TIMEOUT_S:g} s of the "
                    "interruption (rclpy waits for a node handle the interrupted wait left in use); "
                    "exiting without it",
                    file=sys.stderr,
                    flush=True,
                )
                sys.stdout.flush()
                os._exit(status)  # the handle's finaliser would wait the same way at exit
        rclpy.try_shutdown()
    return status


DESTROY_TIMEOUT_S = 3.0
"""After an interruption, the longest wait for ``destroy_node``, s: a Ctrl-C that lands inside the
executor's wait can leave a use of the node's handle that is never released, and rclpy's
``destroy_when_not_in_use`` then waits forever (seen about once in 50 flights: tf-fly had to SIGKILL
the node). Well below tf-fly's SIGINT grace period, so the node still exits on its own, with 0."""


def destroy_within(node, timeout_s: float) -> bool:
    """``node.destroy_node()`` in a daemon thread; whether it returned within ``timeout_s`` s (an
    exception in it is re-raised here)."""
    errors: list[BaseException] = []

    def destroy() -> None:
        try:
            node.destroy_node()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller
            errors.append(exc)

    worker = threading.Thread(target=destroy, name="destroy_node", daemon=True)
    worker.start()
    try:
        worker.join(timeout_s)
    except KeyboardInterrupt:  # another Ctrl-C: stop waiting, as at the timeout
        return False
    if errors:
        raise errors[0]
    return not worker.is_alive()
