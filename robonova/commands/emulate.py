"""``robonova emulate``: a servo bus emulator on a pseudo-terminal."""

from __future__ import annotations

from ..errors import InvalidInput
from ..robot import calibration, load
from ..servo.emulator import BusEmulator, Faults
from ..servo.physics import PhysicalServos, ServoPhysics
from .args import add_robot_data_argument, number


def register(sub) -> None:
    p = sub.add_parser("emulate", help="a servo bus emulator on a pseudo-terminal; prints its path")
    p.add_argument("--calibration", default="default", help="emulate the servos of this map (default: default)")
    p.add_argument("--real-timing", action="store_true", help="pace the bytes as 19200 baud 8N2 does")
    p.add_argument("--mute", action="append", type=number(0, 127, integer=True), default=[], metavar="ID",
                   help="a servo that never answers (repeat)")
    p.add_argument("--stuck", action="append", type=number(0, 127, integer=True), default=[], metavar="ID",
                   help="a servo that answers but never moves, a stalled one (repeat)")
    p.add_argument("--garbage-every", type=number(0, 10**9, integer=True), default=0, metavar="N",
                   help="noise before every N-th echo (0: never)")
    p.add_argument("--corrupt-every", type=number(0, 10**9, integer=True), default=0, metavar="N",
                   help="a bad echo checksum every N-th frame (0: never)")
    p.add_argument("--hangup-after", type=number(0, 10**9, integer=True), metavar="N",
                   help="go silent after N frames (default: never)")
    p.add_argument("--serve-for", type=number(0.0, 1e7, unit="s"), metavar="S",
                   help="stop after S seconds (default: until Ctrl-C)")
    g = p.add_argument_group("physical servos (docs/identify.md): each drives its link's load, the robot hung by the "
                             "torso; read-backs come from that motion. Without --servo-gain the servos are ideal")
    g.add_argument("--servo-gain", type=number(0.1, 1000.0, unit="N·m/rad"), metavar="KP",
                   help="the servos' position gain, N·m/rad (turns the physical servos on)")
    g.add_argument("--servo-latency", type=number(0.0, 1.0, unit="s"), default=0.0, metavar="S",
                   help="dead time from a command's arrival to the servo acting on it (default 0 s)")
    g.add_argument("--servo-damping", type=number(0.0, 100.0, unit="N·m·s/rad"), metavar="B",
                   help="back-EMF damping (default: the robot data's stall torque / no-load speed)")
    g.add_argument("--servo-friction", type=number(0.0, 10.0, unit="N·m"), metavar="F",
                   help="Coulomb friction (default: the robot data's friction_loss)")
    g.add_argument("--servo-noise", type=number(0.0, 100.0, unit="µs"), default=0.0, metavar="US",
                   help="standard deviation of a read-back's noise, µs of pulse (default 0)")
    g.add_argument("--servo-quantum", type=number(1.0, 100.0, unit="µs"), default=1.0, metavar="US",
                   help="the read-back's resolution, µs of pulse (default 1)")
    g.add_argument("--servo-seed", type=number(0, 2**32 - 1, integer=True), default=0, metavar="N",
                   help="seed of the read-back noise (default 0)")
    g.add_argument("--urdf", help="the robot whose links the servos drive (default: the shipped URDF)")
    add_robot_data_argument(g)
    p.set_defaults(func=emulate)


def emulate(args) -> int:
    import sys
    import time


    calib = calibration.load(args.calibration)
    faults = Faults(mute=frozenset(args.mute), garbage_every=args.garbage_every, corrupt_every=args.corrupt_every,
                    hangup_after=args.hangup_after, stuck=frozenset(args.stuck))
    physics, robot = physical(args, calib)
    with BusEmulator(ids=sorted(calib.ids.values()), real_timing=args.real_timing, faults=faults,
                     bus=None if robot is None else robot.bus, physics=physics) as em:
        print(em.path, flush=True)
        how = "" if physics is None else (
            f", physical servos (gain {physics.kp:g} N·m/rad, latency {physics.figures.latency * 1000:g} ms, damping "
            f"{physics.damping:.4g} N·m·s/rad, friction {physics.friction:.4g} N·m, noise {physics.figures.noise:g} µs, "
            f"resolution {physics.figures.quantum:g} µs)")
        print(f"robonova emulate: {len(em.servos)} servos (calibration {calib.name!r}) on {em.path}"
              f"{', real 19200-baud timing' if args.real_timing else ''}{how}; Ctrl-C to stop", file=sys.stderr, flush=True)
        t0 = time.monotonic()
        activity = Activity(sys.stderr)
        try:
            while args.serve_for is None or time.monotonic() - t0 < args.serve_for:
                time.sleep(0.05)
                activity.update(em.frames, time.monotonic())
        except KeyboardInterrupt:
            pass
        activity.end()
        print(f"robonova emulate: {em.frames} frames received", file=sys.stderr)
    return 0


class Activity:
    """What the emulator receives, on stderr as it comes: at most one report a second, and only
    when frames arrived (a counter rewritten in place on a terminal, a line otherwise)."""

    EVERY = 1.0  # s

    def __init__(self, file):
        self.file, self.tty = file, file.isatty()
        self.shown, self.at, self.dirty = 0, None, False

    def update(self, frames: int, now: float) -> None:
        if self.at is None or frames == self.shown:  # idle: the next report counts from here
            self.at = now
            return
        if now - self.at < self.EVERY:
            return
        rate = (frames - self.shown) / (now - self.at)
        line = f"robonova emulate: {frames} frames received ({rate:.0f} frames/s)"
        print(f"\r{line}\x1b[K" if self.tty else line, end="" if self.tty else "\n", file=self.file, flush=True)
        self.shown, self.at, self.dirty = frames, now, self.tty

    def end(self) -> None:
        if self.dirty:
            print(file=self.file)


def physical(args, calib):
    """(``PhysicalServos`` or None, the robot or None) for the --servo-* flags."""

    given = [f for f in ("servo_latency", "servo_noise", "servo_damping", "servo_friction")
             if getattr(args, f) not in (None, 0.0)] + (["servo_quantum"] if args.servo_quantum != 1.0 else [])
    if args.servo_gain is None:
        if given:
            raise InvalidInput(f"--{given[0].replace('_', '-')} needs --servo-gain KP: the physical servos' model")
        return None, (load(args.urdf, robot_data=args.robot_data) if args.robot_data else None)
    robot = load(args.urdf, free_flyer=False, robot_data=args.robot_data)
    figures = ServoPhysics(gain=args.servo_gain, latency=args.servo_latency, damping=args.servo_damping,
                           friction=args.servo_friction, noise=args.servo_noise, quantum=args.servo_quantum,
                           seed=args.servo_seed)
    return PhysicalServos(figures, calib, robot), robot
