"""3-D preview of a gait table or a pose with meshcat: live in the browser, or one HTML file.

``html()`` needs no server, no network, no display: the scene is recorded in-process
(``SceneRecorder``) and written with meshcat's own viewer script inlined. ``live()`` serves it
with meshcat's server and prints the URL.
"""

from __future__ import annotations

import time
from pathlib import Path

from ..files import write_text
from ..table import GaitTable
from . import playback
from .camera import DEFAULT_VIEW, VIEWS, page_script
from .recorder import SceneRecorder
from .scene import OVERLAYS, ROBOT_NODE, Preview

__all__ = ["DEFAULT_VIEW", "OVERLAYS", "ROBOT_NODE", "VIEWS", "Preview", "SceneRecorder", "html", "live"]


def html(table: GaitTable | None, path, robot_ff, pose=None, overlays=OVERLAYS, speed=1.0, loop=True,
         view: str = DEFAULT_VIEW) -> Path:
    """Write one self-contained HTML page (no network, no server) of a table or a pose, opening
    on ``view``; its menu (or ``page.html#view=top``) switches views; a table's page has
    play/pause and a time slider (``playback.py``)."""
    import base64


    rec = SceneRecorder()
    p = Preview(robot_ff, window=rec, overlays=overlays, view=view)
    if table is not None:
        p.animate(table, speed=speed, loop=loop)
    else:
        p.show_pose(pose)
    animations = {k: base64.b64encode(v).decode() for k, v in p.animations.items()} or None
    controls, script = page_script(view, p.view_commands(), animations)
    if table is not None:  # play/pause and the time slider (playback.py)

        controls += playback.controls()
        script += playback.script(t0=float(table.t[0]), speed=speed)
    write_text(path, rec.html(title=f"robonova: {Path(path).stem}", controls=controls, script=script))
    return Path(path)


def live(table: GaitTable | None, robot_ff, pose=None, overlays=OVERLAYS, speed=1.0, loop=True,
         serve_for: float | None = None, out=print, view: str = DEFAULT_VIEW) -> str | None:
    """Serve the scene with meshcat's server, seen from ``view``; print the URL; keep serving
    until Ctrl-C or ``serve_for`` seconds (no browser needed: nothing waits for one)."""
    p = Preview(robot_ff, overlays=overlays, view=view)
    if table is not None:
        p.animate(table, speed=speed, loop=loop)
    else:
        p.show_pose(pose)
    out(f"robonova preview: open {p.url} (Ctrl-C to stop)")
    t0 = time.monotonic()
    while serve_for is None or time.monotonic() - t0 < serve_for:
        time.sleep(0.1 if serve_for is None else min(0.1, max(0.0, serve_for)))
    return p.url
