"""``robonova servos``: scan the bus: which servo ids answer, their positions, firmware."""

from __future__ import annotations

import sys

from ..errors import BusError, NoAnswer
from ..robot import calibration
from .args import add_bus_arguments, open_bus, parse_ids


def register(sub) -> None:
    p = sub.add_parser("servos", help="scan the bus: which servo ids answer, their positions, firmware")
    add_bus_arguments(p)
    p.add_argument("--ids", default="0-31", help="ids to scan, e.g. 0-31 or 0,5,9 (default 0-31)")
    p.set_defaults(func=servos)


def servos(args) -> int:
    calib = calibration.load(args.calibration)
    names = {s.id: s.joint for s in calib.servos}
    found = []
    with open_bus(args) as bus:
        for i in parse_ids(args.ids):
            try:
                pulse = bus.read_position(i, args.speed_byte)
            except NoAnswer:
                continue
            found.append(i)
            joint = names.get(i)
            rad = round(float(calib.from_pulses([joint], [pulse])[0]), 3) + 0.0 if joint else 0.0  # no "-0.000"
            angle = "" if joint is None else f" = {rad:+.3f} rad"
            print(f"servo {i:3d}  {joint or '(not in the calibration)':<18} {pulse:5d} µs{angle}")
        try:
            version, sid = bus.id_version()
            note = f"firmware 0x{version:02X} (id {sid})" if len(found) == 1 else (
                f"firmware: 0x{version:02X} ANDed over {len(found)} servos (0xE7 answers all at once: "
                "scan one servo alone to read its version)")
        except BusError:
            note = "firmware: no answer to 0xE7"
    missing = [s.joint for s in calib.servos if s.id not in found]
    print(f"{len(found)} servo{'s' if len(found) != 1 else ''} answer on {args.port}; {note}")
    if missing:
        print(f"calibration {calib.name!r}: no answer for {', '.join(missing)}", file=sys.stderr)
    return 0 if found else 1
