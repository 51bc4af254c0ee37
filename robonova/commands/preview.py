"""``robonova preview``: a gait table or a pose in 3-D (meshcat), live or as one HTML file."""

from __future__ import annotations

import sys

from .. import files
from .. import preview as pv
from .. import table as gait_table
from ..errors import InvalidInput
from ..joints import NAMES as JOINT_NAMES
from ..preview import OVERLAYS
from ..preview.camera import DEFAULT_VIEW, DESCRIPTIONS, VIEWS
from ..robot import load
from .args import number, parse_joint_values


def register(sub) -> None:
    p = sub.add_parser("preview", help="see a walk or a pose in 3-D: meshcat in the browser, or --html FILE")
    p.add_argument("table", nargs="?", help="a gait table (walk.csv)")
    p.add_argument("--html", metavar="FILE", help="write one self-contained, offline HTML page instead of serving")
    p.add_argument("--pose", action="append", default=[], metavar="JOINT=RAD",
                   help="a static pose instead of a table (repeat; other joints 0)")
    p.add_argument("--speed", type=number(0.01, 100.0), default=1.0, metavar="X",
                   help="playback speed (default 1: the table's real time)")
    p.add_argument("--once", action="store_true", help="play once instead of looping")
    p.add_argument("--hide", action="append", default=[], choices=OVERLAYS,
                   help="leave out an overlay (repeat): " + ", ".join(OVERLAYS))
    p.add_argument("--view", choices=VIEWS, default=DEFAULT_VIEW,
                   help=f"the camera (default {DEFAULT_VIEW}; the page's menu switches it): "
                        + "; ".join(f"{v}: {DESCRIPTIONS[v]}" for v in VIEWS))
    p.add_argument("--serve-for", type=number(0.0, 1e6, unit="s"), metavar="S",
                   help="live mode: stop serving after S seconds (default: until Ctrl-C)")
    p.add_argument("--urdf", help="the URDF the table was planned with")
    p.set_defaults(func=preview)


def parse_pose(items):
    """An 18-joint pose from ``JOINT=RAD`` items (the other joints at 0)."""
    import numpy as np


    values = parse_joint_values(items, "--pose")
    return np.array([values.get(j, 0.0) for j in JOINT_NAMES])


def preview(args) -> int:
    if bool(args.table) == bool(args.pose):
        raise InvalidInput("give a gait table or --pose JOINT=RAD, not both nor neither")
    if args.html:
        files.check_writable(args.html, "--html")
        files.refuse_overwrite(args.html, [args.table, args.table and gait_table.sidecar(args.table), args.urdf],
                               "--html")
    robot = load(args.urdf, free_flyer=True)
    table = gait_table.read(args.table, model_hash=robot.hash) if args.table else None
    pose = parse_pose(args.pose) if args.pose else None
    overlays = tuple(o for o in pv.OVERLAYS if o not in args.hide)
    if pose is not None:
        q_limits = robot.limits()
        for name, v in zip(JOINT_NAMES, pose):
            lo, hi = q_limits[name]
            if not lo <= v <= hi:
                print(f"warning: {name} = {v} rad is outside its limits [{lo:.3f}, {hi:.3f}]", file=sys.stderr)
    if args.html:
        out = pv.html(table, args.html, robot, pose=pose, overlays=overlays, speed=args.speed, loop=not args.once,
                      view=args.view)
        print(f"wrote {out}", file=sys.stderr)
        return 0
    import contextlib
    import io

    shown = sys.stdout  # meshcat prints its own "You can open the visualizer ..." URL: ours is the one line
    with contextlib.redirect_stdout(io.StringIO()):
        pv.live(table, robot, pose=pose, overlays=overlays, speed=args.speed, loop=not args.once,
                serve_for=args.serve_for, view=args.view, out=lambda line: print(line, file=shown, flush=True))
    return 0
