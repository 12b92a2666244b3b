"""Helper process of ``bench.py bag``: publishes a 34-joint JointState stream at a fixed rate.

    python scripts/benchmarks/_stream_publisher.py --rate 5000 --count 20000 --topic /bench/joint_states

Waits for a subscriber, publishes ``count`` messages paced at ``rate``, waits for all to be
acknowledged, and prints one line ``published N in S s``.
"""
from __future__ import annotations

import argparse
import time

from thor_wbc.ros.env import apply_local_ros_defaults

N_JOINTS = 34


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rate", type=float, required=True)
    parser.add_argument("--count", type=int, required=True)
    parser.add_argument("--topic", default="/bench/joint_states")
    args = parser.parse_args()
    apply_local_ros_defaults()
    import rclpy
    from rclpy.duration import Duration
    from sensor_msgs.msg import JointState

    from thor_wbc.ros.qos import qos

    rclpy.init(args=[])
    node = rclpy.create_node("bench_stream_publisher")
    pub = node.create_publisher(JointState, args.topic, qos("stream"))
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    msg = JointState()
    msg.name = [f"joint_{i:02d}" for i in range(N_JOINTS)]
    msg.position = [0.1 * i for i in range(N_JOINTS)]
    msg.velocity = [0.0] * N_JOINTS
    msg.effort = [0.0] * N_JOINTS
    period = 1.0 / args.rate
    t0 = time.monotonic()
    for i in range(args.count):
        due = t0 + i * period
        while time.monotonic() < due:
            pass
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i, 1_000_000)
        pub.publish(msg)
    elapsed = time.monotonic() - t0
    pub.wait_for_all_acked(Duration(seconds=10.0))
    print(f"published {args.count} in {elapsed:.3f} s", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
