"""Render an MP4 of a recorded run off-screen with MuJoCo (``MUJOCO_GL=egl``).

The robot's motion is rebuilt from the bag: the true pelvis pose (``/ground_truth/odom``)
and the joint encoders (``/joint_states``), sampled at the video frame rate, written into
``qpos`` of the same MJCF the simulator uses; a camera follows the pelvis from the side.
Overlaid when the bag has them: the planned footholds of the newest ``/planner/footsteps``
(flat boxes on the floor, blue left, red right), an arrow for each ``/sim/pushes`` push while it
acts (kept at least :data:`PUSH_SHOWN` s, fainter once over), and as text the sim time and the
``/behavior/status`` state.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from thor_wbc.robot import JOINT_NAMES, MODEL_PATH
from thor_wbc.ros.interfaces import PUSH_ARROW_M_PER_N
from thor_wbc.ros.bag import read_bag
from thor_wbc.ros.typestore import decode, stack_typestore
from thor_wbc.viz.walk_plots import Kinematics, footholds

PUSH_SHOWN = 0.5
"""A push arrow stays on screen at least this long [s] (a 0.1 s push would last 3 frames)."""
PUSH_VIDEO_M_PER_N, PUSH_MIN_LENGTH = 0.004, 0.5
"""Drawn push arrows: length per newton [m/N], at least this long [m] (to reach out of the robot)."""
FOOTHOLD_RGBA = {0: (0.15, 0.45, 0.95, 0.7), 1: (0.95, 0.25, 0.2, 0.7)}   # Footstep.SIDE_LEFT, SIDE_RIGHT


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


def _overlay_series(bag: Path) -> dict:
    """Behaviour state changes ``(t, text)``, footstep plans ``(t, footholds)`` and pushes
    ``(t, duration, body, tail, head, text)`` of a bag (each list empty when its topic is absent)."""
    store = stack_typestore()
    out: dict[str, list] = {"states": [], "plans": [], "pushes": []}
    topics = ("/behavior/status", "/planner/footsteps", "/sim/pushes")
    for m in read_bag(bag, topics).messages:
        if m.topic not in topics:   # read_bag reads every topic when the bag has none of these
            continue
        msg = decode(m.data, m.type, store)
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if m.topic == "/behavior/status":
            text = f"{msg.behavior}: {msg.state}" + (f"  (step {msg.step_index}/{msg.step_count})"
                                                     if msg.step_index else "")
            if not out["states"] or out["states"][-1][1] != text:
                out["states"].append((t, text))
        elif m.topic == "/planner/footsteps":
            out["plans"].append((t, footholds(msg)))
        elif len(msg.points) == 2:
            ends = [np.array([p.x, p.y, p.z]) for p in msg.points]
            out["pushes"].append((t, msg.lifetime.sec + msg.lifetime.nanosec * 1e-9, msg.ns, *ends, msg.text))
    out["plans"].sort(key=lambda p: p[0])
    return out


def _newest(series: list, t: float):
    """The last item of a time-sorted ``[(t, ...)]`` at or before ``t`` (None before the first)."""
    k = np.searchsorted([s[0] for s in series], t, side="right") - 1
    return series[k] if k >= 0 else None


def _add_geom(mujoco, scene, kind, size, pos, mat, rgba):
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, kind, np.asarray(size, float), np.asarray(pos, float), np.asarray(mat, float).ravel(),
                        np.asarray(rgba, np.float32))
    geom.emission = 0.4     # readable in the shade of the robot
    scene.ngeom += 1
    return geom


def _draw_scene(mujoco, model, data, scene, over: dict, t: float, half: np.ndarray, anchors: dict) -> list[str]:
    """Footholds and push arrows into ``scene`` (user geoms after ``update_scene``); returns push captions."""
    plan = _newest(over["plans"], t)
    for side, x, y, z, yaw in plan[1] if plan else ():
        c, s = np.cos(yaw), np.sin(yaw)
        _add_geom(mujoco, scene, mujoco.mjtGeom.mjGEOM_BOX, (*half, 0.003), (x, y, z + 0.003),
                  ((c, -s, 0), (s, c, 0), (0, 0, 1)), FOOTHOLD_RGBA[side])
    captions = []
    for k, (t0, duration, body, tail, head, _) in enumerate(over["pushes"]):
        if not t0 <= t <= t0 + max(duration, PUSH_SHOWN):
            continue
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if b > 0:   # the arrow moves with the body: its point fixed in the body frame from the first frame
            R = data.xmat[b].reshape(3, 3)
            local = anchors.setdefault(k, R.T @ (head - data.xpos[b]))
            shift = data.xpos[b] + R @ local - head
        else:
            shift = np.zeros(3)
        acting = t <= t0 + duration
        force = (head - tail) / PUSH_ARROW_M_PER_N
        size = np.linalg.norm(force)
        drawn = force / max(size, 1e-9) * max(PUSH_MIN_LENGTH, PUSH_VIDEO_M_PER_N * size)
        geom = _add_geom(mujoco, scene, mujoco.mjtGeom.mjGEOM_ARROW, (0.03, 0.03, 0.1), head, np.eye(3),
                         (1.0, 0.15, 0.05, 1.0 if acting else 0.35))
        if geom is not None:
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.03, head + shift - drawn, head + shift)
        along = ", ".join(f"{v + 0.0:+.2f}" for v in force / max(size, 1e-9))
        over_ = "" if acting else " (over)"
        captions.append(f"push on {body}: {size:.0f} N along ({along}) for {duration:.2f} s{over_}")
    return captions


@functools.lru_cache(maxsize=4)
def _font(size: int):
    from PIL import ImageFont
    try:
        return ImageFont.load_default(size=size)
    except TypeError:      # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def _caption(image: np.ndarray, lines: list[str]) -> np.ndarray:
    """``lines`` written at the top left of an RGB frame (white, black outline)."""
    from PIL import Image, ImageDraw

    img = Image.fromarray(image)
    draw = ImageDraw.Draw(img)
    size = max(12, image.shape[0] // 30)
    font = _font(size)
    for k, line in enumerate(lines):
        draw.text((8, 6 + k * (size + 4)), line, font=font, fill=(255, 255, 255), stroke_width=2,
                  stroke_fill=(0, 0, 0))
    return np.asarray(img)


def _video_model(mujoco, edit_spec=None):
    """The simulator's MJCF with a checker floor, a sky and a second light (looks only); ``edit_spec``
    adds the scene the run had (terrain, hand loads) before compiling."""
    spec = mujoco.MjSpec.from_file(str(MODEL_PATH))
    if edit_spec is not None:
        edit_spec(spec)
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
                 progress=None, origin: float | None = None, edit_spec=None) -> Path:
    """Write ``out`` (MP4) from ``bag``; returns the path.

    ``origin``: sim time [s] the caption's ``t`` counts from (default: only the sim time is shown).
    ``edit_spec``: called with the model spec before it is compiled, to draw the run's terrain and
    hand loads (``sim_bridge.core.scene_editor``); default: flat ground.

    Raises:
        VideoError: missing topics, or MuJoCo cannot open an off-screen GL context.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    import imageio.v2 as imageio
    import mujoco

    t_pose, poses, t_joint, joints = _series(Path(bag))
    over = _overlay_series(Path(bag))
    half = np.abs(Kinematics().corners[:, :2]).max(axis=0)    # sole half length and width [m]
    anchors: dict = {}
    model = _video_model(mujoco, edit_spec)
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
            pushes = _draw_scene(mujoco, model, data, renderer.scene, over, t, half, anchors)
            state = _newest(over["states"], t)
            clock = f"sim time {t:.2f} s" if origin is None else f"t = {t - origin:.2f} s   (sim time {t:.2f} s)"
            writer.append_data(_caption(renderer.render(), [clock, *([state[1]] if state else []), *pushes]))
            if progress is not None and k % int(fps) == 0:
                progress(k, len(times))
    renderer.close()
    return out
