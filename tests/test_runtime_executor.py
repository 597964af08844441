"""LeanExecutor (colcos_runtime.executor): what every colcos node spins.

In-process participants, each test in a context and ROS domain of its own (loopback-only, as
every ROS test here).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from colcos_runtime import qos
from colcos_runtime.executor import LeanExecutor


@pytest.fixture
def context(ros_env: dict[str, str]) -> Iterator[Context]:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.fixture
def lean(context: Context) -> Iterator[tuple[Node, LeanExecutor]]:
    """A node spun by a LeanExecutor of its own, destroyed after the test."""
    node = Node("lean", context=context)
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        node.destroy_node()


@pytest.fixture
def waits(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts every rcl wait of this process (one element per wait)."""
    counted: list[int] = []
    real = _rclpy.WaitSet.wait

    def wait(self, timeout):  # type: ignore[no-untyped-def]
        counted.append(timeout)
        return real(self, timeout)

    monkeypatch.setattr(_rclpy.WaitSet, "wait", wait)
    return counted


def _spin_until(executor: LeanExecutor | SingleThreadedExecutor, done, timeout: float = 10.0
                ) -> None:
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, "condition not reached in time"
        executor.spin_once(timeout_sec=0.1)


def test_timer_subscription_service_client_and_done_callback_all_run(lean):
    node, executor = lean
    events: list[str] = []
    pub = node.create_publisher(JointState, "/lean/cmd", qos.COMMAND_QOS)
    node.create_subscription(JointState, "/lean/cmd",
                             lambda m: events.append(f"cmd {m.velocity[0]:.0f}"),
                             qos.COMMAND_QOS)
    node.create_service(Trigger, "/lean/trigger",
                        lambda req, res: (events.append("served"),
                                          setattr(res, "success", True), res)[2])
    client = node.create_client(Trigger, "/lean/trigger")
    ticks = []
    timer = node.create_timer(0.01, lambda: ticks.append(1))
    _spin_until(executor, lambda: pub.get_subscription_count() == 1 and client.service_is_ready())
    for k in range(3):
        pub.publish(JointState(name=["l"], velocity=[float(k)]))
        _spin_until(executor, lambda k=k: f"cmd {k}" in events)
    answer = Future()
    future = client.call_async(Trigger.Request())
    future.add_done_callback(lambda f: (events.append("answered"), answer.set_result(f.result())))
    executor.spin_until_future_complete(answer, timeout_sec=10.0)
    assert answer.done() and answer.result().success is True
    _spin_until(executor, lambda: len(ticks) >= 3)
    timer.cancel()
    assert events == ["cmd 0", "cmd 1", "cmd 2", "served", "answered"]


def test_one_wait_per_message_where_rclpys_executor_takes_two(context, waits):
    """The point of the executor: no extra wake-up after each callback."""
    node = Node("lean_count", context=context)
    pub = node.create_publisher(JointState, "/count/cmd", qos.COMMAND_QOS)
    got: list[float] = []
    node.create_subscription(JointState, "/count/cmd", lambda m: got.append(m.velocity[0]),
                             qos.COMMAND_QOS)
    per_message = {}
    for name, executor in (("lean", LeanExecutor(context=context)),
                           ("rclpy", SingleThreadedExecutor(context=context))):
        executor.add_node(node)
        _spin_until(executor, lambda: pub.get_subscription_count() == 1)
        for _ in range(5):  # let discovery and the first messages settle
            executor.spin_once(timeout_sec=0.05)
        got.clear()
        before = len(waits)
        for k in range(20):
            pub.publish(JointState(name=["l"], velocity=[float(k)]))
            time.sleep(0.005)  # the message is in before the wait
            _spin_until(executor, lambda k=k: len(got) == k + 1)
            executor.spin_once(timeout_sec=0.02)  # nothing to do: one wait to its timeout
        per_message[name] = (len(waits) - before) / 20
        executor.remove_node(node)
        assert got == [float(k) for k in range(20)]
    # rclpy's own wake-up after each callback costs it one more wait, with nothing to do
    # (3.0 here; more if a message is late, so only the lean count is pinned exactly).
    assert per_message["lean"] == 2.0
    assert per_message["rclpy"] >= 3.0
    node.destroy_node()


def test_a_coroutine_callback_that_awaits_is_finished_later(lean):
    node, executor = lean
    gate = Future()
    steps: list[str] = []

    async def callback() -> None:
        steps.append("started")
        value = await gate
        steps.append(f"resumed with {value}")

    timer = node.create_timer(0.01, callback)
    _spin_until(executor, lambda: steps == ["started"])
    timer.cancel()
    for _ in range(3):
        executor.spin_once(timeout_sec=0.02)
    assert steps == ["started"]  # still waiting on the gate
    gate.set_result(7)
    _spin_until(executor, lambda: len(steps) == 2)
    assert steps == ["started", "resumed with 7"]


def test_an_exception_in_a_callback_reaches_the_spinner(lean):
    node, executor = lean

    def fail() -> None:
        raise RuntimeError("boom in a timer")

    node.create_timer(0.01, fail)
    with pytest.raises(RuntimeError, match="boom in a timer"):
        _spin_until(executor, lambda: False, timeout=5.0)


def test_entities_destroyed_in_a_callback_are_not_waited_on_again(lean):
    node, executor = lean
    fired: list[str] = []
    timers = []

    def once() -> None:
        fired.append("once")
        node.destroy_timer(timers[0])

    timers.append(node.create_timer(0.01, once))
    node.create_timer(0.03, lambda: fired.append("other"))
    _spin_until(executor, lambda: fired.count("other") >= 3)
    assert fired.count("once") == 1


def test_shutting_the_context_down_ends_spin_from_another_thread(context):
    node = Node("lean_shutdown", context=context)
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    ended: list[str] = []

    def spin() -> None:
        try:
            executor.spin()
            ended.append("returned")
        except ExternalShutdownException:
            ended.append("external shutdown")

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.2)
    assert thread.is_alive()  # blocked in its wait, nothing to do
    node.destroy_node()
    rclpy.shutdown(context=context)
    thread.join(timeout=5.0)
    assert not thread.is_alive()
    assert ended in (["returned"], ["external shutdown"])


def test_spin_until_future_complete_returns_at_its_timeout(lean):
    _, executor = lean
    start = time.monotonic()
    executor.spin_until_future_complete(Future(), timeout_sec=0.3)
    took = time.monotonic() - start
    assert 0.3 <= took < 3.0


def test_a_timer_cancelled_by_an_earlier_callback_of_the_same_wait_does_not_run(lean):
    node, executor = lean
    fired: list[str] = []
    timers = []

    def first() -> None:
        fired.append("first")
        timers[0].cancel()
        timers[1].cancel()

    timers.append(node.create_timer(0.05, first))
    timers.append(node.create_timer(0.05, lambda: fired.append("second")))
    time.sleep(0.12)  # both overdue: ready in the same wait
    executor.spin_once(timeout_sec=1.0)
    for _ in range(3):
        executor.spin_once(timeout_sec=0.06)
    assert fired == ["first"]


def test_a_guard_condition_triggered_from_another_thread_runs_once_per_trigger(lean):
    node, executor = lean
    fired: list[int] = []
    guard = node.create_guard_condition(lambda: fired.append(len(fired)))

    def trigger() -> None:
        for _ in range(3):
            time.sleep(0.05)
            guard.trigger()

    thread = threading.Thread(target=trigger)
    thread.start()
    _spin_until(executor, lambda: len(fired) == 3)
    thread.join()
    for _ in range(3):
        executor.spin_once(timeout_sec=0.05)
    assert fired == [0, 1, 2]


def test_shutdown_from_a_callback_stops_the_rest_of_its_wait(lean):
    node, executor = lean
    fired: list[str] = []

    def stop() -> None:
        fired.append("stop")
        executor.shutdown()

    node.create_timer(0.05, stop)
    node.create_timer(0.05, lambda: (fired.append("after"), executor.create_task(print)))
    time.sleep(0.12)  # both ready in the same wait
    executor.spin_once(timeout_sec=1.0)
    executor.spin_once(timeout_sec=0.1)  # shut down: returns at once
    assert fired == ["stop"]


def test_a_context_shut_down_just_before_the_wait_is_an_external_shutdown(context):
    # A signal can shut the context down between spin's ok() and the wait set's
    # construction; rcl then refuses the context ("failed to initialize wait set").
    node = Node("lean_late_shutdown", context=context)
    executor = LeanExecutor(context=context)
    executor.add_node(node)
    rclpy.shutdown(context=context)
    with pytest.raises(ExternalShutdownException):
        executor._wait(0)
    node.destroy_node()
