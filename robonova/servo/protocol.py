"""The HMI serial protocol of the HSR-8498HB (docs/servo-protocol.md, the thesis's Tables 3.5 and 3.6).

Every command is seven bytes, ``0x80, command, p1, p2, checksum, 0x00, 0x00``, with
``checksum = (256 - (0x80 + command + p1 + p2) % 256) % 256`` (eq. 3.2); the host sends the
last two as zeros and the addressed servo answers in them. Servo 0 to 0° (1500 µs):
``80 00 05 DC 9F 00 00``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ProtocolError
from ..robot import robot_data

HEADER = 0x80
FRAME_LEN = 7
MAX_ID = 0x7F

#: the line's figures live in the robot data (``[bus]`` of robot.toml), which the ``Robot``
#: carries and the sender takes as an argument; these module names give the *shipped* line's
#: figures, read when first asked for (never at import): BAUD 19200, BITS_PER_BYTE 11,
#: BYTES_PER_S 1745.45, COMMANDS_PER_S 249.35
_SHIPPED = {"BAUD": "baud", "BITS_PER_BYTE": "bits_per_byte", "BYTES_PER_S": "bytes_per_s",
            "COMMANDS_PER_S": "commands_per_s"}


def shipped_bus():
    """The shipped robot data's line (``robot_data.Bus``)."""

    return robot_data.load().bus


def __getattr__(name: str):
    if name in _SHIPPED:
        return getattr(shipped_bus(), _SHIPPED[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Command:
    """One command of Tables 3.5/3.6: its byte, parameters and fixed answer bytes (or None)."""

    name: str
    code: int | None  # None: the servo id is the command byte (move)
    p1: str
    p2: str
    answer: tuple  # (a1, a2): an int is a fixed byte, a str names the data
    meaning: str


COMMANDS = {c.name: c for c in (
    Command("move", None, "pos high", "pos low", (0x00, 0x00), "move servo id to position"),
    Command("read_eeprom", 0xE1, "addr", "0x00", ("data", 0x03), "read EEPROM"),
    Command("write_eeprom", 0xE2, "addr", "data", (0x03, 0x03), "write EEPROM"),
    Command("read_ram", 0xE3, "addr", "0x00", ("data", 0x03), "read RAM"),
    Command("write_ram", 0xE4, "addr", "data", (0x03, 0x03), "write RAM"),
    Command("read_position", 0xE5, "0x00", "0x00", ("pos high", "pos low"), "read position (servo on the bus)"),
    Command("move_all", 0xE6, "pos high", "pos low", (0x00, 0x00), "move all servos on the bus"),
    Command("read_id_version", 0xE7, "0x00", "0x00", ("version", "id"), "read id and version"),
    Command("read_pulse_voltage", 0xE8, "0x00", "0x00", ("pulse width", "voltage"), "read pulse width and voltage"),
    Command("speed_position", 0xE9, "id", "speed", ("pos high", "pos low"), "set a servo's speed, read its position"),
    Command("select_parameter", 0xEA, "0x00", "1/2/3", (0x03, 0x06), "select the parameter to control"),
    Command("run", 0xEB, "0x00", "1/0", (0x03, 0x06), "start / stop the servos on the bus"),
    Command("release", 0xEF, "0x00", "0x00", (0x03, 0x06), "release (disable) the servos"),
)}
BY_CODE = {c.code: c for c in COMMANDS.values() if c.code is not None}


def checksum(cmd: int, p1: int, p2: int) -> int:
    """eq. 3.2"""
    return (256 - (HEADER + cmd + p1 + p2) % 256) % 256


def _byte(name, v) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 0xFF:
        raise ProtocolError(f"{name} must be a byte 0..255, not {v!r}")
    return v


def frame(cmd: int, p1: int = 0, p2: int = 0) -> bytes:
    """The seven bytes of a command (answer slots zero)."""
    cmd, p1, p2 = _byte("command", cmd), _byte("p1", p1), _byte("p2", p2)
    return bytes([HEADER, cmd, p1, p2, checksum(cmd, p1, p2), 0, 0])


def split_pulse(pulse: int) -> tuple[int, int]:
    if isinstance(pulse, bool) or not isinstance(pulse, int) or not 0 <= pulse <= 0xFFFF:
        raise ProtocolError(f"a pulse must be 0..65535 µs, not {pulse!r}")
    return pulse >> 8, pulse & 0xFF


def encode(name: str, *args) -> bytes:
    """The frame of a command by name, e.g. ``encode("move", 0, 1500)``.

    move(id, pulse), read_eeprom(addr), write_eeprom(addr, data), read_ram(addr),
    write_ram(addr, data), read_position(), move_all(pulse), read_id_version(),
    read_pulse_voltage(), speed_position(id, speed), select_parameter(n), run(on), release().
    """
    if name not in COMMANDS:
        raise ProtocolError(f"unknown command {name!r}; commands: {', '.join(COMMANDS)}")
    try:
        if name == "move":
            servo_id, pulse = args
            if not isinstance(servo_id, int) or not 0 <= servo_id <= MAX_ID:
                raise ProtocolError(f"a servo id is 0..127, not {servo_id!r}")
            return frame(servo_id, *split_pulse(pulse))
        code = COMMANDS[name].code
        assert code is not None  # only "move" has no command byte of its own
        if name == "move_all":
            return frame(code, *split_pulse(*args))
        if name in ("read_eeprom", "read_ram"):
            return frame(code, args[0], 0)
        if name in ("write_eeprom", "write_ram", "speed_position"):
            if name == "speed_position" and not 0 <= args[0] <= MAX_ID:
                raise ProtocolError(f"a servo id is 0..127, not {args[0]!r}")
            return frame(code, args[0], args[1])
        if name == "select_parameter":
            if args[0] not in (1, 2, 3):
                raise ProtocolError(f"select_parameter takes 1, 2 or 3, not {args[0]!r}")
            return frame(code, 0, args[0])
        if name == "run":
            return frame(code, 0, 1 if args[0] else 0)
        if args:
            raise TypeError
        return frame(code)
    except (TypeError, ValueError, IndexError) as e:
        if isinstance(e, ProtocolError):
            raise
        raise ProtocolError(f"{name}: wrong arguments {args!r}") from None


@dataclass(frozen=True)
class Decoded:
    """A frame read back: the command, its parameters and the answer slots."""

    command: Command
    servo_id: int | None  # move: the id in the command byte; speed_position: p1
    p1: int
    p2: int
    a1: int
    a2: int

    @property
    def pulse_param(self) -> int:
        return (self.p1 << 8) | self.p2

    def answer(self):
        """The answer's value: a pulse, (data,), (version, id), (pulse, voltage), or None
        for commands with fixed answers. Raises ``ProtocolError`` when fixed bytes differ."""
        c = self.command
        for i, (want, got) in enumerate(zip(c.answer, (self.a1, self.a2))):
            if isinstance(want, int) and want != got:
                raise ProtocolError(f"{c.name}: answer byte {i + 1} is 0x{got:02X}, expected 0x{want:02X}")
        if c.answer == ("pos high", "pos low"):
            return (self.a1 << 8) | self.a2
        if c.answer[1] == 0x03 and c.answer[0] == "data":
            return self.a1
        if isinstance(c.answer[0], str):
            return self.a1, self.a2
        return None


def decode(data: bytes) -> Decoded:
    """Parse seven bytes (a command with its answer slots), checking header and checksum."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ProtocolError(f"a frame is 7 bytes, not a {type(data).__name__}")
    if len(data) != FRAME_LEN:
        raise ProtocolError(f"a frame is 7 bytes, not {len(data)}")
    h, cmd, p1, p2, cs, a1, a2 = data
    if h != HEADER:
        raise ProtocolError(f"frame starts with 0x{h:02X}, not 0x80")
    if cs != checksum(cmd, p1, p2):
        raise ProtocolError(f"bad checksum 0x{cs:02X} (expected 0x{checksum(cmd, p1, p2):02X})")
    if cmd <= MAX_ID:
        return Decoded(COMMANDS["move"], cmd, p1, p2, a1, a2)
    if cmd not in BY_CODE:
        raise ProtocolError(f"unknown command byte 0x{cmd:02X}")
    c = BY_CODE[cmd]
    return Decoded(c, p1 if c.name == "speed_position" else None, p1, p2, a1, a2)


def hexs(data: bytes) -> str:
    return " ".join(f"{b:02X}" for b in data)
