"""Slider move to updated readouts in `robonova tune`, measured in a real browser.

Run by hand:  python bench/tune.py [--moves N] [--preset P] [--chromium PATH]
Serves the tuner in this process (127.0.0.1, a free port), opens its page in headless
Chromium (Playwright driving the distribution's /usr/bin/chromium), then moves the
step-length slider N times (default 20), each once the previous walk is on screen, and prints
the time from the slider's input event to the new readouts in the page (median, 90th
percentile, best), the server's share (planning and judging the walk), its CPU time (which a
busy machine does not stretch), and the time until the new walk's scene replays. Target:
<= 100 ms for the default preset's 4-step walk. The machine's load average is printed too:
the figures are only comparable on a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=20)
    ap.add_argument("--preset", default="default")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--size", default="1200x800", help="the page's viewport, WxH (default 1200x800)")
    args = ap.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from robonova.robot import load
    from robonova.tune import Session, Tune, TuneServer

    robot = load(free_flyer=True)
    out = tempfile.mkdtemp(prefix="robonova-bench-tune-")
    session = Session(robot, preset=args.preset, out_dir=out)
    p = session.current.params
    print(f"walk: preset {args.preset}, {p.steps} steps, {len(session.current.table)} samples, "
          f"{p.duration:.2f} s; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    w, h = (int(x) for x in args.size.split("x"))
    latencies, server, cpu, scene = [], [], [], []
    with TuneServer(Tune(session), "127.0.0.1", 0) as srv, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=args.chromium, headless=True,
                                     args=["--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        page = browser.new_page(viewport={"width": w, "height": h})
        page.goto(f"http://127.0.0.1:{srv.port}/", wait_until="domcontentloaded")
        page.wait_for_function("window.tune && tune.ready && tune.sceneRevision === tune.revision", timeout=120000)
        slider = page.locator('input[type=range][name="step_length"]')
        values = [0.03 + 0.001 * (k % 10 + 1) * (1 if k % 2 else -1) for k in range(args.moves + 3)]
        for k, v in enumerate(values):
            r = page.evaluate("tune.revision")
            t0 = time.perf_counter()
            slider.fill(f"{max(0.0, v):.4f}")
            page.wait_for_function(f"tune.revision > {r}", timeout=60000, polling=5)
            page.wait_for_function("tune.frameRevision === tune.revision", timeout=60000,
                                   polling=5)
            t_scene = time.perf_counter() - t0
            got = page.evaluate("[tune.lastLatencyMs, tune.lastServerMs, tune.lastServerCpuMs]")
            if k < 3:  # warm-up: the first plans and scenes
                continue
            latencies.append(got[0])
            server.append(got[1])
            cpu.append(got[2])
            scene.append(t_scene * 1000)
        browser.close()
    shutil.rmtree(out, ignore_errors=True)

    def line(name, xs):
        xs = sorted(xs)
        p90 = xs[min(len(xs) - 1, int(round(0.9 * (len(xs) - 1))))]
        return f"  {name:<38} median {statistics.median(xs):7.1f} ms   p90 {p90:7.1f} ms   best {xs[0]:7.1f} ms"

    print(f"{len(latencies)} step-length moves in headless Chromium ({w}x{h}):")
    print(line("slider input -> readouts updated", latencies))
    print(line("  of which planning + judging (server)", server))
    print(line("    its CPU time (the planning thread's)", cpu))
    print(line("slider input -> new walk replaying", scene))
    target = statistics.median(latencies) <= 100
    print(f"target <= 100 ms (median): {'met' if target else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
