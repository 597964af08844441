"""A single-threaded rclpy executor with less Python per wake-up (every colcos node spins one).

rclpy's ``SingleThreadedExecutor`` builds, on every wake-up, a generator, filters each entity
through its callback group twice, enters each handle through an ``ExitStack``, wraps every
callback in a ``Task`` and triggers its own guard condition twice per callback, which makes
the next wait return at once with nothing to do. In the lockstep loop every process wakes once
or twice per message, so that bookkeeping is most of a robot's CPU (bench/README.md).

``LeanExecutor`` waits on the same entities (subscriptions, timers, clients, services, guard
conditions, waitables, shutdown) and takes each ready one with rclpy's own ``_take_*``
methods, but runs the callback at once, to completion, in the spinning thread; ready
entities run by kind (waitables, timers, subscriptions, guard conditions, clients,
services), and a timer cancelled by an earlier callback of the same wait is skipped. Done
callbacks of futures (a service client's answer) run as tasks at the next spin, as in
rclpy. What that gives up: callback groups are not consulted. Plain callbacks cannot
overlap anyway (one thread); but a callback that is a coroutine and awaits something not yet
done is finished later as a ``Task``, and its timer or subscription may start it again
meanwhile, where rclpy's mutually exclusive group would wait. No colcos callback is a
coroutine.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ExternalShutdownException,
    SingleThreadedExecutor,
    TimeoutObject,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Task
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities


class LeanExecutor(SingleThreadedExecutor):
    """Drop-in for ``SingleThreadedExecutor`` (``spin``, ``spin_once``,
    ``spin_until_future_complete``) for nodes whose callbacks are plain functions."""

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._spin_once_impl(timeout_sec)

    def spin_once_until_future_complete(self, future: Any,
                                        timeout_sec: float | TimeoutObject | None = None
                                        ) -> None:
        self._spin_once_impl(timeout_sec, future.done)

    def _spin_once_impl(self, timeout_sec: float | TimeoutObject | None = None,
                        wait_condition: Callable[[], bool] = lambda: False) -> None:
        if self._is_shutdown:
            return
        if self._tasks:
            self._run_tasks()
        if wait_condition():
            return
        if isinstance(timeout_sec, TimeoutObject):
            timeout_sec = timeout_sec.timeout
        ready = self._wait(timeout_sec_to_nsec(timeout_sec))
        for entity, take in ready:
            if self._is_shutdown or not self._context.ok():
                return  # shut down by an earlier callback of this batch, or by a signal
            if take == self._take_timer and not _timer_still_ready(entity):
                continue  # not due (rcl's cancelled-timer quirk), or cancelled or reset by
                # an earlier callback of this batch
            call = take(entity)
            if call is None:
                continue
            coroutine = call()
            try:
                coroutine.send(None)
            except StopIteration:
                continue
            task = Task(coroutine, executor=self)  # it awaits something: finish it later
            with self._tasks_lock:
                self._tasks.append((task, entity, None))

    def _run_tasks(self) -> None:
        """Run (or resume) every pending task once, then drop the finished ones."""
        with self._tasks_lock:
            tasks = list(self._tasks)
        for task, _entity, _node in tasks:
            if not task.executing() and not task.done():
                task()
                if task.exception() is not None:
                    raise task.exception()
        with self._tasks_lock:
            self._tasks = [t for t in self._tasks if not t[0].done() and not t[0].cancelled()]

    def _wait(self, timeout_ns: int) -> list[tuple[Any, Callable[[Any], Any]]]:
        """Wait once on every entity of every node; the ready ones, grouped by kind, each
        with the rclpy method that takes its data."""
        nodes = self.get_nodes()
        subscriptions, timers, clients, services, guards, waitables = [], [], [], [], [], []
        for node in nodes:
            subscriptions += node.subscriptions
            timers += node.timers
            clients += node.clients
            services += node.services
            guards += node.guards
            waitables += node.waitables
        for gc in guards:  # re-trigger a guard condition that fired but was not handled
            if gc._executor_triggered:
                gc.trigger()
        entered: list[Any] = []
        try:
            subs = _enter(subscriptions, entered)
            tmrs = _enter(timers, entered)
            clis = _enter(clients, entered)
            srvs = _enter(services, entered)
            gcs = _enter(guards + [self._guard, self._sigint_gc], entered)
            wts = _enter(waitables, entered, lambda waitable: waitable)
            count = NumberOfEntities(len(subs), len(gcs), len(tmrs), len(clis), len(srvs))
            for waitable in wts:
                count += waitable.get_num_entities()
            self._context.handle.__enter__()
            entered.append(self._context.handle)
            wait_set = _rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions,
                                      count.num_timers, count.num_clients,
                                      count.num_services, count.num_events,
                                      self._context.handle)
            wait_set.clear_entities()
            for entity in subs:
                wait_set.add_subscription(entity.handle)
            for entity in clis:
                wait_set.add_client(entity.handle)
            for entity in srvs:
                wait_set.add_service(entity.handle)
            for entity in tmrs:
                wait_set.add_timer(entity.handle)
            for entity in gcs:
                wait_set.add_guard_condition(entity.handle)
            for waitable in wts:
                waitable.add_to_wait_set(wait_set)
            wait_set.wait(timeout_ns)
            if self._is_shutdown:
                return []
            if not self._context.ok():
                raise ExternalShutdownException()
            ready: list[tuple[Any, Callable[[Any], Any]]] = []
            ready_gcs = wait_set.get_ready_entities("guard_condition")
            for gc in guards:
                if gc.handle.pointer in ready_gcs:
                    gc._executor_triggered = True
            ready += [(w, self._take_waitable) for w in wts if w.is_ready(wait_set)]
            ready_timers = wait_set.get_ready_entities("timer")
            ready += [(t, self._take_timer) for t in tmrs  # is_timer_ready: at the take
                      if t.handle.pointer in ready_timers]
            ready_subs = wait_set.get_ready_entities("subscription")
            ready += [(s, self._take_subscription) for s in subs
                      if s.handle.pointer in ready_subs]
            ready += [(g, self._take_guard_condition) for g in guards
                      if g._executor_triggered]
            ready_clients = wait_set.get_ready_entities("client")
            ready += [(c, self._take_client) for c in clis
                      if c.handle.pointer in ready_clients]
            ready_services = wait_set.get_ready_entities("service")
            ready += [(s, self._take_service) for s in srvs
                      if s.handle.pointer in ready_services]
            return ready
        finally:
            for handle in reversed(entered):
                handle.__exit__(None, None, None)


def _timer_still_ready(timer: Any) -> bool:
    try:
        with timer.handle:
            return not timer.is_canceled() and timer.handle.is_timer_ready()
    except InvalidHandle:  # destroyed by an earlier callback
        return False


def _enter(entities: list[Any], entered: list[Any],
           handle: Callable[[Any], Any] = lambda entity: entity.handle) -> list[Any]:
    """The entities whose handle could be entered (kept alive for the wait), in order."""
    kept = []
    for entity in entities:
        held = handle(entity)
        try:
            held.__enter__()
        except InvalidHandle:  # destroyed meanwhile: not waited on
            continue
        entered.append(held)
        kept.append(entity)
    return kept
