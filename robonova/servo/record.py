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
from ..robot.calibration import Calibration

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


#: the most readings a record may hold (an hour of 18 servos at 25 frames/s)
MAX_ROWS = 18 * 25 * 3600


def read_record(path) -> list[dict[str, str]]:
    """The rows of a send record as {column: cell}, every cell checked: ``TableError`` names the
    file, the line and the column of the first bad one."""
    import math

    from ..files import read_csv
    from ..joints import NAMES

    rows = read_csv(path, error=lambda p, reason, line=None: TableError(p, reason, line=line), max_rows=MAX_ROWS + 1)
    if not rows or tuple(rows[0]) != COLUMNS:
        raise TableError(path, f"not a send record (columns {', '.join(COLUMNS)})", line=1)
    if len(rows) < 2:
        raise TableError(path, "no readings", line=2)
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(COLUMNS):
            raise TableError(path, f"{len(row)} cells, expected {len(COLUMNS)}", line=line)
        r = dict(zip(COLUMNS, row))
        if r["joint"] not in NAMES:
            raise TableError(path, f"{r['joint']!r} is not a joint", line=line, column="joint")
        for c in ("t", "servo_id", "desired_pulse_us", "measured_pulse_us", "desired_rad", "measured_rad"):
            if r[c] == "" and c.startswith("measured"):
                continue
            try:
                v = float(r[c])
            except ValueError:
                raise TableError(path, f"{r[c]!r} is not a number", line=line, column=c) from None
            if not math.isfinite(v):
                raise TableError(path, f"{r[c]!r} is not a finite number", line=line, column=c)
        if (r["measured_pulse_us"] == "") != (r["measured_rad"] == ""):
            raise TableError(path, "measured_pulse_us and measured_rad must both be given or both be empty", line=line)
        out.append(r)
    return out
