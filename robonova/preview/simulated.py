"""The simulated motion as the self-contained meshcat HTML page of ``robonova preview``.

The simulated robot (its free-floating base with its orientation) walks on the table's
footprints; the planned motion, drawn as a second, translucent blue robot, walks beside it
(``GHOST_OFFSET`` to its left, so the two never overlap), at the table's real time. Overlays:
the table's footprints and sole trails (``Preview.add_static_overlays``), the simulated CoP
(red) and the planned ZMP (purple, beside the ghost). The page has the preview's view menu
(``#view=side`` …, camera.py), a legend, the run's verdict, and the playback bar
(play/pause, time slider, the time: playback.py). ``robonova.preview``'s ``Preview`` and
``SceneRecorder`` are reused as they are (composition, no edits).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import optional
from ..files import write_text
from ..joints import NAMES as JOINT_NAMES
from . import camera, playback
from .camera import page_script
from .recorder import SceneRecorder
from .scene import Preview

PLANNED_NODE = "planned"
FPS = 30.0
GHOST_OFFSET = 0.22  # m, the planned robot's sideways (+y, the robot's left) distance from the simulated one
PANEL_STYLE = ("position: absolute; top: 26px; right: 8px; z-index: 10; max-width: 340px; font: 13px/1.4 sans-serif; "
               "color: #fff; background: rgba(0,0,0,0.55); padding: 6px 10px; border-radius: 4px")


def pin_configuration(robot_ff, joints, base_xyz, quat_wxyz) -> np.ndarray:
    """A Pinocchio free-flyer configuration from joints (JOINT_NAMES order), the base
    position and MuJoCo's (w, x, y, z) quaternion (``Robot.q`` only sets the identity)."""
    q = robot_ff.q(joints, base_xyz)
    w, x, y, z = np.asarray(quat_wxyz, dtype=float) / np.linalg.norm(quat_wxyz)
    q[..., 3:7] = (x, y, z, w)  # Pinocchio's order
    return q


def _planned_at(table, t):
    tt = table.t - table.t[0]
    base = np.column_stack([np.interp(t, tt, table.base[:, i]) for i in range(3)])
    joints = np.column_stack([np.interp(t, tt, table.joints[:, i]) for i in range(len(JOINT_NAMES))])
    zmp = np.column_stack([np.interp(t, tt, table.zmp[:, i]) for i in range(2)])
    return base, joints, zmp, np.interp(t, tt, table.base_yaw)


def verdict_line(result) -> tuple[str, bool]:
    """The run's verdict in words (as ``robonova simulate`` prints it) and whether it walked."""
    if result is None:
        return "", True
    head = "WALKED" if result.walked else "DID NOT WALK"
    figures = (f"feet {'flat' if result.feet_flat else 'NOT flat'}; {result.distance * 100:.1f} of "
               f"{result.planned_distance * 100:.1f} cm, peak tilt {np.degrees(result.peak_tilt):.1f}°")
    fell = f"; fell at t = {result.fall_time:.2f} s: {result.fall_cause}" if result.fell else ""
    return f"{head}: {figures}{fell}", bool(result.walked)


def panel(result=None) -> str:
    """The page's legend and verdict (HTML, over the viewer, top right)."""
    import html as h

    text, walked = verdict_line(result)
    colour = "#7ee787" if walked else "#ff7b72"
    verdict = (f'<div id="robonova-verdict" style="font-size: 16px; font-weight: 700; color: {colour}">'
               f"{h.escape(text)}</div>") if text else ""
    swatch = '<span style="display: inline-block; width: 10px; height: 10px; margin-right: 5px; background: {}"></span>'
    rows = [("#b8bdc7", "simulated robot (MuJoCo, as send streams the table)"),
            ("rgba(64,140,242,0.6)", f"planned motion, drawn {GHOST_OFFSET * 100:.0f} cm to its left"),
            ("#d32f2f", "simulated centre of pressure"), ("#6a1b9a", "planned ZMP (beside the plan)"),
            ("#2e7d32", "planned footprints"), ("#e65100", "left sole's planned path"), ("#1565c0", "right sole's planned path")]
    legend = "".join(f"<div>{swatch.format(c)}{h.escape(t)}</div>" for c, t in rows)
    return (f'<div id="robonova-panel" style="{PANEL_STYLE}">{verdict}<details open><summary style="cursor: pointer">'
            f'legend</summary><div id="robonova-legend">{legend}</div></details></div>')


def write(path, trace, table, robot_ff, title: str | None = None, from_time: float = -0.2,
          loop: bool = True, result=None, view: str = "front") -> Path:
    """Write the page: the run (from table time ``from_time`` to its end) beside the plan,
    opening on ``view`` (from ahead: the two robots side by side); ``result`` (the run's
    ``RunResult``): the verdict shown."""
    import base64


    rec, p, times, packed, _ = _scene(trace, table, robot_ff, from_time, loop, view)
    animations = {k: base64.b64encode(v).decode() for k, v in packed.items()}
    controls, script = page_script(view, p.view_commands(), animations)
    controls += panel(result) + playback.controls()
    script += playback.script(t0=float(times[0]))
    write_text(path, rec.html(title=title or f"robonova simulate: {Path(path).stem}", controls=controls, script=script))
    return Path(path)


def scene(trace, table, robot_ff, from_time: float = -0.2, loop: bool = True):
    """The recorded scene (a ``SceneRecorder``) and its meshcat ``Animation``."""
    rec, _, _, _, shown = _scene(trace, table, robot_ff, from_time, loop, "corner")
    return rec, shown


def _scene(trace, table, robot_ff, from_time, loop, view):
    pin = optional.load("pinocchio")
    Animation = optional.load("meshcat.animation").Animation
    MeshcatVisualizer = optional.load("pinocchio.visualize").MeshcatVisualizer


    rec = SceneRecorder()
    p = Preview(robot_ff, window=rec, overlays=("footprints", "trails"), view=view)
    p.add_static_overlays(table)
    visual = pin.buildGeomFromUrdf(robot_ff.model, str(robot_ff.urdf_path), pin.GeometryType.VISUAL)
    collision = pin.buildGeomFromUrdf(robot_ff.model, str(robot_ff.urdf_path), pin.GeometryType.COLLISION)
    planned = MeshcatVisualizer(robot_ff.model, collision, visual)
    planned.initViewer(viewer=p.vis)
    planned.loadViewerModel(rootNodeName=PLANNED_NODE, visual_color=[0.25, 0.55, 0.95, 0.3])
    g, tf = p.g, p.tf
    p.vis["/overlays/cop"].set_object(g.Sphere(0.005), g.MeshLambertMaterial(color=0xD32F2F))
    p.vis["/overlays/zmp"].set_object(g.Sphere(0.004), g.MeshLambertMaterial(color=0x6A1B9A))

    times = np.arange(max(from_time, trace.t[0]), trace.t[-1], 1.0 / FPS)
    idx = np.clip(np.searchsorted(trace.t, times), 0, len(trace.t) - 1)
    base, joints, zmp, yaw = _planned_at(table, times)
    beside = np.array([0.0, GHOST_OFFSET, 0.0])
    anim = Animation(default_framerate=FPS)
    sim_viewer, plan_viewer = p.viz.viewer, planned.viewer
    try:
        for f, i in enumerate(idx):
            qpos = trace.qpos[i]
            with anim.at_frame(p.vis, f) as frame:
                p.viz.viewer = frame
                p.viz.display(pin_configuration(robot_ff, trace.joints[i], qpos[0:3], qpos[3:7]))
                planned.viewer = frame
                planned.display(robot_ff.q(joints[f], base[f] + beside, yaw[f]))
                cop = trace.cop[i]
                visible = bool(np.all(np.isfinite(cop)))
                frame["/overlays/cop"].set_property("visible", "boolean", visible)
                if visible:
                    frame["/overlays/cop"].set_transform(tf.translation_matrix([cop[0], cop[1], 0.002]))
                frame["/overlays/zmp"].set_transform(tf.translation_matrix([zmp[f, 0], zmp[f, 1] + GHOST_OFFSET, 0.0015]))
    finally:
        p.viz.viewer, planned.viewer = sim_viewer, plan_viewer
    q0 = trace.qpos[idx[0]]
    p.viz.display(pin_configuration(robot_ff, trace.joints[idx[0]], q0[0:3], q0[3:7]))
    planned.display(robot_ff.q(joints[0], base[0] + beside, yaw[0]))
    # the front and top views frame both robots' ground (the footprints, and the same beside
    # them); the side and follow views look at the simulated robot, the plan behind it
    ground = p.ground_box(table)
    both_grounds = camera.Box.around([ground.lo, ground.hi, np.add(ground.lo, beside[:2]), np.add(ground.hi, beside[:2])])
    p.cameras = {v: camera.camera(v, both_grounds if v in ("front", "top") else ground, float(trace.qpos[idx[0], 0]))
                 for v in camera.VIEWS}
    camera.apply(p.vis, p.cameras[view], tf, p._robot)
    follow, look = Animation(default_framerate=FPS), p.cameras["follow"].target
    for f, i in enumerate(idx):
        with follow.at_frame(p.vis, f) as frame:
            camera.shift(frame, [trace.qpos[i, 0], look[1], look[2]], tf)
    both = Animation(clips={**anim.clips, **follow.clips}, default_framerate=FPS)
    repetitions = 1_000_000 if loop else 1
    packed = {k: p._packed(a, repetitions) for k, a in (("fixed", anim), ("follow", both))}
    shown = both if view == "follow" else anim
    p.vis.set_animation(shown, play=True, repetitions=repetitions)
    return rec, p, times, packed, shown
