"""The record of ``robonova send --record``: desired vs measured positions (its figure:
``robonova.figures.record``).

One row per frame and moving servo: the desired pulse always, the measured one in the
frames where that servo was read back (``--read-per-frame`` servos a frame, in turn).
"""

from __future__ import annotations

import csv
import io

from ..errors import TableError
from ..files import write_text
from ..model.calibration import Calibration

COLUMNS = ("t", "servo_id", "joint", "desired_pulse_us", "measured_pulse_us", "desired_rad", "measured_rad")


def write_record(path, rows, calib: Calibration) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for t, sid, joint, desired, measured in rows:
        qd = float(calib.from_pulses([joint], [desired])[0])
        qm = "" if measured is None else f"{float(calib.from_pulses([joint], [measured])[0]):.6f}"
        w.writerow([f"{t:.4f}", sid, joint, desired, "" if measured is None else measured, f"{qd:.6f}", qm])
    write_text(path, buf.getvalue())


def read_record(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise TableError(path, f"cannot read it ({e.strerror})") from e
    if not rows or tuple(rows[0]) != COLUMNS:
        raise TableError(path, f"not a send record (columns {', '.join(COLUMNS)})", line=1)
    return rows
