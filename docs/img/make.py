"""Make the README's pictures (docs/img/*.png) from the code as it is: run it after a change
that alters a figure or a page, and commit the PNGs it writes.

    python docs/img/make.py            # every picture, into docs/img/
    python docs/img/make.py OUT_DIR    # elsewhere (the tests do this)

It runs the README's "First walk" path in a temporary folder: `robonova plan`, `plot`,
`preview --html`, `simulate --html`, `tune`, and `send --record` to an emulated bus
(in-process, `BusEmulator`), then `plot` of the record. The pages are photographed in headless
Chromium (/usr/bin/chromium through Playwright, as the browser tests do) at 800 × 500, paused at
a fixed time of the walk, so a picture only changes when the code does. Each PNG is 800 px wide
and reduced to 256 colours (a few tens of kB each).
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
WIDTH = 800
#: the file each picture is written to, and what it shows
PICTURES = {
    "plan.png": "robonova plot first.png: the walk's task trajectories, joints, and the ZMP over the footprints",
    "preview.png": "robonova preview --html, side view, paused at t = 2.6 s",
    "simulate.png": "robonova simulate --html: the simulated robot, the plan beside it, the verdict",
    "tune.png": "robonova tune: sliders, the 3-D walk, check's figures, the buttons",
    "record.png": "robonova plot of a send --record to the emulator: desired vs measured",
    "directions.png": "robonova preview --html --view top of the presets backward, side-left, side-right, turn-left "
                      "and turn-right and of examples/footsteps-turn.toml, each at its end: the footprints",
}
#: the walks of directions.png, in its order: each a name and its `robonova plan` arguments
DIRECTIONS = {name: ["--preset", name] for name in ("backward", "side-left", "side-right", "turn-left", "turn-right")}
DIRECTIONS["footsteps-turn"] = ["--preset", "turn-left", "--footsteps", str(HERE.parents[1] / "examples" / "footsteps-turn.toml")]


def small(src: Path, dst: Path) -> Path:
    """``src`` scaled to WIDTH px wide and reduced to 256 colours, written to ``dst``."""
    from PIL import Image

    img = Image.open(src).convert("RGB")
    if img.width != WIDTH:
        img = img.resize((WIDTH, round(img.height * WIDTH / img.width)), Image.LANCZOS)
    img.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(dst, optimize=True)
    return dst


def _page(browser, url: str, shot: Path, at: float | None, size=(WIDTH, 500)) -> None:
    page = browser.new_page(viewport={"width": size[0], "height": size[1]})
    page.goto(url)
    page.wait_for_function("document.title.endsWith('(ready)')", timeout=120000)
    if at is not None:
        page.evaluate(f"robonovaPlayback.pause(); robonovaPlayback.seek({at})")
    page.wait_for_timeout(500)
    page.screenshot(path=str(shot))
    page.close()


def _tuner(browser, work: Path, shot: Path) -> None:
    from robonova.robot import load
    from robonova.tune import Session, Tune, TuneServer

    with TuneServer(Tune(Session(load(free_flyer=True), out_dir=work)), "127.0.0.1", 0) as s:
        page = browser.new_page(viewport={"width": 1100, "height": 700})
        page.goto(f"http://127.0.0.1:{s.port}/")
        page.wait_for_function("window.tune && tune.ready && tune.sceneRevision === tune.revision", timeout=60000)
        page.wait_for_timeout(800)
        page.screenshot(path=str(shot))
        page.close()


def _tiles(shots: list[tuple[str, Path]], dst: Path) -> Path:
    """The screenshots side by side, three a row, each labelled: one picture WIDTH px wide."""
    from PIL import Image, ImageDraw

    cols, band = 3, 18
    w = WIDTH // cols
    imgs = []
    for label, p in shots:
        shot = Image.open(p).convert("RGB")
        shot = shot.resize((w, round(shot.height * w / shot.width)), Image.LANCZOS)
        img = Image.new("RGB", (w, shot.height + band), "white")
        img.paste(shot, (0, band))
        ImageDraw.Draw(img).text((6, 3), label, fill=(0, 0, 0))
        imgs.append(img)
    h = max(i.height for i in imgs)
    rows = -(-len(imgs) // cols)
    sheet = Image.new("RGB", (WIDTH, rows * h), "white")
    for k, img in enumerate(imgs):
        sheet.paste(img, ((k % cols) * w, (k // cols) * h))
    sheet.save(dst)
    return dst


def make(out: Path) -> list[Path]:
    from playwright.sync_api import sync_playwright

    from robonova.cli import main
    from robonova.servo.emulator import BusEmulator

    out.mkdir(parents=True, exist_ok=True)
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        walk = work / "first.csv"
        steps = [["plan", "-o", str(walk)], ["plot", str(walk), "-o", str(work / "first.png")],
                 ["preview", str(walk), "--html", str(work / "first-preview.html"), "--view", "side"],
                 ["simulate", str(walk), "--html", str(work / "first-sim.html")]]
        for name, how in DIRECTIONS.items():
            steps += [["plan", *how, "-o", str(work / f"{name}.csv")],
                      ["preview", str(work / f"{name}.csv"), "--html", str(work / f"{name}.html"), "--view", "top"]]
        for argv in steps:
            if main(argv) not in (0, 1):  # simulate exits 1 for a walk that falls: still a picture
                raise SystemExit(f"robonova {' '.join(argv)} failed")
        with BusEmulator() as em:
            if main(["send", str(walk), "--port", em.path, "--record", str(work / "first-record.csv")]) != 0:
                raise SystemExit("robonova send to the emulator failed")
        main(["plot", str(work / "first-record.csv"), "-o", str(work / "record.png")])
        written += [small(work / "first.png", out / "plan.png"), small(work / "record.png", out / "record.png")]
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True,
                                        args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
            try:
                _page(browser, (work / "first-preview.html").as_uri(), work / "preview.png", 2.6)
                _page(browser, (work / "first-sim.html").as_uri(), work / "simulate.png", 2.6)
                _tuner(browser, work, work / "tune.png")
                for name in DIRECTIONS:
                    _page(browser, (work / f"{name}.html").as_uri(), work / f"{name}.png", 1e6, size=(500, 500))
            finally:
                browser.close()
        _tiles([(name, work / f"{name}.png") for name in DIRECTIONS], work / "directions.png")
        written += [small(work / n, out / n) for n in ("preview.png", "simulate.png", "tune.png", "directions.png")]
    return written


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE
    for path in make(out):
        print(f"wrote {path} ({path.stat().st_size // 1024} kB)")
