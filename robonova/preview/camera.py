"""The preview's camera views: corner, side, front, top and follow.

meshcat's camera (0.3.x) sits at ``/Cameras/default/rotated/<object>`` (a y-up frame: world
(x, y, z) is (x, z, -y) there) and its orbit controls always look at the **world origin**:
moving ``/Cameras/default`` moves the eye, not the point it looks at, and this viewer has no
``set_target``. So a view puts the point to look at at the origin instead: the scene's roots
(``SHIFTED``: the robot, the overlays, the grid and the axes) are translated by −target, and the eye is
placed relative to it with the camera's ``position`` (and ``fov``) properties. The follow view
animates that translation with the torso, so the camera keeps the robot in frame while the
ground, the footprints and the grid pass under it; dragging the mouse orbits around the target.

Each view frames the ground area of the walk (``Box``: its footprints) for a window of
``ASPECT`` (width / height; a 1200 × 800 page) and the robot's height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PreviewError

VIEWS = ("corner", "side", "front", "top", "follow")
DEFAULT_VIEW = "corner"
#: what each view shows, for the flag's help and the page's menu
DESCRIPTIONS = {
    "corner": "meshcat's three-quarter view from the front right, looking at the start",
    "side": "from the robot's right, the whole walk in frame",
    "front": "from ahead, the robot walking towards the camera",
    "top": "from above: the ground plane with the footprints, support polygons and the ZMP trail",
    "follow": "three-quarter view that travels with the torso",
}
#: the scene's roots a view translates by −target (meshcat's orbit controls look at the origin)
SHIFTED = ("/meshcat", "/overlays", "/Grid", "/Axes")
CAMERA = "/Cameras/default/rotated/<object>"
ASPECT = 1.5  # the page's width / height the views are framed for
ROBOT_HEIGHT = 0.34  # m, the robot standing, with a little headroom
LOOK_HEIGHT = 0.15  # m, the side, front and follow views look at the torso's height
FOV = 35.0  # degrees, vertical, of the side, front and follow views
ELEVATION = math.radians(12)  # the side and front views look slightly down: the ground shows
TOP_HEIGHT = 3.0  # m, the top view's eye above the ground: far, narrow, nearly a plan (the head
#: 30 cm up looks 11 % bigger than the ground, not 50 % as from 0.9 m)
TOP_ROBOT_OPACITY = 0.35  # the robot seen from above: the overlays under it show through
MARGIN = 0.06  # m, ground around the footprints in the top view


@dataclass(frozen=True)
class Box:
    """The ground area to frame (m, world): the walk's footprints, or a pose's soles."""

    lo: tuple[float, float]
    hi: tuple[float, float]

    @classmethod
    def around(cls, points) -> Box:
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return cls(tuple(p.min(axis=0)), tuple(p.max(axis=0)))

    @property
    def center(self) -> np.ndarray:
        return (np.asarray(self.lo) + np.asarray(self.hi)) / 2

    @property
    def size(self) -> np.ndarray:
        return np.asarray(self.hi) - np.asarray(self.lo)


@dataclass(frozen=True)
class Camera:
    """A view: the eye and the point it looks at (world, m), and the vertical field of view."""

    eye: np.ndarray
    target: np.ndarray
    fov: float  # degrees
    robot_opacity: float = 1.0


def _distance(width: float, height: float, fov: float) -> float:
    """How far a camera of ``fov`` must be to show ``width`` × ``height`` (m) at ``ASPECT``."""
    t = math.tan(math.radians(fov) / 2)
    return max(height / 2 / t, width / 2 / (ASPECT * t))


def camera(view: str, box: Box, torso_x: float | None = None) -> Camera:
    """The camera of ``view`` for a walk on ``box``; ``torso_x``: where the follow view starts."""

    c, (wx, wy) = box.center, box.size
    look = np.array([c[0], c[1], LOOK_HEIGHT])
    up, down = math.sin(ELEVATION), math.cos(ELEVATION)
    if view == "corner":  # meshcat's usual corner, as this preview always opened
        return Camera(np.array([0.45, -0.45, 0.3]), np.zeros(3), 75.0)
    if view == "side":
        d = _distance(wx + 0.16, ROBOT_HEIGHT + 0.06, FOV)
        return Camera(look + d * np.array([0.0, -down, up]), look, FOV)
    if view == "front":
        d = max(_distance(wy + 0.2, ROBOT_HEIGHT + 0.12, FOV), wx / 2 + 0.45)
        return Camera(look + d * np.array([down, 0.0, up]), look, FOV)
    if view == "top":
        ground = np.array([c[0], c[1], 0.0])
        half = max((wy + 2 * MARGIN) / 2, (wx + 2 * MARGIN) / 2 / ASPECT)
        fov = math.degrees(2 * math.atan(half / TOP_HEIGHT))
        # a millimetre towards -y: looking straight down is degenerate for the orbit controls;
        # this keeps +x to the right and +y up, as the plot's ground panel
        return Camera(ground + np.array([0.0, -0.001, TOP_HEIGHT]), ground, fov, TOP_ROBOT_OPACITY)
    if view == "follow":
        target = np.array([c[0] if torso_x is None else torso_x, c[1], LOOK_HEIGHT])
        direction = np.array([0.55, -0.75, 0.35])
        d = 1.15 * _distance(0.0, ROBOT_HEIGHT + 0.06, FOV)
        return Camera(target + d * direction / np.linalg.norm(direction), target, FOV)
    raise PreviewError(f"unknown view {view!r}; views: {', '.join(VIEWS)}")


def overview(box: Box, aspect: float = 1.3) -> Camera:
    """The tuner's view: three-quarter from the front right (as the corner view), looking at the
    middle of the walk on ``box`` at the torso's height, as near as it can be while every corner
    of the walk's room (``box`` with a margin, from the ground to the robot's height) stays in a
    window of ``aspect`` (narrower than ``ASPECT``: the tuner's 3-D box) with 5 % to spare."""
    c = box.center
    look = np.array([c[0], c[1], LOOK_HEIGHT * 0.8])
    back = np.array([0.55, -0.75, 0.35])
    back /= np.linalg.norm(back)
    right = np.cross([0.0, 0.0, 1.0], back)
    right /= np.linalg.norm(right)
    up = np.cross(back, right)
    (x0, y0), (x1, y1) = np.asarray(box.lo) - 0.06, np.asarray(box.hi) + 0.06
    room = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (0.0, ROBOT_HEIGHT)]) - look
    tv = 0.95 * math.tan(math.radians(FOV) / 2)
    th = tv * aspect
    # a corner at depth (d - p·back) must have |p·right| <= th (d - p·back) and |p·up| <= tv (d - p·back)
    depth = room @ back
    d = float(np.max(np.concatenate([np.abs(room @ right) / th, np.abs(room @ up) / tv]) + np.tile(depth, 2)))
    return Camera(look + d * back, look, FOV)


def y_up(v) -> list[float]:
    """World (z up) -> meshcat's camera frame (y up)."""
    return [float(v[0]), float(v[2]), float(-v[1])]


def shift(vis, target, tf) -> None:
    """Put ``target`` at the origin, where meshcat's camera looks (``vis``: a visualizer or an
    animation frame)."""
    for node in SHIFTED:
        vis[node].set_transform(tf.translation_matrix(-np.asarray(target, dtype=float)))


def apply(vis, cam: Camera, tf, robot: tuple[list[str], tuple] | None = None) -> None:
    """Set a visualizer's camera to ``cam``; ``robot``: (its meshes' nodes, its RGB), drawn
    with the view's opacity. (Each mesh's own ``<object>`` node: a property of a parent node
    would be replayed, by meshcat's server or the recorded page, before the meshes exist.)"""
    shift(vis, cam.target, tf)
    vis[CAMERA].set_property("position", y_up(cam.eye - cam.target))
    vis[CAMERA].set_property("fov", float(cam.fov))
    if robot is not None:
        nodes, rgb = robot
        for node in nodes:
            vis[f"{node}/<object>"].set_property("color", [*map(float, rgb), float(cam.robot_opacity)])


def page_script(view: str, views: dict[str, list[str]], animations: dict[str, str] | None) -> tuple[str, str]:
    """The HTML page's view menu and its script: ``views`` maps each view to its commands
    (base64 msgpack), ``animations`` the walk's animation with and without the follow view's
    tracks ("follow", "fixed"). Switching between the two reloads the animation where it was."""
    import json

    options = "".join(f'<option value="{v}" title="{DESCRIPTIONS[v]}"{" selected" if v == view else ""}>{v}</option>'
                      for v in VIEWS)
    html = ('<div id="robonova-views" style="position: absolute; top: 8px; left: 8px; z-index: 10; '
            'font: 13px sans-serif; color: #fff; background: rgba(0,0,0,0.45); padding: 4px 6px; border-radius: 4px">'
            f'<label>view <select id="robonova-view">{options}</select></label></div>')
    script = f"""
const robonovaViews = {json.dumps(views)};
const robonovaAnimations = {json.dumps(animations or {})};
let robonovaView = {json.dumps(view)};
function robonovaSend(b64) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(b64), ch => ch.charCodeAt(0)));
}}
function robonovaSetView(v) {{
  if (!(v in robonovaViews)) return;
  const follow = v === "follow";
  if (robonovaAnimations.follow && follow !== (robonovaView === "follow")) {{
    const playing = viewer.animator.playing;  // the follow view's tracks come and go with their animation
    const t = viewer.animator.actions.reduce((m, x) => Math.max(m, x.time), 0);
    robonovaSend(follow ? robonovaAnimations.follow : robonovaAnimations.fixed);
    viewer.animator.seek(t);
    if (!playing) viewer.animator.pause();  // a paused walk stays paused, where it was
  }}
  robonovaViews[v].forEach(robonovaSend);
  robonovaView = v;
  document.getElementById("robonova-view").value = v;
}}
document.getElementById("robonova-view").addEventListener("change", e => robonovaSetView(e.target.value));
const robonovaHash = location.hash.replace(/^#(view=)?/, "");
if (robonovaHash in robonovaViews && robonovaHash !== robonovaView) robonovaSetView(robonovaHash);
"""
    return html, script
