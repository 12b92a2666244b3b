"""Record a bag from running nodes, read it with two readers, replay it into a subscriber."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"
REPLAYED = ["/joint_command", "/joint_states", "/clock"]


def _mcap_counts(bag: Path) -> tuple[dict[str, int], object]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    sample = None
    (file,) = bag.glob("*.mcap")
    with open(file, "rb") as f:
        for _schema, channel, _msg, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/joint_command" and sample is None:
                sample = decoded
    return counts, sample


def test_record_read_back_with_both_readers_and_replay(stack, probe, tmp_path):
    from thor_wbc.ros.bag import read_bag

    run = stack("--nodes=sim_bridge,gravity_comp")
    bag = tmp_path / "bag"
    rec = subprocess.run([sys.executable, str(SCRIPTS / "record_bag.py"), "-o", str(bag), "--duration", "4"],
                         capture_output=True, text=True, timeout=60)
    assert rec.returncode == 0, rec.stdout + rec.stderr
    assert "no loss" in rec.stdout, rec.stdout
    run.stop()

    ours = read_bag(bag).counts()
    theirs, sample = _mcap_counts(bag)
    # a channel without messages (e.g. the latched /sim/pushes before any push) exists only for rosbags
    assert {t: n for t, n in ours.items() if n} == theirs, "rosbags and mcap readers disagree on the counts per topic"
    for topic in ("/clock", "/joint_states", "/imu", "/joint_command"):
        assert ours.get(topic, 0) > 50, f"{topic}: only {ours.get(topic, 0)} messages recorded"
    assert sample is not None and len(sample.joint_names) == 30, "custom type not decoded from the embedded schema"

    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from thor_msgs.msg import JointCommand

    # a subscriber deep enough to take the replay burst without KEEP_LAST overwriting
    got = {"/joint_command": probe.collect("/joint_command", JointCommand, depth=20000),
           "/joint_states": probe.collect("/joint_states", JointState, depth=20000),
           "/clock": probe.collect("/clock", Clock, depth=20000)}
    replay = subprocess.Popen([sys.executable, str(SCRIPTS / "replay_bag.py"), str(bag), "--rate", "2",
                               "--wait-subscribers", "10", "--topics", *REPLAYED],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert probe.spin_until(lambda: replay.poll() is not None and all(
            len(got[t]) >= ours[t] for t in REPLAYED), 60), {t: (len(got[t]), ours[t]) for t in REPLAYED}
    finally:
        if replay.poll() is None:
            replay.kill()
        out = replay.communicate()[0]
    assert replay.returncode == 0, out
    assert {t: len(got[t]) for t in REPLAYED} == {t: ours[t] for t in REPLAYED}, out
    stamps = [m.clock.sec + m.clock.nanosec * 1e-9 for m in got["/clock"]]
    assert stamps == sorted(stamps), "replay reordered /clock"
