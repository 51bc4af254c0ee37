"""Play a gait table on the simulated robot, as ``robonova send`` would stream it.

``schedule`` turns a table into servo command arrivals: ``sender.plan_frames`` resamples it
(its frame rate, its frames, only the servos whose pulse changed), the pulses (whole µs)
are turned back into radians by the calibration (``Calibration.from_pulses``), and the
k-th command (k = 0, 1, ...) of a frame that starts at t_f arrives at
``t_f + (k + 1) / commands_per_s + latency`` (the robot data's line, 249.35 commands/s): the bus carries one 7-byte command each
1/249.35 s, in the frame's order. Frame 0 is where ``send``'s ramp leaves the servos: it is
held while the robot settles. ``ideal=True`` plays the rows themselves, linearly
interpolated, without quantisation or slots.

The commanded targets are ``targets`` if given, else the table's ``commanded`` attribute if
it has one (servo-sag-compensated targets), else its ``joints``. The robot starts in the
table's first row (``joints``: where the plan says the body is), the torso upright at the
table's base x, y and at the height that puts the lowest sole corner on the floor; it holds
the first targets for ``settle_time``, plays, then holds the last row for ``hold_time``.
Times in a ``Trace`` are table time: 0 is the table's first row, the settling is negative.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .. import optional
from ..errors import InvalidInput
from ..joints import NAMES as JOINT_NAMES
from ..robot import calibration
from ..servo.sender import plan_frames
from .model import SOLE_GEOMS, SimModel, SimParams, build, place

MAX_TILT_STOP = np.radians(30.0)  # a run stops shortly after the torso tilts this far
STOP_AFTER_FALL = 0.3  # s simulated after a fall (for the HTML), then the run ends


@dataclass(frozen=True)
class Schedule:
    """Servo command arrivals, table time. ``initial`` (18,) holds during the settling."""

    time: np.ndarray  # (M,) s
    joint: np.ndarray  # (M,) index into JOINT_NAMES
    value: np.ndarray  # (M,) rad
    initial: np.ndarray  # (18,) rad
    rate: float  # frames/s (0 for ideal)
    frame_time: np.ndarray  # (M,) s the frame each command belongs to
    slot: np.ndarray  # (M,) its place in the frame (0 = first)

    def targets_at(self, t) -> np.ndarray:
        """(len(t), 18) the servos' targets: the last command that has arrived at each t."""
        t = np.asarray(t, dtype=float)
        out = np.tile(self.initial, (len(t), 1))
        for j in range(len(JOINT_NAMES)):
            sel = self.joint == j
            if not sel.any():
                continue
            at, val = self.time[sel], self.value[sel]
            order = np.argsort(at, kind="stable")
            at, val = at[order], val[order]
            k = np.searchsorted(at, t + 1e-12, side="right") - 1
            out[k >= 0, j] = val[k[k >= 0]]
        return out


def commanded(table, targets=None) -> np.ndarray:
    """The commanded joint targets (N, 18): ``targets``, else ``table.commanded``, else joints."""
    q = targets if targets is not None else getattr(table, "commanded", None)
    q = table.joints if q is None else np.asarray(q, dtype=float)
    if q.shape != table.joints.shape:
        raise InvalidInput(f"targets have shape {q.shape}; the table's joints have {table.joints.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInput("targets contain a non-finite value")
    return q


def schedule(table, calib, targets=None, latency: float = 0.0, rate: float | None = None,
             robot_data=None) -> Schedule:
    """The command arrivals ``robonova send`` gives (see the module docstring), on the line of
    ``robot_data`` (default the shipped one)."""

    q = commanded(table, targets)
    fp = plan_frames(replace(table, targets=q), calib, rate=rate, data=robot_data)
    col = {int(i): j for j, i in enumerate(fp.ids)}
    name_index = np.array([JOINT_NAMES.index(n) for n in fp.joints])
    q_frames = calib.from_pulses(list(fp.joints), fp.pulses)  # whole µs back to rad
    rows = []  # (frame, slot, column): the order send writes them in
    for frame in range(1, len(fp.t)):
        for n, (sid, _pulse) in enumerate(fp.commands(frame)):
            rows.append((frame, n, col[sid]))
    k, slot, j = (np.array(c, dtype=int) for c in zip(*rows)) if rows else (np.zeros(0, dtype=int),) * 3
    times = fp.t[k] + (slot + 1) / fp.commands_per_s + latency
    initial = np.empty(len(JOINT_NAMES))
    initial[name_index] = q_frames[0]
    return Schedule(times - table.t[0], name_index[j], q_frames[k, j], initial,
                    fp.rate, fp.t[k] - table.t[0], slot)


def ideal_targets(table, t, targets=None, latency: float = 0.0) -> np.ndarray:
    """(len(t), 18) the rows themselves, linearly interpolated (held before and after)."""
    q = commanded(table, targets)
    tt = table.t - table.t[0] + latency
    return np.column_stack([np.interp(t, tt, q[:, j]) for j in range(q.shape[1])])


@dataclass(frozen=True)
class Trace:
    """What a run recorded, one sample per timestep (table time; settling negative)."""

    t: np.ndarray  # (K,) s
    qpos: np.ndarray  # (K, nq): free joint (x, y, z, qw, qx, qy, qz), then MuJoCo's joint order
    joints: np.ndarray  # (K, 18) JOINT_NAMES order
    target: np.ndarray  # (K, 18) the servos' targets
    sole_force: np.ndarray  # (K, 2) N, normal force on the left, right sole
    sole_cop: np.ndarray  # (K, 2, 2) each sole's own CoP (world x, y); NaN without load
    sole_pose: np.ndarray  # (K, 2, 3, 4) each sole frame [R | p] in the world
    cop: np.ndarray  # (K, 2) the CoP of all contact forces; NaN in the air
    clamped: np.ndarray  # (K,) bool: some servo at its force clamp
    start_height: float  # m, torso height as placed
    duration: float  # s, the table's duration
    params: SimParams
    ideal: bool
    stopped_early: bool


def run(table, calib=None, params: SimParams | None = None, targets=None, ideal: bool = False,
        urdf_text: str | None = None, servo=None, sim_model: SimModel | None = None,
        rate: float | None = None) -> Trace:
    """Simulate one run of ``table`` (see the module docstring)."""
    mujoco = optional.load("mujoco")


    params = params or (sim_model.params if sim_model else SimParams())
    sm = sim_model or build(urdf_text, params, servo)
    m = sm.model
    d = mujoco.MjData(m)
    dt = m.opt.timestep
    n_settle = round(params.settle_time / dt)
    n_play = int(np.ceil((table.duration + params.hold_time) / dt))
    t = (np.arange(n_settle + n_play) - n_settle) * dt  # table time before each step
    latency = params.latency + sm.servo.latency  # the run's, on top of the servo record's own
    if ideal:
        ctrl = ideal_targets(table, t, targets, latency)
    else:
        sch = schedule(table, calib or calibration.load(), targets, latency, rate, sm.robot_data)
        ctrl = sch.targets_at(t)
    z0 = place(sm, d, table.joints[0], table.base[0, :2], yaw=float(getattr(table, "base_yaw", [0.0])[0]))
    K = len(t)
    qpos = np.empty((K, m.nq))
    force = np.zeros((K, 2))
    cop_num = np.zeros((K, 2, 2))
    pose = np.empty((K, 2, 3, 4))
    clamped = np.zeros(K, dtype=bool)
    geom_side = {sm.sole_geom["left"]: 0, sm.sole_geom["right"]: 1}
    sole_bodies = [sm.sole_body["left"], sm.sole_body["right"]]
    limit = sm.force_limit * (1 - 1e-9)
    f6 = np.zeros(6)
    torso, cos_stop = sm.torso, np.cos(MAX_TILT_STOP)
    fell_at, end = None, K
    for i in range(K):
        d.ctrl[:] = ctrl[i]
        qpos[i] = d.qpos  # the state at t[i]: what mj_step's forward pass (poses, contacts) sees
        mujoco.mj_step(m, d)
        for c in range(d.ncon):
            con = d.contact[c]
            s = geom_side.get(con.geom[0], geom_side.get(con.geom[1]))
            if s is None:
                continue
            mujoco.mj_contactForce(m, d, c, f6)
            fn = f6[0]
            force[i, s] += fn
            cop_num[i, s] += fn * con.pos[:2]
        for s, b in enumerate(sole_bodies):
            pose[i, s, :, :3] = d.xmat[b].reshape(3, 3)
            pose[i, s, :, 3] = d.xpos[b]
        clamped[i] = bool(np.any(np.abs(d.actuator_force) >= limit))
        if fell_at is None and (d.xmat[torso][8] < cos_stop or d.xpos[torso][2] < 0.7 * z0):
            fell_at = i
        if fell_at is not None and i - fell_at >= STOP_AFTER_FALL / dt:
            end = i + 1
            break
    sl = slice(0, end)
    with np.errstate(invalid="ignore", divide="ignore"):
        sole_cop = np.where(force[sl, :, None] > 0, cop_num[sl] / force[sl, :, None], np.nan)
        total = force[sl].sum(axis=1)
        cop = np.where(total[:, None] > 0, cop_num[sl].sum(axis=1) / total[:, None], np.nan)
    return Trace(t[sl], qpos[sl], qpos[sl][:, sm.qpos_adr], ctrl[sl], force[sl], sole_cop, pose[sl], cop,
                 clamped[sl], float(z0), float(table.duration), params, bool(ideal), end < K)


__all__ = ["SOLE_GEOMS", "Schedule", "Trace", "commanded", "ideal_targets", "run", "schedule"]
