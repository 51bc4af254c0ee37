"""The tuner's 3-D scene: ``robonova.preview``'s robot and overlays, replayed by the page.

The robot's meshes, the grid and the camera are set up once by ``robonova.preview.Preview``
into a ``SceneRecorder`` (``base``: meshcat commands, sent to the page once). For every new
walk the page gets (``walk``) the static overlays as meshcat commands (footprints, trails,
support polygons, the CoM and ZMP markers: drawn by ``Preview`` itself) and the walk as
arrays the page plays at the table's real time: each visual's placement per sample (what
Pinocchio's ``MeshcatVisualizer.display`` would send, 16 floats column-major), the CoM and
ZMP per sample, the support polygon shown at each sample. Building meshcat's own
``Animation`` takes a second for a 4-step walk; these arrays take milliseconds
(docs/tuner.md, "The scene").
"""

from __future__ import annotations

import base64

import numpy as np

from .. import optional
from ..preview import OVERLAYS, Preview, SceneRecorder, camera
from ..preview.recorder import meshcat_modules
from ..table import GaitTable


class _LoggingRecorder(SceneRecorder):
    """A ``SceneRecorder`` that also keeps the commands sent while ``log`` is a list."""

    def __init__(self):
        super().__init__()
        self.log: list[bytes] | None = None

    def send(self, command) -> None:
        if self.log is None:
            super().send(command)
        else:  # a walk's overlays: for the page only (``base`` leaves them out of the tree anyway)
            _, _, _, umsgpack = meshcat_modules()
            self.log.append(umsgpack.packb(command.lower()))


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


class Scene:
    """The robot and its overlays for the tuner's page (not thread-safe: one caller at a time)."""

    def __init__(self, robot_ff, overlays=OVERLAYS):
        pin = optional.load("pinocchio")

        self.robot = robot_ff
        self.recorder = _LoggingRecorder()
        self.preview = Preview(robot_ff, window=self.recorder, overlays=overlays)
        viz = self.preview.viz
        self._pin = pin
        self._model, self._data = viz.model, viz.model.createData()
        self._geom, self._geom_data = viz.visual_model, pin.GeometryData(viz.visual_model)
        self.paths = ["/meshcat/" + viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                      for g in viz.visual_model.geometryObjects]
        self._scaled = [(k, np.diag([*g.meshScale, 1.0])) for k, g in enumerate(viz.visual_model.geometryObjects)
                        if not np.allclose(g.meshScale, 1.0)]

    def base(self) -> list[str]:
        """The scene without a walk (meshes, grid, camera): meshcat commands, base64 msgpack."""
        return [_b64(c) for c in self.recorder.commands() if not _is_overlay(c)]

    def placements(self, table: GaitTable) -> np.ndarray:
        """(N, G, 16) float32: each visual's world placement per sample, column-major."""
        pin = self._pin
        out = np.empty((len(table), len(self.paths), 16), dtype=np.float32)
        for i in range(len(table)):
            pin.forwardKinematics(self._model, self._data, self.robot.q(table.joints[i], table.base[i], table.base_yaw[i]))
            pin.updateGeometryPlacements(self._model, self._data, self._geom, self._geom_data)
            m = np.stack([x.homogeneous for x in self._geom_data.oMg])  # (G, 4, 4)
            for g, s in self._scaled:
                m[g] = m[g] @ s
            out[i] = m.transpose(0, 2, 1).reshape(len(self.paths), 16)
        return out

    def walk(self, table: GaitTable) -> dict:
        """What the page needs to show and replay ``table`` (JSON-ready)."""
        p = self.preview
        show = set(p.overlays)
        log: list[bytes] = []
        self.recorder.log = log
        try:
            p.vis["/overlays"].delete()
            hulls, current = p.add_overlays(table)  # the preview's, as its animation draws them
        finally:
            self.recorder.log = None
        box = p.ground_box(table)
        return {
            "overlays": [_b64(c) for c in log],
            # the camera framed on this walk (the page applies it when the walk outgrows the view)
            "view": self.view_commands(box),
            "frame": [list(map(float, box.lo)), list(map(float, box.hi))],
            "sample_period": table.sample_period,
            "samples": len(table),
            "paths": self.paths,
            "placements": _b64(self.placements(table).tobytes()),
            "com": np.round(table.com, 6).tolist() if "com" in show else None,
            "zmp": np.round(table.zmp, 6).tolist() if "zmp" in show else None,
            "support": None if current is None else [int(k) for k in current],
            "polygons": len(hulls),
        }


    def view_commands(self, box) -> list[str]:
        """The commands that put the camera on ``camera.overview(box)`` (base64 msgpack)."""
        meshcat = optional.load("meshcat")


        rec = SceneRecorder()
        camera.apply(meshcat.Visualizer(window=rec), camera.overview(box), self.preview.tf)
        return [_b64(c) for c in rec.commands()]


def _is_overlay(packed: bytes) -> bool:
    _, _, _, umsgpack = meshcat_modules()
    return str(umsgpack.unpackb(packed).get("path", "")).startswith("/overlays")
