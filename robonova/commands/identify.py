"""``robonova identify``: measure the servo model on the robot (docs/identify.md)."""

from __future__ import annotations

import sys

from .. import files
from ..errors import InvalidInput
from ..joints import NAMES
from ..robot import calibration, load
from ..servo import identify as idf
from ..servo import sender
from ..servo.sender import MAX_LATE
from .args import add_bus_arguments, add_robot_data_argument, number, open_bus


def register(sub) -> None:
    p = sub.add_parser("identify", help="measure the servos' gain, damping, friction and latency on the robot",
                       description="Hang the robot by its torso first (docs/identify.md). Moves one joint at a time "
                                   "inside its limits at safe speeds (steps, ramps, a chirp), reads it back, fits the "
                                   "servo model and writes a robot-data file every command takes with --robot-data. "
                                   "Every servo is read back before anything moves; Ctrl-C stops at a frame boundary.")
    add_bus_arguments(p, port_required=True)
    p.add_argument("-o", "--output", required=True, metavar="TOML", help="the robot-data file to write (my-servos.toml)")
    p.add_argument("--joints", metavar="J,J,...",
                   help="the joints to move, in turn (default: every joint of the calibration)")
    p.add_argument("--repeats", type=number(1, 20, integer=True), default=3, metavar="N",
                   help="blocks of steps, ramps and chirp per joint: the figures' spread is over them (default 3)")
    p.add_argument("--max-late", type=number(0.0, 10.0, above=True, unit="s"), default=MAX_LATE, metavar="S",
                   help=f"stop (at a frame boundary) when the stream falls this far behind (default {MAX_LATE} s)")
    p.add_argument("--urdf", help="the robot's URDF: the links' inertia and weight the servos drive")
    add_robot_data_argument(p)
    p.set_defaults(func=identify)


def joints_of(text: str | None) -> list[str]:
    if not text:
        return list(NAMES)
    names = [j.strip() for j in text.split(",") if j.strip()]
    bad = [j for j in names if j not in NAMES]
    if bad or not names:
        raise InvalidInput(f"--joints {text!r}: {', '.join(bad) or 'no joint'} is not a joint of {', '.join(NAMES)}")
    return list(dict.fromkeys(names))


def identify(args) -> int:
    import datetime
    import signal


    joints = joints_of(args.joints)
    files.check_writable(args.output, "-o")
    files.refuse_overwrite(args.output, [args.calibration, args.robot_data, args.urdf], "-o")
    calib = calibration.load(args.calibration)
    robot = load(args.urdf, free_flyer=False, robot_data=args.robot_data)
    sig_ = idf.Signal(repeats=int(args.repeats))
    rate = idf.frame_rate(robot)
    print(f"robonova identify: {len(joints)} joint{'s' if len(joints) != 1 else ''} in turn, {sig_.repeats} repeats, "
          f"{rate:.1f} frames/s (a move and a read-back a frame, or two read-backs); keep the robot hung by its torso",
          file=sys.stderr)
    runs = []
    with open_bus(args, robot.bus.baud) as bus, sender._StopOnSignals() as stop:
        ids = [calib[j].id for j in NAMES]
        start = dict(zip(ids, (int(p) for p in sender.read_ids(bus, ids, args.speed_byte))))
        pose = calib.from_pulses(list(NAMES), [start[i] for i in ids], robot.servo)
        for joint in joints:
            print(f"robonova identify: {joint} (servo {calib[joint].id})", file=sys.stderr, flush=True)
            run = idf.run_joint(bus, joint, calib, robot, sig_, start, args.speed_byte, stop=stop.stop,
                                max_late=args.max_late)
            if run.interrupted:
                if run.late_stop is not None:
                    print(f"robonova identify: error: stopped at a frame boundary: the stream fell "
                          f"{run.late_stop * 1000:.0f} ms behind its schedule (bound {args.max_late * 1000:.0f} ms); "
                          f"{joint} holding; nothing written", file=sys.stderr)
                    return 1
                name = signal.Signals(stop.signum).name if stop.signum else "a stop request"
                print(f"robonova identify: stopped by {name} at a frame boundary while moving {joint}; servos holding; "
                      "nothing written", file=sys.stderr)
                return 128 + (stop.signum or signal.SIGINT)
            runs.append(run)
    figures = []
    for run in runs:
        jf = idf.fit_joint(run, robot, pose)
        figures.append(jf)
        print(idf.summary_line(jf), file=sys.stderr, flush=True)
    t = idf.per_type(figures)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    header = [f"Servo figures measured by `robonova identify` on {args.port}, {now}:",
              f"joints {', '.join(joints)}; {sig_.repeats} repeats each (docs/identify.md).",
              "Pass it to any command: --robot-data " + str(args.output) + " (a partial robot.toml)."]
    files.write_text(args.output, idf.robot_data_text(figures, robot.servo, header))
    print(f"wrote {args.output}: gain {t['position_gain']:.2f} N·m/rad, no-load speed "
          f"{robot.servo.stall_torque() / t['damping']:.2f} rad/s, friction {t['friction']:.4f} N·m, latency "
          f"{t['latency'] * 1000:.1f} ms (median of {len(figures)} joint{'s' if len(figures) != 1 else ''})",
          file=sys.stderr)
    return 0
