"""The simulated motion as the self-contained meshcat HTML page of ``robonova preview``.

The simulated robot (its free-floating base with its orientation) moves beside the planned
motion, drawn as a second, translucent robot, at the table's real time. Overlays: the
table's footprints and sole trails (``Preview.add_static_overlays``), the simulated CoP
(red) and the planned ZMP (purple). ``robonova.preview``'s ``Preview`` and
``SceneRecorder`` are reused as they are (composition, no edits).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..joints import NAMES as JOINT_NAMES

PLANNED_NODE = "planned"
FPS = 30.0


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
    return base, joints, zmp


def write(path, trace, table, robot_ff, title: str | None = None, from_time: float = -0.2,
          loop: bool = True) -> Path:
    """Write the page: the run (from table time ``from_time`` to its end) beside the plan."""
    from ..files import write_text

    rec, _ = scene(trace, table, robot_ff, from_time, loop)
    write_text(path, rec.html(title=title or f"robonova simulate: {Path(path).stem}"))
    return Path(path)


def scene(trace, table, robot_ff, from_time: float = -0.2, loop: bool = True):
    """The recorded scene (a ``SceneRecorder``) and its meshcat ``Animation``."""
    import pinocchio as pin
    from meshcat.animation import Animation
    from pinocchio.visualize import MeshcatVisualizer

    from .recorder import SceneRecorder
    from .scene import Preview

    rec = SceneRecorder()
    p = Preview(robot_ff, window=rec, overlays=("footprints", "trails"))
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
    base, joints, zmp = _planned_at(table, times)
    anim = Animation(default_framerate=FPS)
    sim_viewer, plan_viewer = p.viz.viewer, planned.viewer
    try:
        for f, i in enumerate(idx):
            qpos = trace.qpos[i]
            with anim.at_frame(p.vis, f) as frame:
                p.viz.viewer = frame
                p.viz.display(pin_configuration(robot_ff, trace.joints[i], qpos[0:3], qpos[3:7]))
                planned.viewer = frame
                planned.display(robot_ff.q(joints[f], base[f]))
                cop = trace.cop[i]
                visible = bool(np.all(np.isfinite(cop)))
                frame["/overlays/cop"].set_property("visible", "boolean", visible)
                if visible:
                    frame["/overlays/cop"].set_transform(tf.translation_matrix([cop[0], cop[1], 0.002]))
                frame["/overlays/zmp"].set_transform(tf.translation_matrix([zmp[f, 0], zmp[f, 1], 0.0015]))
    finally:
        p.viz.viewer, planned.viewer = sim_viewer, plan_viewer
    q0 = trace.qpos[idx[0]]
    p.viz.display(pin_configuration(robot_ff, trace.joints[idx[0]], q0[0:3], q0[3:7]))
    planned.display(robot_ff.q(joints[0], base[0]))
    p.vis.set_animation(anim, play=True, repetitions=1_000_000 if loop else 1)
    return rec, anim
