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

from collections.abc import Callable, Coroutine, Iterable
from contextlib import AbstractContextManager
from typing import Protocol, TypeVar

from rclpy.client import Client
from rclpy.exceptions import InvalidHandle
from rclpy.executors import (
    ExternalShutdownException,
    SingleThreadedExecutor,
    TimeoutObject,
)
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Future, Task
from rclpy.timer import Timer
from rclpy.utilities import timeout_sec_to_nsec
from rclpy.waitable import NumberOfEntities, Waitable

_Entity = Subscription | Timer | Client | Service | GuardCondition | Waitable
"""What an executor waits on."""
_Held = AbstractContextManager[object]
"""An entered handle (or waitable), kept alive for the wait and exited after it."""
_Take = Callable[[_Entity], Callable[[], Coroutine[object, object, None]] | None]
"""An executor's ``_take_*`` method: the entity's callback as a coroutine function, or None
when there was nothing to take."""

_E = TypeVar("_E", bound=_Entity)


class _HasHandle(Protocol):
    @property
    def handle(self) -> _Held: ...


class LeanExecutor(SingleThreadedExecutor):
    """Drop-in for ``SingleThreadedExecutor`` (``spin``, ``spin_once``,
    ``spin_until_future_complete``) for nodes whose callbacks are plain functions."""

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._spin_once_impl(timeout_sec)

    def spin_once_until_future_complete(self, future: Future,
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
        seconds: float | None = (timeout_sec.timeout if isinstance(timeout_sec, TimeoutObject)
                                 else timeout_sec)
        ready = self._wait(timeout_sec_to_nsec(seconds))
        for entity, take in ready:
            if self._is_shutdown or not self._context.ok():
                return  # shut down by an earlier callback of this batch, or by a signal
            if isinstance(entity, Timer) and not _timer_still_ready(entity):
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

    def _wait(self, timeout_ns: int) -> list[tuple[_Entity, _Take]]:
        """Wait once on every entity of every node; the ready ones, grouped by kind, each
        with the rclpy method that takes its data."""
        nodes = self.get_nodes()
        subscriptions: list[Subscription] = []
        timers: list[Timer] = []
        clients: list[Client] = []
        services: list[Service] = []
        guards: list[GuardCondition] = []
        waitables: list[Waitable] = []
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
        entered: list[_Held] = []
        try:
            subs = _enter(subscriptions, entered, _handle)
            tmrs = _enter(timers, entered, _handle)
            clis = _enter(clients, entered, _handle)
            srvs = _enter(services, entered, _handle)
            gcs = _enter(guards + [self._guard, self._sigint_gc], entered, _handle)
            wts = _enter(waitables, entered, lambda waitable: waitable)
            count = NumberOfEntities(len(subs), len(gcs), len(tmrs), len(clis), len(srvs))
            for waitable in wts:
                count += waitable.get_num_entities()
            context = self._context.handle
            if context is None:  # never initialised: not ok, as Context.ok() says
                raise ExternalShutdownException()
            context.__enter__()
            entered.append(context)
            try:
                wait_set = _rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions,
                                          count.num_timers, count.num_clients,
                                          count.num_services, count.num_events,
                                          self._context.handle)
            except _rclpy.RCLError:
                # A signal may shut the context down after spin's ok() and before here:
                # "the given context is not valid" is then the shutdown, not an error.
                if not self._context.ok():
                    raise ExternalShutdownException() from None
                raise
            wait_set.clear_entities()
            for sub in subs:
                wait_set.add_subscription(sub.handle)
            for client in clis:
                wait_set.add_client(client.handle)
            for service in srvs:
                wait_set.add_service(service.handle)
            for timer in tmrs:
                wait_set.add_timer(timer.handle)
            for guard in gcs:
                wait_set.add_guard_condition(guard.handle)
            for waitable in wts:
                waitable.add_to_wait_set(wait_set)
            wait_set.wait(timeout_ns)
            if self._is_shutdown:
                return []
            if not self._context.ok():
                raise ExternalShutdownException()
            ready: list[tuple[_Entity, _Take]] = []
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


def _timer_still_ready(timer: Timer) -> bool:
    try:
        with timer.handle:
            return not timer.is_canceled() and timer.handle.is_timer_ready()
    except InvalidHandle:  # destroyed by an earlier callback
        return False


def _handle(entity: _HasHandle) -> _Held:
    return entity.handle


def _enter(entities: Iterable[_E], entered: list[_Held],
           handle: Callable[[_E], _Held]) -> list[_E]:
    """The entities whose handle could be entered (kept alive for the wait), in order."""
    kept: list[_E] = []
    for entity in entities:
        held = handle(entity)
        try:
            held.__enter__()
        except InvalidHandle:  # destroyed meanwhile: not waited on
            continue
        entered.append(held)
        kept.append(entity)
    return kept
