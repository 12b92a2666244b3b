"""ROS 2 node ``sim_bridge``: the simulated robot behind the topics of ``interfaces.SIM_BRIDGE``.

Thin shell around :class:`sim_bridge.core.SimCore` (MuJoCo at 2 kHz, ideal or SEA drives behind
the emulated CAN bus, sensors, pushes, terrain; Sec. 5.1, Table 1), in lockstep or real time.
Topics and services: the ``sim_bridge`` rows of docs/interfaces.md; modes, time, sensors and
parameters: docs/sim_bridge.md.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from sim_bridge.core import PARAM_DOCS as CORE_DOCS, SimCore
from sim_bridge.drive_events import DriveStateReporter
from sim_bridge.errors import SimRequestError
from sim_bridge.lockstep import Verdict
from sim_bridge.sensor_cdr import SensorCdr
from sim_bridge.sensors import SensorSample
from thor_wbc.ros.queues import PeriodGate, period_gate, take_queued
from thor_wbc.canbus.parameters import PARAM_DOCS as CAN_DOCS
from thor_wbc.drives.parameters import PARAM_DOCS as DRIVE_DOCS
from thor_wbc.params import NodeParams, ParamDoc, prefixed
from thor_wbc.ros.convert import sec_to_stamp, stamp_to_ns
from thor_wbc.ros.graph import message_class
from thor_wbc.ros.interfaces import PUSH_ARROW_M_PER_N, SIM_BRIDGE
from thor_wbc.ros.node_main import run_node
from thor_wbc.ros.params import declare_node_params

from rclpy.node import Node  # noqa: E402  (after the ROS-free imports on purpose)
from thor_wbc.ros.qos import qos  # noqa: E402
from thor_wbc.ros.throttled_log import ThrottledLog  # noqa: E402

if TYPE_CHECKING:
    from geometry_msgs.msg import PointStamped
    from nav_msgs.msg import Odometry


PARAMS = NodeParams("sim_bridge", ("sim_bridge.yaml", "drives.yaml"), {
    **CORE_DOCS,
    "mode": ParamDoc("lockstep: publish sample t_k, wait for the command answering it, step one control period; "
                     "realtime: a wall-clock timer steps with the newest command", "enum: lockstep|realtime"),
    "diagnostics_period": ParamDoc("sim time between /drives/diagnostics messages (whole control periods, at "
                                   "least one)", "s", ge=0),
    "clock_period": ParamDoc("sim time between /clock messages; 0: every sample (real time: 0.01, "
                             "runner.REALTIME_OVERRIDES)", "s", ge=0),
    "ground_truth_period": ParamDoc("sim time between /ground_truth/odom and /ground_truth/com messages "
                                    "(evaluation only); 0: every sample", "s", ge=0),
    "drive_params_file": ParamDoc("not read: the drive and CAN parameters are those of params/drives.yaml, "
                                  "overridden like every other with --params-file or -p", "string"),
    "lockstep.wait_warn_after": ParamDoc("wall time waiting for a command after which a (throttled) warning is "
                                         "logged", "s", ge=0),
    "lockstep.gated": ParamDoc("step only up to the sim time last received on /sim/run_until (none yet: hold at "
                               "the first sample); a scripted operator (scripts/demo.py) moves it, so it acts on "
                               "a held sim and a run takes its requests at the same sample every time", "bool"),
    "lockstep.republish_after": ParamDoc("wall time waiting for a command after which the awaited sample is "
                                         "published again (and then every that long), so that a node swapped or "
                                         "restarted mid-run gets it; the nodes answer a repeated stamp again",
                                         "s", gt=0),
    "lockstep.initial_republish_period": ParamDoc("wall time between republishing the first sample until a command "
                                                  "arrives, so late joiners get it (real time too)", "s", gt=0),
    "realtime.max_catchup_periods": ParamDoc("control periods stepped per timer tick at most when behind the wall "
                                             "clock (the rest are skipped)", "-", ge=1),
    "realtime.time_scale": ParamDoc("sim seconds per wall second; < 1 runs real time slowed down for a slow machine",
                                    "-", gt=0, le=1),
    **prefixed("drives.", DRIVE_DOCS),
    **prefixed("can.", CAN_DOCS),
})
"""Every parameter of the node: the core's (:data:`sim_bridge.core.PARAM_DOCS`), the node's own, the drive
models' and the CAN bus's."""


class SimBridgeNode(Node):
    """MuJoCo simulation, sensors and drives on the ROS graph."""

    def __init__(self) -> None:
        super().__init__("sim_bridge")
        self._log = ThrottledLog(self.get_logger(), period=1.0)
        params = declare_node_params(self, PARAMS)
        drive_params = {"drives": params.pop("drives"), "can": params.pop("can")}
        self.core = SimCore(params, drive_params)
        self.mode = str(params["mode"])
        if self.mode not in ("lockstep", "realtime"):
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got '{self.mode}'")
        self.params = params
        self._pubs = {t.name: self.create_publisher(message_class(t.type), t.name, qos(t.qos))
                      for t in SIM_BRIDGE.publishes}
        self._drive_state = DriveStateReporter(lambda: self.core.drives.mode_state(),
                                               self._pubs["/drives/state"], self.get_logger())
        cmd_topic, until_topic = SIM_BRIDGE.subscribes
        self._cmd_sub = self.create_subscription(message_class(cmd_topic.type), cmd_topic.name, self._on_command,
                                                 qos(cmd_topic.qos))
        self._gated = self.mode == "lockstep" and bool(params["lockstep"]["gated"])
        self._run_until_ns = 0
        self._held_cmd = None                  # gated: the accepted command waiting for /sim/run_until
        self.create_subscription(message_class(until_topic.type), until_topic.name, self._on_run_until,
                                 qos(until_topic.qos))                 # the contract's, acted on when gated
        srv = {s.name: s for s in SIM_BRIDGE.services}
        self.create_service(message_class(srv["/sim/push"].type), "/sim/push", self._on_push)
        self.create_service(message_class(srv["/sim/set_terrain"].type), "/sim/set_terrain", self._on_terrain)
        self.create_service(message_class(srv["/sim/reset"].type), "/sim/reset", self._on_reset)
        self._make_messages()
        self._diag_every = max(1, round(float(params["diagnostics_period"]) / self.core.period))
        self._decimated: list[tuple[PeriodGate, tuple[str, ...]]] = []   # a gate and the topics it lets through
        for name, topics in (("clock_period", ("/clock",)),
                             ("ground_truth_period", ("/ground_truth/odom", "/ground_truth/com"))):
            self._decimated.append((period_gate(name, params[name]), topics))
        self._commands = 0
        self._push_count = 0
        self._bad_commands = 0
        self._last_publish_wall = time.monotonic()
        self._latest_cmd = None
        self._answered_ns = -1        # real time: the newest sample a command taken answered
        self._stale_rt = 0            # real time: commands answering that sample or an older one
        self._republish = None
        if self.mode == "lockstep":
            ls = params["lockstep"]
            self._warn_after = float(ls["wait_warn_after"])
            self._republish = self.create_timer(float(ls["initial_republish_period"]), self._republish_initial)
            self._republish_after = float(ls["republish_after"])
            self._last_step_wall = time.monotonic()
            self.create_timer(max(0.1, min(self._warn_after, self._republish_after) / 2), self._check_waiting)
        else:
            self._max_catchup = int(params["realtime"]["max_catchup_periods"])
            self._time_scale = float(params["realtime"]["time_scale"])
            if not 0.0 < self._time_scale <= 1.0:
                raise ValueError(f"realtime.time_scale must be in (0, 1] sim s per wall s, got {self._time_scale}")
            self._wall_period = self.core.period / self._time_scale
            self._republish_period = float(params["lockstep"]["initial_republish_period"])
            self._started = False
            self._wall0 = time.monotonic()
            self._ticks0 = self.core.tick
            self._overruns = 0
            self.create_timer(self._wall_period, self._on_realtime_timer)
        self._publish(self.core.sample)
        self.get_logger().info(
            f"sim_bridge up: mode {self.mode}"
            f"{f' x{self._time_scale:g}' if self.mode == 'realtime' else ''}, drives {self.core.drive_mode}, "
            f"{1 / self.core.period:g} Hz, terrain {self.core.options.terrain.label()}, "
            f"fixed_base {self.core.options.fixed_base}")

    # ------------------------------------------------------------------ messages
    def _make_messages(self) -> None:
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry
        from rosgraph_msgs.msg import Clock
        self._m_clock = Clock()
        self._cdr = SensorCdr(self.core.joint_names, imu_frame="imu")
        self._m_odom = Odometry()
        self._m_odom.header.frame_id = "world"
        self._m_odom.child_frame_id = "pelvis"
        self._m_com = PointStamped()
        self._m_com.header.frame_id = "world"
        # publish order of a sample: the sensors first (the loop waits for those), /clock after them
        self._fillers = (
            ("/joint_states", self._fill_joint_states), ("/imu", self._fill_imu),
            ("/ft/left", self._fill_ft_left), ("/ft/right", self._fill_ft_right),
            ("/clock", self._fill_clock), ("/ground_truth/odom", self._fill_odom),
            ("/ground_truth/com", self._fill_com))

    def _publish(self, s: SensorSample) -> None:
        try:
            self._publish_all(s)
        except Exception:
            if self.context.ok():
                raise
            # SIGTERM's shutdown ran in the middle of this callback: nothing left to publish to

    def _publish_all(self, s: SensorSample) -> None:
        """One sample on every topic that has a subscriber (a message nobody takes is not even filled);
        the ``/clock`` message carries the stamp every filler uses."""
        sec, nsec = divmod(s.stamp_ns, 1_000_000_000)
        c = self._m_clock
        c.clock.sec, c.clock.nanosec = sec, nsec
        held = {t for gate, topics in self._decimated if not gate.due(s.stamp_ns) for t in topics}
        for topic, fill in self._fillers:
            pub = self._pubs[topic]
            if topic not in held and pub.get_subscription_count():
                pub.publish(fill(s))
        self._drive_state.check(c.clock, self.core.time)
        if self.core.tick % self._diag_every == 0:
            self._publish_diagnostics(c.clock)
        self._last_publish_wall = time.monotonic()

    # the 500 Hz sensor messages go out as CDR bytes (sim_bridge.sensor_cdr); the ground truth
    # (evaluation only) as messages
    def _fill_clock(self, s: SensorSample) -> bytes:
        return self._cdr.clock(s.stamp_ns)

    def _fill_joint_states(self, s: SensorSample) -> bytes:
        return self._cdr.joint_state(s.stamp_ns, s.q, s.qd, s.tau)

    def _fill_imu(self, s: SensorSample) -> bytes:
        return self._cdr.imu(s.stamp_ns, s.imu_quat, s.imu_gyro, s.imu_accel)

    def _fill_ft_left(self, s: SensorSample) -> bytes:
        return self._cdr.wrench(s.stamp_ns, "l_ft", s.ft_left)

    def _fill_ft_right(self, s: SensorSample) -> bytes:
        return self._cdr.wrench(s.stamp_ns, "r_ft", s.ft_right)

    def _fill_odom(self, s: SensorSample) -> Odometry:
        od = self._m_odom
        od.header.stamp = self._m_clock.clock
        p, q = od.pose.pose.position, od.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in s.base_pos)
        q.w, q.x, q.y, q.z = (float(v) for v in s.base_quat)
        lin, ang = od.twist.twist.linear, od.twist.twist.angular
        lin.x, lin.y, lin.z = (float(v) for v in s.base_linvel)
        ang.x, ang.y, ang.z = (float(v) for v in s.base_angvel)
        return od

    def _fill_com(self, s: SensorSample) -> PointStamped:
        com = self._m_com
        com.header.stamp = self._m_clock.clock
        com.point.x, com.point.y, com.point.z = (float(v) for v in s.com)
        return com

    def _publish_diagnostics(self, stamp) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        st = self.core.status()
        st.update(commands=self._commands, rejected_commands=self._bad_commands)
        if self.mode == "realtime":
            st.update(overruns=self._overruns, stale_commands=self._stale_rt)
        status = DiagnosticStatus(level=bytes([int(st.pop("level"))]), name="sim_bridge/drives",
                                  message=str(st.pop("message")), hardware_id=str(st["drive_model"]))
        status.values = [KeyValue(key=k, value=f"{v:.6g}" if isinstance(v, float) else str(v))
                         for k, v in st.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = stamp
        self._pubs["/drives/diagnostics"].publish(arr)

    # ------------------------------------------------------------------ commands
    def _decode(self, msg):
        try:
            return self.core.decode(msg.mode, msg.joint_names, msg.effort, msg.velocity, msg.position,
                                    msg.stiffness, msg.damping, stamp_to_ns(msg.sensor_stamp))
        except SimRequestError as exc:
            self._bad_commands += 1
            self._log.error("command", f"rejected joint command ({exc}): drives in safe damping")
            return None

    def _on_command(self, msg) -> None:
        self._commands += 1
        if self.mode == "realtime":
            queued = take_queued(self._cmd_sub)          # superseded before they could be used
            if queued:
                self._commands += len(queued)
                msg = queued[-1]
            if stamp_to_ns(msg.sensor_stamp) <= self._answered_ns:
                self._stale_rt += 1      # a second controller (make-before-break swap) or a late answer
                return
            cmd = self._decode(msg)
            if cmd is None:
                self.core.drives.enter_safe_damping("rejected command")
            else:
                self._latest_cmd, self._answered_ns = cmd, cmd.sensor_stamp_ns
            return
        st = msg.sensor_stamp
        verdict = self.core.gate.offer(stamp_to_ns(st))
        if verdict is not Verdict.ACCEPT:
            if verdict is Verdict.FUTURE:
                self._log.warning("future", f"command answers a sample not published yet "
                                           f"({st.sec}.{st.nanosec:09d} > t={self.core.time:.4f})")
            return
        if self._gated and self.core.stamp_ns + self.core.period_ns > self._run_until_ns:
            self._held_cmd = msg                       # stepped once /sim/run_until allows it
            return
        self._step_lockstep(msg)

    def _on_run_until(self, msg) -> None:
        until = stamp_to_ns(msg.clock)
        if until < self._run_until_ns:
            self._log.warning("run_until back", f"/sim/run_until moved back to t={until * 1e-9:.4f} s: the sim "
                              f"holds at t={self.core.time:.4f} s (it never runs backwards)")
        self._run_until_ns = until
        if not self._gated:
            self._log.warning("not gated", "/sim/run_until ignored: lockstep.gated is false")
            return
        if self._held_cmd is not None and self.core.stamp_ns + self.core.period_ns <= self._run_until_ns:
            cmd, self._held_cmd = self._held_cmd, None
            self._step_lockstep(cmd)

    def _step_lockstep(self, msg) -> None:
        self._last_step_wall = time.monotonic()
        if self._republish is not None:                # the first step: late joiners are served from now on
            self._republish.cancel()
            self.destroy_timer(self._republish)
            self._republish = None
        cmd = self._decode(msg)
        if cmd is None:
            self.core.drives.enter_safe_damping("rejected command")
        self._publish(self.core.step(cmd))

    def _republish_initial(self) -> None:
        self._publish(self.core.sample)

    def _check_waiting(self) -> None:
        now = time.monotonic()
        if self._republish is not None or self._held_cmd is not None:
            return                        # before the first step (its own republish), or held by the gate
        if now - self._last_publish_wall > self._republish_after:
            self._publish(self.core.sample)   # a node (re)started mid-run subscribed after it went out
        waited = now - self._last_step_wall
        if waited > self._warn_after:
            self._log.warning("waiting", f"lockstep: waiting {waited:.1f} s for the /joint_command answering "
                                        f"t={self.core.time:.4f} s", period=5.0)

    def _on_realtime_timer(self) -> None:
        if not self._started:
            # the clock starts with the first command: a controller that takes seconds to come
            # up must not find the robot already fallen; until then the first sample is repeated
            if self._latest_cmd is None:
                if time.monotonic() - self._last_publish_wall > self._republish_period:
                    self._publish(self.core.sample)
                return
            self._started = True
            self._wall0, self._ticks0 = time.monotonic(), self.core.tick
        due = int((time.monotonic() - self._wall0) / self._wall_period) - (self.core.tick - self._ticks0)
        if due > self._max_catchup:
            self._overruns += 1
            self._wall0 += (due - self._max_catchup) * self._wall_period
            due = self._max_catchup
        for _ in range(due):
            cmd, self._latest_cmd = self._latest_cmd, None
            self._publish(self.core.step(cmd, enforce_timeout=True))

    # ------------------------------------------------------------------ services
    def _on_push(self, req, resp):
        p, f = req.point, req.force
        try:
            push = self.core.request_push(req.body, (p.x, p.y, p.z), (f.x, f.y, f.z), req.duration,
                                          stamp_to_ns(req.stamp))
        except SimRequestError as exc:
            resp.accepted, resp.reason = False, str(exc)
        else:
            resp.accepted = True
            start = self.core.time + push.delay_steps * self.core.physics.dt
            resp.reason = (f"push on {req.body} from t={start:.4f} s for {push.steps_left} physics "
                           f"steps, impulse {np.round(push.impulse, 3).tolist()} N s")
            self._pubs["/sim/pushes"].publish(self._push_marker(req.body, push, resp.reason))
        self.get_logger().info(f"/sim/push: {resp.reason}")
        return resp

    def _push_marker(self, body: str, push, text: str):
        """The accepted push as an arrow ending at its application point (``/sim/pushes``)."""
        from builtin_interfaces.msg import Duration
        from geometry_msgs.msg import Point
        from visualization_msgs.msg import Marker

        self._push_count += 1
        d, b = self.core.physics.data, push.body_id
        head = d.xpos[b] + d.xmat[b].reshape(3, 3) @ push.point
        tail = head - PUSH_ARROW_M_PER_N * push.force
        m = Marker(ns=body, id=self._push_count, type=Marker.ARROW, action=Marker.ADD, text=text,
                   points=[Point(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in (tail, head)])
        m.header.frame_id = "world"
        m.header.stamp = sec_to_stamp(self.core.time + push.delay_steps * self.core.physics.dt)
        ns = int(round(push.steps_left * self.core.physics.dt * 1e9))
        m.lifetime = Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        m.pose.orientation.w = 1.0
        m.scale.x, m.scale.y, m.scale.z = 0.02, 0.04, 0.06   # shaft and head diameter, head length [m]
        m.color.r, m.color.g, m.color.b, m.color.a = 1.0, 0.2, 0.1, 1.0
        return m

    def _on_terrain(self, req, resp):
        try:
            t = self.core.request_terrain(req.terrain, req.parameter, req.friction, req.direction, req.damping_ratio)
        except SimRequestError as exc:
            resp.accepted, resp.reason = False, str(exc)
        else:
            resp.accepted, resp.reason = True, f"terrain {t.label()} at the next /sim/reset"
        self.get_logger().info(f"/sim/set_terrain: {resp.reason}")
        return resp

    def _on_reset(self, req, resp):
        try:
            sample = self.core.reset()
        except SimRequestError as exc:  # a pending terrain that cannot be built with this time step
            resp.success, resp.message = False, str(exc)
            return resp
        self._publish(sample)
        if self.mode == "realtime":
            self._wall0, self._ticks0 = time.monotonic(), self.core.tick
            self._answered_ns = -1
        resp.success = True
        resp.message = (f"reset to the standing keyframe at t={self.core.time:.4f} s, terrain "
                        f"{self.core.options.terrain.label()}")
        self.get_logger().info(f"/sim/reset: {resp.message}")
        return resp


    def destroy_node(self) -> None:
        self.core.close()
        super().destroy_node()


def main() -> None:
    run_node(SimBridgeNode)


if __name__ == "__main__":
    main()
