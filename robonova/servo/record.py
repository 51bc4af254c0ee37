"""The record of ``robonova send --record``: desired vs measured positions (its figure:
``robonova.figures.record``).

One row per frame and moving servo: the desired pulse always, the measured one in the
frames where that servo was read back (``--read-per-frame`` servos a frame, in turn).
"""

from __future__ import annotations

import csv
import io

import numpy as np

from ..errors import InvalidInput, TableError
from ..files import write_text
from ..robot.calibration import Calibration

COLUMNS = ("t", "servo_id", "joint", "desired_pulse_us", "measured_pulse_us", "desired_rad", "measured_rad")


def write_record(path, rows, calib: Calibration) -> None:
    """Write the readings ``rows`` (each ``(t, servo_id, joint, desired_us, measured_us or None)``)
    as a record ``read_record`` reads; a bad row is an ``InvalidInput`` naming it."""
    if not isinstance(calib, Calibration):
        raise InvalidInput(f"calib must be a Calibration, not {type(calib).__name__}")
    try:
        rows = list(rows)
    except TypeError:
        raise InvalidInput(f"rows must be a list of (t, servo_id, joint, desired_us, measured_us), not {rows!r}") from None
    for i, row in enumerate(rows):
        _check_row(i, row, calib)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for t, sid, joint, desired, measured in rows:
        qd = float(calib.from_pulses([joint], [desired])[0])
        qm = "" if measured is None else f"{float(calib.from_pulses([joint], [measured])[0]):.6f}"
        w.writerow([f"{t:.4f}", sid, joint, desired, "" if measured is None else measured, f"{qd:.6f}", qm])
    write_text(path, buf.getvalue())


def _check_row(i: int, row, calib: Calibration) -> None:
    def number(v) -> bool:
        return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and bool(np.isfinite(v))

    def whole(v) -> bool:
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    if not isinstance(row, (tuple, list)) or len(row) != 5:
        raise InvalidInput(f"rows[{i}] must be (t, servo_id, joint, desired_us, measured_us), not {row!r}")
    t, sid, joint, desired, measured = row
    if not number(t) or t < 0:
        raise InvalidInput(f"rows[{i}]: t = {t!r} must be a finite number of seconds >= 0")
    if not whole(sid):
        raise InvalidInput(f"rows[{i}]: servo_id = {sid!r} must be a whole number")
    if not isinstance(joint, str) or joint not in calib.ids:
        raise InvalidInput(f"rows[{i}]: joint {joint!r} is not one of the calibration's joints")
    for name, v in (("desired_us", desired), ("measured_us", measured)):
        if (v is not None or name == "desired_us") and not whole(v):
            raise InvalidInput(f"rows[{i}]: {name} = {v!r} must be a whole number of µs"
                               f"{' (or None: not read)' if name == 'measured_us' else ''}")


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
