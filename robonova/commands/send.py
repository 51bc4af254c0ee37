"""``robonova send``: stream a gait table to the servos in real time."""

from __future__ import annotations

import sys

from ..errors import InvalidInput
from .args import add_bus_arguments, open_bus


def register(sub) -> None:
    p = sub.add_parser("send", help="stream a gait table to the servos in real time")
    p.add_argument("table", help="a gait table (walk.csv)")
    add_bus_arguments(p, port_required=False)
    p.add_argument("--dry-run", action="store_true", help="print the frames (time, id, hex) instead of sending")
    p.add_argument("--rate", type=float, help="frames per second (default: the table's, within the bus budget)")
    p.add_argument("--record", metavar="CSV", help="read positions back while walking; write desired vs measured")
    p.add_argument("--read-per-frame", type=int, metavar="N",
                   help="with --record: servos read back per frame, in turn (default 1)")
    p.add_argument("--release-on-exit", action="store_true", help="release the servos at the end (default: hold)")
    p.add_argument("--no-ramp", action="store_true",
                   help="skip reading back and ramping to the first row: only if the robot already stands there")
    p.add_argument("--urdf", help="the URDF the table was planned with")
    p.set_defaults(func=send)


def send(args) -> int:
    from .. import table as gait_table
    from ..errors import RobonovaError
    from ..model import calibration, load
    from ..servo import protocol, sender
    from ..servo.record import write_record

    if not args.dry_run and not args.port:
        raise InvalidInput("give --port PORT to send, or --dry-run to print the frames")
    calib = calibration.load(args.calibration)
    robot = load(args.urdf)
    table = gait_table.read(args.table, model_hash=robot.hash)
    plan = sender.plan_frames(table, calib, rate=args.rate, read=bool(args.record),
                              reads_per_frame=args.read_per_frame)
    info = (f"{len(plan.t)} frames at {plan.rate:.2f} frames/s ({int(plan.moving.sum())} moving servos"
            f"{f', {plan.reads_per_frame} read back' if plan.reads_per_frame else ''}): bus use {plan.bus_use:.0%} "
            f"of {protocol.COMMANDS_PER_S:.1f} commands/s, at most {plan.max_rate:.2f} frames/s; "
            f"resampling error {plan.resample_error:.2e} rad")
    if args.dry_run:
        print(f"# {info}")
        print("# t [s]  id  frame")
        for k, t in enumerate(plan.t):
            for sid, data in sender.frame_bytes(plan, k):
                print(f"{t:8.3f} {sid:3d}  {protocol.hexs(data)}")
        return 0
    print(info, file=sys.stderr)
    with open_bus(args) as bus:
        try:
            result = sender.send(bus, plan, calib, record=bool(args.record), ramp=not args.no_ramp,
                                 speed=args.speed_byte)
        finally:
            if args.release_on_exit:
                try:
                    bus.release()
                except RobonovaError as e:
                    print(f"robonova send: warning: release failed: {e}", file=sys.stderr)
    j = result.jitter()
    rate = (result.frames - 1) / result.elapsed if result.elapsed > 0 and result.frames > 1 else 0.0
    print(f"sent {result.frames} frames ({result.commands} commands) in {result.elapsed:.2f} s: {rate:.2f} frames/s, "
          f"late by {j['mean_ms']:.2f} ms on average, {j['max_ms']:.2f} ms at most", file=sys.stderr)
    if args.record:
        write_record(args.record, result.record, calib)
        print(f"wrote {args.record}: {len(result.record)} readings", file=sys.stderr)
    if result.interrupted:
        held = "released" if args.release_on_exit else "holding"
        print(f"robonova send: stopped at a frame boundary, t = {plan.t[max(0, result.frames - 1)]:.3f} s; servos {held}",
              file=sys.stderr)
        return 130
    return 0
