"""Sensor models of the simulated robot (Sec. 5, 5.2): what the real robot would measure.

- joint encoders: post-transmission absolute encoders, ``q_m = Q(q + n_q)`` with Gaussian
  noise ``n_q`` and quantisation ``Q`` to ``2 pi / 2^bits``;
- joint velocities: backward difference of the encoder readings over the control period
  (as the paper's estimator, Sec. 5.2) plus optional Gaussian noise;
- joint torques: what the drive path reports (load cells for the SEAs) plus Gaussian noise;
- pelvis IMU: MuJoCo ``framequat`` / ``gyro`` / ``accelerometer`` at site ``imu`` with
  a small random rotation on the orientation and Gaussian noise on rates and accelerations;
- sole F/T: MuJoCo ``force`` / ``torque`` sensors at ``l_ft`` / ``r_ft``, sign flipped so the
  wrench is the one the ground (through the sole) exerts on the foot, in the site frame
  (+z up through the ankle when standing), plus Gaussian noise;
- ground truth: pelvis pose, pelvis twist in the pelvis frame, whole-body CoM (world).

All noise comes from one ``numpy`` generator seeded by the ``seed`` param, so a run is
reproducible bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from thor_wbc.params import doc
from thor_wbc.robot import FT_SENSORS, IMU_SENSORS, PELVIS


@dataclass(frozen=True)
class SensorConfig:
    """Noise and resolution of the sensors (params ``sensors``; Gaussian noise std devs); each
    field's meaning, unit and range is its :func:`~thor_wbc.params.doc` metadata."""

    encoder_bits: int = field(default=18, metadata=doc(
        "absolute joint encoders: positions quantised to 2π / 2^bits", "-", ge=4, le=32))
    encoder_noise: float = field(default=0.0, metadata=doc(
        "std dev of the joint position noise, added before quantisation", "rad", ge=0))
    velocity_noise: float = field(default=0.0, metadata=doc(
        "std dev of the noise on the joint velocities (encoder backward differences over the control period)",
        "rad/s", ge=0))
    torque_noise: float = field(default=0.0, metadata=doc(
        "std dev of the noise on the joint torques the drives report (load cells)", "N m", ge=0))
    imu_orientation_noise: float = field(default=0.0, metadata=doc(
        "std dev per axis of a random rotation applied to the IMU orientation", "rad", ge=0))
    imu_gyro_noise: float = field(default=0.0, metadata=doc("std dev of the IMU angular rate noise", "rad/s", ge=0))
    imu_accel_noise: float = field(default=0.0, metadata=doc("std dev of the IMU acceleration noise", "m/s²", ge=0))
    ft_force_noise: float = field(default=0.0, metadata=doc("std dev of the sole F/T force noise", "N", ge=0))
    ft_torque_noise: float = field(default=0.0, metadata=doc("std dev of the sole F/T torque noise", "N m", ge=0))

    @classmethod
    def from_params(cls, p: dict[str, Any]) -> "SensorConfig":
        cfg = cls(**{k: type(getattr(cls, k))(v) for k, v in p.items()})
        for k, v in vars(cfg).items():
            if not math.isfinite(v) or v < 0:
                raise ValueError(f"sensors.{k} must be finite and >= 0, got {v}")
        if not 4 <= cfg.encoder_bits <= 32:
            raise ValueError(f"sensors.encoder_bits must be in [4, 32], got {cfg.encoder_bits}")
        return cfg


@dataclass
class SensorSample:
    """One sensor sample (preallocated, overwritten in place every control period).

    Attributes:
        stamp_ns: sim time [ns].
        q, qd, tau: (n,) encoder positions [rad], velocities [rad/s], joint torques [Nm].
        imu_quat: (4,) pelvis orientation w, x, y, z; imu_gyro (3,) [rad/s]; imu_accel (3,) [m/s^2].
        ft_left, ft_right: (6,) force [N] then torque [Nm], site frame.
        base_pos (3,), base_quat (4, w x y z), base_linvel (3,), base_angvel (3,): true pelvis
            pose (world) and twist (pelvis frame).
        com: (3,) true CoM (world) [m].
    """

    stamp_ns: int
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    tau: NDArray[np.float64]
    imu_quat: NDArray[np.float64]
    imu_gyro: NDArray[np.float64]
    imu_accel: NDArray[np.float64]
    ft_left: NDArray[np.float64]
    ft_right: NDArray[np.float64]
    base_pos: NDArray[np.float64]
    base_quat: NDArray[np.float64]
    base_linvel: NDArray[np.float64]
    base_angvel: NDArray[np.float64]
    com: NDArray[np.float64]

    @classmethod
    def empty(cls, n: int) -> "SensorSample":
        z = np.zeros
        return cls(0, z(n), z(n), z(n), z(4), z(3), z(3), z(6), z(6), z(3), z(4), z(3), z(3), z(3))

    def copy(self) -> "SensorSample":
        return SensorSample(self.stamp_ns, *(getattr(self, k).copy() for k in (
            "q", "qd", "tau", "imu_quat", "imu_gyro", "imu_accel", "ft_left", "ft_right",
            "base_pos", "base_quat", "base_linvel", "base_angvel", "com")))


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    s = model.sensor(name)
    return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))


class SensorModel:
    """Turn the MuJoCo state into a :class:`SensorSample`.

    Args:
        model: the compiled model.
        cfg: noise/resolution.
        period: control period [s] (velocity differencing).
        seed: noise generator seed.
    """

    def __init__(self, model: mujoco.MjModel, cfg: SensorConfig, period: float, seed: int) -> None:
        self.cfg = cfg
        self.period = period
        self.seed = seed
        self.resolution = 2.0 * math.pi / 2.0 ** cfg.encoder_bits
        self._imu = {k: _sensor_slice(model, v) for k, v in IMU_SENSORS.items()}
        self._ft = {side: tuple(_sensor_slice(model, n) for n in names) for side, names in FT_SENSORS.items()}
        self._pelvis = model.body(PELVIS).id
        self._q_prev: NDArray[np.float64] | None = None
        self._vel6 = np.zeros(6)
        self._dquat = np.zeros(4)
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        """Restart the noise stream and the velocity differencing."""
        self.rng = np.random.default_rng(self.seed)
        self._q_prev = None

    def _noise(self, out: NDArray[np.float64], std: float) -> None:
        if std > 0.0:
            out += self.rng.normal(0.0, std, out.shape)

    def read(self, model: mujoco.MjModel, data: mujoco.MjData, q_true: NDArray[np.float64],
             tau: NDArray[np.float64], stamp_ns: int, out: SensorSample) -> SensorSample:
        """Fill ``out`` from the current state (``mj_step`` has left sensordata consistent).

        Args:
            q_true: (n,) true joint angles [rad].
            tau: (n,) joint torques reported by the drive path [Nm].
            stamp_ns: sim time of the sample [ns].
        """
        c = self.cfg
        out.stamp_ns = stamp_ns
        np.copyto(out.q, q_true)
        self._noise(out.q, c.encoder_noise)
        np.divide(out.q, self.resolution, out=out.q)
        np.round(out.q, out=out.q)
        out.q *= self.resolution
        if self._q_prev is None:
            out.qd[:] = 0.0
            self._q_prev = out.q.copy()
        else:
            np.subtract(out.q, self._q_prev, out=out.qd)
            out.qd /= self.period
            np.copyto(self._q_prev, out.q)
        self._noise(out.qd, c.velocity_noise)
        np.copyto(out.tau, tau)
        self._noise(out.tau, c.torque_noise)

        sd = data.sensordata
        np.copyto(out.imu_quat, sd[self._imu["quat"]])
        if c.imu_orientation_noise > 0.0:
            rot = self.rng.normal(0.0, c.imu_orientation_noise, 3)
            mujoco.mju_quatIntegrate(out.imu_quat, rot, 1.0)
        np.copyto(out.imu_gyro, sd[self._imu["gyro"]])
        self._noise(out.imu_gyro, c.imu_gyro_noise)
        np.copyto(out.imu_accel, sd[self._imu["accel"]])
        self._noise(out.imu_accel, c.imu_accel_noise)
        for side, wrench in (("left", out.ft_left), ("right", out.ft_right)):
            fs, ts = self._ft[side]
            np.negative(sd[fs], out=wrench[:3])
            np.negative(sd[ts], out=wrench[3:])
            self._noise(wrench[:3], c.ft_force_noise)
            self._noise(wrench[3:], c.ft_torque_noise)

        b = self._pelvis
        np.copyto(out.base_pos, data.xpos[b])
        np.copyto(out.base_quat, data.xquat[b])
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, b, self._vel6, 1)
        np.copyto(out.base_angvel, self._vel6[:3])
        np.copyto(out.base_linvel, self._vel6[3:])
        np.copyto(out.com, data.subtree_com[b])
        return out
