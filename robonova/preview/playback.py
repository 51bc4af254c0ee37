"""The HTML pages' playback bar: play/pause, a time slider (scrubbing) and the time.

meshcat's viewer plays a recorded animation with its ``Animator`` (``viewer.animator``:
``play()``, ``pause()``, ``seek(t)``, ``time``, ``duration``, ``playing``), the one its own
controls panel drives. The bar drives the same animator from the page: dragging the slider
pauses the walk and shows the frame at that time; Play (or the space bar) goes on from there.
The time shown is the table's (``t0 + speed × the animation's time``), in seconds.

``window.robonovaPlayback`` (``play``, ``pause``, ``seek(tableTime)``, ``time()``,
``playing()``, ``duration``) is what tests and scripts drive.
"""

from __future__ import annotations

import json

BAR_STYLE = ("position: absolute; left: 8px; right: 8px; bottom: 8px; z-index: 10; display: flex; gap: 8px; "
             "align-items: center; font: 13px sans-serif; color: #fff; background: rgba(0,0,0,0.55); "
             "padding: 4px 8px; border-radius: 4px")


def controls() -> str:
    """The bar's HTML (over the viewer, at the bottom)."""
    return (f'<div id="robonova-playback" style="{BAR_STYLE}">'
            '<button id="robonova-play" type="button" style="min-width: 64px" title="play or pause (space bar)">pause</button>'
            '<input id="robonova-time" type="range" min="0" max="1" step="0.001" value="0" style="flex: 1" '
            'aria-label="time (drag to scrub)">'
            '<span id="robonova-clock" style="font-variant-numeric: tabular-nums; min-width: 9em; text-align: right">'
            't = 0.00 s</span></div>')


def script(t0: float = 0.0, speed: float = 1.0) -> str:
    """The bar's JS (run once the scene is loaded, with ``viewer``): the table's time is
    ``t0 + speed × animation time``."""
    return f"""
const robonovaPlayback = window.robonovaPlayback = (() => {{
  const a = viewer.animator, t0 = {json.dumps(float(t0))}, speed = {json.dumps(float(speed))};
  const button = document.getElementById("robonova-play"), slider = document.getElementById("robonova-time");
  const clock = document.getElementById("robonova-clock");
  const duration = a.duration;
  const end = t0 + speed * duration;
  slider.min = t0; slider.max = end; slider.step = Math.max(0.001, speed * duration / 2000);
  const now = () => t0 + speed * (a.actions.length ? a.actions.reduce((m, x) => Math.max(m, x.time), 0) : 0);
  const show = () => {{
    const t = now();
    slider.value = t;
    clock.textContent = `t = ${{t.toFixed(2)}} of ${{end.toFixed(2)}} s`;
    button.textContent = a.playing ? "pause" : "play";
  }};
  const p = {{
    duration: speed * duration, t0, end,
    play() {{
      // a walk played once stops with its actions reset: start it again from where the slider is
      if (a.actions.every((x) => x.paused)) a.actions.forEach((x) => {{ x.paused = false; }});
      a.play(); show();
    }},
    pause() {{ a.pause(); show(); }},
    seek(t) {{ a.seek((Math.min(end, Math.max(t0, t)) - t0) / speed); show(); }},
    time: now,
    playing: () => a.playing,
  }};
  button.addEventListener("click", () => (a.playing ? p.pause() : p.play()));
  slider.addEventListener("input", () => {{ if (a.playing) a.pause(); p.seek(Number(slider.value)); }});
  document.addEventListener("keydown", (e) => {{
    if (e.code === "Space" && e.target.tagName !== "INPUT" && e.target.tagName !== "SELECT") {{
      e.preventDefault(); a.playing ? p.pause() : p.play();
    }}
  }});
  (function tick() {{ if (a.playing) show(); requestAnimationFrame(tick); }})();
  show();
  return p;
}})();
"""
