"""The host end of the one-wire servo bus, over pyserial.

On the HMI bus the host reads back what it sends, with the addressed servo's answer in
place of the two trailing zeros. ``ServoBus.transact`` writes a frame, finds its echo in
what comes back (skipping garbage before it: resynchronisation), checks it, and returns
the two answer bytes. Adapters that do not echo (separate RX/TX) return only the answer:
``echo=False``. Every failure is a ``BusError`` naming the port, the servo and the time.
"""

from __future__ import annotations

import time

from .. import optional
from ..errors import BadEcho, BusError, BusTimeout, NoAnswer, PortError  # noqa: F401 (re-exported)
from . import protocol as P

#: garbage tolerated before an echo before the bus counts as broken
MAX_GARBAGE = 64
#: what a read or write that fails means, whatever the words of the OS or pyserial (EIO, "device
#: reports readiness to read but returned no data", ...), which race with each other
LINE_DOWN = "the line went down (the port closed, or the adapter was unplugged)"


def open_serial(port: str, timeout: float = 0.02, baud: int | None = None):
    """A pyserial port at 19200 8N2 (``port`` may be a pyserial URL such as ``loop://``;
    ``baud``: the robot data's ``[bus] baud``, default the shipped one)."""
    serial = optional.load("serial")

    try:
        return serial.serial_for_url(port, baudrate=baud or P.shipped_bus().baud, bytesize=serial.EIGHTBITS,
                                     parity=serial.PARITY_NONE, stopbits=serial.STOPBITS_TWO, timeout=timeout, exclusive=True)
    except serial.SerialException as e:
        text = str(e)
        if "No such file" in text or "FileNotFoundError" in text:
            reason = "no such port (is the adapter plugged in? on a Raspberry Pi enable the UART)"
        elif "ermission" in text:
            reason = "permission denied (add yourself to the dialout group, or run as a user who may use it)"
        elif "busy" in text.lower() or "lock" in text.lower() or "Resource temporarily unavailable" in text:
            reason = "busy: another program has it open"
        else:
            reason = text
        raise PortError(port, f"cannot open it: {reason}") from e
    except (OSError, ValueError) as e:
        raise PortError(port, f"cannot open it: {e}") from e


class ServoBus:
    def __init__(self, ser, port: str | None = None, echo: bool = True, timeout: float = 0.1):
        self.ser = ser
        self.port = port or getattr(ser, "port", None) or "serial port"
        self.echo = echo
        self.timeout = timeout
        self.t = None  # walk time for error messages, set by the sender
        self.garbage_skipped = 0
        self.transactions = 0
        self.bytes_sent = 0

    @classmethod
    def open(cls, port: str, echo: bool = True, timeout: float = 0.1, baud: int | None = None) -> ServoBus:
        return cls(open_serial(port, baud=baud), port, echo, timeout)

    def close(self) -> None:
        try:
            self.ser.close()
        except Exception:  # noqa: BLE001 - closing a dead port must not hide the first error
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- one command ----------------------------------------------------------------------

    def _read_until(self, n_or_prefix, deadline, servo):
        serial = optional.load("serial")

        buf = bytearray()
        while True:
            try:
                chunk = self.ser.read(max(1, self.ser.in_waiting or 1))
            except (serial.SerialException, OSError) as e:
                raise BusError(self.port, LINE_DOWN, servo, self.t) from e
            if chunk:
                buf += chunk
                yield buf
            elif time.monotonic() > deadline:
                return

    def transact(self, frame: bytes, servo: int | None = None) -> tuple[int, int]:
        """Send one frame; return its two answer bytes (after checking the echo)."""
        serial = optional.load("serial")

        self.transactions += 1
        try:
            self.ser.write(frame)
            self.bytes_sent += len(frame)
        except (serial.SerialException, OSError) as e:
            raise BusError(self.port, f"cannot write: {LINE_DOWN}", servo, self.t) from e
        deadline = time.monotonic() + self.timeout
        if not self.echo:
            got = b""
            for buf in self._read_until(2, deadline, servo):
                if len(buf) >= 2:
                    got = bytes(buf[:2])
                    break
            if len(got) < 2:
                raise BusTimeout(self.port, f"no answer within {self.timeout * 1000:.0f} ms", servo, self.t)
            return got[0], got[1]
        prefix = bytes(frame[:5])
        last = bytearray()
        for buf in self._read_until(7, deadline, servo):
            last = buf
            i = buf.find(prefix)
            if i >= 0 and len(buf) >= i + P.FRAME_LEN:
                self.garbage_skipped += i
                return buf[i + 5], buf[i + 6]
            if len(buf) > MAX_GARBAGE + P.FRAME_LEN:
                break
        self.garbage_skipped += len(last)
        if not last:
            raise BusTimeout(self.port, f"no echo within {self.timeout * 1000:.0f} ms (is the bus powered and "
                             "connected? for an adapter that does not echo, use --no-echo)", servo, self.t)
        j = last.find(bytes(prefix[:4]))
        if j >= 0 and len(last) >= j + 5:
            raise BadEcho(self.port, f"bad checksum in the echo (0x{last[j + 4]:02X}, sent 0x{prefix[4]:02X})",
                          servo, self.t)
        raise BadEcho(self.port, f"the echo of {P.hexs(frame)} did not come back; got {P.hexs(bytes(last[:16]))}"
                      f"{' ...' if len(last) > 16 else ''}", servo, self.t)

    # --- commands ---------------------------------------------------------------------------

    def move(self, servo_id: int, pulse: int) -> None:
        self.transact(P.encode("move", servo_id, int(pulse)), servo_id)

    def read_position(self, servo_id: int, speed: int = 0) -> int:
        """Pulse (µs) of one servo, by 0xE9 (which also sets its speed byte)."""
        a1, a2 = self.transact(P.encode("speed_position", servo_id, speed), servo_id)
        pulse = (a1 << 8) | a2
        if pulse == 0:
            raise NoAnswer(self.port, "does not answer (its answer slots stayed empty)", servo_id, self.t)
        return pulse

    def id_version(self) -> tuple[int, int]:
        """(version, id) by 0xE7: meaningful with one servo on the bus."""
        a1, a2 = self.transact(P.encode("read_id_version"))
        if (a1, a2) == (0, 0):
            raise NoAnswer(self.port, "no servo answered the id/version request", None, self.t)
        return a1, a2

    def release(self) -> None:
        """0xEF: release (disable) the servos on the bus."""
        a1, a2 = self.transact(P.encode("release"))
        if (a1, a2) != (0x03, 0x06):
            raise NoAnswer(self.port, f"release not acknowledged (answer {a1:02X} {a2:02X})", None, self.t)

    def command(self, name: str, *args):
        """Any command of the protocol by name; returns its decoded answer."""
        frame = P.encode(name, *args)
        a1, a2 = self.transact(frame, args[0] if name in ("move", "speed_position") else None)
        return P.decode(frame[:5] + bytes([a1, a2])).answer()
