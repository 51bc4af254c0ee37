"""``robonova tune``: a slider per gait parameter, the walk replayed in 3-D, its margins live."""

from __future__ import annotations

import sys

from ..errors import ConfigError
from ..planners import params as gp
from ..robot import calibration
from ..tune import Session, Tune, TuneServer, is_loopback, parse_listen
from ..tune.sending import Sending
from .args import (
    add_gait_arguments,
    add_robot_data_argument,
    add_threshold_arguments,
    gait_params,
    load_robot,
    number,
    thresholds,
)


def register(sub) -> None:
    p = sub.add_parser("tune", help="tune the gait parameters in the browser: sliders, live margins, 3-D walk",
                       description="Serve a page with a slider per gait parameter, the walk replayed in 3-D and its "
                                   "margins as `robonova check` judges them; Optimise, Simulate, Save (table, sidecar "
                                   "and preset TOML for `plan --config`) and, with --serial, Send through `send`'s gate. "
                                   "Prints the URL; Ctrl-C stops it. See docs/tuner.md.")
    p.add_argument("--listen", default="127.0.0.1:7010", metavar="HOST:PORT",
                   help="where to serve (default 127.0.0.1:7010; port 0: any free port). Any address but loopback "
                        "needs the token printed in the URL on every request")
    p.add_argument("--no-browser", action="store_true", help="print the URL only; do not open a browser")
    p.add_argument("--out-dir", default=".", metavar="DIR", help="where Save writes (default: the current folder)")
    p.add_argument("--serial", metavar="PORT", help="enable Send: the servo bus's port (e.g. /dev/ttyAMA0)")
    p.add_argument("--calibration", default="default", help="servo map for Send and Simulate (default: default)")
    p.add_argument("--no-echo", action="store_true", help="with --serial: the adapter does not echo what it sends")
    p.add_argument("--serve-for", type=number(0.0, 1e6, unit="s"), metavar="S", help="stop serving after S seconds")
    p.add_argument("--urdf", help="plan for a URDF other than the shipped one")
    add_robot_data_argument(p)
    add_gait_arguments(p)
    add_threshold_arguments(p)
    p.set_defaults(func=tune)


def tune(args) -> int:
    from pathlib import Path


    host, port = parse_listen(args.listen)
    if not Path(args.out_dir).is_dir():
        raise ConfigError(f"--out-dir {args.out_dir}: not a folder")
    p, preset = gait_params(args)
    overrides = {n: getattr(p, n) for n in gp.NAMES}
    robot = load_robot(args)
    calibration.load(args.calibration)  # refuse a bad servo map before serving
    session = Session(robot, preset=preset, config=args.config, overrides=overrides, thresholds=thresholds(args),
                      out_dir=args.out_dir, urdf=args.urdf)
    sending = Sending(args.serial, robot, args.calibration, echo=not args.no_echo) if args.serial else None
    # the token on every request beyond loopback, and with a robot attached (another user of
    # this machine could otherwise read the page's token and move it): docs/tuner.md
    server = TuneServer(Tune(session, token_required=not is_loopback(host) or sending is not None, sending=sending,
                             calibration=args.calibration), host, port)

    def ready(url):
        print(f"robonova tune: open {url} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        if not is_loopback(host) or sending is not None:
            why = "serving beyond this machine" if not is_loopback(host) else f"the robot on {args.serial}"
            print(f"robonova tune: {why}: every request needs the token in that URL", file=sys.stderr, flush=True)
        if not args.no_browser:
            import webbrowser

            webbrowser.open(url)

    try:
        server.serve_forever(on_ready=ready, serve_for=args.serve_for)
    except KeyboardInterrupt:
        print("robonova tune: stopped", file=sys.stderr)
    return 0
