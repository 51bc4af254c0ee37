"""The record of ``robonova send --record``: desired vs measured positions (its figure:
``robonova.figures.record``).

One row per frame and moving servo: the desired pulse always, the measured one in the
frames where that servo was read back (``--read-per-frame`` servos a frame, in turn). With a
prediction (what ``send`` writes), two more columns: ``predicted_rad``, where the servo model
says the joint is (``predict``), and ``departure_bound_rad``, the bound a servo's largest
departure from it is judged against (``departures``; docs/servo-protocol.md, "Read-back
during a walk").
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from ..dynamics.torque import torque_profile_from_table
from ..errors import InvalidInput, TableError
from ..files import read_csv, write_text
from ..joints import NAMES
from ..robot.calibration import Calibration
from .physics import implicit_velocity

COLUMNS = ("t", "servo_id", "joint", "desired_pulse_us", "measured_pulse_us", "desired_rad", "measured_rad")
PREDICTED_COLUMNS = COLUMNS + ("predicted_rad", "departure_bound_rad")
#: a servo whose read-back departs farther than this from the model's prediction is named (rad): 5°
DEPARTURE_BOUND = math.radians(5.0)


class Prediction:
    """Where the servo model puts each joint while ``send`` streams ``plan`` (docs/servo-protocol.md,
    "Read-back during a walk"): every command arrives in its slot of its frame (the k-th
    command of a frame at t_f + (k + 1) / commands_per_s) and acts ``servo.latency`` later;
    the servo then gives kp (u - q), clamped at the stall torque, against the planned joint
    torque tau(t) (the table's, the load the servo targets were made for), its back-EMF damping
    and friction: b q' + f s(q') = clip(kp (u - q), -S, S) - tau. Under the commands of a table
    sampled finely this is the planned angle (the targets are q + (tau + b q' + f s) / kp);
    the frames' steps and the latency make it lag. Integrated at 1 ms from the first row."""

    def __init__(self, plan, table, robot, calib, dt: float = 0.001):
        servo = robot.servo
        self.plan, self.cps = plan, plan.commands_per_s
        col = {int(i): n for n, i in enumerate(plan.ids)}
        arrivals = []  # (time, column, target rad)
        for k in range(1, len(plan.t)):
            for slot, (sid, pulse) in enumerate(plan.commands(k)):
                target = float(calib.from_pulses([plan.joints[col[sid]]], [pulse], servo)[0])
                arrivals.append((plan.t[k] + (slot + 1) / self.cps + servo.latency, col[sid], target))
        arrivals.sort(key=lambda a: a[0])
        tau_table = torque_profile_from_table(robot, table, strict=False).tau  # (N, 18) NAMES order
        order = [NAMES.index(j) for j in plan.joints]
        self.t = np.arange(plan.t[0], plan.t[-1] + 0.5, dt)
        tau = np.column_stack([np.interp(self.t, table.t, tau_table[:, j]) for j in order])
        u = calib.from_pulses(list(plan.joints), plan.pulses[0], servo)
        q = np.array([np.interp(plan.t[0], table.t, table.joints[:, j]) for j in order])
        kp, stall, b, f = servo.position_gain, servo.stall_torque(), servo.back_emf_damping(), servo.friction_loss
        out = np.empty((len(self.t), len(order)))
        a_i = 0
        for i, ti in enumerate(self.t):
            while a_i < len(arrivals) and arrivals[a_i][0] <= ti:
                u[arrivals[a_i][1]] = arrivals[a_i][2]
                a_i += 1
            out[i] = q
            drive = np.clip(kp * (u - q), -stall, stall) - tau[i]
            q = q + dt * implicit_velocity(drive, b, f)
        self.q = out
        self.col = {j: n for n, j in enumerate(plan.joints)}

    def read_time(self, t: float) -> float:
        """When the read-back of the frame at table time ``t`` happens: after that frame's moves."""
        k = int(np.clip(np.searchsorted(self.plan.t, t - 1e-9), 0, len(self.plan.t) - 1))
        return float(t) + (len(self.plan.commands(k)) + 0.5) / self.cps

    def __call__(self, t: float, joint: str) -> float:
        """The predicted angle (rad) of ``joint`` read back in the frame at table time ``t``."""
        return float(np.interp(self.read_time(t), self.t, self.q[:, self.col[joint]]))


@dataclass(frozen=True)
class Departure:
    joint: str
    servo_id: int
    largest: float  # rad, |measured - predicted| at its largest
    t: float  # s, table time
    reads: int

    def beyond(self, bound: float) -> bool:
        return self.largest > bound


def departures(rows, calib: Calibration, predict) -> dict[str, Departure]:
    """Per joint read back: its largest departure from ``predict(t, joint)`` and when."""
    out: dict[str, Departure] = {}
    for t, sid, joint, _desired, measured in rows:
        if measured is None:
            continue
        d = abs(float(calib.from_pulses([joint], [measured])[0]) - predict(t, joint))
        old = out.get(joint)
        if old is None or d > old.largest:
            out[joint] = Departure(joint, int(sid), d, float(t), (old.reads if old else 0) + 1)
        else:
            out[joint] = Departure(joint, old.servo_id, old.largest, old.t, old.reads + 1)
    return out


def write_record(path, rows, calib: Calibration, predict=None, bound: float = DEPARTURE_BOUND) -> None:
    """Write the readings ``rows`` (each ``(t, servo_id, joint, desired_us, measured_us or None)``)
    as a record ``read_record`` reads; with ``predict`` (a ``Prediction``), the predicted columns
    too. A bad row is an ``InvalidInput`` naming it."""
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
    w.writerow(COLUMNS if predict is None else PREDICTED_COLUMNS)
    for t, sid, joint, desired, measured in rows:
        qd = float(calib.from_pulses([joint], [desired])[0])
        qm = "" if measured is None else f"{float(calib.from_pulses([joint], [measured])[0]):.6f}"
        row = [f"{t:.4f}", sid, joint, desired, "" if measured is None else measured, f"{qd:.6f}", qm]
        if predict is not None:
            row += [f"{predict(t, joint):.6f}", f"{bound:.6f}"]
        w.writerow(row)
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

    rows = read_csv(path, error=lambda p, reason, line=None: TableError(p, reason, line=line), max_rows=MAX_ROWS + 1)
    if not rows or tuple(rows[0]) not in (COLUMNS, PREDICTED_COLUMNS):
        raise TableError(path, f"not a send record (columns {', '.join(COLUMNS)}[, {', '.join(PREDICTED_COLUMNS[7:])}])",
                         line=1)
    columns = tuple(rows[0])
    if len(rows) < 2:
        raise TableError(path, "no readings", line=2)
    out = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(columns):
            raise TableError(path, f"{len(row)} cells, expected {len(columns)}", line=line)
        r = dict(zip(columns, row))
        if r["joint"] not in NAMES:
            raise TableError(path, f"{r['joint']!r} is not a joint", line=line, column="joint")
        for c in ("t", "servo_id", "desired_pulse_us", "measured_pulse_us", "desired_rad", "measured_rad",
                  *columns[7:]):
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
