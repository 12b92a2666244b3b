"""The probe of ``bench.py loop``: send times of each hop of the loop, and the ground truth.

It subscribes to each hop and takes the publishers' own send times (DDS source timestamps, one
clock for all processes on this machine: when the probe takes a message does not matter, so it
takes them every :data:`PROBE_POLL_S` instead of waking for each). It subscribes raw and reads
only the stamps from the CDR bytes (woken for every message, it took ~20 % of the simulator's
CPU at 500 Hz). The true CoM height (``/ground_truth/com``) and pelvis pose
(``/ground_truth/odom``, judged by :func:`thor_wbc.evaluation.has_fallen`) are evaluation only.
"""
from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

from thor_wbc.evaluation import has_fallen, pelvis_tilt

HOPS = (("/joint_states", "header"), ("/state/robot", "sensor_stamp"), ("/behavior/status", "sensor_stamp"),
        ("/joint_command", "sensor_stamp"))
"""(topic, the field whose stamp keys a sample) of each hop of the loop, sensor first, command last."""
SENSOR, COMMAND = HOPS[0][0], HOPS[-1][0]
PROBE_POLL_S = 0.02
"""The probe takes what is queued this often (its readers keep 0.5 s at 500 Hz)."""
WARMUP_COMMANDS = 20
"""Commands left out at the start (start-up): the window opens after these."""


@dataclass
class Window:
    """The measured window: from the :data:`WARMUP_COMMANDS`-th command to the end.

    Attributes:
        wall: wall seconds of the window (0 if it never opened).
        commands: commands sent in it (if it never opened: all commands taken).
        sensor_ns: newest sensor stamp [ns] at the window's start and end (empty if it never opened).
    """

    wall: float = 0.0
    commands: int = 0
    sensor_ns: tuple[int, ...] = ()


class LoopProbe:
    """A never-spun rclpy node on ``domain`` that polls the loop's topics.

    Attributes:
        sent: per hop topic, ``{sample stamp [ns]: send time [ns]}`` (first send of each stamp).
        com_z: true CoM heights [m] in the order received.
        pelvis_samples: true pelvis poses received; fell: one of them was down
            (:func:`thor_wbc.evaluation.has_fallen`).
    """

    def __init__(self, domain: int) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from thor_msgs.msg import BehaviorStatus, JointCommand, RobotState

        from thor_wbc.ros.qos import qos

        os.environ["ROS_DOMAIN_ID"] = str(domain)
        self.sent: dict[str, dict[int, int]] = {t: {} for t, _ in HOPS}
        self.com_z: list[float] = []
        self.pelvis_samples = 0
        self.fell = False
        self._context = rclpy.Context()
        rclpy.init(context=self._context, args=[])
        self._node = rclpy.create_node("bench_loop_probe", context=self._context)
        types = {"/joint_states": JointState, "/state/robot": RobotState, "/behavior/status": BehaviorStatus,
                 "/joint_command": JointCommand}
        # best effort: the writers need not wait for or resend to the probe (reliable writers
        # deliver to it all the same on this host); depth as the stream profile
        probe_qos = QoSProfile(depth=qos("stream").depth, reliability=ReliabilityPolicy.BEST_EFFORT)
        sub = self._node.create_subscription
        self._hops = [(sub(types[topic], topic, lambda _: None, probe_qos, raw=True), self.sent[topic], field)
                      for topic, field in HOPS]
        self._com = sub(PointStamped, "/ground_truth/com", lambda _: None, probe_qos)
        self._odom = sub(Odometry, "/ground_truth/odom", lambda _: None, probe_qos)

    def take(self) -> None:
        """Take everything queued on the probe's subscriptions."""
        from thor_wbc.ros.convert import cdr_stamp_ns
        from thor_wbc.ros.queues import take_queued

        for sub, table, field in self._hops:
            for data, info in take_queued(sub, with_info=True):
                table.setdefault(cdr_stamp_ns(data, field), info["source_timestamp"])
        self.com_z.extend(m.point.z for m in take_queued(self._com))
        for m in take_queued(self._odom):
            p, q = m.pose.pose.position, m.pose.pose.orientation
            self.pelvis_samples += 1
            self.fell = self.fell or has_fallen(p.z, pelvis_tilt((q.w, q.x, q.y, q.z)))

    @property
    def standing(self) -> bool:
        """The true pelvis pose was received and never down."""
        return self.pelvis_samples > 0 and not self.fell

    def watch(self, seconds: float, check: Callable[[], None]) -> Window:
        """Poll for ``seconds`` of wall time, calling ``check`` (the runner's: raises if a node died)
        after each take; the window opens once :data:`WARMUP_COMMANDS` commands have come."""
        sensor, command = self.sent[SENSOR], self.sent[COMMAND]
        t_end = time.monotonic() + seconds
        t_start, n_start, first_ns = None, 0, None
        while time.monotonic() < t_end:
            time.sleep(PROBE_POLL_S)
            self.take()
            check()
            if t_start is None and len(command) > WARMUP_COMMANDS and sensor:
                t_start, n_start, first_ns = time.monotonic(), len(command), max(sensor)
        if t_start is None:
            return Window(commands=len(command))
        return Window(time.monotonic() - t_start, len(command) - n_start, (first_ns, max(sensor)))

    def close(self) -> None:
        import rclpy

        self._node.destroy_node()
        rclpy.try_shutdown(context=self._context)
