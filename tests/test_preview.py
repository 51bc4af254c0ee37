"""Preview: the animation's frames are the FK placements; the HTML is offline and complete."""

import base64
import re
import shutil
import subprocess

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from robonova import preview
from robonova import table as gait_table
from robonova.cli import main
from robonova.planners import params, plan


@pytest.fixture(scope="module")
def table():
    return plan.plan(params.load_preset("default").replace(steps=1))


@pytest.fixture(scope="module")
def recorded(table, robot_ff):
    rec = preview.SceneRecorder()
    p = preview.Preview(robot_ff, window=rec)
    anim = p.animate(table)
    return rec, p, anim


def _commands(html: str):
    return [umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'atob\("([A-Za-z0-9+/=]+)"\)', html)]


def test_animation_has_one_frame_per_sample_with_fk_placements(recorded, table, robot_ff):
    rec, p, anim = recorded
    model, data = robot_ff.model, robot_ff.model.createData()
    visual = p.viz.visual_model
    vdata = pin.GeometryData(visual)
    clips = {str(path.lower()): clip for path, clip in anim.clips.items()}
    for name in ("l_foot_0", "r_thigh_0", "torso_0"):
        clip = clips[f"/meshcat/{preview.ROBOT_NODE}/visuals/{name}"]
        keys = clip.tracks["position"]
        assert len(keys.frames) == len(table) and keys.frames == list(range(len(table)))
        gid = visual.getGeometryId(name)
        for i in (0, len(table) // 3, len(table) - 1):
            q = robot_ff.q(table.joints[i], table.base[i])
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, visual, vdata)
            np.testing.assert_allclose(keys.values[i], vdata.oMg[gid].translation, atol=1e-9)
    assert clip.fps == pytest.approx(1 / table.sample_period)
    com = clips["/overlays/com/point"].tracks["position"]
    np.testing.assert_allclose(np.array(com.values), table.com, atol=1e-9)
    zmp = clips["/overlays/zmp/point"].tracks["position"]
    np.testing.assert_allclose(np.array(zmp.values)[:, :2], table.zmp, atol=1e-9)


def test_support_polygon_visibility_follows_phase(recorded, table):
    rec, p, anim = recorded
    clips = {str(path.lower()): clip for path, clip in anim.clips.items()}
    polys = [k for k in clips if k.startswith("/overlays/support/polygon_")]
    assert len(polys) >= 5  # start double, single, double ... for a one-step walk
    # exactly one polygon is visible at every keyframe time
    times = sorted({f for k in polys for f in clips[k].tracks["visible"].frames})
    for f in times:
        visible = [clips[k].tracks["visible"].values[clips[k].tracks["visible"].frames.index(f)] for k in polys]
        assert sum(visible) == 1


def test_html_is_self_contained_and_carries_overlays(tmp_path, table, robot_ff):
    out = preview.html(table, tmp_path / "walk.html", robot_ff)
    text = out.read_text()
    assert "<script src" not in text and "<link" not in text
    assert not [u for u in re.findall(r"https?://[^\s\"')]+", text) if "www.w3.org" not in u]
    paths = {c.get("path") for c in _commands(text)}
    for name in ("/overlays/com/point", "/overlays/com/ground", "/overlays/zmp/point", "/overlays/trails/left",
                 "/overlays/support/polygon_0", "/overlays/footprints/left_0", f"/meshcat/{preview.ROBOT_NODE}/visuals/l_foot_0"):
        assert name in paths, name
    anims = [c for c in _commands(text) if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["options"]["play"] is True


def test_hidden_overlays_are_left_out(tmp_path, table, robot_ff):
    out = preview.html(table, tmp_path / "w.html", robot_ff, overlays=("com",))
    paths = {c.get("path") for c in _commands(out.read_text())}
    assert "/overlays/com/point" in paths and not any(p and p.startswith("/overlays/zmp") for p in paths)


def test_cli_html_and_pose(tmp_path, table, capsys):
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    assert main(["preview", str(path), "--html", str(tmp_path / "walk.html"), "--hide", "trails"]) == 0
    assert (tmp_path / "walk.html").stat().st_size > 100_000
    assert main(["preview", "--pose", "l_knee=0.5", "--pose", "r_knee=0.5", "--html", str(tmp_path / "p.html")]) == 0
    assert main(["preview", "--pose", "l_kne=0.5", "--html", str(tmp_path / "x.html")]) == 2
    assert "expected JOINT=RAD" in capsys.readouterr().err


def test_table_of_another_model_refused(tmp_path, table, capsys):
    path = tmp_path / "walk.csv"
    gait_table.write(table.with_meta(urdf_sha256="f" * 64), path)
    assert main(["preview", str(path), "--html", str(tmp_path / "w.html")]) == 2
    assert "planned for another model" in capsys.readouterr().err
    text = path.read_text().replace(",l_knee,", ",knee,")
    path.write_text(text)
    assert main(["preview", str(path), "--html", str(tmp_path / "w.html")]) == 2
    assert "missing joint l_knee" in capsys.readouterr().err
    assert not (tmp_path / "w.html").exists()


def test_live_mode_prints_url_and_does_not_hang(tmp_path, table, capsys):
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    assert main(["preview", str(path), "--serve-for", "0.2"]) == 0
    assert re.search(r"open http://127\.0\.0\.1:\d+/static/", capsys.readouterr().out)


CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium (Debian package chromium) is not installed")
def test_page_renders_the_robot_in_headless_chromium(tmp_path, table, robot_ff):
    import matplotlib.image

    page = preview.html(table, tmp_path / "walk.html", robot_ff)
    shot = tmp_path / "shot.png"
    subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                    "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
                    "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
                    "--virtual-time-budget=8000", "--window-size=800,600", f"--screenshot={shot}",
                    page.as_uri()], check=True, timeout=120, capture_output=True)
    img = matplotlib.image.imread(shot)[..., :3]
    # the robot's grey links and the coloured overlays differ from meshcat's plain background
    background = np.median(img.reshape(-1, 3), axis=0)
    differs = np.abs(img - background).max(axis=-1) > 0.1
    assert differs.mean() > 0.002, "the page shows nothing but its background"
