"""tf_ros.polling: polled subscriptions never run by an executor, and direct waits outside it."""

from __future__ import annotations

import time

import pytest
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt32

from tf_ros.polling import (
    DirectWait,
    PolledGroup,
    clock_subscriptions,
    has_executor_to_itself,
    take_all,
    until_next_timer_s,
)

pytestmark = pytest.mark.ros
N = 500
QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=N,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


@pytest.mark.parametrize("executor_type", [SingleThreadedExecutor, MultiThreadedExecutor])
@pytest.mark.parametrize("raw", [False, True])
def test_polled_subscription_is_never_executed_and_loses_nothing(context, executor_type, raw):
    node = Node("polling_test", context=context)
    calls = []
    group = PolledGroup()
    sub = node.create_subscription(UInt32, "/polled", calls.append, QOS, callback_group=group, raw=raw)
    pub = node.create_publisher(UInt32, "/polled", QOS)
    executor = executor_type(context=context)
    executor.add_node(node)
    try:
        for i in range(N):
            pub.publish(UInt32(data=i))
        assert pub.wait_for_all_acked()
        got = []
        end = time.monotonic() + 10.0
        first = True
        while len(got) < N and time.monotonic() < end:
            # The executor spins (it would run a normal subscription's callback here) ...
            executor.spin_once(timeout_sec=0.01)
            # ... and the owner takes the messages in batches, the first one capped.
            batch = take_all(sub, limit=7 if first else None)
            if first and batch:
                assert len(batch) <= 7
                first = False
            got += batch
        assert calls == []
        values = [m.data if not raw else int.from_bytes(m[4:8], "little") for m, _ in got]
        assert values == list(range(N))
        info = got[0][1]
        assert info["received_timestamp"] >= info["source_timestamp"] > 0
        assert take_all(sub) == []
    finally:
        executor.shutdown()
        node.destroy_subscription(sub)
        assert take_all(sub) == []  # a destroyed subscription has nothing more to give
        node.destroy_node()


def test_direct_wait_takes_in_order_within_its_budget_and_stops_when_destroyed(context):
    node = Node("direct_wait_test", context=context)
    sub = node.create_subscription(UInt32, "/direct", lambda m: None, QOS)
    pub = node.create_publisher(UInt32, "/direct", QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    assert has_executor_to_itself(node)
    other = Node("direct_wait_other", context=context)
    executor.add_node(other)
    assert not has_executor_to_itself(node)  # composed: blocking would starve the other node
    wait = DirectWait(sub, context)
    try:
        t0 = time.monotonic()
        assert wait.take(0.2) is None  # nothing published: the timeout, not a hang
        assert 0.15 < time.monotonic() - t0 < 5.0
        for i in range(50):
            pub.publish(UInt32(data=i))
        got = []
        # Each message is handed over as it comes, oldest first, until more() says stop.
        assert wait.serve(lambda m: got.append(m.data), 10.0, lambda: len(got) < 20) == 20
        assert got == list(range(20))

        def handle_then_destroy(m):
            got.append(m.data)
            if m.data == 24:
                wait.destroy()

        # A handler that ends the wait (the sim at the end of a flight) stops the loop at once.
        assert wait.serve(handle_then_destroy, 10.0) == 5
        assert got == list(range(25))
        wait.destroy()  # a second destroy is harmless
    finally:
        wait.destroy()
        executor.shutdown()
        other.destroy_node()
        node.destroy_node()


def test_direct_wait_returns_at_its_budget_when_messages_keep_coming(context):
    node = Node("direct_budget_test", context=context)
    sub = node.create_subscription(UInt32, "/budget", lambda m: None, QOS)
    pub = node.create_publisher(UInt32, "/budget", QOS)
    wait = DirectWait(sub, context)
    try:
        for i in range(N):
            pub.publish(UInt32(data=i))
        assert pub.wait_for_all_acked()

        def slow(_m):
            time.sleep(0.01)

        t0 = time.monotonic()
        handled = wait.serve(slow, 0.1)
        assert 0.09 < time.monotonic() - t0 < 2.0
        assert 0 < handled < N  # the budget, not the supply of messages, ended the loop
    finally:
        wait.destroy()
        node.destroy_node()


def _main_and_side(context, name: str):
    """A node with a main and a side subscription (the side's messages kept in a list) and their writers."""
    node = Node(f"direct_{name}_test", context=context)
    sub = node.create_subscription(UInt32, f"/{name}_main", lambda m: None, QOS)
    side_got = []
    side = node.create_subscription(UInt32, f"/{name}_side", side_got.append, QOS)
    main_pub = node.create_publisher(UInt32, f"/{name}_main", QOS)
    side_pub = node.create_publisher(UInt32, f"/{name}_side", QOS)
    return node, sub, side, side_got, main_pub, side_pub


def test_direct_wait_hands_inline_messages_to_their_callbacks_and_waits_on(context):
    """The inline subscriptions (the node's /clock) are taken on the way: their messages go to their
    own callbacks, and one arriving does not end the wait for the main subscription."""
    import threading

    node, sub, side, side_got, main_pub, side_pub = _main_and_side(context, "inline")
    wait = DirectWait(sub, context, inline=[side])
    try:
        side_pub.publish(UInt32(data=1))
        assert side_pub.wait_for_all_acked()
        t0 = time.monotonic()
        assert wait.take(0.3) is None  # only an inline message came: the wait ran to its timeout
        assert 0.25 < time.monotonic() - t0 < 5.0
        assert [m.data for m in side_got] == [1]

        def later():
            time.sleep(0.2)
            side_pub.publish(UInt32(data=2))
            time.sleep(0.2)
            main_pub.publish(UInt32(data=7))

        feeder = threading.Thread(target=later)
        feeder.start()
        got = wait.take(10.0)
        feeder.join()
        assert got is not None and got[0].data == 7  # woken by the side message, it waited on
        assert [m.data for m in side_got] == [1, 2]
        assert wait.take(0.0) is None
    finally:
        wait.destroy()
        node.destroy_node()


def test_until_next_timer_is_the_time_to_the_first_due_timer(context):
    node = Node("direct_timer_test", context=context)
    try:
        assert until_next_timer_s(node, 0.1) == 0.1  # no timer: the cap
        slow = node.create_timer(5.0, lambda: None)
        fast = node.create_timer(0.05, lambda: None)
        assert 0.0 < until_next_timer_s(node, 0.1) <= 0.05
        fast.cancel()  # a cancelled timer is never due
        assert until_next_timer_s(node, 0.1) == 0.1
        assert until_next_timer_s(node, 10.0) <= 5.0
        overdue = node.create_timer(0.01, lambda: None)
        time.sleep(0.05)  # due and not called: overdue
        assert until_next_timer_s(node, 0.1) == 0.0
        for t in (slow, fast, overdue):
            node.destroy_timer(t)
    finally:
        node.destroy_node()


@pytest.mark.parametrize("executor_type", [SingleThreadedExecutor, MultiThreadedExecutor])
def test_clock_subscriptions_are_the_time_sources_on_a_single_threaded_executor(context, executor_type):
    from rclpy.parameter import Parameter

    node = Node(
        "direct_clock_test", context=context, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )
    plain = Node("direct_noclock_test", context=context)
    executor, other = executor_type(context=context), SingleThreadedExecutor(context=context)
    executor.add_node(node)
    other.add_node(plain)
    try:
        subs = clock_subscriptions(node)
        if executor_type is SingleThreadedExecutor:
            assert [s.topic_name for s in subs] == ["/clock"]
            assert subs[0].callback.__func__.__name__ == "clock_callback"  # rclpy's TimeSource
        else:
            assert subs == []  # another thread may run the time source's callback meanwhile
        assert clock_subscriptions(plain) == []  # no use_sim_time: no /clock subscription
    finally:
        executor.shutdown()
        other.shutdown()
        node.destroy_node()
        plain.destroy_node()


def test_direct_wait_asks_a_callable_inline_again_at_every_serve(context):
    """use_sim_time switched on mid-flight adds the node's /clock subscription: the next serve
    takes it on the way too."""
    node, sub, side, side_got, main_pub, side_pub = _main_and_side(context, "again")
    current = []
    wait = DirectWait(sub, context, inline=lambda: list(current))
    try:
        side_pub.publish(UInt32(data=1))
        main_pub.publish(UInt32(data=10))
        assert side_pub.wait_for_all_acked() and main_pub.wait_for_all_acked()
        got = []
        assert wait.serve(lambda m: got.append(m.data), 0.2) == 1
        assert got == [10] and side_got == []  # not inline yet: the side message waits
        current.append(side)
        main_pub.publish(UInt32(data=11))
        assert main_pub.wait_for_all_acked()
        assert wait.serve(lambda m: got.append(m.data), 0.2) == 1
        assert got == [10, 11] and [m.data for m in side_got] == [1]
        current.clear()  # and gone again (use_sim_time off)
        side_pub.publish(UInt32(data=2))
        assert side_pub.wait_for_all_acked()
        assert wait.serve(lambda m: got.append(m.data), 0.2) == 0
        assert [m.data for m in side_got] == [1]
    finally:
        wait.destroy()
        node.destroy_node()


def test_direct_wait_polls_while_the_answers_come_within_the_poll(context):
    """``spin_s``: the wait polls (spends its CPU) for an answer that comes within it; one poll that
    ends without the answer makes the next waits block (no CPU) until an answer comes within
    ``spin_s`` of its wait's start again."""
    import threading

    node = Node("direct_poll_test", context=context)
    sub = node.create_subscription(UInt32, "/poll", lambda m: None, QOS)
    pub = node.create_publisher(UInt32, "/poll", QOS)
    spin_s = 0.5
    wait = DirectWait(sub, context, spin_s=spin_s)
    blocking = DirectWait(sub, context)
    assert blocking.polling is False  # spin_s 0: never
    blocking.destroy()

    def take_answered_after(delay_s: float, value: int) -> float:
        """The thread CPU time of one take whose answer is published ``delay_s`` after it starts."""
        feeder = threading.Timer(delay_s, lambda: pub.publish(UInt32(data=value)))
        cpu0 = time.thread_time()
        feeder.start()
        got = wait.take(10.0)
        cpu = time.thread_time() - cpu0
        feeder.join()
        assert got is not None and got[0].data == value
        return cpu

    try:
        assert wait.polling
        polled = take_answered_after(0.2, 1)
        assert wait.polling and polled > 0.05  # polled for it: the CPU of most of the 0.2 s
        take_answered_after(1.0, 2)  # later than the poll
        assert not wait.polling
        blocked = take_answered_after(0.2, 3)  # blocked for it, and it came within spin_s
        assert blocked < 0.05 and wait.polling
        assert take_answered_after(0.2, 4) > 0.05  # polling again
    finally:
        wait.destroy()
        node.destroy_node()
