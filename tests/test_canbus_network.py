"""Host ↔ drive endpoint over python-can virtual buses: round trip, timeouts, faults."""
import uuid

import can
import numpy as np
import pytest

from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.drive_endpoint import DriveEndpoint, FaultInjection
from thor_wbc.canbus.host import CanHost, open_virtual_buses
from thor_wbc.canbus.layout import DriveLayout
from thor_wbc.drives.bank import DriveBank, DriveMode
from thor_wbc.params import PARAMS_DIR, load_params
from thor_wbc.robot import JOINT_NAMES

PAR = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")
CAN = PAR["can"]
N = len(JOINT_NAMES)
DT = 2e-3          # 500 Hz control period = 4 drive periods


class Rig:
    """Host and endpoint on their own virtual buses, sharing a simulated clock."""

    def __init__(self, model="ideal", faults=None):
        self.t = 0.0
        layout = DriveLayout(CAN["drives"], JOINT_NAMES)
        name = f"t{uuid.uuid4().hex[:8]}_"
        self.host_buses = open_virtual_buses(layout.n_buses, name)
        self.drive_buses = open_virtual_buses(layout.n_buses, name)
        self.host = CanHost(self.host_buses, layout, p.Scaling.from_params(CAN["scaling"]),
                            clock=lambda: self.t)
        self.bank = DriveBank(dict(PAR["drives"], model=model), JOINT_NAMES)
        self.ep = DriveEndpoint(self.drive_buses, layout, self.bank, CAN, faults)
        self.q = np.linspace(-1.0, 1.0, N)
        self.qd = np.linspace(0.5, -0.5, N)

    def tick(self, tau, qd_cmd, heartbeat=True, setpoints=True):
        if heartbeat:
            self.host.send_heartbeat()
        if setpoints:
            self.host.send_setpoints(tau, qd_cmd)
        out = self.ep.step(self.q, self.qd, self.t, DT)
        self.host.poll()
        self.t += DT
        return out

    def close(self):
        for b in self.host_buses + self.drive_buses:
            b.shutdown()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_round_trip_over_virtual_bus(rig):
    tau = np.linspace(-9.0, 9.0, N)
    qd_cmd = np.linspace(1.0, -1.0, N)
    out = rig.tick(tau, qd_cmd)
    np.testing.assert_allclose(out, 0.0)                   # drives start disabled
    rig.host.send_command(int(DriveMode.ENABLED))
    for _ in range(CAN["torque_feedback_divider"]):     # one FEEDBACK_TORQUE per divider
        out = rig.tick(tau, qd_cmd)
    np.testing.assert_allclose(out, tau, atol=0.005 + 1e-12)   # ideal drives, 0.01 Nm LSB
    np.testing.assert_allclose(rig.host.q, rig.q, atol=0.5e-4 + 1e-12)
    np.testing.assert_allclose(rig.host.qd, rig.qd, atol=0.5e-3 + 1e-12)
    np.testing.assert_allclose(rig.host.tau, tau, atol=0.011)
    assert np.all(rig.host.modes == DriveMode.ENABLED)
    assert rig.host.stale_drives(0.01) == []
    assert rig.ep.decode_errors == 0 and rig.host.decode_errors == 0


def _enable(rig):
    rig.host.send_command(int(DriveMode.ENABLED))
    rig.tick(np.zeros(N), np.zeros(N))


def test_heartbeat_loss_puts_drives_in_safe_damping(rig):
    _enable(rig)
    tau = np.full(N, 3.0)
    steps = int(CAN["heartbeat_timeout_s"] / DT) + 5
    for _ in range(steps):
        out = rig.tick(tau, np.zeros(N), heartbeat=False)
    assert np.all(rig.bank.mode == DriveMode.FAULT)
    np.testing.assert_allclose(out, -rig.bank.b_safe * rig.qd)
    codes = {f[2] for f in rig.host.faults}
    assert codes == {p.FaultCode.HEARTBEAT_LOST}
    assert np.all(rig.host.modes == DriveMode.FAULT)
    _enable(rig)                                           # host re-enables explicitly
    assert np.all(rig.bank.mode == DriveMode.ENABLED)


def test_setpoint_timeout_trips_only_starved_drives(rig):
    _enable(rig)
    for _ in range(int(CAN["command_timeout_s"] / DT) + 3):
        rig.tick(None, None, setpoints=False)
    assert np.all(rig.bank.mode == DriveMode.FAULT)
    assert {f[2] for f in rig.host.faults} == {p.FaultCode.HOST_TIMEOUT}


def test_nan_setpoint_is_rejected_before_sending(rig):
    _enable(rig)
    bad = np.zeros(N)
    bad[7] = np.nan
    before = rig.ep.rx_frames
    with pytest.raises(p.CanEncodeError, match="r_hip_roll"):
        rig.host.send_setpoints(bad, np.zeros(N))
    rig.ep.step(rig.q, rig.qd, rig.t, DT)
    assert rig.ep.rx_frames == before                      # not a single frame left


def test_malformed_setpoint_trips_the_drive(rig):
    _enable(rig)
    raw = can.Message(arbitration_id=p.arbitration_id(p.MessageKind.SETPOINT, 2), is_extended_id=False,
                      data=bytes([0, 0x80, 0, 0, 0, 0, 0, 0]))
    rig.host_buses[0].send(raw)
    rig.tick(np.zeros(N), np.zeros(N), setpoints=False)
    assert rig.ep.modes(2) == (DriveMode.FAULT, DriveMode.FAULT)
    assert rig.ep.modes(1) == (DriveMode.ENABLED, DriveMode.ENABLED)
    assert (p.FaultCode.INVALID_SETPOINT in {f[2] for f in rig.host.faults})


def test_estop_damps_everything(rig):
    _enable(rig)
    rig.host.send_estop()
    out = rig.tick(np.full(N, 5.0), np.zeros(N))
    np.testing.assert_allclose(out, -rig.bank.b_safe * rig.qd)


def test_silent_drive_and_frame_loss_are_visible_to_the_host():
    rig = Rig(faults=FaultInjection(loss_rate=0.1, silent_nodes={12}, seed=4))
    try:
        _enable(rig)
        for _ in range(20):
            rig.tick(np.zeros(N), np.zeros(N))
        assert rig.host.stale_drives(0.02) == ["r_shoulder"]     # 10 periods without feedback
        assert rig.ep.rx_lost > 0 and rig.ep.tx_lost > 0
    finally:
        rig.close()


def test_delay_injection_postpones_feedback():
    rig = Rig(faults=FaultInjection(delay_s=3 * DT))
    try:
        for _ in range(3):                                   # t = 0, DT, 2 DT
            rig.tick(np.zeros(N), np.zeros(N))
            assert rig.host.feedback_time == {}
        rig.tick(np.zeros(N), np.zeros(N))                   # t = 3 DT: first replies out
        assert len(rig.host.feedback_time) == len(rig.host.layout.drives)
    finally:
        rig.close()


def test_sea_drives_over_the_bus():
    rig = Rig(model="sea")
    try:
        rig.q[:] = 0.0
        rig.qd[:] = 0.0
        rig.bank.reset(rig.q)
        _enable(rig)
        tau = np.zeros(N)
        tau[:12] = 40.0
        for _ in range(100):
            out = rig.tick(tau, np.zeros(N))
        np.testing.assert_allclose(out[:12], 40.0, atol=2.0)
        np.testing.assert_allclose(rig.host.tau[:12], 40.0, atol=3.0)
    finally:
        rig.close()
