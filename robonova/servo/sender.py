"""Stream a gait table to the servos: resampled to what the bus carries, paced in real time.

``plan_frames`` turns a table into frames of servo commands: the joint columns are
resampled (a clamped cubic through the table's samples) at a frame rate the 19200-baud bus can carry (a requested rate it
cannot is refused, naming the maximum), turned into pulses by the calibration (a pulse
out of range anywhere is refused before the first byte), and each frame carries only the
servos whose pulse changed by at least 1 µs (the first frame carries every servo). The bus
carries one command at a time, so the k-th command of a frame reaches its servo (k + 1)
commands after the frame starts, and then the servo's own latency: each servo's column is read
at the moment its command takes effect (``FramePlan.lead``), not at the frame's start, so the
servos act on the table's timeline, none of them late by its place in the frame
(docs/servo-protocol.md, "Timing"). ``send`` paces the frames on a monotonic clock, optionally reads positions back, and stops
at a frame boundary on Ctrl-C.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import BudgetError, InvalidInput, RobonovaError, UnsafeTable
from ..interp import ClampedCubic
from ..joints import NAMES as JOINT_NAMES
from ..robot import robot_data
from ..robot.calibration import Calibration
from ..table import MAX_SAMPLES, GaitTable
from .protocol import encode

RAMP_SPEED = 0.5  # rad/s, the ramp to the first row
RAMP_MIN_TIME = 1.0  # s


@dataclass(frozen=True)
class FramePlan:
    t: np.ndarray  # (K,) s
    joints: tuple[str, ...]  # the servos' joints, JOINT_NAMES order
    ids: np.ndarray  # (J,)
    pulses: np.ndarray  # (K, J) µs
    q: np.ndarray  # (K, J) rad, as resampled: servo j at t[k] + lead[j]
    rate: float  # frames/s
    moving: np.ndarray  # (J,) bool
    reads_per_frame: int  # servos read back in a frame that reads (--record)
    max_rate: float
    resample_error: float  # rad: the frames, joined by straight lines, vs the table at its samples
    read_every: int = 1  # frames from one reading frame to the next
    commands_per_s: float = 0.0  # the line's capacity (the robot data's [bus]); 0: the shipped line's
    bus_share: float = 0.0  # the share of it a rate chosen for the user may fill; 0: the shipped one
    #: (J,) s: how long after its frame starts each servo acts on its command (``arrival_lead``):
    #: frame k's pulses are the table's at t[k] + lead
    lead: np.ndarray | None = None

    def __post_init__(self):
        bus = robot_data.load().bus
        if not self.commands_per_s:
            object.__setattr__(self, "commands_per_s", bus.commands_per_s)
        if not self.bus_share:
            object.__setattr__(self, "bus_share", bus.send_share)
        if self.lead is None:
            object.__setattr__(self, "lead", np.zeros(len(self.joints)))

    def commands(self, k: int) -> list[tuple[int, int]]:
        """(id, pulse) of frame k: every servo in frame 0, then those whose pulse changed."""
        if k == 0:
            return [(int(i), int(p)) for i, p in zip(self.ids, self.pulses[0])]
        changed = self.pulses[k] != self.pulses[k - 1]
        return [(int(i), int(p)) for i, p, c in zip(self.ids, self.pulses[k], changed) if c]

    @property
    def commands_per_frame(self) -> float:
        """Commands a frame carries on average (reads spread over ``read_every`` frames)."""
        return int(self.moving.sum()) + self.reads_per_frame / self.read_every

    @property
    def bus_use(self) -> float:
        return self.rate * self.commands_per_frame / self.commands_per_s


def max_frame_rate(commands_per_frame: int, commands_per_s: float | None = None) -> float:
    return (commands_per_s or robot_data.load().bus.commands_per_s) / max(1, commands_per_frame)


def _check_arguments(table, calib, rate, reads_per_frame) -> None:
    """``plan_frames``'s arguments, each refused by an ``InvalidInput`` naming it."""
    if not isinstance(table, GaitTable):
        raise InvalidInput(f"table must be a GaitTable (robonova.table.read), not {type(table).__name__}")
    if not isinstance(calib, Calibration):
        raise InvalidInput(f"calib must be a Calibration (robonova.robot.calibration.load), not {type(calib).__name__}")
    if rate is not None and (isinstance(rate, bool) or not isinstance(rate, (int, float, np.integer, np.floating))
                             or not np.isfinite(float(rate) if abs(rate) < 1e300 else np.inf)):
        raise InvalidInput(f"rate must be a finite number of frames/s (or None: the table's), not {rate!r}")
    if reads_per_frame is not None and (isinstance(reads_per_frame, bool)
                                        or not isinstance(reads_per_frame, (int, np.integer))):
        raise InvalidInput(f"reads_per_frame must be a whole number (or None), not {reads_per_frame!r}")


def arrival_lead(moving, commands_per_s: float, latency: float = 0.0) -> np.ndarray:
    """(J,) s: how long after its frame starts each servo acts on its command when every moving
    servo's pulse changes: the frame writes them in JOINT_NAMES order, the k-th moving servo's
    command arrives k + 1 commands in, and the servo acts ``latency`` after that (the robot
    data's ``servo.latency``). A servo that does not move acts at the frame's start."""
    moving = np.asarray(moving, dtype=bool)
    return np.where(moving, np.cumsum(moving) / float(commands_per_s) + float(latency), 0.0)


def plan_frames(table: GaitTable, calib: Calibration, rate: float | None = None, read: bool = False,
                reads_per_frame: int | None = None, data=None) -> FramePlan:
    """``data``: the robot data (``RobotData`` or a path; the ``Robot``'s ``robot.robot_data``) whose
    ``[bus]`` sets the budget and whose ``[servo]`` the pulse range; None: the shipped figures."""
    _check_arguments(table, calib, rate, reads_per_frame)
    data = robot_data.load(data)
    cps, share = data.bus.commands_per_s, data.bus.send_share
    joints = tuple(JOINT_NAMES)
    q_table = table.commanded  # the servo targets: the planned angles plus the servos' sag
    calib.to_pulses(list(joints), q_table, data.servo, times=table.t)  # refuse before anything is sent
    pulses_table = calib.to_pulses(list(joints), q_table, data.servo)
    moving = np.ptp(pulses_table, axis=0) > 0
    n_moving = int(moving.sum())
    reads = (1 if reads_per_frame is None else int(reads_per_frame)) if read else 0
    if read and not 1 <= reads <= max(1, n_moving):
        raise RobonovaError(f"--read-per-frame must be 1..{max(1, n_moving)}, not {reads}")
    table_rate = 1.0 / table.sample_period
    read_every = 1
    if read and reads_per_frame is None and rate is None:
        # read one servo every k-th frame, k the smallest that keeps the table's own rate within
        # the bus share: the walk is then sent as planned, not resampled for the sake of a record
        spare = share * cps / table_rate - n_moving
        if 0 < spare < 1:
            read_every = int(np.ceil(1 / spare))
    per_frame = n_moving + reads / read_every
    max_rate = cps / max(1.0, per_frame)
    if rate is None:
        rate = min(table_rate, share * max_rate)
    elif not rate > 0:
        raise RobonovaError(f"--rate must be > 0 frames/s, not {rate}")
    elif rate > max_rate:
        raise BudgetError(rate, max_rate, round(per_frame, 2), cps)

    if table.duration * rate > MAX_SAMPLES:  # bounded before the frames are allocated
        raise RobonovaError(f"{table.duration:.6g} s at {rate:.2f} frames/s would be {table.duration * rate:.0f} frames, "
                            f"more than {MAX_SAMPLES}: not a walk robonova sends")
    n = int(np.floor(table.duration * rate + 1e-9))
    t = table.t[0] + np.arange(n + 1) / rate
    if t[-1] < table.t[-1] - 1e-9:
        t = np.append(t, table.t[-1])  # end exactly on the last row
    # a cubic through the table's samples (at rest at both ends, as every walk is), each servo's
    # column read where that servo acts on the frame's command (held after the table's end)
    lead = arrival_lead(moving, cps, data.servo.latency)
    q = commanded_at(table, t, lead)
    q[np.isclose(t, table.t[-1])] = q_table[-1]
    pulses = calib.to_pulses(list(joints), q, data.servo, times=t)
    ids = np.array([calib[j].id for j in joints])
    return FramePlan(t, joints, ids, pulses, q, float(rate), moving, reads, max_rate,
                     float(resample_departure(t, lead, q, table).max()), read_every, cps, share, lead)


def commanded_at(table: GaitTable, t, lead) -> np.ndarray:
    """(len(t), J) rad: servo j's target at t + lead[j] (held from the table's last row on): the
    clamped cubic through the table's commanded samples ``send`` plays."""
    q_table = table.commanded
    at = np.minimum(np.asarray(t, dtype=float)[:, None] + np.asarray(lead)[None, :], table.t[-1])
    cols = range(q_table.shape[1])
    if len(table.t) <= 3:
        return np.column_stack([np.interp(at[:, j], table.t, q_table[:, j]) for j in cols])
    spline = ClampedCubic(table.t, q_table)
    return np.column_stack([spline(at[:, j])[:, j] for j in cols])


def resample_departure(t, lead, q_sent, table: GaitTable) -> np.ndarray:
    """(N, J) rad: how far the frames at times ``t`` (their targets ``q_sent``), joined by straight
    lines, depart from the table at its samples, each servo on its own clock (its samples read
    ``lead`` later, as its frames are): 0 where the frames are the table's own samples, the
    detail a lower frame rate loses otherwise (``FramePlan.resample_error`` is its largest; the
    gate's resampling check judges it)."""
    back = np.column_stack([np.interp(table.t, t, q_sent[:, j]) for j in range(q_sent.shape[1])])
    return np.abs(back - commanded_at(table, table.t, lead))


def ramp_frames(start_pulses, joints, q_target, calib: Calibration, rate: float):
    """(times, pulses) from measured pulses to ``q_target`` (rad), at most RAMP_SPEED rad/s
    (and at least RAMP_MIN_TIME), eased in and out: never a jump."""
    q0 = calib.from_pulses(list(joints), start_pulses)
    q1 = np.asarray(q_target, dtype=float)
    duration = max(RAMP_MIN_TIME, float(np.abs(q1 - q0).max()) / RAMP_SPEED)
    k = max(1, int(np.ceil(duration * rate)))
    s = np.linspace(0.0, 1.0, k + 1)[1:]
    smooth = 3 * s**2 - 2 * s**3  # at rest at both ends
    q = q0 + smooth[:, None] * (q1 - q0)
    return np.arange(1, k + 1) / rate, calib.to_pulses(list(joints), q)


def run_ramp(bus, ids, start, times, pulses, stop, clock=time.monotonic, sleep=time.sleep) -> int | None:
    """Send a ramp (only servos whose pulse changes); None if ``stop`` was set, else commands sent."""
    t0, prev, sent = clock(), start, 0
    for tk, row in zip(times, pulses):
        if stop.is_set():
            return None
        _wait(t0 + tk, clock, sleep)
        for i, p, q in zip(ids, row, prev):
            if p != q:
                bus.move(int(i), int(p))
                sent += 1
        prev = row
    return sent


@dataclass
class SendResult:
    frames: int = 0
    interrupted: bool = False
    late: list = field(default_factory=list)  # s, how late each frame started
    elapsed: float = 0.0
    record: list = field(default_factory=list)  # (t, id, joint, desired, measured or None)
    commands: int = 0
    signal: int | None = None  # the signal that stopped it (SIGINT, SIGTERM, SIGHUP)
    late_stop: float | None = None  # s behind its schedule when it stopped for being late

    def jitter(self) -> dict:
        late = np.array(self.late) if self.late else np.zeros(1)
        return {"mean_ms": float(late.mean() * 1000), "p99_ms": float(np.quantile(late, 0.99) * 1000),
                "max_ms": float(late.max() * 1000)}


class _StopOnSignals:
    """Turn Ctrl-C, SIGTERM and SIGHUP into a flag checked at frame boundaries (main thread
    only): the stream stops between frames, never inside one."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.stop = threading.Event()
        self.signum: int | None = None
        self._old: dict = {}

    def _handle(self, signum, frame):
        self.signum = self.signum or signum
        self.stop.set()

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


#: a servo measured farther than this from the first row refuses ``ramp=False`` (rad): 5°
NO_RAMP_TOLERANCE = np.radians(5.0)
#: default bound on how far behind its schedule a stream may fall before it stops (s)
MAX_LATE = 0.1


def read_all(bus, plan: FramePlan, speed: int = 0) -> np.ndarray:
    """Every servo's measured pulse (µs): a servo that does not answer raises ``NoAnswer``,
    naming it, before anything moves."""
    return read_ids(bus, plan.ids, speed)


def read_ids(bus, ids, speed: int = 0) -> np.ndarray:
    """The measured pulses (µs) of servos ``ids``, in order (``NoAnswer`` names one that is silent)."""
    return np.array([bus.read_position(int(i), speed) for i in ids])


def ramp_rate(plan: FramePlan) -> float:
    """The ramp's frame rate: what the bus carries for every servo (never the walk's --rate,
    so a low rate cannot turn the ramp into a jump)."""
    return plan.bus_share * max_frame_rate(len(plan.ids), plan.commands_per_s)


def send(bus, plan: FramePlan, calib: Calibration, record: bool = False, ramp: bool = True, speed: int = 0,
         clock=time.monotonic, sleep=time.sleep, stop: threading.Event | None = None,
         max_late: float = MAX_LATE) -> SendResult:
    """Stream ``plan`` to ``bus`` in real time.

    Every servo is read back first (its presence; ``ramp=False`` skips the ramp, not this);
    then a ramp from where the robot is to the first row; then the frames on a monotonic
    clock. ``stop``, Ctrl-C, SIGTERM or SIGHUP end it at a frame boundary
    (``result.signal``); a stream more than ``max_late`` s behind its schedule stops at the
    next frame boundary (``result.late_stop``)."""
    result = SendResult()
    with _StopOnSignals() as sig:
        stop = stop or sig.stop
        bus.t = None
        start = read_all(bus, plan, speed)  # presence: every servo the table uses answers
        result.commands += len(plan.ids)
        if ramp:  # from where the robot is (read back) to the first row
            times, pulses = ramp_frames(start, plan.joints, plan.q[0], calib, ramp_rate(plan))
            sent = run_ramp(bus, plan.ids, start, times, pulses, stop, clock, sleep)
            if sent is None:
                result.interrupted, result.signal = True, sig.signum
                return result
            result.commands += sent
        else:  # the user says the robot stands at the first row: check it, set every servo once
            q_now = calib.from_pulses(list(plan.joints), start)
            q_first = calib.from_pulses(list(plan.joints), plan.pulses[0])
            off = np.abs(q_now - q_first)
            j = int(np.argmax(off))
            if off[j] > NO_RAMP_TOLERANCE:
                raise UnsafeTable("ramp", f"without a ramp: {plan.joints[j]} (servo {int(plan.ids[j])}) is at "
                                  f"{q_now[j]:+.3f} rad, the table starts at {q_first[j]:+.3f} rad "
                                  f"({np.degrees(off[j]):.0f}° away, more than {np.degrees(NO_RAMP_TOLERANCE):.0f}°): "
                                  "drop --no-ramp", plan.joints[j], float(plan.t[0]), float(q_now[j]),
                                  float(q_first[j]))
            for servo_id, pulse in plan.commands(0):
                bus.move(servo_id, pulse)
                result.commands += 1
        moving_ids = [int(i) for i, m in zip(plan.ids, plan.moving) if m]
        moving_cols = {int(i): j for j, i in enumerate(plan.ids)}
        reader = 0
        t0 = clock() + 0.005
        for k, tk in enumerate(plan.t - plan.t[0]):
            if stop.is_set():
                result.interrupted, result.signal = True, sig.signum
                break
            deadline = t0 + tk
            late = max(0.0, _wait(deadline, clock, sleep))
            result.late.append(late)
            if late > max_late:  # at a frame boundary: stop here, the servos hold the last frame
                result.late_stop = late
                result.interrupted = True
                break
            bus.t = float(plan.t[k])
            cmds = plan.commands(k) if k else []  # frame 0 is where the ramp (or the set-up) left it
            for servo_id, pulse in cmds:
                bus.move(servo_id, pulse)
            result.commands += len(cmds)
            if record and moving_ids and k % plan.read_every == 0:
                measured = {}
                for _ in range(plan.reads_per_frame):
                    sid = moving_ids[reader % len(moving_ids)]
                    reader += 1
                    measured[sid] = bus.read_position(sid, speed)
                    result.commands += 1
                for sid in moving_ids:  # every moving servo's desired pulse, measured where read
                    jj = moving_cols[sid]
                    result.record.append((float(plan.t[k]), sid, plan.joints[jj], int(plan.pulses[k, jj]),
                                          measured.get(sid)))
            result.frames += 1
        result.elapsed = clock() - t0
    return result


def _wait(deadline, clock, sleep) -> float:
    """Sleep until ``deadline``; return how late we are (s, >= 0 when on time or late)."""
    now = clock()
    if deadline - now > 0.002:
        sleep(deadline - now - 0.001)
    while clock() < deadline:  # the last millisecond by spinning: less jitter
        pass
    return clock() - deadline


def frame_bytes(plan: FramePlan, k: int) -> list[tuple[int, bytes]]:
    """(id, frame bytes) of frame k, as ``send`` writes them (for --dry-run)."""
    return [(i, encode("move", i, p)) for i, p in plan.commands(k)]
