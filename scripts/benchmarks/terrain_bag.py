"""Figures of one terrain run from its bag (``scripts/demo.py`` records it): the walk's outcome and
heel strikes from ``/behavior/status``, Fig. 14's CoP error, the stance foot's slip, and how close
the palm came to each hand target.

Slip is ground truth: the stance sole centre (true pelvis pose ``/ground_truth/odom`` through the
encoders' joint angles in ``/state/robot``, MJCF kinematics) may move horizontally while the other
foot swings; the figure is its largest displacement from where it was at lift-off of the swing.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from thor_wbc.behavior.walk import HEEL_STRIKE_MESSAGE as HEEL_STRIKE, WALK_DONE_MESSAGE as WALK_DONE
from thor_wbc.evaluation import FALL_TILT, pelvis_tilt
from thor_wbc.robot import JOINT_NAMES
from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.convert import cdr_stamp_ns
from thor_wbc.ros.typestore import decode, stack_typestore
from thor_wbc.viz.run_plots import PlotError
from thor_wbc.viz.walk_plots import Kinematics, cop_error, load_walk

SWING = re.compile(r"^swing_(left|right)$")
SAMPLE_NS = 10_000_000
"""Ground truth and joint angles are read at 100 Hz (every 10 ms stamp) for the slip."""


@dataclass
class RunFigures:
    """One run as its bag shows it (SI units)."""

    walked: bool = False                  # "walk done" was reported
    steps: int = 0
    goal_error: float = math.nan          # final stance centre to the goal [m]
    heel_strikes: list = field(default_factory=list)   # foothold errors [m], in order
    safe: bool = False                    # the behaviour went to safe mode (a fall or a fault)
    tilt_max: float = 0.0                 # largest true pelvis tilt [rad]
    cop_error: np.ndarray = field(default_factory=lambda: np.zeros(0))   # [m] over the walk (or the run)
    slip_max: float = math.nan            # [m]
    support_tilt_max: float = math.nan    # largest tilt of the line between the soles (a board's roll) [rad]
    hand_errors: list = field(default_factory=list)     # true palm error at the end of each hand target [m]
    sim_seconds: float = 0.0

    @property
    def fell(self) -> bool:
        return self.safe or self.tilt_max > FALL_TILT

    @property
    def foothold_error_max(self) -> float:
        return max(self.heel_strikes, default=math.nan)

    def cop_stat(self, kind: str) -> float:
        e = self.cop_error[np.isfinite(self.cop_error)]
        if not len(e):
            return math.nan
        return float({"mean": np.mean, "max": np.max}[kind](e)) if kind != "p95" else float(np.percentile(e, 95))


def _status(bag: Path, store) -> list[tuple[float, str, str, str]]:
    out = []
    for m in read_bag(bag, ["/behavior/status"]).messages:
        if m.topic == "/behavior/status":
            msg = decode(m.data, m.type, store)
            out.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, msg.behavior, msg.state, msg.message))
    return out


def _truth(bag: Path, store, estimated: dict | None = None) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
    """Ground-truth pelvis poses (x, y, z, qw, qx, qy, qz) and encoder angles by stamp [ns] (100 Hz);
    the estimated pelvis poses go into ``estimated`` (same layout) when it is given."""
    poses, joints = {}, {}
    for m in read_bag(bag, ["/ground_truth/odom", "/state/robot"]).messages:
        if m.topic not in ("/ground_truth/odom", "/state/robot") or cdr_stamp_ns(m.data) % SAMPLE_NS:
            continue
        msg = decode(m.data, m.type, store)
        stamp = cdr_stamp_ns(m.data)
        if m.topic == "/ground_truth/odom":
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            poses[stamp] = np.array([p.x, p.y, p.z, o.w, o.x, o.y, o.z])
        else:
            names = list(msg.joint_names)
            joints[stamp] = np.asarray(msg.position)[[names.index(n) for n in JOINT_NAMES]]
            if estimated is not None:
                p, o = msg.pelvis_pose.position, msg.pelvis_pose.orientation
                estimated[stamp] = np.array([p.x, p.y, p.z, o.w, o.x, o.y, o.z])
    return poses, joints


def _se3(pose: np.ndarray):
    import pinocchio as pin
    return pin.SE3(pin.Quaternion(pose[3], pose[4], pose[5], pose[6]).toRotationMatrix(), pose[:3].copy())


def _hand_targets(bag: Path, store) -> list[tuple[str, str, np.ndarray, float, float]]:
    """Each hand target of ``/behavior/references``: (side, frame, final palm position, time its move
    ends [s], time it was replaced or dropped [s])."""
    out, current = [], {}
    for m in read_bag(bag, ["/behavior/references"]).messages:
        if m.topic != "/behavior/references":
            continue
        msg = decode(m.data, m.type, store)
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        seen, start = {}, 0
        for side, frame, k in zip(msg.hand_sides, msg.hand_frames, msg.hand_waypoints):
            last = msg.hand_positions[start + k - 1]
            seen[side] = (frame, np.array([last.x, last.y, last.z]), float(msg.hand_times[start + k - 1]))
            start += k
        for side in ("left", "right"):
            old, new = current.get(side), seen.get(side)
            if old is not None and (new is None or not np.allclose(old[1], new[1]) or old[0] != new[0]):
                out.append((side, old[0], old[1], old[2], t))
                current.pop(side)
            if new is not None and side not in current:
                current[side] = new
    out += [(side, f, p, end, math.inf) for side, (f, p, end) in current.items()]
    return out


def hand_errors(targets, poses: dict, joints: dict, est: dict) -> list[float]:
    """True palm error [m] at the end of each hand target's hold (just before the next target or the
    release): the target, given to the stack in its own (estimated) world or pelvis heading frame,
    is carried into the simulator's world with the estimate's offset from the truth at that time.
    ``targets`` as :func:`_hand_targets` reads them; true and estimated pelvis poses and joint angles
    by stamp as :func:`_truth` reads them."""
    import mujoco
    from thor_wbc.robot import HAND_SITES, MODEL_PATH
    from thor_wbc.trajectories import heading_rotation
    if not targets:
        return []
    stamps = np.array(sorted(set(poses) & set(joints) & set(est)))
    model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in JOINT_NAMES])
    errors = []
    for side, frame, p_rel, end, until in targets:
        t_eval = min(until - 0.02, stamps[-1] * 1e-9)
        if t_eval < end:
            continue                                   # replaced before it was reached
        s = int(stamps[np.searchsorted(stamps, int(t_eval * 1e9), side="right") - 1])
        e = est[s]
        H = heading_rotation(_se3(e).rotation)
        target_est = e[:3] + H @ p_rel if frame == "pelvis" else p_rel
        target = _se3(poses[s]) * _se3(e).inverse() * target_est
        data.qpos[:7], data.qpos[qadr] = poses[s], joints[s]
        mujoco.mj_kinematics(model, data)
        errors.append(float(np.linalg.norm(data.site_xpos[model.site(HAND_SITES[side]).id] - target)))
    return errors


def _slip(status, poses, joints) -> tuple[float, float, float]:
    """(largest stance-sole slip during a swing [m] (NaN: no swing), largest true pelvis tilt [rad],
    largest tilt of the line between the soles' centres in the double_support states [rad]: a board's
    roll, a cross slope's)."""
    tilt = max((pelvis_tilt(p[3:]) for p in poses.values()), default=0.0)
    stamps = sorted(set(poses) & set(joints))
    if not stamps:
        return math.nan, tilt, math.nan
    kin, t = Kinematics(), np.array(stamps) * 1e-9
    soles = np.array([kin(poses[s], joints[s])[0][:2] for s in stamps])      # (n, 2 soles, 3)
    d = soles[:, 0] - soles[:, 1]
    st_t = np.array([s[0] for s in status])
    k = np.searchsorted(st_t, t, side="right") - 1              # the status in force at each sample
    double = np.array([i >= 0 and status[i][2] == "double_support" for i in k])
    tilt_ds = np.abs(np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1])))[double]
    support_tilt = float(np.max(tilt_ds)) if len(tilt_ds) else math.nan
    slip, swing_side, start = math.nan, "", None
    for ts, _, state, _ in status + [(math.inf, "", "", "")]:
        m = SWING.match(state)
        side = m[1] if m else ""
        if side != swing_side:
            if swing_side and start is not None:
                stance = 1 if swing_side == "left" else 0
                k = (t >= start) & (t <= ts)
                if k.any():
                    xy = soles[k, stance, :2]
                    moved = float(np.max(np.linalg.norm(xy - xy[0], axis=1)))
                    slip = moved if math.isnan(slip) else max(slip, moved)
            swing_side, start = side, ts
    return slip, tilt, support_tilt


def run_figures(bag: Path) -> RunFigures:
    """The figures of the run recorded in ``bag`` (raises ``PlotError`` when it holds no stack data)."""
    store, r = stack_typestore(), RunFigures()
    status = _status(bag, store)
    if not status:
        raise PlotError(f"{bag}: no /behavior/status (did the stack run?)")
    last_heel, walk_t = "", []
    for ts, behavior, state, message in status:
        r.safe |= state == "safe"
        if behavior == "walk":
            walk_t.append(ts)
        h = HEEL_STRIKE.search(message)
        if h is not None and h[0] != last_heel:          # each heel strike is quoted again by the replan
            last_heel = h[0]
            r.heel_strikes.append(float(h[4]) * 0.01)
        if (d := WALK_DONE.search(message)) is not None:
            r.walked, r.steps, r.goal_error = True, int(d[1]), float(d[2]) * 0.01
    r.sim_seconds = status[-1][0] - status[0][0]
    run = load_walk(bag, origin=0.0)
    t, err = cop_error(run)
    if walk_t:                                            # Fig. 14 covers the walk
        err = err[(t >= min(walk_t)) & (t <= max(walk_t))]
    r.cop_error = err
    est: dict[int, np.ndarray] = {}
    poses, joints = _truth(bag, store, est)            # one read of the truth and the estimate for both
    r.slip_max, r.tilt_max, r.support_tilt_max = _slip(status, poses, joints)
    r.hand_errors = hand_errors(_hand_targets(bag, store), poses, joints, est)
    return r
