"""``robonova tune``: the gait parameters live in the browser (docs/tuner.md).

A small tornado server in the process (``server``) answers the page's JSON requests through
the CLI's own planner, checks, optimiser and simulator (``session``), plans the latest slider
values on one worker thread (``worker``), replays the walk in the preview's meshcat scene
(``scene``) and sends it through ``robonova send``'s gate (``sending``). The page is static
files of this package (``static/``): no CDN, it works offline.
"""

from __future__ import annotations

from .server import Tune, TuneServer, is_loopback, parse_listen
from .session import Session

__all__ = ["Session", "Tune", "TuneServer", "is_loopback", "parse_listen"]
