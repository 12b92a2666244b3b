"""Frame layouts, fixed-point scaling, frame lengths and arbitration (docs/can_protocol.md)."""
import can
import numpy as np
import pytest

from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.layout import DriveLayout, LayoutError, drive_table
from thor_wbc.canbus.timing import arbitrate, bus_load, frame_bits, stuff_count, worst_case_bits
from thor_wbc.params import PARAMS_DIR, load_params
from thor_wbc.robot import JOINT_NAMES

CAN = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["can"]
S = p.Scaling.from_params(CAN["scaling"])


def test_priority_order_of_ids():
    ids = [p.arbitration_id(k, 3) for k in (p.MessageKind.FAULT, p.MessageKind.SETPOINT,
                                            p.MessageKind.FEEDBACK_STATE, p.MessageKind.DRIVE_HEARTBEAT)]
    assert ids == sorted(ids)
    assert p.arbitration_id(p.MessageKind.ESTOP, 0) == 0
    assert p.arbitration_id(p.MessageKind.HOST_HEARTBEAT, 0) < 0x800
    assert p.parse_id(p.arbitration_id(p.MessageKind.SETPOINT, 17)) == (p.MessageKind.SETPOINT, 17)


def test_setpoint_and_feedback_round_trip_within_quantisation():
    rng = np.random.default_rng(0)
    for _ in range(50):
        tau, qd, q = rng.uniform(-180, 180, 2), rng.uniform(-20, 20, 2), rng.uniform(-3, 3, 2)
        node, t2, v2 = p.decode_setpoint(p.encode_setpoint(5, tau, qd, S), S)
        assert node == 5
        assert np.all(np.abs(t2 - tau) <= S.torque / 2 + 1e-12)
        assert np.all(np.abs(v2 - qd) <= S.velocity / 2 + 1e-12)
        _, q2, v3 = p.decode_feedback_state(p.encode_feedback_state(5, q, qd, S), S)
        assert np.all(np.abs(q2 - q) <= S.position / 2 + 1e-12)
        assert np.all(np.abs(v3 - qd) <= S.velocity / 2 + 1e-12)
        _, qs = p.decode_position_setpoint(p.encode_position_setpoint(5, q, S), S)
        assert np.all(np.abs(qs - q) <= S.position_setpoint / 2 + 1e-12)
        _, t3, modes = p.decode_feedback_torque(p.encode_feedback_torque(5, tau, (1, 2), S), S)
        assert np.all(np.abs(t3 - tau) <= S.torque / 2 + 1e-12) and modes == (1, 2)
    m = p.encode_setpoint(11, [1.5], [0.25], S)                   # single-axis drive
    assert m.dlc == 4 and p.decode_setpoint(m, S)[1].tolist() == [1.5]


def test_management_frames_round_trip():
    assert p.decode_command(p.encode_command(4, (1, 2))) == (4, (1, 2))
    assert p.decode_fault(p.encode_fault(4, p.FaultCode.HOST_TIMEOUT, 3, (3, 3))) == \
        (4, p.FaultCode.HOST_TIMEOUT, 3, (3, 3))
    assert p.decode_drive_heartbeat(p.encode_drive_heartbeat(9, (1,), 0, 7)) == (9, (1, 0), 0, 7)


def test_bad_values_are_rejected():
    with pytest.raises(p.CanEncodeError, match="non-finite"):
        p.encode_setpoint(1, [np.nan, 0.0], [0.0, 0.0], S)
    with pytest.raises(p.CanEncodeError, match="outside"):
        p.encode_setpoint(1, [400.0, 0.0], [0.0, 0.0], S)
    with pytest.raises(p.CanEncodeError):
        p.encode_command(1, (5,))
    bad = can.Message(arbitration_id=p.arbitration_id(p.MessageKind.SETPOINT, 1), is_extended_id=False,
                      data=bytes([0x00, 0x80, 0, 0, 0, 0, 0, 0]))
    with pytest.raises(p.CanDecodeError, match="reserved"):
        p.decode_setpoint(bad, S)
    short = can.Message(arbitration_id=p.arbitration_id(p.MessageKind.SETPOINT, 1), is_extended_id=False,
                        data=bytes(3))
    with pytest.raises(p.CanDecodeError, match="length"):
        p.decode_setpoint(short, S)
    with pytest.raises(p.CanDecodeError):
        p.parse_id(0x7FF)


def test_frame_bits_hand_computation():
    # Worst case, 8 data bytes, 11-bit id: 47 fixed + 64 data + floor((34 + 64 - 1)/4) = 135.
    assert worst_case_bits(8) == 135 and worst_case_bits(0) == 55
    assert worst_case_bits(8, extended=True) == 67 + 64 + (54 + 64 - 1) // 4
    # ID 0x000, DLC 0: SOF..DLC = 19 dominant bits, CRC of zeros = 0 -> 34 zeros in a row;
    # a stuff bit after zeros 5, 10, ..., 30 -> 6 stuff bits; + 13 trailing bits = 53.
    m = can.Message(arbitration_id=0, is_extended_id=False, data=b"")
    assert frame_bits(m) == 53
    assert stuff_count([0] * 34) == 6 and stuff_count([0, 1] * 20) == 0
    # bus load of one 8-byte frame at 1 kHz on 1 Mbit/s, worst case: 135 kbit/s = 13.5 %
    full = can.Message(arbitration_id=0x061, is_extended_id=False, data=bytes(8))
    assert bus_load([(full, 1000.0)], 1e6) == pytest.approx(0.135)
    assert frame_bits(full) <= 135


def test_arbitration_orders_by_id_and_delays_excess_frames():
    def msg(i):
        return can.Message(arbitration_id=i, is_extended_id=False, data=bytes(8))
    frames = [(0.0, msg(0x0A1), "c", 1e-3), (0.0, msg(0x021), "a", 1e-3), (0.0, msg(0x061), "b", 1e-3)]
    out = arbitrate(frames, 1e6)
    assert [f.label for f in out] == ["a", "b", "c"]
    assert out[2].latency == pytest.approx(3 * 135e-6)
    # a high-priority frame released while the bus is busy waits for the current frame only
    out = arbitrate([(0.0, msg(0x100), "low", 1.0), (1e-6, msg(0x001), "hi", 1.0)], 1e6)
    assert out[0].label == "low" and out[1].start == pytest.approx(135e-6)
    # 10 frames in a 1 ms period at 1 Mbit/s: 1.35 ms of traffic, the last three miss, none dropped
    many = [(0.0, msg(0x060 + k), str(k), 1e-3) for k in range(10)]
    out = arbitrate(many, 1e6)
    assert len(out) == 10 and [f.late for f in out].count(True) == 3
    assert [f.label for f in out if f.late] == ["7", "8", "9"]


def test_default_layout_maps_every_joint_once():
    layout = DriveLayout(CAN["drives"], JOINT_NAMES)
    assert sum(d.n_axes for d in layout.drives) == len(JOINT_NAMES)
    legs = {d.name: [JOINT_NAMES[j] for j in d.joints] for d in layout.drives}
    assert legs["l_hip"] == ["l_hip_yaw", "l_hip_roll"] and legs["r_ankle"] == ["r_ankle_pitch", "r_ankle_roll"]
    with pytest.raises(LayoutError, match="without a drive"):
        DriveLayout(drive_table(CAN["drives"])[:-1], JOINT_NAMES)
    dup = drive_table(CAN["drives"]) + [{"name": "x", "node": 30, "bus": 0, "axes": ["neck_yaw", ""]}]
    with pytest.raises(LayoutError, match="neck_yaw"):
        DriveLayout(dup, JOINT_NAMES)
