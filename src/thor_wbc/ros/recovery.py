"""Put the simulated robot back on its feet and a running stack back to standing, no restart.

:func:`reset_robot`, for ``scripts/reset_robot.py`` and the demo's ``fall_reset`` scenario:
``/sim/reset`` (the standing keyframe), ``/state_estimator/reset`` (forget the contacts latched
before; the estimate starts again at the next sample), then, once the behaviour has stepped on
``settle_steps`` estimates made after that, ``/behavior/set stand_double``: the behaviour leaves
``safe`` when the robot stands (both soles loaded, upright, DCM inside the support) and the
controller starts afresh.

Which estimates are made after the estimator's reset: those it published (DDS source time, one
wall clock on this host) after its answer arrived; it serves the service between samples, in
one thread. Estimates of samples in flight before (the keyframe sample among them) still use the
contacts latched before, and the behaviour must not stand up on those.
"""
from __future__ import annotations

import time
from collections.abc import Callable


class ResetError(RuntimeError):
    """A step of the reset was refused (the reason is the service's) or timed out."""


def reset_robot(node, spin: Callable[[], None], timeout: float = 20.0, settle_steps: int = 3,
                say: Callable[[str], None] = print) -> str:
    """Reset the robot and stand it up again through ``node`` (an rclpy node on the stack's domain).

    Args:
        node: creates the clients and subscriptions it needs, destroyed again at the end.
        spin: runs ``node``'s callbacks for a moment (e.g. ``rclpy.spin_once(node, timeout_sec=0.05)``).
        timeout: wall seconds allowed per step.
        settle_steps: behaviour steps on estimates made after the reset before ``stand_double``.
        say: receives one line per answer.

    Returns:
        The behaviour's status message once it reports ``double_support`` again.

    Raises:
        ResetError: a service refused (its reason) or a step timed out.
    """
    from std_srvs.srv import Trigger
    from thor_msgs.msg import BehaviorStatus, RobotState
    from thor_msgs.srv import SetBehavior

    from thor_wbc.ros import interfaces as itf
    from thor_wbc.ros.convert import cdr_stamp_ns, stamp_to_ns
    from thor_wbc.ros.qos import qos

    statuses: list = []
    reset_wall_ns: list[int] = []
    after_reset: list[int] = []                   # sensor stamps [ns] of estimates made after the reset

    def on_state(data: bytes, info) -> None:
        if reset_wall_ns and info["source_timestamp"] > reset_wall_ns[0]:
            after_reset.append(cdr_stamp_ns(data, "sensor_stamp"))

    subs = [node.create_subscription(BehaviorStatus, itf.BEHAVIOR_STATUS.name, statuses.append,
                                     qos(itf.BEHAVIOR_STATUS.qos)),
            node.create_subscription(RobotState, itf.ROBOT_STATE.name, on_state, qos(itf.ROBOT_STATE.qos),
                                     raw=True)]
    # every service found before the first call: in lockstep the loop runs on while the robot,
    # put back by /sim/reset, sags in safe damping until stand_double; no discovery in between
    clients = {name: node.create_client(srv_type, name) for name, srv_type in
               (("/sim/reset", Trigger), ("/state_estimator/reset", Trigger), ("/behavior/set", SetBehavior))}

    def spin_until(done: Callable[[], object], what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise ResetError(f"no {what} within {timeout:g} s (is the stack running?)")
            spin()

    def call(name: str, request) -> None:
        future = clients[name].call_async(request)
        spin_until(future.done, f"answer from {name}")
        res = future.result()
        ok, text = (res.success, res.message) if name != "/behavior/set" else (res.accepted, res.reason)
        say(f"{name}: {'ok' if ok else 'refused'}: {text}")
        if not ok:
            raise ResetError(f"{name} refused: {text}")

    try:
        for name, client in clients.items():
            spin_until(client.service_is_ready, f"service {name}")
        call("/sim/reset", Trigger.Request())
        call("/state_estimator/reset", Trigger.Request())
        reset_wall_ns.append(time.time_ns())
        spin_until(lambda: after_reset, "state estimate made after the estimator's reset")
        first = after_reset[0]
        spin_until(lambda: sum(stamp_to_ns(m.sensor_stamp) >= first for m in statuses) >= settle_steps,
                   f"{settle_steps} behaviour steps on estimates made after the reset")
        call("/behavior/set", SetBehavior.Request(behavior="stand_double"))
        spin_until(lambda: statuses and statuses[-1].state == "double_support" and statuses[-1].ok,
                   "behaviour status double_support")
        return statuses[-1].message
    finally:
        for client in clients.values():
            node.destroy_client(client)
        for sub in subs:
            node.destroy_subscription(sub)
