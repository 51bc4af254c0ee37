"""A bus of emulated HSR-8498HB servos on a pseudo-terminal.

The servos turn toward their targets at the HSR-8498HB's top speed (364.5 °/s), so a
record shows measured positions lagging the desired ones as a real robot's would.

``BusEmulator`` opens a pty; the host opens its ``path`` with pyserial as it would open
``/dev/ttyAMA0``. Like the real one-wire bus it echoes every byte the host sends, with
the addressed servo's answer in place of the two trailing zeros (several servos answering
the same broadcast are ANDed, as on an open-collector line). Servos keep a position,
speed, EEPROM/RAM, id and firmware version; ``real_timing`` paces the bytes as 19200
baud 8N2 carries them. Faults for tests and rehearsals: ``mute`` ids that never answer,
``garbage_every`` frames a burst of noise before the echo, ``corrupt_every`` frames a
damaged echo checksum, ``hangup_after`` frames silence (or a closed line with
``hangup="close"``).

``physics`` (a ``physics.PhysicalServos``) makes the servos move like physical ones instead,
each driving its link's load with the robot hung by the torso: read-backs then come from that
motion (with noise and the read-back's resolution), not from the last command.
"""

from __future__ import annotations

import os
import random
import select
import termios
import threading
import time
import tty
from dataclasses import dataclass, field

from .protocol import BY_CODE, FRAME_LEN, HEADER, MAX_ID, checksum, shipped_bus

SPIN = 0.001  # s: the last part of a byte-timing wait is spun, not slept

#: the HSR-8498HB's 364.5 °/s, in µs of pulse per second (10 µs a degree)
SLEW_US_PER_S = 3645.0


@dataclass
class EmulatedServo:
    """A servo that turns toward its target at the servo's top speed (``slew`` µs/s)."""

    id: int
    pulse: int = 1500
    target: int = 1500
    slew: float = SLEW_US_PER_S
    since: float = 0.0  # when ``pulse`` was last brought up to date
    speed: int = 0
    version: int = 0x10
    running: bool = True
    eeprom: bytearray = field(default_factory=lambda: bytearray(256))
    ram: bytearray = field(default_factory=lambda: bytearray(256))
    voltage: int = 66  # 6.6 V in tenths

    def __post_init__(self):
        self.eeprom[0x29] = self.id  # where this emulator keeps the id

    def update(self, now: float) -> int:
        step = self.slew * max(0.0, now - self.since)
        self.pulse = int(round(self.target if abs(self.target - self.pulse) <= step else
                               self.pulse + step * (1 if self.target > self.pulse else -1)))
        self.since = now
        return self.pulse

    def command(self, target: int, now: float) -> None:
        self.update(now)
        self.target = target


@dataclass
class Faults:
    mute: frozenset = frozenset()
    garbage_every: int = 0
    corrupt_every: int = 0
    hangup_after: int | None = None
    hangup: str = "silent"  # or "close"
    stuck: frozenset = frozenset()  # ids that answer but never move (a stalled servo)


class BusEmulator:
    def __init__(self, ids=range(18), pulses=None, real_timing: bool = False, faults: Faults | None = None,
                 seed: int = 0, echo: bool = True, bus=None, physics=None):
        self.servos = {i: EmulatedServo(i) for i in ids}
        for i, p in (pulses or {}).items():
            self.servos[i].pulse = self.servos[i].target = int(p)
        self.real_timing = real_timing
        self.physics = physics  # None: ideal servos turning toward their targets at top speed
        self.bytes_per_s = shipped_bus().bytes_per_s if bus is None else bus.bytes_per_s
        self.echo = echo  # False: an adapter with separate RX/TX lines returns only the answers
        self.faults = faults or Faults()
        self.rng = random.Random(seed)
        self.frames = 0  # complete frames received
        self.log: list[tuple[float, bytes]] = []  # (monotonic time, frame bytes as received)
        self._buf = bytearray()
        self._line_free = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.master: int | None = None
        self.slave: int | None = None
        self.path: str | None = None

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> str:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave, termios.TCSANOW)
        path = os.ttyname(self.slave)
        self.path = path
        thread = threading.Thread(target=self._run, name="robonova-bus-emulator", daemon=True)
        self._thread = thread
        thread.start()
        return path

    def stop(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(timeout=2)
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    # --- the bus --------------------------------------------------------------------------

    def _write(self, data: bytes) -> None:
        if self.real_timing:  # the line is busy len(data) byte times after it was last free
            self._line_free = max(self._line_free, time.monotonic()) + len(data) / self.bytes_per_s
            # sleep to within a millisecond, then spin: a thread's wake-up is late by ~0.1-1 ms
            # here, and that, per command, is a tenth of the wire time of a frame
            delay = self._line_free - time.monotonic()
            if delay > SPIN:
                time.sleep(delay - SPIN)
            while time.monotonic() < self._line_free:
                pass
        if self.master is not None:
            os.write(self.master, data)

    def _run(self) -> None:
        while not self._stop.is_set() and self.master is not None:
            master = self.master
            try:
                ready, _, _ = select.select([master], [], [], 0.02 if self.physics is None else 0.005)
                if self.physics is not None:
                    self.physics.advance(time.monotonic())  # the servos move between frames too
                if not ready:
                    continue
                chunk = os.read(master, 256)
            except OSError:
                return
            self._buf += chunk
            self._consume()

    def _consume(self) -> None:
        while True:
            start = self._buf.find(bytes([HEADER]))
            if start < 0:
                self._buf.clear()
                return
            del self._buf[:start]
            if len(self._buf) < FRAME_LEN:
                return
            frame = bytes(self._buf[:FRAME_LEN])
            if frame[4] != checksum(frame[1], frame[2], frame[3]):
                # not a frame start: the servos ignore it; drop the byte and look again
                del self._buf[:1]
                continue
            del self._buf[:FRAME_LEN]
            self._handle(frame)
            if self.master is None:
                return

    def _handle(self, frame: bytes) -> None:
        self.frames += 1
        self.log.append((time.monotonic(), frame))
        f = self.faults
        if f.hangup_after is not None and self.frames > f.hangup_after:
            if f.hangup == "close" and self.master is not None:
                os.close(self.master)
                self.master = None
                self._stop.set()
            return  # silent: the line is dead
        answer = self._answer(frame)
        if not self.echo:
            if answer is not None:
                self._write(bytes(answer))
            return
        echo = bytearray(frame[:5]) + bytes(answer if answer is not None else frame[5:])
        if f.corrupt_every and self.frames % f.corrupt_every == 0:
            echo[4] ^= 0x5A
        if f.garbage_every and self.frames % f.garbage_every == 0:
            noise = bytes(self.rng.randrange(0, 0x80) for _ in range(self.rng.randrange(1, 6)))
            self._write(noise)
        self._write(bytes(echo))

    def _physical(self, s: EmulatedServo) -> int:
        """A read-back from the physical servos (``s.pulse`` keeps it, for the record)."""
        assert self.physics is not None
        if s.id in self.physics.col:
            s.pulse = self.physics.read(s.id, time.monotonic())
        return s.pulse

    def _answering(self, servo_id):
        s = self.servos.get(servo_id)
        return None if s is None or servo_id in self.faults.mute else s

    def _broadcast_answer(self, fn):
        answers = [fn(s) for i, s in self.servos.items() if i not in self.faults.mute]
        if not answers:
            return None
        a1 = a2 = 0xFF
        for x, y in answers:  # open collector: a low bit from any servo wins
            a1 &= x
            a2 &= y
        return a1, a2

    def _answer(self, frame: bytes):
        _, cmd, p1, p2, _, _, _ = frame
        if cmd <= MAX_ID:
            s = self._answering(cmd)
            if s is not None and cmd in self.faults.stuck:
                return 0x00, 0x00  # it takes the command and stays where it is
            if s is not None:
                s.command((p1 << 8) | p2, time.monotonic())
                if self.physics is not None:
                    self.physics.command(cmd, (p1 << 8) | p2, time.monotonic())
                return 0x00, 0x00
            return None
        name = BY_CODE[cmd].name if cmd in BY_CODE else None
        if name == "speed_position":
            s = self._answering(p1)
            if s is None:
                return None
            s.speed = p2
            pulse = s.update(time.monotonic()) if self.physics is None else self._physical(s)
            return pulse >> 8, pulse & 0xFF
        if name == "move_all":
            for s in self.servos.values():
                s.command((p1 << 8) | p2, time.monotonic())
                if self.physics is not None:
                    self.physics.command(s.id, (p1 << 8) | p2, time.monotonic())
            return self._broadcast_answer(lambda s: (0x00, 0x00))
        if name == "read_position":
            now = time.monotonic()
            if self.physics is not None:
                return self._broadcast_answer(lambda s: ((p := self._physical(s)) >> 8, p & 0xFF))
            return self._broadcast_answer(lambda s: (s.update(now) >> 8, s.pulse & 0xFF))
        if name == "read_id_version":
            return self._broadcast_answer(lambda s: (s.version, s.id))
        if name == "read_pulse_voltage":
            return self._broadcast_answer(lambda s: (min(255, s.pulse // 10), s.voltage))
        if name in ("read_eeprom", "read_ram"):
            mem = "eeprom" if name == "read_eeprom" else "ram"
            return self._broadcast_answer(lambda s: (getattr(s, mem)[p1], 0x03))
        if name in ("write_eeprom", "write_ram"):
            mem = "eeprom" if name == "write_eeprom" else "ram"
            for s in self.servos.values():
                if s.id not in self.faults.mute:
                    getattr(s, mem)[p1] = p2
            return self._broadcast_answer(lambda s: (0x03, 0x03))
        if name == "select_parameter":
            return self._broadcast_answer(lambda s: (0x03, 0x06))
        if name == "run":
            for s in self.servos.values():
                s.running = bool(p2)
            return self._broadcast_answer(lambda s: (0x03, 0x06))
        if name == "release":
            for s in self.servos.values():
                s.running = False
            return self._broadcast_answer(lambda s: (0x03, 0x06))
        return None
