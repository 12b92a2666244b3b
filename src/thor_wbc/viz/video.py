"""Render an MP4 of a recorded run off-screen with MuJoCo (``MUJOCO_GL=egl``).

The robot's motion is rebuilt from the bag: the true pelvis pose (``/ground_truth/odom``)
and the joint encoders (``/joint_states``), sampled at the video frame rate, written into
``qpos`` of the same MJCF the simulator uses; a camera follows the pelvis from the side.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from thor_wbc.robot import JOINT_NAMES, MODEL_PATH
from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.typestore import decode, stack_typestore


class VideoError(RuntimeError):
    """The bag lacks what a video needs, or off-screen rendering is unavailable."""


def _series(bag: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    store = stack_typestore()
    contents = read_bag(bag, ["/ground_truth/odom", "/joint_states"])
    t_pose, poses, t_joint, joints = [], [], [], []
    index = None
    for m in contents.messages:
        msg = decode(m.data, m.type, store)
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if m.topic == "/ground_truth/odom":
            p, o = msg.pose.pose.position, msg.pose.pose.orientation
            t_pose.append(t)
            poses.append([p.x, p.y, p.z, o.w, o.x, o.y, o.z])
        else:
            if index is None:
                names = list(msg.name)
                missing = [n for n in JOINT_NAMES if n not in names]
                if missing:
                    raise VideoError(f"/joint_states lacks joints {missing}")
                index = np.array([names.index(n) for n in JOINT_NAMES])
            t_joint.append(t)
            joints.append(np.asarray(msg.position)[index])
    if len(t_pose) < 2 or len(t_joint) < 2:
        raise VideoError(f"{bag}: needs /ground_truth/odom and /joint_states (got {len(t_pose)} and {len(t_joint)})")
    return np.array(t_pose), np.array(poses), np.array(t_joint), np.array(joints)


def _video_model(mujoco):
    """The simulator's MJCF with a checker floor, a sky and a second light (looks only)."""
    spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
    spec.add_texture(name="video_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.55, 0.7, 0.9], rgb2=[0.1, 0.12, 0.18],
                     width=256, height=256)
    spec.add_texture(name="video_grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.62, 0.64, 0.66], rgb2=[0.48, 0.5, 0.53],
                     width=256, height=256)
    material = spec.add_material(name="video_floor", texrepeat=[8, 8], reflectance=0.1)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "video_grid"
    for geom in spec.geoms:
        if geom.name == "floor":
            geom.material = "video_floor"
            geom.rgba = [1, 1, 1, 1]
    spec.worldbody.add_light(pos=[2.0, -2.0, 3.0], dir=[-0.5, 0.5, -1.0], diffuse=[0.5, 0.5, 0.5])
    return spec.compile()


def render_video(bag: Path, out: Path, fps: float = 30.0, width: int = 640, height: int = 480,
                 progress=None) -> Path:
    """Write ``out`` (MP4) from ``bag``; returns the path.

    Raises:
        VideoError: missing topics, or MuJoCo cannot open an off-screen GL context.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio.v2 as imageio
    import mujoco

    t_pose, poses, t_joint, joints = _series(Path(bag))
    model = _video_model(mujoco)
    data = mujoco.MjData(model)
    qadr = np.array([model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)]
                     for n in JOINT_NAMES])
    try:
        renderer = mujoco.Renderer(model, height, width)
    except Exception as exc:  # no GL: EGL/OSMesa libraries missing
        raise VideoError(f"off-screen rendering unavailable (MUJOCO_GL={os.environ['MUJOCO_GL']}): {exc}") from exc
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = 2.8, 135.0, -12.0
    times = np.arange(max(t_pose[0], t_joint[0]), min(t_pose[-1], t_joint[-1]), 1.0 / fps)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(out, fps=fps, codec="libx264", quality=7, macro_block_size=8) as writer:
        for k, t in enumerate(times):
            i = min(np.searchsorted(t_pose, t), len(t_pose) - 1)
            j = min(np.searchsorted(t_joint, t), len(t_joint) - 1)
            data.qpos[:7] = poses[i]
            data.qpos[qadr] = joints[j]
            mujoco.mj_kinematics(model, data)
            camera.lookat[:] = (data.qpos[0], data.qpos[1], 0.75 * data.qpos[2])  # follow the pelvis
            renderer.update_scene(data, camera)
            writer.append_data(renderer.render())
            if progress is not None and k % int(fps) == 0:
                progress(k, len(times))
    renderer.close()
    return out
