"""TSID peer of ``scripts/bench.py wbc``; runs in ``.venv-tsid`` (tsid 1.7.1, pin 3.4), not the stack.

Usage: ``.venv-tsid/bin/python _tsid_peer.py SPEC.json`` where the JSON names the MJCF, an
``.npz`` of the trajectory written by :mod:`benchmarks.wbc` (q, v, momentum-rate, arm
and pelvis targets of every tick) and the weights. Builds analogous TSID tasks on the same
model (pinocchio 3.4 ``buildModelFromMJCF``, which drops the sites of welded bodies: the
contact frames are re-added from the placements the bench passes): point contacts with friction cones (motion
weight = our contact weight, Kp = Kd = 0), CoM acceleration (our linear-momentum weight ×
m², reference l̇_d / m), angular-momentum rate, joint-posture tasks masked to arms / waist
/ neck, pelvis orientation, a swing-foot task in single support, and hard actuation bounds; solver ``SolverHQuadProgFast``
(eiquadprog). Times ``computeProblemData`` (includes TSID's dynamics update) + ``solve`` +
``getActuatorForces`` per tick with ``time.perf_counter_ns`` and prints one JSON line.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
import pinocchio as pin
from tsid import tsid_pywrap as tsid


def _sample(size: int, acc: np.ndarray | None = None) -> "tsid.TrajectorySample":
    s = tsid.TrajectorySample(size)
    if acc is not None:
        s.second_derivative(acc)
    return s


def _load_model(spec: dict) -> "pin.Model":
    """The MJCF model, with the contact frames pinocchio 3.4's parser drops (sites of welded bodies)."""
    model = pin.buildModelFromMJCF(spec["model"])
    for name, frame in spec["frames"].items():
        if not model.existFrame(name):
            joint = frame["joint"]
            parent = model.getFrameId(model.names[joint], pin.FrameType.JOINT)
            model.addFrame(pin.Frame(name, joint, parent, pin.SE3(np.array(frame["placement"])),
                                     pin.FrameType.OP_FRAME))
    return model


def _add_contacts(formulation, robot, model, data, spec: dict) -> None:
    """Point contacts with friction cones at the spec's frames (motion weight = our contact weight, Kp = Kd = 0)."""
    for frame in spec["contacts"]:
        c = tsid.ContactPoint(frame, robot, frame, np.array([0.0, 0.0, 1.0]), spec["mu"], 0.0, 1e4)
        c.setKp(np.zeros(3))
        c.setKd(np.zeros(3))
        c.useLocalFrame(False)
        c.setReference(robot.framePosition(data, model.getFrameId(frame)))
        formulation.addRigidContact(c, spec["force_regularization"], float(spec["weights"]["contact_points"]), 1)


def _add_postures(formulation, robot, names: list, w: dict) -> dict:
    """Joint-posture tasks masked to arms / waist / neck: ``{group: (task, mask)}``."""
    postures = {}
    for group, fragments in (("arms", ("shoulder", "elbow", "wrist")), ("waist", ("waist",)),
                             ("neck", ("neck",))):
        task = tsid.TaskJointPosture(group, robot)
        mask = np.array([1.0 if any(f in n for f in fragments) else 0.0 for n in names])
        task.setMask(mask)
        task.setKp(np.zeros(len(names)))
        task.setKd(np.zeros(len(names)))
        formulation.addMotionTask(task, float(w[group]), 1, 0.0)
        postures[group] = (task, mask.astype(bool))
    return postures


def _add_swing(formulation, robot, model, data, spec: dict) -> None:
    """The swing-foot task in single support (held where the foot is), none in double support."""
    if not spec["swing_foot"]:
        return
    swing = tsid.TaskSE3Equality("swing", robot, spec["swing_foot"])
    swing.setKp(np.zeros(6))
    swing.setKd(np.zeros(6))
    swing.useLocalFrame(False)
    formulation.addMotionTask(swing, float(spec["weights"]["swing_foot_linear"][0]), 1, 0.0)
    swing_ref = tsid.TrajectorySample(12, 6)
    placement = robot.framePosition(data, model.getFrameId(spec["swing_foot"]))
    swing_ref.value(np.r_[placement.translation, placement.rotation.reshape(-1)])
    swing.setReference(swing_ref)


def _add_tasks(formulation, robot, model, data, spec: dict, mass: float, names: list) -> dict:
    """Every task and bound of the spec; the ones whose reference changes per tick:
    ``{"com", "am", "pelvis", "postures"}``."""
    w = spec["weights"]
    com = tsid.TaskComEquality("com", robot)
    com.setKp(np.zeros(3))
    com.setKd(np.zeros(3))
    formulation.addMotionTask(com, float(w["linear_momentum"][0]) * mass ** 2, 1, 0.0)
    am = tsid.TaskAMEquality("am", robot)
    am.setKp(np.zeros(3))
    am.setKd(np.zeros(3))
    formulation.addMotionTask(am, float(w["angular_momentum"][0]), 1, 0.0)
    postures = _add_postures(formulation, robot, names, w)
    pelvis = tsid.TaskSE3Equality("pelvis", robot, "pelvis")
    pelvis.setMask(np.array([0, 0, 0, 1, 1, 1.0]))
    pelvis.setKp(np.zeros(6))
    pelvis.setKd(np.zeros(6))
    pelvis.useLocalFrame(False)
    formulation.addMotionTask(pelvis, float(w["pelvis_angular"][0]), 1, 0.0)
    _add_swing(formulation, robot, model, data, spec)
    bounds = tsid.TaskActuationBounds("tau", robot)
    tau_max = np.array(spec["tau_max"])
    bounds.setBounds(-tau_max, tau_max)
    formulation.addActuationTask(bounds, 1.0, 0, 0.0)
    return {"com": com, "am": am, "pelvis": pelvis, "postures": postures}


def _run_ticks(formulation, tasks: dict, traj, mass: float, n_joints: int) -> tuple[np.ndarray, int]:
    """Every tick of the trajectory: set the references, time data + solve + forces; (tick times [ns], failures)."""
    solver = tsid.SolverHQuadProgFast("eiquadprog")
    solver.resize(formulation.nVar, formulation.nEq, formulation.nIn)
    pelvis_ref = tsid.TrajectorySample(12, 6)
    pelvis_ref.value(np.r_[np.zeros(3), np.eye(3).reshape(-1)])
    postures = tasks["postures"]
    ticks = traj["q"].shape[0]
    tick_ns = np.zeros(ticks, dtype=np.int64)
    failures = 0
    for k in range(ticks):
        q, v = traj["q"][k], traj["v"][k]
        tasks["com"].setReference(_sample(3, traj["momentum_rate"][k][:3] / mass))
        tasks["am"].setReference(_sample(3, traj["momentum_rate"][k][3:]))
        arms_acc = np.zeros(n_joints)
        arms_acc[postures["arms"][1]] = traj["arms"][k]
        postures["arms"][0].setReference(_sample(n_joints, arms_acc))
        for group in ("waist", "neck"):
            postures[group][0].setReference(_sample(n_joints, np.zeros(n_joints)))
        pelvis_ref.second_derivative(traj["pelvis"][k])
        tasks["pelvis"].setReference(pelvis_ref)
        t0 = time.perf_counter_ns()
        hqp = formulation.computeProblemData(k * 0.002, q, v)
        sol = solver.solve(hqp)
        formulation.getActuatorForces(sol)
        t1 = time.perf_counter_ns()
        failures += sol.status != 0
        tick_ns[k] = t1 - t0
    return tick_ns, failures


def main(spec_path: str) -> None:
    spec = json.loads(open(spec_path).read())
    traj = np.load(spec["trajectory"])
    model = _load_model(spec)
    robot = tsid.RobotWrapper(model, tsid.FLOATING_BASE_SYSTEM, False)
    mass = sum(inertia.mass for inertia in model.inertias)
    names = list(model.names[2:])
    formulation = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    formulation.computeProblemData(0.0, traj["q"][0], traj["v"][0])
    data = formulation.data()
    _add_contacts(formulation, robot, model, data, spec)
    tasks = _add_tasks(formulation, robot, model, data, spec, mass, names)
    tick_ns, failures = _run_ticks(formulation, tasks, traj, mass, len(names))
    us = tick_ns[int(spec["warmup"]):] / 1e3
    print(json.dumps({"min_us": float(us.min()), "median_us": float(np.median(us)),
                      "p99_us": float(np.percentile(us, 99)), "ticks": int(us.size),
                      "failures": int(failures), "n_var": int(formulation.nVar),
                      "n_eq": int(formulation.nEq), "n_in": int(formulation.nIn),
                      "tsid_version": "1.7.1", "pinocchio": pin.__version__}))


if __name__ == "__main__":
    main(sys.argv[1])
