"""SEA plant (Eq. (25)), its identification and the force loop with DOB (Sec. 5.1.2)."""
import dataclasses

import numpy as np
import pytest
from scipy import signal

from thor_wbc.drives import sysid
from thor_wbc.drives.force_control import ForceController, ForceGains, NominalPlant
from thor_wbc.drives.sea import SeaPlant, SeaSpec
from thor_wbc.params import PARAMS_DIR, load_params

DT = 5e-4
P = load_params("sim_bridge", PARAMS_DIR / "drives.yaml")["drives"]
SPEC = SeaSpec.from_params(P["sea"])
LINEAR = dataclasses.replace(SPEC, stiction=0.0, coulomb=0.0, force_noise=0.0)
Z = np.zeros(1)


def _eq25(spec):
    return signal.TransferFunction([spec.gamma * spec.spring_stiffness],
                                   [spec.sprung_mass, spec.transmission_damping, spec.spring_stiffness])


def test_gamma_from_table1():
    # 0.9 * 0.0255 Nm/A * 3 * 2 pi / 2 mm
    assert SPEC.gamma == pytest.approx(0.9 * 0.0255 * 3 * 2 * np.pi / 0.002)
    assert SPEC.peak_current * SPEC.gamma == pytest.approx(2225.0)


def test_open_loop_step_matches_eq25():
    plant = SeaPlant(LINEAR, 1)
    plant.reset(0.0)
    n = 1600
    y = np.empty(n)
    for k in range(n):
        y[k] = plant.force[0]
        plant.step(np.array([2.0]), Z, Z, DT)
    t = np.arange(n) * DT
    _, y_ref = signal.step(_eq25(LINEAR), T=t)
    y_ref *= 2.0
    assert np.max(np.abs(y - y_ref)) < 0.03 * np.max(np.abs(y_ref))


def test_frequency_response_fit_recovers_eq25_parameters():
    u = sysid.excitation(8.0, DT, 2.0, 0.0, (1.0, 150.0), seed=3)
    y = sysid.fixed_end_experiment(LINEAR, u, DT)
    fit = sysid.fit_second_order(sysid.h1_estimate(u, y, DT), LINEAR.spring_stiffness, (1.0, 150.0))
    assert fit.dc_gain == pytest.approx(LINEAR.gamma, rel=0.03)
    assert fit.mass == pytest.approx(LINEAR.sprung_mass, rel=0.03)
    assert fit.damping == pytest.approx(LINEAR.transmission_damping, rel=0.15)


def test_stored_nominal_plant_matches_a_fresh_identification():
    sp = P["sysid"]
    fit, _ = sysid.identify(SPEC, DT, 10.0, sp["rms_current_A"], sp["bias_current_A"],
                            tuple(sp["band_hz"]), seed=sp["seed"])
    stored = NominalPlant.from_params(P["nominal_plant"])
    assert fit.dc_gain == pytest.approx(stored.dc_gain, rel=0.05)
    assert fit.mass == pytest.approx(stored.mass, rel=0.1)
    assert fit.damping == pytest.approx(stored.damping, rel=0.3)


def test_spring_force_follows_load_motion():
    plant = SeaPlant(SPEC, 1)
    plant.reset(0.0)
    rate = 0.2e-3 / (20 * DT)                 # load side moves 0.2 mm in 20 steps
    for k in range(20):
        f = plant.step(Z, np.array([k * rate * DT]), np.array([rate]), DT)
    # 131 N < 200 N stiction: the motor holds and the spring force is -k_S * 0.2 mm
    assert f[0] == pytest.approx(-SPEC.spring_stiffness * 0.2e-3, rel=1e-6)
    assert plant.xd[0] == 0.0


def test_stiction_holds_below_breakaway():
    plant = SeaPlant(dataclasses.replace(SPEC, force_noise=0.0), 1)
    plant.reset(0.0)
    for _ in range(200):
        plant.step(np.array([150.0 / SPEC.gamma]), Z, Z, DT)
    assert plant.force[0] == 0.0            # 150 N < 200 N stiction: motor never moves
    for _ in range(200):
        plant.step(np.array([400.0 / SPEC.gamma]), Z, Z, DT)
    assert plant.force[0] > 100.0


def test_current_and_velocity_limits():
    plant = SeaPlant(SPEC, 3)
    plant.xd[:] = [0.0, 0.15, 0.25]
    i = plant.saturate(np.array([100.0, 100.0, 100.0]))
    assert i[0] == pytest.approx(SPEC.peak_current)
    assert i[1] == pytest.approx(SPEC.stall_force * 0.25 / SPEC.gamma)
    assert i[2] == 0.0
    assert plant.saturate(np.array([0.0, -100.0, -100.0]))[2] == pytest.approx(-SPEC.peak_current)


def _track(ref, dob):
    plant = SeaPlant(SPEC, 1, seed=2)
    plant.reset(0.0)
    fc = ForceController(ForceGains.from_params(P["force_control"]),
                         NominalPlant.from_params(P["nominal_plant"]), SPEC.peak_current, DT, 1, dob)
    r, y = np.empty(1), np.empty(len(ref))
    for k, f in enumerate(ref):
        r[0] = f
        y[k] = plant.force[0]
        plant.step(fc.step(r, plant.measured_force(), plant.current), Z, Z, DT)
    return y


def test_dob_beats_pid_alone_under_stiction():
    t = np.arange(0, 1.5, DT)
    ref = 300.0 + 200.0 * np.sin(2 * np.pi * 2.0 * t)
    half = len(t) // 3
    err = {dob: np.sqrt(np.mean((_track(ref, dob) - ref)[half:] ** 2)) for dob in (False, True)}
    assert err[True] < 0.6 * err[False]
    assert err[True] < 15.0


def test_sensor_noise_is_the_seeded_sequence_one_reading_at_a_time():
    """Noise drawn 256 readings ahead is the same stream as one draw per reading (runs
    stay reproducible from the drive seed), and readings are true force + that noise."""
    plant = SeaPlant(SPEC, 3, seed=5)
    plant.reset(0.0, np.array([10.0, -20.0, 30.0]))
    expected = np.random.default_rng(5).normal(0.0, SPEC.force_noise, (300, 3))
    readings = np.array([plant.measured_force() for _ in range(300)])
    np.testing.assert_allclose(readings - plant.force, expected, rtol=1e-12, atol=1e-9)


def test_plant_and_force_loop_reject_mis_shaped_input():
    plant = SeaPlant(SPEC, 2)
    fc = ForceController(ForceGains.from_params(P["force_control"]),
                         NominalPlant.from_params(P["nominal_plant"]), SPEC.peak_current, DT, 2)
    with pytest.raises(ValueError, match=r"expected \(2,\)"):
        plant.step(np.zeros(3), np.zeros(2), np.zeros(2), DT)
    with pytest.raises(ValueError, match=r"expected \(2,\)"):
        fc.step(np.zeros(2), np.zeros(1))
