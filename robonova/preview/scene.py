"""The robot and its overlays in a meshcat scene: a live viewer or a ``SceneRecorder``.

The robot is ``models/robonova.urdf`` through Pinocchio's ``MeshcatVisualizer``, placed by
the table's base and joint columns (world frame) at the table's real time. Overlays live
under ``/overlays/<name>`` so each can be switched off in the viewer's controls (or left
out with ``overlays=``): ``com`` (the CoM and its ground projection), ``zmp`` (the ZMP and its
trail), ``support`` (the current support polygon, outlined and filled), ``footprints`` (every
sole rectangle of the walk) and ``trails`` (the soles' paths). The lines and markers are drawn
over the robot (no depth test): the ZMP under a foot stays visible. The camera is one of
``camera.VIEWS`` (``view=``).
"""

from __future__ import annotations

import numpy as np

from .. import optional
from ..dynamics.support import corners as support_corners
from ..dynamics.support import distinct_polygons
from ..errors import PreviewError
from ..table import GaitTable
from . import camera
from .recorder import SceneRecorder, meshcat_modules

OVERLAYS = ("com", "zmp", "support", "footprints", "trails")
ROBOT_NODE = "robonova"
ROBOT_RGB = (0.72, 0.74, 0.78)


class Preview:
    """The robot and its overlays in a meshcat scene (a live viewer or a ``SceneRecorder``)."""

    def __init__(self, robot_ff, window=None, overlays=OVERLAYS, view: str = camera.DEFAULT_VIEW):
        pin = optional.load("pinocchio")
        MeshcatVisualizer = optional.load("pinocchio.visualize").MeshcatVisualizer

        meshcat, self.g, self.tf, _ = meshcat_modules()
        unknown = set(overlays) - set(OVERLAYS)
        if unknown:
            raise PreviewError(f"unknown overlay {sorted(unknown)[0]!r}; overlays: {', '.join(OVERLAYS)}")
        self.overlays = tuple(overlays)
        if view not in camera.VIEWS:
            raise PreviewError(f"unknown view {view!r}; views: {', '.join(camera.VIEWS)}")
        self.view = view
        self.cameras: dict[str, camera.Camera] = {}  # every view of the content shown, once shown
        self.animations: dict[str, bytes] = {}  # the set_animation command without/with the follow tracks
        self.robot = robot_ff
        try:
            self.vis = meshcat.Visualizer(window=window) if window is not None else meshcat.Visualizer()
        except Exception as e:  # zmq/tornado failures of the live server
            raise PreviewError(f"cannot start the meshcat server: {e}") from e
        visual = pin.buildGeomFromUrdf(robot_ff.model, str(robot_ff.urdf_path), pin.GeometryType.VISUAL)
        collision = pin.buildGeomFromUrdf(robot_ff.model, str(robot_ff.urdf_path), pin.GeometryType.COLLISION)
        self.viz = MeshcatVisualizer(robot_ff.model, collision, visual)
        self.viz.initViewer(viewer=self.vis)
        self.viz.loadViewerModel(rootNodeName=ROBOT_NODE, visual_color=[*ROBOT_RGB, 1.0])
        self.vis["/Grid"].set_property("visible", True)
        camera.apply(self.vis, camera.camera(camera.DEFAULT_VIEW, camera.Box((0, 0), (0, 0))), self.tf)

    @property
    def url(self) -> str | None:
        return getattr(self.vis.window, "web_url", None)

    # --- overlays -------------------------------------------------------------------------

    def _line(self, path, points, color, loop=True, width=2):
        g = self.g
        geom = g.PointsGeometry(np.asarray(points, dtype=np.float32).T)
        mat = g.LineBasicMaterial(color=color, linewidth=width, transparent=True, depthTest=False)  # over the robot
        self.vis[path].set_object(g.LineLoop(geom, mat) if loop else g.Line(geom, mat))

    def _marker(self, path, radius, color):
        self.vis[path].set_object(self.g.Sphere(radius),
                                  self.g.MeshLambertMaterial(color=color, transparent=True, depthTest=False))

    def _fill(self, path, polygon, z, color, opacity=0.35):
        """A convex polygon (k, 2), filled (a fan of triangles), just above the ground."""
        g = self.g
        k = len(polygon)
        vertices = np.column_stack([polygon, np.full(k, z)]).astype(np.float32)
        faces = np.array([[0, i, i + 1] for i in range(1, k - 1)], dtype=np.uint32)
        mat = g.MeshBasicMaterial(color=color, opacity=opacity, transparent=True, side=2)  # DoubleSide
        self.vis[path].set_object(g.TriangularMeshGeometry(vertices, faces), mat)

    # --- the camera -----------------------------------------------------------------------

    def _frame_views(self, box: camera.Box, torso_x: float) -> None:
        self.cameras = {v: camera.camera(v, box, torso_x) for v in camera.VIEWS}
        camera.apply(self.vis, self.cameras[self.view], self.tf, self._robot)

    @property
    def _robot(self) -> tuple[list[str], tuple]:
        """The robot's meshes (their meshcat paths) and colour."""
        pin = optional.load("pinocchio")

        nodes = [self.viz.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in self.viz.visual_model.geometryObjects]
        return nodes, ROBOT_RGB

    def view_commands(self) -> dict[str, list[str]]:
        """Each view's camera commands (base64 msgpack), for the page's view menu."""
        import base64

        meshcat = optional.load("meshcat")


        out = {}
        for v, cam in self.cameras.items():
            rec = SceneRecorder()
            camera.apply(meshcat.Visualizer(window=rec), cam, self.tf, self._robot)
            out[v] = [base64.b64encode(c).decode() for c in rec.commands()]
        return out

    def footprints(self, table: GaitTable) -> dict[str, np.ndarray]:
        """Each side's distinct sole placements on the ground (k, 3): x, y (m) and yaw (rad),
        where a sole rests (not while it slides in a turning step's scissor)."""
        out = {}
        for side, sole in (("left", table.l_sole), ("right", table.r_sole)):
            placed = np.round(np.column_stack([sole[:, :2], table.base_yaw]), 6)
            still = np.zeros(len(sole), dtype=bool)
            same = np.all(placed[1:] == placed[:-1], axis=1)
            still[1:] |= same
            still[:-1] |= same
            rest = (sole[:, 2] == 0) & (still | (len(sole) == 1))
            out[side] = np.unique(placed[rest], axis=0)
        return out

    def ground_box(self, table: GaitTable) -> camera.Box:
        """The walk's ground area: every footprint's rectangle."""
        corners = [support_corners(xy[:, :2], self.robot.sole_rectangle(side), xy[:, 2])
                   for side, xy in self.footprints(table).items() if len(xy)]
        return camera.Box.around(np.concatenate([c.reshape(-1, 2) for c in corners] + [table.zmp]))

    def add_overlays(self, table: GaitTable):
        """The static overlays and the objects the animation moves (CoM and ZMP markers, one
        support polygon per support phase): (the polygons, the polygon of each sample, or None
        without the support overlay)."""
        self.add_static_overlays(table)
        show = set(self.overlays)
        if "com" in show:
            self._marker("/overlays/com/point", 0.006, 0xD32F2F)
            self._marker("/overlays/com/ground", 0.004, 0xD32F2F)
        if "zmp" in show:
            self._marker("/overlays/zmp/point", 0.005, 0x6A1B9A)
        hulls, current = self._support_polygons(table) if "support" in show else ([], None)
        for k, h in enumerate(hulls):
            self._line(f"/overlays/support/polygon_{k}", np.column_stack([h, np.full(len(h), 0.002)]), 0xF9A825, width=3)
            self._fill(f"/overlays/support/polygon_{k}/fill", h, 0.0005, 0xF9A825)
        return hulls, current

    def add_static_overlays(self, table: GaitTable):
        z = 0.001  # just above the ground
        if "zmp" in self.overlays:
            self._line("/overlays/zmp/trail", np.column_stack([table.zmp, np.full(len(table), 0.0015)]), 0x6A1B9A,
                       loop=False)
        if "footprints" in self.overlays:
            rects = self.robot.sole_rectangle("left"), self.robot.sole_rectangle("right")
            for (side, placed), rect in zip(self.footprints(table).items(), rects):
                for k, corners in enumerate(support_corners(placed[:, :2], rect, placed[:, 2])):
                    self._line(f"/overlays/footprints/{side}_{k}", np.column_stack([corners, np.full(4, z)]), 0x2E7D32)
        if "trails" in self.overlays:
            for side, sole, color in (("left", table.l_sole, 0xE65100), ("right", table.r_sole, 0x1565C0)):
                self._line(f"/overlays/trails/{side}", sole + [0, 0, z], color, loop=False)

    def _support_polygons(self, table):
        """Distinct support polygons (hull vertices) and, per sample, which one is current."""

        hulls, _, index = distinct_polygons(table.phase, table.l_sole[:, :2], table.r_sole[:, :2],
                                            self.robot.sole_rectangle("left"), self.robot.sole_rectangle("right"),
                                            table.base_yaw)
        return hulls, index

    # --- content --------------------------------------------------------------------------

    def show_pose(self, joints, base=None):
        """A static pose; the torso placed so that the lower sole rests on the ground."""
        joints = np.asarray(joints, dtype=float)
        if base is None:
            soles = [self.robot.frame_placement(joints, f, [0, 0, 0])[2, 3] for f in ("l_sole", "r_sole")]
            base = np.array([0.0, 0.0, -min(soles)])
        self.viz.display(self.robot.q(joints, base))
        corners = [self.robot.sole_rectangle(side) + self.robot.frame_placement(joints, f"{side[0]}_sole", base)[:2, 3]
                   for side in ("left", "right")]
        self._frame_views(camera.Box.around(corners), float(base[0]))
        if "com" in self.overlays:
            com = self.robot.com(joints, base)
            self._marker("/overlays/com/point", 0.006, 0xD32F2F)
            self._marker("/overlays/com/ground", 0.004, 0xD32F2F)
            self.vis["/overlays/com/point"].set_transform(self.tf.translation_matrix(com))
            self.vis["/overlays/com/ground"].set_transform(self.tf.translation_matrix([com[0], com[1], 0.001]))

    def animate(self, table: GaitTable, speed: float = 1.0, loop: bool = True):
        """Load the whole table as a meshcat animation: one frame per sample, real time."""
        Animation = optional.load("meshcat.animation").Animation

        if not speed > 0:
            raise PreviewError(f"speed must be > 0, not {speed}")
        fps = speed / table.sample_period
        anim = Animation(default_framerate=fps)
        show = set(self.overlays)
        hulls, current = self.add_overlays(table)
        viewer = self.viz.viewer
        try:
            for i in range(len(table)):
                with anim.at_frame(self.vis, i) as frame:
                    self.viz.viewer = frame  # Pinocchio writes its placements into the frame
                    self.viz.display(self.robot.q(table.joints[i], table.base[i], table.base_yaw[i]))
                    c, zmp = table.com[i], table.zmp[i]
                    if "com" in show:
                        frame["/overlays/com/point"].set_transform(self.tf.translation_matrix(c))
                        frame["/overlays/com/ground"].set_transform(self.tf.translation_matrix([c[0], c[1], 0.001]))
                    if "zmp" in show:
                        frame["/overlays/zmp/point"].set_transform(self.tf.translation_matrix([zmp[0], zmp[1], 0.001]))
                    if current is not None and (i == 0 or current[i] != current[i - 1]):
                        for k in range(len(hulls)):
                            frame[f"/overlays/support/polygon_{k}"].set_property("visible", "boolean", bool(k == current[i]))
        finally:
            self.viz.viewer = viewer
        self.viz.display(self.robot.q(table.joints[0], table.base[0], table.base_yaw[0]))
        self._frame_views(self.ground_box(table), float(table.base[0, 0]))
        # the follow view: the scene moves under the camera with the torso (camera.py: meshcat's
        # camera looks at the origin); its own clips, so the page can switch them off
        follow, look = Animation(default_framerate=fps), self.cameras["follow"].target
        for i in range(len(table)):
            with follow.at_frame(self.vis, i) as frame:
                camera.shift(frame, [table.base[i, 0], look[1], look[2]], self.tf)
        both = Animation(clips={**anim.clips, **follow.clips}, default_framerate=fps)
        repetitions = 1_000_000 if loop else 1
        self.animations = {k: self._packed(a, repetitions) for k, a in (("fixed", anim), ("follow", both))}
        shown = both if self.view == "follow" else anim
        self.vis.set_animation(shown, play=True, repetitions=repetitions)
        return shown

    @staticmethod
    def _packed(anim, repetitions: int) -> bytes:
        umsgpack = optional.load("umsgpack")
        SetAnimation = optional.load("meshcat.commands").SetAnimation

        return umsgpack.packb(SetAnimation(anim, play=True, repetitions=repetitions).lower())
