"""The tuner and the two HTML pages (``preview --html``, ``simulate --html``) in a real browser
(Playwright driving the distribution's /usr/bin/chromium, headless), at 1280×800 and 800×700:
the 3-D view's size, the robot's feet inside it, the tuner's header after each action, the
pages' legend, verdict, view menu and playback bar. Screenshots go to the test's tmp_path
(printed: ``pytest -s``)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from robonova.cli import main
from robonova.preview.simulated import GHOST_OFFSET
from robonova.tune import Session, Tune, TuneServer

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
SIZES = [(1280, 800), (800, 700)]
HEADER = 34  # px, the tuner's header
#: a walk that fails several checks at once: a long failure list
FAILING = {"step_length": 0.08, "step_time": 0.5, "double_support_time": 0.2, "body_height": 0.17}
RED = "rgb(207, 34, 46)"

# world bounding boxes of meshes under a scene path, projected by the viewer's camera
GEOMETRY_JS = """
window.robonovaTest = {
  box(path) {
    viewer.scene.updateMatrixWorld(true);
    const node = viewer.scene_tree.find(path.split("/").filter((x) => x)).object;
    let out = null;
    node.traverse((o) => {
      if (!o.isMesh) return;
      o.geometry.computeBoundingBox();
      const b = o.geometry.boundingBox.clone().applyMatrix4(o.matrixWorld);
      out = out ? out.union(b) : b;
    });
    return out;
  },
  // the box's 8 corners in normalised device coordinates: inside the view is [-1, 1]²
  ndc(path) {
    const b = this.box(path), cam = viewer.camera;
    cam.updateMatrixWorld(true);
    const out = [];
    for (const x of [b.min.x, b.max.x]) for (const y of [b.min.y, b.max.y]) for (const z of [b.min.z, b.max.z]) {
      const v = b.min.clone().set(x, y, z).project(cam);
      out.push([v.x, v.y]);
    }
    return out;
  },
  centre(path) { const c = this.box(path).getCenter(this.box(path).min.clone()); return [c.x, c.y, c.z]; },
  apart(a, b) { return !this.box(a).intersectsBox(this.box(b)); },
};
"""


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip("Chromium (Debian package chromium) is not installed")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        yield b
        b.close()


def _shot(page, tmp_path, name):
    path = tmp_path / f"{name}.png"
    page.screenshot(path=str(path))
    print(f"screenshot: {path}")
    return path


def _canvas(page, selector):
    return page.evaluate(f"(() => {{ const r = document.querySelector('{selector} canvas').getBoundingClientRect(); "
                         "return [r.width, r.height]; })()")


def _feet_inside(page, root, box):
    """Both feet's meshes project inside the canvas and inside ``box``, the element that shows it
    (a canvas larger than its box would be cut off)."""
    page.evaluate(GEOMETRY_JS)
    canvas, shown = page.evaluate(f"""[document.querySelector('{box} canvas').getBoundingClientRect().toJSON(),
                                       document.querySelector('{box}').getBoundingClientRect().toJSON()]""")
    for foot in ("l_foot_0", "r_foot_0"):
        for x, y in page.evaluate(f"robonovaTest.ndc('{root}/visuals/{foot}')"):
            px = canvas["left"] + (x + 1) / 2 * canvas["width"]
            py = canvas["top"] + (1 - y) / 2 * canvas["height"]
            assert -1 <= x <= 1 and -1 <= y <= 1, (foot, x, y)
            assert shown["left"] <= px <= shown["right"] and shown["top"] <= py <= shown["bottom"], (foot, px, py, shown)


# --- the tuner ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def server(robot_ff, tmp_path_factory):
    s = TuneServer(Tune(Session(robot_ff, out_dir=tmp_path_factory.mktemp("tune-out"))), "127.0.0.1", 0).start()
    yield s
    s.stop()


def _tuner_layout(page, width, height):
    # the canvas follows its box on the next rendering step (a ResizeObserver): wait for it
    page.wait_for_function("Math.abs(document.querySelector('#scene canvas').getBoundingClientRect().height - "
                           "document.getElementById('scene').clientHeight) < 2", timeout=30000)
    w, h = _canvas(page, "#scene-box")
    assert w >= 0.55 * width and h >= 0.5 * (height - HEADER), (w, h)  # the CSS keeps 52 % of the page under the header
    _feet_inside(page, "/meshcat/robonova", "#scene-box")


def _status(page):
    return page.locator("#status").inner_text()


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_tuner_keeps_its_view_and_says_each_outcome(browser, server, tmp_path, size):
    width, height = size
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"http://127.0.0.1:{server.port}/", wait_until="domcontentloaded")
    page.wait_for_function("window.tune && tune.ready && tune.sceneRevision === tune.revision", timeout=60000)
    page.evaluate("setValues(config.base); changed()")
    page.wait_for_function("!inFlight && tune.sceneRevision === tune.revision", timeout=60000)
    assert "passes check" in _status(page)
    _tuner_layout(page, width, height)
    # each slider's label shows the slider's own range
    for name, lo, hi, label in page.evaluate("""[...document.querySelectorAll('input[type=range]')].map((r) =>
        [r.name, r.min, r.max, document.querySelector('#param-' + r.name + ' .unit').textContent])"""):
        assert f"{lo}…{hi}" in label, (name, lo, hi, label)
    # no serial port: Send and Stop disabled, Stop not red, the hint says what enables Send
    assert page.locator("#send").is_disabled() and page.locator("#stop").is_disabled()
    assert page.evaluate("getComputedStyle(document.getElementById('stop')).backgroundColor") != RED
    assert page.locator("#send-hint").is_visible()
    assert "robonova tune --serial PORT" in page.locator("#send-hint").inner_text()
    _shot(page, tmp_path, f"tune-{width}x{height}")

    # a walk failing many checks: the list scrolls in its own box, the view keeps its size
    revision = page.evaluate("tune.revision")
    page.evaluate(f"setValues({json.dumps(FAILING)}); changed()")
    page.wait_for_function(f"tune.revision > {revision} && !inFlight && tune.sceneRevision === tune.revision",
                           timeout=60000)
    assert "FAILS check" in _status(page)
    failures = page.evaluate("[document.querySelectorAll('#failures li').length, "
                             "document.getElementById('failures').clientHeight]")
    assert failures[0] >= 3 and failures[1] <= 110, failures
    _tuner_layout(page, width, height)
    _shot(page, tmp_path, f"tune-failing-{width}x{height}")

    # an Optimise answered with HTTP 400: the header says it failed, not "optimising…"
    page.route("**/api/optimize", lambda route: route.fulfill(
        status=400, content_type="application/json",
        body='{"error": "parameter body_height = 0.19 must be < 0.1896 m"}'))
    page.click("#opt-margin")
    page.wait_for_function("!document.getElementById('opt-margin').disabled", timeout=30000)
    assert "optimise (margin) failed: parameter body_height = 0.19" in _status(page)
    assert "optimising" not in _status(page)
    page.unroute("**/api/optimize")

    # Simulate: the verdict in its own box, the header says it; Save does not replace it
    page.evaluate("setValues(config.base); changed()")
    page.wait_for_function("!inFlight && tune.sceneRevision === tune.revision", timeout=60000)
    page.click("#simulate")
    page.wait_for_function("!document.getElementById('simulate').disabled", timeout=120000)
    verdict = page.locator("#verdict")
    assert verdict.is_visible()
    simulated = page.evaluate("tune.simulated")
    head = "WALKED" if simulated["walked"] else "DID NOT WALK"
    assert f"Simulated walk {simulated['revision']}: {head}" in verdict.inner_text()
    assert f"simulated: {head}" in _status(page) and "simulating" not in _status(page)
    assert float(page.evaluate("getComputedStyle(document.getElementById('verdict')).fontSize")[:-2]) >= 14
    text = verdict.inner_text()
    page.click("#save")
    page.wait_for_function("!document.getElementById('save').disabled", timeout=30000)
    assert re.search(r"saved tuned(-\d+)?\.csv", _status(page)), _status(page)
    assert verdict.is_visible() and verdict.inner_text() == text
    _tuner_layout(page, width, height)
    _shot(page, tmp_path, f"tune-simulated-{width}x{height}")
    # a new walk: the verdict stays, marked as the old walk's
    page.locator('input[name="steps-number"]').fill("3")
    page.wait_for_function(f"tune.revision > {simulated['revision']} && !inFlight", timeout=60000)
    assert "Simulate again" in verdict.inner_text() and "saved" not in _status(page)
    assert not errors
    page.close()


# --- the HTML pages -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    d = tmp_path_factory.mktemp("pages")
    walk = d / "walk.csv"
    assert main(["plan", "-o", str(walk), "--steps", "2"]) == 0
    assert main(["preview", str(walk), "--html", str(d / "preview.html")]) == 0
    code = main(["simulate", str(walk), "--html", str(d / "sim.html")])
    return {"preview": d / "preview.html", "sim": d / "sim.html", "walked": code == 0}


BOX = "#meshcat-pane"


def _open(browser, path, size, view=None):
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri() + (f"#view={view}" if view else ""))
    page.wait_for_function("document.title.endsWith('(ready)')", timeout=120000)
    page.errors = errors
    return page


def _playback(page):
    """Pause holds the time; the slider scrubs; Play goes on from there."""
    assert page.locator("#robonova-play").is_visible() and page.locator("#robonova-time").is_visible()
    page.click("#robonova-play") if page.evaluate("robonovaPlayback.playing()") else None
    assert not page.evaluate("robonovaPlayback.playing()") and page.locator("#robonova-play").inner_text() == "play"
    t = page.evaluate("robonovaPlayback.time()")
    page.wait_for_timeout(400)
    assert page.evaluate("robonovaPlayback.time()") == pytest.approx(t, abs=1e-9)
    page.locator("#robonova-time").fill("1.5")  # the slider, as a drag leaves it
    assert page.evaluate("robonovaPlayback.time()") == pytest.approx(1.5, abs=0.01)
    assert "t = 1.50 of" in page.locator("#robonova-clock").inner_text()
    page.click("#robonova-play")
    assert page.evaluate("robonovaPlayback.playing()")
    # (the animation advances with rendered frames: a loaded machine renders few)
    page.wait_for_function("robonovaPlayback.time() > 1.55", timeout=30000)
    page.evaluate("robonovaPlayback.pause(); robonovaPlayback.seek(1.0)")


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_preview_page_plays_pauses_and_scrubs(browser, pages, tmp_path, size):
    page = _open(browser, pages["preview"], size, view="side")
    w, h = _canvas(page, "#meshcat-pane")
    assert w >= 0.95 * size[0] and h >= 0.95 * size[1]
    assert page.input_value("#robonova-view") == "side"
    _playback(page)
    page.wait_for_timeout(300)
    _feet_inside(page, "/meshcat/robonova", BOX)
    _shot(page, tmp_path, f"preview-side-{size[0]}x{size[1]}")
    assert not page.errors
    page.close()


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_the_simulation_page_shows_the_plan_beside_legend_verdict_and_time(browser, pages, tmp_path, size):
    page = _open(browser, pages["sim"], size)
    assert page.input_value("#robonova-view") == "front"
    w, h = _canvas(page, "#meshcat-pane")
    assert w >= 0.95 * size[0] and h >= 0.95 * size[1]
    verdict = page.locator("#robonova-verdict").inner_text()
    assert verdict.startswith("WALKED" if pages["walked"] else "DID NOT WALK")
    legend = page.locator("#robonova-legend").inner_text()
    assert "simulated robot" in legend and f"drawn {GHOST_OFFSET * 100:.0f} cm to its left" in legend
    _playback(page)
    page.wait_for_timeout(300)
    page.evaluate(GEOMETRY_JS)
    # the plan stands beside the simulated robot: torsos GHOST_OFFSET apart, no mesh overlapping
    a, b = (page.evaluate(f"robonovaTest.centre('/meshcat/{n}/visuals/torso_0')") for n in ("robonova", "planned"))
    assert sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5 == pytest.approx(GHOST_OFFSET, abs=0.03)
    assert page.evaluate("robonovaTest.apart('/meshcat/robonova/visuals', '/meshcat/planned/visuals')")
    _feet_inside(page, "/meshcat/robonova", BOX)
    _feet_inside(page, "/meshcat/planned", BOX)
    _shot(page, tmp_path, f"sim-front-{size[0]}x{size[1]}")
    # the view menu and #view= as on the preview pages
    page.select_option("#robonova-view", "side")
    assert page.input_value("#robonova-view") == "side"
    page.wait_for_timeout(300)
    _feet_inside(page, "/meshcat/robonova", BOX)
    _feet_inside(page, "/meshcat/planned", BOX)
    _shot(page, tmp_path, f"sim-side-{size[0]}x{size[1]}")
    assert not page.errors
    page.close()
    page = _open(browser, pages["sim"], size, view="top")
    assert page.input_value("#robonova-view") == "top"
    page.close()
