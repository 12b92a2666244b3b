"""Host ↔ drive endpoint over python-can virtual buses: round trip, timeouts, faults."""
import uuid

import can
import numpy as np
import pytest

from thor_wbc.canbus import protocol as p
from thor_wbc.canbus.drive_endpoint import DriveEndpoint, FaultInjection
from thor_wbc.canbus.host import CanHost, open_virtual_buses
from thor_wbc.canbus.layout import DriveLayout
from thor_wbc.canbus.sim_bus import SimBus, open_sim_buses
from thor_wbc.drives.bank import DriveBank, DriveMode
from thor_wbc.params import PARAMS_DIR, load_params
from thor_wbc.robot import JOINT_NAMES

PAR = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")
CAN = PAR["can"]
N = len(JOINT_NAMES)
DT = 2e-3          # 500 Hz control period = 4 drive periods


class Rig:
    """Host and endpoint on their own virtual buses, sharing a simulated clock."""

    def __init__(self, model="ideal", faults=None, open_buses=open_virtual_buses):
        self.t = 0.0
        layout = DriveLayout(CAN["drives"], JOINT_NAMES)
        name = f"t{uuid.uuid4().hex[:8]}_"
        self.host_buses = open_buses(layout.n_buses, name)
        self.drive_buses = open_buses(layout.n_buses, name)
        self.host = CanHost(self.host_buses, layout, p.Scaling.from_params(CAN["scaling"]),
                            clock=lambda: self.t)
        self.bank = DriveBank(dict(PAR["drives"], model=model), JOINT_NAMES)
        self.ep = DriveEndpoint(self.drive_buses, layout, self.bank, CAN, faults)
        self.q = np.linspace(-1.0, 1.0, N)
        self.qd = np.linspace(0.5, -0.5, N)

    def tick(self, tau, qd_cmd, heartbeat=True, setpoints=True, substeps=1):
        """One control period of ``DT``, the drives stepped ``substeps`` times in it (reading
        the bus only at the first, as the simulator does)."""
        if heartbeat:
            self.host.send_heartbeat()
        if setpoints:
            self.host.send_setpoints(tau, qd_cmd)
        for k in range(substeps):
            out = self.ep.step(self.q, self.qd, self.t + k * DT / substeps, DT / substeps, poll=k == 0)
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


def _scenario(open_buses, substeps):
    """SEA drives over the bus with frame loss, a silent drive, then a host that stops."""
    rig = Rig(model="sea", faults=FaultInjection(loss_rate=0.05, silent_nodes={9}, seed=7), open_buses=open_buses)
    try:
        rig.q[:] = 0.0
        rig.qd[:] = 0.0
        rig.bank.reset(rig.q)
        _enable(rig)
        tau = np.zeros(N)
        tau[:12] = 30.0
        trace = []
        for k in range(40):
            out = rig.tick(tau, np.zeros(N), setpoints=k < 25, substeps=substeps)
            trace.append(np.concatenate([out, rig.host.q, rig.host.qd, rig.host.tau, rig.bank.mode]))
        counters = (rig.ep.rx_frames, rig.ep.rx_lost, rig.ep.tx_frames, rig.ep.tx_lost,
                    [(f[1], f[2]) for f in rig.host.faults], sorted(rig.host.feedback_time.items()))
        return np.array(trace), counters
    finally:
        rig.close()


def test_sim_bus_gives_the_same_exchange_as_python_can_virtual():
    """The copy-free in-process bus changes nothing: same frames, losses, faults, torques."""
    ref, ref_counters = _scenario(open_virtual_buses, 1)
    fast, fast_counters = _scenario(open_sim_buses, 1)
    np.testing.assert_array_equal(np.nan_to_num(fast, nan=1e300), np.nan_to_num(ref, nan=1e300))
    assert fast_counters == ref_counters
    assert ref_counters[1] > 0 and ref_counters[3] > 0                     # losses happened
    assert p.FaultCode.HOST_TIMEOUT in {code for _, code in ref_counters[4]}   # host stopped


def test_polling_only_at_period_starts_keeps_supervision_timing():
    """Reading the bus once per control period (poll=False on the other drive steps) keeps
    timeouts, heartbeats and faults on the same drive steps as polling every step."""
    def run(poll_every_step):
        rig = Rig(model="sea", open_buses=open_sim_buses)
        try:
            rig.q[:] = 0.0
            rig.qd[:] = 0.0
            _enable(rig)
            times = []
            for k in range(60):
                if k < 10:
                    rig.host.send_heartbeat()
                    rig.host.send_setpoints(np.zeros(N), np.zeros(N))
                for s in range(4):
                    now = rig.t + s * DT / 4
                    rig.ep.step(rig.q, rig.qd, now, DT / 4, poll=poll_every_step or s == 0)
                    if (rig.bank.mode == DriveMode.FAULT).any() and not times:
                        times.append(now)
                rig.host.poll()
                rig.t += DT
            return times, [(f[1], f[2]) for f in rig.host.faults], rig.ep.tx_frames
        finally:
            rig.close()
    every, once = run(True), run(False)
    assert every == once
    assert every[0] and every[0][0] == pytest.approx(10 * DT + CAN["command_timeout_s"], abs=DT / 4 + 1e-12)


def test_batched_frames_equal_the_per_frame_encoders():
    rig = Rig(open_buses=open_sim_buses)
    listen = open_sim_buses(rig.host.layout.n_buses, rig.host_buses[0].channel_id[:-1])
    try:
        rng = np.random.default_rng(3)
        tau, qd, q = rng.uniform(-50, 50, N), rng.uniform(-5, 5, N), rng.uniform(-2, 2, N)
        rig.host.send_setpoints(tau, qd, q)
        S = rig.host.scaling
        for d in rig.host.layout.drives:
            j = list(d.joints)
            got = [listen[d.bus].recv(0.0) for _ in range(2)]
            want = [p.encode_setpoint(d.node, tau[j], qd[j], S), p.encode_position_setpoint(d.node, q[j], S)]
            assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(m.arbitration_id, bytes(m.data)) for m in want]
        rig.host.send_setpoints(np.full(N, 400.0), qd)     # beyond full scale: sent at it, counted
        assert rig.host.setpoints_saturated == N
        for b in listen:
            while b.recv(0.0) is not None:
                pass
        _enable(rig)                        # drive replies: compare with the single-frame encoders
        for b in listen:
            while b.recv(0.0) is not None:
                pass
        rig.tick(tau, qd)
        modes = tuple(int(m) for m in rig.bank.mode)
        frames = {}
        for b in listen:
            while (m := b.recv(0.0)) is not None:
                frames[m.arbitration_id] = bytes(m.data)
        torque_frames = 0
        for d in rig.host.layout.drives:
            j = list(d.joints)
            st = p.encode_feedback_state(d.node, rig.q[j], rig.qd[j], S)
            assert frames[st.arbitration_id] == bytes(st.data)
            tq = p.encode_feedback_torque(d.node, rig.bank.tau_measured[j], [modes[k] for k in j], S)
            if tq.arbitration_id in frames:
                torque_frames += 1
                assert frames[tq.arbitration_id] == bytes(tq.data)
        assert torque_frames >= len(rig.host.layout.drives) // CAN["torque_feedback_divider"]
    finally:
        rig.close()
        for b in listen:
            b.shutdown()


def test_quantise_array_rounds_like_the_frame_encoders():
    x = np.array([0.005, 0.015, -0.025, 1.234567, -3.0])
    assert p.quantise_array(x, 0.01, 16, "torque") == [round(v / 0.01) for v in x]
    with pytest.raises(p.CanEncodeError, match="non-finite"):
        p.quantise_array(np.array([0.0, np.inf]), 0.01, 16, "torque")
    with pytest.raises(p.CanEncodeError, match="outside"):
        p.quantise_array(np.array([327.68]), 0.01, 16, "torque")


def test_sim_bus_delivers_to_every_other_connection_in_order():
    a, b, c = SimBus("sb_test"), SimBus("sb_test"), SimBus("sb_test", receive_own_messages=True)
    try:
        msgs = [can.Message(arbitration_id=i, is_extended_id=False, data=bytes([i])) for i in range(3)]
        for m in msgs:
            a.send(m)
        c.send(msgs[0])
        assert a.recv(0.0) is msgs[0] and a.recv(0.0) is None        # only c's frame
        assert [b.recv(0.0) for _ in range(4)] == msgs + [msgs[0]]
        assert [c.recv(0.0) for _ in range(4)] == msgs + [msgs[0]]    # own frame back
        assert b.recv(timeout=0.01) is None                           # waits, then gives up
    finally:
        for bus in (a, b, c):
            bus.shutdown()
    with pytest.raises(can.CanOperationError):
        a.send(msgs[0])


def test_sim_bus_fast_receive_keeps_python_cans_filters_and_frame_log(caplog):
    a, b = SimBus("sb_filter"), SimBus("sb_filter", can_filters=[{"can_id": 0x12, "can_mask": 0x7FF}])
    try:
        msgs = [can.Message(arbitration_id=i, is_extended_id=False, data=bytes([i])) for i in (0x11, 0x12, 0x13)]
        for m in msgs:
            a.send(m)
        assert b.recv(0.5) is msgs[1] and b.recv(0.0) is None, "filters still apply (BusABC.recv)"
        b.set_filters(None)
        a.send(msgs[0])
        with caplog.at_level(b.RECV_LOGGING_LEVEL, logger="can.bus"):
            assert b.recv(0.0) is msgs[0]
        assert "Received" in caplog.text, "the frame log of BusABC.recv when that level is on"
    finally:
        for bus in (a, b):
            bus.shutdown()


def test_a_setpoint_beyond_full_scale_is_sent_at_full_scale_and_counted(rig):
    _enable(rig)
    qd = np.zeros(N)
    qd[3] = -40.0                                          # beyond the velocity field's ±32.767 rad/s
    frames = rig.host.send_setpoints(np.zeros(N), qd)
    assert frames > 0 and rig.host.setpoints_saturated == 1
