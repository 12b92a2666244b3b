"""A lean single-threaded executor for the stack's nodes, so a 500 Hz loop fits on 2 cores.

rclpy's ``SingleThreadedExecutor`` spends a large share of a callback in Python bookkeeping
(it rebuilds the wait set through an ``ExitStack`` per entity, filters callback groups, adds
the QoS event waitables of every publisher and subscription and wraps each callback in a
``Task``); the estimator alone has 4 sensor callbacks per 2 ms sample. :class:`LeanExecutor`
does the same work for what the nodes use — subscriptions, timers, services, guard
conditions, SIGINT/SIGTERM shutdown — with one reused entity list and direct calls.

Not handled (:class:`ExecutorError` when a node has them): service clients, and callbacks
that are coroutines. QoS event callbacks (incompatible QoS etc.) are not dispatched.
Subscriptions marked polled (:func:`thor_wbc.ros.queues.set_polled`) stay out of the wait
set: their node takes their messages itself.
Use as ``rclpy.spin(node, LeanExecutor())``.
"""
from __future__ import annotations

import inspect

from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.timer import Timer

from thor_wbc.ros.queues import is_polled


class ExecutorError(RuntimeError):
    """A node uses something :class:`LeanExecutor` does not dispatch."""


class LeanExecutor(Executor):
    """Waits on all entities of its nodes, then runs every ready callback in place.

    The entity lists (and a map from each handle's pointer to its entity) are rebuilt only when
    they can have changed: at the first spin, when the executor's guard condition fired (rclpy
    triggers it when a node is added or creates or destroys an entity) and when a handle turned
    out to be destroyed (a callback destroyed an entity: that spin waits for nothing and the next
    one rebuilds). A callback then costs one dictionary lookup per ready entity.
    """

    def __init__(self, *, context=None) -> None:
        super().__init__(context=context)
        self._stale = True
        self._subs: list = []
        self._timers: list = []
        self._services: list = []
        self._guards: list = []
        self._by_pointer: dict[int, object] = {}

    def _refresh(self) -> None:
        nodes = self.get_nodes()
        entities = [{kind: list(getattr(n, kind)) for kind in ("subscriptions", "timers", "services", "guards",
                                                               "clients")} for n in nodes]
        for n, e in zip(nodes, entities):
            if e["clients"]:
                raise ExecutorError(f"node '{n.get_name()}' has service clients: LeanExecutor does not "
                                    "dispatch responses (use rclpy's SingleThreadedExecutor)")
            for entity in (*e["subscriptions"], *e["timers"], *e["services"]):
                if inspect.iscoroutinefunction(entity.callback):
                    raise ExecutorError(f"node '{n.get_name()}': coroutine callback {entity.callback!r}")
        self._subs = [s for e in entities for s in e["subscriptions"]]
        self._timers = [t for e in entities for t in e["timers"]]
        self._services = [s for e in entities for s in e["services"]]
        self._guards = [g for e in entities for g in e["guards"]]
        self._by_pointer = {x.handle.pointer: x for x in (*self._subs, *self._timers, *self._services, *self._guards)}
        self._stale = False

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to ``timeout_sec`` (None: forever) and run every callback that is ready."""
        refreshed = self._stale
        if refreshed:
            self._refresh()
        subs = [s for s in self._subs if not is_polled(s)]
        timers, services, guards = self._timers, self._services, self._guards
        own_guards = (self._guard, self._sigint_gc)
        if self._is_shutdown or not self._context.ok():
            raise ExternalShutdownException()
        timeout_timer = None
        if timeout_sec is not None and timeout_sec >= 0:
            timeout_timer = Timer(None, None, int(timeout_sec * 1e9), self._clock, context=self._context)
        try:
            wait_set = _rclpy.WaitSet(len(subs), len(guards) + len(own_guards), len(timers) + (timeout_timer is not None),
                                      0, len(services), 0, self._context.handle)
            try:
                for x in subs:
                    wait_set.add_subscription(x.handle)
                for x in timers:
                    wait_set.add_timer(x.handle)
                for x in services:
                    wait_set.add_service(x.handle)
                for x in guards:
                    wait_set.add_guard_condition(x.handle)
            except (InvalidHandle, _rclpy.RCLError):
                if refreshed:
                    raise
                self._stale = True       # a callback destroyed an entity since the last refresh: rebuild
                return
            if timeout_timer is not None:
                wait_set.add_timer(timeout_timer.handle)
            for g in own_guards:
                wait_set.add_guard_condition(g.handle)
            wait_set.wait(-1 if timeout_timer is None else int(timeout_sec * 1e9))
            if self._is_shutdown or not self._context.ok():
                raise ExternalShutdownException()
            ready_subs = wait_set.get_ready_entities("subscription") if subs else ()
            ready_timers = wait_set.get_ready_entities("timer") if timers else ()
            ready_services = wait_set.get_ready_entities("service") if services else ()
            ready_guards = wait_set.get_ready_entities("guard_condition")
        except _rclpy.RCLError:
            if self._context.ok():
                raise
            raise ExternalShutdownException() from None   # SIGTERM's shutdown ran between check and wait
        finally:
            if timeout_timer is not None:
                timeout_timer.destroy()
        if self._guard.handle.pointer in ready_guards:
            self._refresh()              # entities created or destroyed, a node added
        try:
            self._dispatch(ready_timers, ready_subs, ready_services, ready_guards)
        except InvalidHandle:
            self._stale = True           # a callback destroyed an entity that was ready too: rebuild, skip it

    def _dispatch(self, ready_timers, ready_subs, ready_services, ready_guards) -> None:
        entity = self._by_pointer.get
        for p in ready_timers:
            t = entity(p)
            if t is not None and t.handle.is_timer_ready():
                t.handle.call_timer()
                t.callback()
        for p in ready_subs:
            s = entity(p)
            if s is not None:
                got = s.handle.take_message(s.msg_type, s.raw)
                if got is not None:
                    if s._callback_type is s.CallbackType.MessageOnly:
                        s.callback(got[0])
                    else:
                        s.callback(*got)
        for p in ready_services:
            srv = entity(p)
            if srv is not None:
                request, header = srv.handle.service_take_request(srv.srv_type.Request)
                if header is not None:
                    srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
        for p in ready_guards:
            g = entity(p)
            if g is not None and g.callback is not None:
                g.callback()
