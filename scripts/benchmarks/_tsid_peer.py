"""TSID peer of ``scripts/bench.py wbc``; runs in ``.venv-tsid`` (tsid 1.7.1, pin 3.4), not the stack.

Usage: ``.venv-tsid/bin/python _tsid_peer.py SPEC.json`` where the JSON names the MJCF, an
``.npz`` of the trajectory written by :mod:`thor_wbc.bench.wbc` (q, v, momentum-rate, arm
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


def main(spec_path: str) -> None:
    spec = json.loads(open(spec_path).read())
    traj = np.load(spec["trajectory"])
    w = spec["weights"]
    model = pin.buildModelFromMJCF(spec["model"])
    for name, frame in spec["frames"].items():  # sites of welded bodies, absent in pin 3.4's parser
        if not model.existFrame(name):
            joint = frame["joint"]
            parent = model.getFrameId(model.names[joint], pin.FrameType.JOINT)
            model.addFrame(pin.Frame(name, joint, parent, pin.SE3(np.array(frame["placement"])),
                                     pin.FrameType.OP_FRAME))
    robot = tsid.RobotWrapper(model, tsid.FLOATING_BASE_SYSTEM, False)
    mass = sum(inertia.mass for inertia in model.inertias)
    names = list(model.names[2:])
    formulation = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    q0, v0 = traj["q"][0], traj["v"][0]
    formulation.computeProblemData(0.0, q0, v0)
    data = formulation.data()

    contacts = []
    for frame in spec["contacts"]:
        c = tsid.ContactPoint(frame, robot, frame, np.array([0.0, 0.0, 1.0]), spec["mu"], 0.0, 1e4)
        c.setKp(np.zeros(3))
        c.setKd(np.zeros(3))
        c.useLocalFrame(False)
        c.setReference(robot.framePosition(data, model.getFrameId(frame)))
        formulation.addRigidContact(c, spec["force_regularization"], float(w["contact_points"]), 1)
        contacts.append(c)

    com = tsid.TaskComEquality("com", robot)
    com.setKp(np.zeros(3))
    com.setKd(np.zeros(3))
    formulation.addMotionTask(com, float(w["linear_momentum"][0]) * mass ** 2, 1, 0.0)
    am = tsid.TaskAMEquality("am", robot)
    am.setKp(np.zeros(3))
    am.setKd(np.zeros(3))
    formulation.addMotionTask(am, float(w["angular_momentum"][0]), 1, 0.0)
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
    pelvis = tsid.TaskSE3Equality("pelvis", robot, "pelvis")
    pelvis.setMask(np.array([0, 0, 0, 1, 1, 1.0]))
    pelvis.setKp(np.zeros(6))
    pelvis.setKd(np.zeros(6))
    pelvis.useLocalFrame(False)
    formulation.addMotionTask(pelvis, float(w["pelvis_angular"][0]), 1, 0.0)
    swing = None
    if spec["swing_foot"]:
        swing = tsid.TaskSE3Equality("swing", robot, spec["swing_foot"])
        swing.setKp(np.zeros(6))
        swing.setKd(np.zeros(6))
        swing.useLocalFrame(False)
        formulation.addMotionTask(swing, float(w["swing_foot_linear"][0]), 1, 0.0)
        swing_ref = tsid.TrajectorySample(12, 6)
        placement = robot.framePosition(data, model.getFrameId(spec["swing_foot"]))
        swing_ref.value(np.r_[placement.translation, placement.rotation.reshape(-1)])
        swing.setReference(swing_ref)
    bounds = tsid.TaskActuationBounds("tau", robot)
    tau_max = np.array(spec["tau_max"])
    bounds.setBounds(-tau_max, tau_max)
    formulation.addActuationTask(bounds, 1.0, 0, 0.0)

    solver = tsid.SolverHQuadProgFast("eiquadprog")
    solver.resize(formulation.nVar, formulation.nEq, formulation.nIn)
    pelvis_ref = tsid.TrajectorySample(12, 6)
    pelvis_ref.value(np.r_[np.zeros(3), np.eye(3).reshape(-1)])
    ticks = traj["q"].shape[0]
    tick_ns = np.zeros(ticks, dtype=np.int64)
    taus = np.zeros((ticks, len(names)))
    failures = 0
    for k in range(ticks):
        q, v = traj["q"][k], traj["v"][k]
        com.setReference(_sample(3, traj["momentum_rate"][k][:3] / mass))
        am.setReference(_sample(3, traj["momentum_rate"][k][3:]))
        arms_acc = np.zeros(len(names))
        arms_acc[postures["arms"][1]] = traj["arms"][k]
        postures["arms"][0].setReference(_sample(len(names), arms_acc))
        for group in ("waist", "neck"):
            postures[group][0].setReference(_sample(len(names), np.zeros(len(names))))
        pelvis_ref.second_derivative(traj["pelvis"][k])
        pelvis.setReference(pelvis_ref)
        t0 = time.perf_counter_ns()
        hqp = formulation.computeProblemData(k * 0.002, q, v)
        sol = solver.solve(hqp)
        tau = formulation.getActuatorForces(sol)
        t1 = time.perf_counter_ns()
        failures += sol.status != 0
        tick_ns[k] = t1 - t0
        taus[k] = tau
    warm = int(spec["warmup"])
    us = tick_ns[warm:] / 1e3
    print(json.dumps({"min_us": float(us.min()), "median_us": float(np.median(us)),
                      "p99_us": float(np.percentile(us, 99)), "ticks": int(us.size),
                      "failures": int(failures), "n_var": int(formulation.nVar),
                      "n_eq": int(formulation.nEq), "n_in": int(formulation.nIn),
                      "tsid_version": "1.7.1", "pinocchio": pin.__version__}))


if __name__ == "__main__":
    main(sys.argv[1])
