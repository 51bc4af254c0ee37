"""The preview's camera views: each puts the camera where it says (recorded scene and page), the
follow view tracks the torso, the page's menu switches views, and a headless Chromium render of
the top view shows the ground overlays bigger than the corner view does."""

import base64
import re
import shutil
import subprocess

import numpy as np
import pytest
import umsgpack

from robonova import preview
from robonova import table as gait_table
from robonova.cli import main
from robonova.planners import params, plan
from robonova.preview import camera

CAM = camera.CAMERA


@pytest.fixture(scope="module")
def table():
    return plan.plan(params.load_preset("default").replace(steps=2))


def _commands(html: str):
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'atob\("([A-Za-z0-9+/=]+)"\)', html)]


def _pose(cmds):
    """(eye, target, fov) in the world as the commands leave meshcat's camera: the scene's roots
    translated by -target, the eye at the camera's position (y-up) from the origin."""
    shifts = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"
              and c["path"] in camera.SHIFTED}
    assert set(shifts) == set(camera.SHIFTED)
    t = [m[:3, 3] for m in shifts.values()]
    assert all(np.allclose(x, t[0]) for x in t) and all(np.allclose(m[:3, :3], np.eye(3)) for m in shifts.values())
    props = {c["property"]: c["value"] for c in cmds if c["type"] == "set_property" and c["path"] == CAM}
    x, y, z = props["position"]
    target = -t[0]
    return target + np.array([x, -z, y]), target, props["fov"]


@pytest.fixture(scope="module")
def pages(table, robot_ff, tmp_path_factory):
    d = tmp_path_factory.mktemp("views")
    return {v: preview.html(table, d / f"{v}.html", robot_ff, view=v).read_text() for v in preview.VIEWS}


def test_each_view_places_the_camera(pages, table, robot_ff):
    p = preview.Preview(robot_ff, window=preview.SceneRecorder())
    box = p.ground_box(table)
    cx, cy = box.center
    poses = {v: _pose(_commands(html)) for v, html in pages.items()}
    eye, target, fov = poses["corner"]  # meshcat's corner, as the preview always opened
    np.testing.assert_allclose(target, 0, atol=1e-12)
    np.testing.assert_allclose(eye, [0.45, -0.45, 0.3], atol=1e-12)
    assert fov == 75.0
    eye, target, fov = poses["side"]  # from the robot's right (-y), level with the torso, the walk's middle
    np.testing.assert_allclose(target, [cx, cy, camera.LOOK_HEIGHT], atol=1e-9)
    d = eye - target
    assert d[1] < -0.5 and abs(d[0]) < 1e-9 and 0 < d[2] < 0.3 * -d[1]
    eye, target, fov = poses["front"]  # from ahead (+x), beyond the walk's end
    d = eye - target
    assert d[0] > box.size[0] / 2 + 0.3 and abs(d[1]) < 1e-9 and 0 < d[2] < 0.3 * d[0]
    eye, target, fov = poses["top"]  # straight down on the ground plane's walk, framing its footprints
    np.testing.assert_allclose(target, [cx, cy, 0.0], atol=1e-9)
    d = eye - target
    assert d[2] == pytest.approx(camera.TOP_HEIGHT) and np.hypot(d[0], d[1]) < 0.002
    half_height = np.tan(np.radians(fov) / 2) * d[2]
    assert box.size[1] / 2 < half_height and box.size[0] / 2 < half_height * camera.ASPECT
    assert half_height < 0.3  # narrow: the walk (25 cm long) fills the page
    eye, target, fov = poses["follow"]  # starts at the torso, three-quarter from the front right
    np.testing.assert_allclose(target, [table.base[0, 0], cy, camera.LOOK_HEIGHT], atol=1e-9)
    d = eye - target
    assert d[0] > 0 and d[1] < 0 and d[2] > 0
    assert len({tuple(np.round(np.r_[e, t, f], 6)) for e, t, f in poses.values()}) == len(preview.VIEWS)


def test_top_view_shows_the_robot_translucent(pages):
    def opacity(html):
        return {c["value"][3] for c in _commands(html) if c["type"] == "set_property" and c["property"] == "color"
                and c["path"].startswith(f"/meshcat/{preview.ROBOT_NODE}/visuals/")}

    assert opacity(pages["top"]) == {camera.TOP_ROBOT_OPACITY} and opacity(pages["side"]) == {1.0}


def _clips(html):
    (anim,) = [c for c in _commands(html) if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def test_follow_view_tracks_the_torso(pages, table):
    clips = _clips(pages["follow"])
    for node in camera.SHIFTED:
        (track,) = [t for t in clips[node]["tracks"] if t["name"] == ".position"]
        frames = [k["time"] for k in track["keys"]]
        values = np.array([k["value"] for k in track["keys"]])
        assert frames == list(range(len(table)))
        # the scene moves by -torso x under a camera that looks at the origin: the torso stays put
        np.testing.assert_allclose(values[:, 0], -table.base[:, 0], atol=1e-6)
        assert np.ptp(values[:, 1]) == 0 and np.ptp(values[:, 2]) == 0
    assert np.ptp(table.base[:, 0]) > 0.05  # it did walk
    for view in ("corner", "side", "front", "top"):  # the fixed views do not move
        assert not set(camera.SHIFTED) & set(_clips(pages[view]))


def test_page_menu_offers_every_view_with_its_commands(pages):
    for view, html in pages.items():
        assert re.search(rf'<option value="{view}"[^>]* selected>', html)
        assert all(f'<option value="{v}"' in html for v in preview.VIEWS)
        views = re.search(r"const robonovaViews = (\{.*?\});\n", html)
        import json

        cmds = {v: [umsgpack.unpackb(base64.b64decode(b)) for b in bs] for v, bs in json.loads(views.group(1)).items()}
        assert set(cmds) == set(preview.VIEWS)
        # the menu's commands for the page's own view are the ones it opened with
        assert np.allclose(np.r_[_pose(cmds[view])[:2]].ravel(), np.r_[_pose(_commands(html))[:2]].ravel())
        anims = json.loads(re.search(r"const robonovaAnimations = (\{.*?\});\n", html).group(1))
        assert set(anims) == {"fixed", "follow"}
        follow = {a["path"] for a in umsgpack.unpackb(base64.b64decode(anims["follow"]))["animations"]}
        fixed = {a["path"] for a in umsgpack.unpackb(base64.b64decode(anims["fixed"]))["animations"]}
        assert follow - fixed == set(camera.SHIFTED)


def test_cli_view_flag_for_the_page_and_the_live_viewer(tmp_path, table, capsys, monkeypatch):
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    assert main(["preview", str(path), "--html", str(tmp_path / "top.html"), "--view", "top"]) == 0
    assert re.search(r'<option value="top"[^>]* selected>', (tmp_path / "top.html").read_text())
    seen = []
    real = preview.Preview

    class Spy(real):
        def __init__(self, *a, **k):
            seen.append(k.get("view"))
            super().__init__(*a, **k)

    monkeypatch.setattr(preview, "Preview", Spy)
    assert main(["preview", str(path), "--view", "follow", "--serve-for", "0.2"]) == 0
    assert seen == ["follow"] and "open http://127.0.0.1:" in capsys.readouterr().out
    assert main(["preview", str(path), "--view", "back"]) == 2
    assert "invalid choice: 'back'" in capsys.readouterr().err


def test_pose_has_views_too(robot_ff, tmp_path):
    page = preview.html(None, tmp_path / "pose.html", robot_ff, pose=np.zeros(18), view="front").read_text()
    eye, target, _ = _pose(_commands(page))
    assert eye[0] > target[0] + 0.3 and abs(target[0]) < 0.05


CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def _overlay_pixels(shot) -> int:
    """Pixels of the overlays' colours: warm (support yellow, trail orange, CoM red), green
    (footprints) or purple (ZMP); the background, the grid and the robot are blue or grey."""
    import matplotlib.image

    img = matplotlib.image.imread(shot)[..., :3].astype(float)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    m = (r - b > 0.12) | (g - np.maximum(r, b) > 0.08) | ((r - g > 0.12) & (b - g > 0.12))
    m[:40, :] = False  # the view menu and meshcat's controls bar
    return int(m.sum())


def _render(page, shot, profile):
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                    "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
                    "--disable-sync", "--no-first-run", f"--user-data-dir={profile}", "--virtual-time-budget=4000",
                    "--window-size=900,600", f"--screenshot={shot}", page], check=True, timeout=180, capture_output=True)
    return _overlay_pixels(shot)


def test_top_view_renders_the_overlays_bigger_than_the_corner_view(tmp_path, table):
    """Rendered (the walk played at 100x, once: its last frame), each page once with its
    overlays and once without, so that only the overlays are counted (the axes, the grid and
    the robot count the same in both)."""
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    count = {}
    for view in ("top", "corner"):
        for hide in ((), preview.OVERLAYS):
            name = f"{view}{'-bare' if hide else ''}"
            args = ["preview", str(path), "--html", str(tmp_path / f"{name}.html"), "--view", view, "--speed", "100",
                    "--once"] + [x for o in hide for x in ("--hide", o)]
            assert main(args) == 0
            count[name] = _render((tmp_path / f"{name}.html").as_uri(), tmp_path / f"{name}.png", tmp_path / name)
    top, corner = count["top"] - count["top-bare"], count["corner"] - count["corner-bare"]
    assert corner > 100, count  # the corner view shows them, small
    assert top > 2.5 * corner, count
    # the page's menu: the corner page opened on #view=top shows what the top page shows
    menu = _render((tmp_path / "corner.html").as_uri() + "#view=top", tmp_path / "menu.png", tmp_path / "menu")
    assert menu == pytest.approx(count["top"], rel=0.15), (menu, count)
