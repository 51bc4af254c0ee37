"""``robonova pose``: move single joints, ramped from where they are."""

from __future__ import annotations

from ..errors import LimitError
from ..robot import calibration
from ..robot.limits import joint_limits
from ..servo import sender
from .args import add_bus_arguments, open_bus, parse_joint_values


def register(sub) -> None:
    p = sub.add_parser("pose", help="move single joints (ramped from where they are)")
    add_bus_arguments(p)
    p.add_argument("--set", action="append", required=True, metavar="JOINT=RAD", help="a joint's target (repeat)")
    p.set_defaults(func=pose)


def pose(args) -> int:
    import threading

    import numpy as np


    calib = calibration.load(args.calibration)
    limits = joint_limits(calib)
    targets = parse_joint_values(args.set, "--set")
    for name, v in targets.items():
        lo, hi = limits[name]
        if not lo <= v <= hi:
            raise LimitError(name, v, lo, hi)
    joints = list(targets)
    ids = [calib[j].id for j in joints]
    with open_bus(args) as bus:
        start = np.array([bus.read_position(i, args.speed_byte) for i in ids])
        times, pulses = sender.ramp_frames(start, joints, [targets[j] for j in joints], calib, rate=20.0)
        sender.run_ramp(bus, ids, start, times, pulses, threading.Event())
        for j, i, g in zip(joints, ids, pulses[-1]):
            print(f"{j} (servo {i}): {int(g)} µs, measured {bus.read_position(i, args.speed_byte)} µs")
    return 0
