"""``robonova send``: stream a gait table to the servos in real time, through the safety gate."""

from __future__ import annotations

import sys

import numpy as np

from .. import files
from .. import table as gait_table
from ..errors import InvalidInput, RobonovaError
from ..robot import calibration
from ..servo import gate, protocol, sender
from ..servo.gate import RESAMPLE_TOLERANCE
from ..servo.record import Prediction, departures, write_record
from ..servo.sender import MAX_LATE
from ..verdict.check import Thresholds
from .args import add_bus_arguments, add_robot_data_argument, load_robot, note_robot_data, number, open_bus


def register(sub) -> None:
    p = sub.add_parser("send", help="stream a gait table to the servos in real time",
                       description="Refuses, before the first byte, a table whose joints leave their limits, move "
                                   "faster than the servos between two frames, or depart from the table when resampled "
                                   "to the sent rate (no flag overrides these), and one that fails its balance checks "
                                   "(unless --unbalanced-ok). Every servo is read back before anything moves.")
    p.add_argument("table", help="a gait table (walk.csv)")
    add_bus_arguments(p, port_required=False)
    p.add_argument("--dry-run", action="store_true", help="print the frames (time, id, hex) instead of sending")
    p.add_argument("--rate", type=number(0.0, 1000.0, above=True, unit="frames/s"), metavar="HZ",
                   help="frames per second (default: the table's, within the bus budget)")
    p.add_argument("--record", metavar="CSV", help="read positions back while walking; write desired vs measured")
    p.add_argument("--departure-bound", type=number(0.0, 90.0, above=True, unit="deg"), default=5.0, metavar="DEG",
                   help="with --record: name a servo whose read-back departs farther than this from the servo "
                        "model's prediction (default 5°)")
    p.add_argument("--read-per-frame", type=number(1, 18, integer=True), metavar="N",
                   help="with --record: servos read back per frame, in turn (default 1)")
    p.add_argument("--release-on-exit", action="store_true",
                   help="release the servos at the end, or when stopped (default: hold)")
    p.add_argument("--no-ramp", action="store_true",
                   help="skip the ramp to the first row (the robot already stands there); every servo is still "
                        "read back first, and one farther than 5° from the first row refuses the send")
    p.add_argument("--max-late", type=number(0.0, 10.0, above=True, unit="s"), default=MAX_LATE, metavar="S",
                   help=f"stop (at a frame boundary) when the stream falls this far behind its schedule "
                        f"(default {MAX_LATE} s)")
    p.add_argument("--resample-tolerance", type=number(0.0, 10.0, above=True, unit="deg"),
                   default=float(np.degrees(RESAMPLE_TOLERANCE)), metavar="DEG",
                   help="refuse a table whose frames at the sent rate depart from it by more than this "
                        f"(default {np.degrees(RESAMPLE_TOLERANCE):g}°)")
    p.add_argument("--unbalanced-ok", action="store_true",
                   help="send a table that fails its balance checks (the ZMP outside the support polygon's margin, "
                        "or a joint needing more torque than the check allows): the robot may tip")
    p.add_argument("--urdf", help="the URDF the table was planned with")
    add_robot_data_argument(p)
    p.set_defaults(func=send)


def send(args) -> int:
    if not args.dry_run and not args.port:
        raise InvalidInput("give --port PORT to send, or --dry-run to print the frames")
    if args.record:
        files.check_writable(args.record, "--record")
        files.refuse_overwrite(args.record, [args.table, gait_table.sidecar(args.table), args.urdf,
                                             args.calibration, args.robot_data], "--record")
    calib = calibration.load(args.calibration)
    robot = load_robot(args)
    table = gait_table.read(args.table, model_hash=robot.hash)
    note_robot_data(table, robot, "send", args.table)
    plan = gate.prepare(table, calib, robot, rate=args.rate, read=bool(args.record),
                        reads_per_frame=args.read_per_frame, tolerance=np.radians(args.resample_tolerance),
                        balance=not args.unbalanced_ok, min_zmp_margin=Thresholds().min_zmp_margin,
                        max_torque_ratio=Thresholds().max_torque_ratio)
    info = (f"{len(plan.t)} frames at {plan.rate:.2f} frames/s ({int(plan.moving.sum())} moving servos"
            f"{_reads(plan)}): bus use {plan.bus_use:.0%} "
            f"of {plan.commands_per_s:.1f} commands/s, at most {plan.max_rate:.2f} frames/s; "
            f"resampling error {np.degrees(plan.resample_error):.3f}°")
    if args.dry_run:
        print(f"# {info}")
        print("# t [s]  id  frame")
        for k, t in enumerate(plan.t):
            for sid, data in sender.frame_bytes(plan, k):
                print(f"{t:8.3f} {sid:3d}  {protocol.hexs(data)}")
        return 0
    print(info, file=sys.stderr)
    with open_bus(args, robot.bus.baud) as bus:
        try:
            result = sender.send(bus, plan, calib, record=bool(args.record), ramp=not args.no_ramp,
                                 speed=args.speed_byte, max_late=args.max_late)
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
        bound = float(np.radians(args.departure_bound))
        predict = Prediction(plan, table, robot, calib)
        write_record(args.record, result.record, calib, predict, bound)
        print(f"wrote {args.record}: {len(result.record)} readings", file=sys.stderr)
        _report_departures(result.record, calib, predict, robot.servo.latency, bound)
    if result.interrupted:
        held = "released" if args.release_on_exit else "holding"
        at = plan.t[max(0, result.frames - 1)]
        if result.late_stop is not None:
            print(f"robonova send: error: stopped at a frame boundary, t = {at:.3f} s: the stream fell "
                  f"{result.late_stop * 1000:.0f} ms behind its schedule (bound {args.max_late * 1000:.0f} ms; the bus "
                  f"carries less than planned: noise on the line? try a lower --rate); servos {held}", file=sys.stderr)
            return 1
        import signal

        name = signal.Signals(result.signal).name if result.signal else "a stop request"
        print(f"robonova send: stopped by {name} at a frame boundary, t = {at:.3f} s; servos {held}", file=sys.stderr)
        return 128 + (result.signal or signal.SIGINT)
    return 0


def _report_departures(rows, calib, predict, latency: float, bound: float) -> None:
    """Per joint read back, its largest departure from the servo model's prediction; the
    servos beyond ``bound`` named (docs/servo-protocol.md, "Read-back during a walk")."""

    deps = departures(rows, calib, predict)
    if not deps:
        return
    cells = [f"{d.joint} {np.degrees(d.largest):.1f}° at {d.t:.2f} s" for d in deps.values()]
    print(f"read-back against the servo model (latency {latency * 1000:.0f} ms), largest departure: " + "; ".join(cells),
          file=sys.stderr)
    beyond = [d for d in deps.values() if d.beyond(bound)]
    for d in beyond:
        print(f"robonova send: warning: {d.joint} (servo {d.servo_id}) departs {np.degrees(d.largest):.1f}° from the "
              f"servo model at t = {d.t:.3f} s, beyond the {np.degrees(bound):g}° bound: stalled, slipping or "
              "overheated?", file=sys.stderr)


def _reads(plan) -> str:
    if not plan.reads_per_frame:
        return ""
    every = "" if plan.read_every == 1 else f" every {plan.read_every} frames"
    return f", {plan.reads_per_frame} read back{every}"
