"""Live operator page on localhost (``scripts/operator.py serve``): a top-down view of the feet,
the footstep plan, the waypoints, CoM, DCM, VRP and CoP with the support polygon, rolling DCM/VRP
plots, click-to-walk, and buttons for stand/stop/push.

One process: an rclpy node spun in a thread reads the same topics as every other client
(``/state/robot``, ``/wbc/diagnostics``, ``/behavior/status``, ``/planner/footsteps``,
``/operator/targets``) and keeps the newest of each (raw bytes, read only when a snapshot is
made); a ``websockets`` server serves the page (``operator_page/``: plain HTML and
JS, no download) and pushes one JSON snapshot to every browser at ``rate_hz``. What the browser
asks for goes through the same interfaces as the CLI: ``/walk_to`` (action), ``/behavior/set``,
``/sim/push``.
"""
from __future__ import annotations

import asyncio
import copy
import http
import json
import math
import threading
import time
from pathlib import Path

from thor_wbc.ros.convert import stamp_to_sec, yaw_from_quaternion

PAGE_DIR = Path(__file__).with_name("operator_page")
FILES = {"/": ("index.html", "text/html; charset=utf-8"), "/app.js": ("app.js", "text/javascript; charset=utf-8")}
BEHAVIOR_REQUESTS = ("stand_double", "stand_left", "stand_right", "stop")


def _xy(p) -> list[float]:
    return [round(float(p.x), 4), round(float(p.y), 4)]


class PageNode:
    """The ROS side: newest messages in, operator commands out (thread-safe through ``lock``)."""

    def __init__(self, node) -> None:
        from rclpy.action import ActionClient
        from thor_msgs.action import WalkTo
        from geometry_msgs.msg import PoseArray
        from thor_msgs.msg import BehaviorStatus, ControllerDiagnostics, FootstepPlan, RobotState
        from thor_msgs.srv import Push, SetBehavior

        from thor_wbc.ros import interfaces as itf
        from thor_wbc.ros.qos import qos

        self.node, self.lock = node, threading.Lock()
        self.snapshot: dict = {"t": None, "state": "", "message": "waiting for /behavior/status", "ok": True}
        self.feedback: str = ""
        self._finished: set[bytes] = set()     # goals whose result is in
        self.commands = 0
        # raw subscriptions: the newest bytes of each topic, read only when a snapshot is made
        self._raw: dict[str, bytes] = {}
        self._readers = {}
        for topic, msg_type, reader in ((itf.ROBOT_STATE, RobotState, self._on_state),
                                        (itf.WBC_DIAG, ControllerDiagnostics, self._on_diag),
                                        (itf.BEHAVIOR_STATUS, BehaviorStatus, self._on_status),
                                        (itf.FOOTSTEPS, FootstepPlan, self._on_plan),
                                        (itf.OPERATOR_TARGETS, PoseArray, self._on_targets)):
            self._readers[topic.name] = (msg_type, reader)
            newest = copy.copy(qos(topic.qos))
            newest.depth = 1                      # only the newest is drawn (see spin_throttled)
            node.create_subscription(msg_type, topic.name, self._keeper(topic.name), newest, raw=True)
        self.walk_client = ActionClient(node, WalkTo, "/walk_to")
        self.set_client = node.create_client(SetBehavior, "/behavior/set")
        self.push_client = node.create_client(Push, "/sim/push")
        self.WalkTo, self.SetBehavior, self.Push = WalkTo, SetBehavior, Push
        self._goal = None

    # -- topics ----------------------------------------------------------------------------------
    def _keeper(self, name: str):
        def keep(data: bytes) -> None:
            with self.lock:
                self._raw[name] = data
        return keep

    def _read_new(self) -> None:
        """Deserialise the newest message of each topic that changed since the last snapshot."""
        from rclpy.serialization import deserialize_message

        with self.lock:
            raw, self._raw = self._raw, {}
        for name, data in raw.items():
            msg_type, reader = self._readers[name]
            reader(deserialize_message(data, msg_type))

    def _on_state(self, m) -> None:
        feet = {"left": [], "right": []}
        for name, p, active in zip(m.contacts.names, m.contacts.positions,
                                   list(m.contacts.active) or [True] * len(m.contacts.names)):
            feet["left" if name.startswith("l_") else "right"].append(_xy(p) + [bool(active)])
        with self.lock:
            self.snapshot.update(t=stamp_to_sec(m.header.stamp), com=_xy(m.com), dcm=_xy(m.dcm), feet=feet,
                                 pelvis=_xy(m.pelvis_pose.position) + [yaw_from_quaternion(m.pelvis_pose.orientation)])

    def _on_diag(self, m) -> None:
        with self.lock:
            self.snapshot.update(dcm_ref=_xy(m.dcm_reference), vrp=_xy(m.vrp_command), cop=_xy(m.cop_admissible),
                                 qp=m.status_text or "ok")

    def _on_status(self, m) -> None:
        with self.lock:
            self.snapshot.update(state=f"{m.behavior}/{m.state}", message=m.message, ok=bool(m.ok),
                                 step=[int(m.step_index), int(m.step_count)])

    def _on_plan(self, m) -> None:
        steps = [["left" if s.side == s.SIDE_LEFT else "right", round(s.pose.position.x, 4), round(s.pose.position.y, 4),
                  round(yaw_from_quaternion(s.pose.orientation), 4)] for s in m.steps]
        goal = _xy(m.goal.position) + [yaw_from_quaternion(m.goal.orientation)]
        with self.lock:
            self.snapshot.update(plan=steps, goal=goal, plan_id=int(m.plan_id))

    def _on_targets(self, m) -> None:
        targets = [_xy(p.position) + [yaw_from_quaternion(p.orientation)] for p in m.poses]
        with self.lock:
            self.snapshot.update(targets=targets)

    def frame(self) -> str:
        self._read_new()
        with self.lock:
            return json.dumps(dict(self.snapshot, feedback=self.feedback, commands=self.commands))

    # -- commands from the page ------------------------------------------------------------------
    def command(self, msg: dict) -> str:
        """Do what the page asked; a one-line answer for the page (or why not)."""
        kind = msg.get("cmd")
        with self.lock:
            self.commands += 1
        if kind == "walk_to":
            values = [msg.get(k) for k in ("x", "y", "yaw", "step_duration")]
            if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
                return f"walk_to needs finite x, y, yaw, step_duration: {values}"
            return self._walk_to(*[float(v) for v in values])
        if kind == "behavior" and msg.get("behavior") in BEHAVIOR_REQUESTS:
            self.set_client.call_async(self.SetBehavior.Request(behavior=msg["behavior"]))
            return f"sent {msg['behavior']}"
        if kind == "push":
            f = msg.get("force", [])
            if not (isinstance(f, list) and len(f) == 3 and all(isinstance(v, (int, float)) for v in f)):
                return f"push needs a force [fx, fy, fz]: {f}"
            from geometry_msgs.msg import Vector3
            self.push_client.call_async(self.Push.Request(body="pelvis", duration=0.1,
                                                          force=Vector3(x=float(f[0]), y=float(f[1]), z=float(f[2]))))
            return f"push {f} N for 0.1 s"
        return f"unknown command {msg!r}"

    def _walk_to(self, x: float, y: float, yaw: float, step_duration: float) -> str:
        from thor_wbc.ros.operator_client import pose

        if not self.walk_client.server_is_ready():
            return "no /walk_to action server: start the stack with the operator node"
        goal = self.WalkTo.Goal(target=pose(x, y, yaw), step_duration=step_duration)
        future = self.walk_client.send_goal_async(goal, feedback_callback=self._on_feedback)
        future.add_done_callback(self._on_accepted)
        return f"walk_to ({x:.2f}, {y:.2f}, {math.degrees(yaw):.0f} deg) sent"

    def _on_feedback(self, msg) -> None:
        f = msg.feedback
        with self.lock:
            if bytes(msg.goal_id.uuid) in self._finished:
                return                       # feedback that arrived after its goal's result
            self.feedback = (f"{f.state}: step {f.step_index}/{f.step_count}, {f.distance_left:.2f} m and "
                             f"{math.degrees(f.yaw_left):+.0f} deg left, ETA {f.eta:.1f} s")

    def _on_accepted(self, future) -> None:
        handle = future.result()
        if handle is not None and handle.accepted:
            goal_id = bytes(handle.goal_id.uuid)
            handle.get_result_async().add_done_callback(lambda f: self._on_result(goal_id, f))

    def _on_result(self, goal_id: bytes, future) -> None:
        r = future.result().result
        with self.lock:
            self._finished.add(goal_id)
            self.feedback = f"{r.outcome}" + (f": {r.reason}" if r.reason else "")


def spin_throttled(executor, period: float = 0.02) -> None:
    """Spin ``executor`` until its context shuts down, waking every ``period`` s for what is ready.

    With depth-1 subscriptions this takes one message per topic per wake-up instead of every
    message of the 500 Hz streams: a fraction of a core and of the GIL the web server needs."""
    context = executor.context
    while context.ok():
        for _ in range(50):
            executor.spin_once(timeout_sec=0.0)
        time.sleep(period)


async def serve(page: PageNode, host: str, port: int, rate_hz: float, ready=None) -> None:
    """Serve the page and the snapshot stream until cancelled; ``ready(port)`` once listening."""
    from websockets.asyncio.server import serve as ws_serve
    from websockets.datastructures import Headers
    from websockets.http11 import Response

    def http_files(connection, request):
        if request.path == "/ws":
            return None                                  # the websocket handshake
        name, ctype = FILES.get(request.path, (None, None))
        if name is None:
            return connection.respond(http.HTTPStatus.NOT_FOUND, f"no page at {request.path}\n")
        body = (PAGE_DIR / name).read_bytes()
        return Response(200, "OK", Headers({"Content-Type": ctype, "Content-Length": str(len(body)),
                                            "Cache-Control": "no-store"}), body)

    async def handler(ws) -> None:
        async def push() -> None:
            while True:
                await ws.send(page.frame())
                await asyncio.sleep(1.0 / rate_hz)

        sender = asyncio.create_task(push())
        try:
            async for text in ws:
                try:
                    answer = page.command(json.loads(text))
                except (ValueError, TypeError) as exc:
                    answer = f"bad command: {exc}"
                await ws.send(json.dumps({"answer": answer}))
        finally:
            sender.cancel()

    async with ws_serve(handler, host, port, process_request=http_files) as server:
        bound = server.sockets[0].getsockname()[1]
        if ready is not None:
            ready(bound)
        await asyncio.Future()
