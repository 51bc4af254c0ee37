"""``robonova emulate``: a servo bus emulator on a pseudo-terminal."""

from __future__ import annotations

from .args import number


def register(sub) -> None:
    p = sub.add_parser("emulate", help="a servo bus emulator on a pseudo-terminal; prints its path")
    p.add_argument("--calibration", default="default", help="emulate the servos of this map (default: default)")
    p.add_argument("--real-timing", action="store_true", help="pace the bytes as 19200 baud 8N2 does")
    p.add_argument("--mute", action="append", type=number(0, 127, integer=True), default=[], metavar="ID",
                   help="a servo that never answers (repeat)")
    p.add_argument("--garbage-every", type=number(0, 10**9, integer=True), default=0, metavar="N",
                   help="noise before every N-th echo (0: never)")
    p.add_argument("--corrupt-every", type=number(0, 10**9, integer=True), default=0, metavar="N",
                   help="a bad echo checksum every N-th frame (0: never)")
    p.add_argument("--hangup-after", type=number(0, 10**9, integer=True), metavar="N",
                   help="go silent after N frames (default: never)")
    p.add_argument("--serve-for", type=number(0.0, 1e7, unit="s"), metavar="S",
                   help="stop after S seconds (default: until Ctrl-C)")
    p.set_defaults(func=emulate)


def emulate(args) -> int:
    import sys
    import time

    from ..robot import calibration
    from ..servo.emulator import BusEmulator, Faults

    calib = calibration.load(args.calibration)
    faults = Faults(mute=frozenset(args.mute), garbage_every=args.garbage_every, corrupt_every=args.corrupt_every,
                    hangup_after=args.hangup_after)
    with BusEmulator(ids=sorted(calib.ids.values()), real_timing=args.real_timing, faults=faults) as em:
        print(em.path, flush=True)
        print(f"robonova emulate: {len(em.servos)} servos (calibration {calib.name!r}) on {em.path}"
              f"{', real 19200-baud timing' if args.real_timing else ''}; Ctrl-C to stop", file=sys.stderr, flush=True)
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
