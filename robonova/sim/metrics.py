"""The verdict of one simulated run: did it walk, were the feet flat, and the figures.

``judge_run(trace, table, rectangles)`` gives a ``RunResult``. Definitions (``Criteria``):

- **fell**: the torso tilts past ``max_tilt`` (30°) from upright, or its origin drops below
  ``min_height_ratio`` (70 %) of its height as placed; ``fall_time`` is the first such
  sample (table time, s; negative while settling), ``fall_cause`` says which and where to.
- **walked**: did not fall; the torso's x and y travel from the table's first row to the end
  of the run are each within 1 - ``min_distance_ratio`` (20 %) of the length of the table's
  planned base displacement from the planned x and y travel (a table that moves the base less
  than ``min_planned_distance``, 2 cm: within ``max_drift``, 3 cm; a walk forward, backward,
  sideways or in place is judged against its own plan); at the end the torso's yaw is within
  ``max_yaw`` (10°) of the table's planned turn, or within 1 - ``min_distance_ratio`` (20 %) of
  it if that is larger (a turn of 50° or more), and its lateral position within ``max_drift``
  (3 cm, or the 20 % if larger: a sideways plan shorter than 15 cm is held to 3 cm in y) of the plan.
- **loaded**: a sole whose contact normal forces sum to more than ``load_fraction`` (5 %)
  of the robot's weight (≈ 0.8 N).
- **feet flat**: from the table's first row on, the CoP of all contact forces
  (``mj_contactForce``), averaged over ``cop_window`` (10 ms, the contact's time constant, as
  a force plate's low-pass would: a servo command's impulse moves the CoP for 1-3 ms, a foot
  rolling onto its edge keeps it there), stays at least ``flat_margin`` (2 mm) inside the
  touching soles (any contact force): inside the loaded sole in single support, inside the convex hull of both soles'
  rectangles when both carry load. A robot rolled onto an edge of its support has its CoP on
  that edge (margin 0). Reported beside it, not judged: each loaded sole's own CoP margin
  (``min_cop_margin``: a foot rolled onto its edge while the other foot holds the robot) and
  the share of loaded time a sole spends on an edge, overall, in double support and for the
  support sole in single support; and how much of single support the swing sole carries
  load (it scuffs or has not lifted).
- **foot slip**: the largest horizontal travel of a sole origin within one loaded interval.
- **clamp share**: the share of the played part (table time 0 .. duration) in which some
  servo's force is at its clamp (± stall torque).
- **CoP error**: the CoP of all contact forces vs the table's planned ZMP at the same table
  time, RMS over the played part (up to a fall); also the smallest RMS over delays of
  0..0.3 s of the CoP behind the plan, and that delay (the servos lag their targets).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .. import optional
from ..dynamics.support import hull_margin
from ..robot import GRAVITY as GRAVITY_Z
from .model import SimModel
from .play import Trace

MAX_LAG = 0.3  # s, delays searched for the CoP's best alignment
TOUCH_FORCE = 0.01  # N: a sole with more normal force than this touches the floor


@dataclass(frozen=True)
class Criteria:
    max_tilt: float = np.radians(30.0)  # rad
    min_height_ratio: float = 0.7
    min_distance_ratio: float = 0.8
    min_planned_distance: float = 0.02  # m: below it x, as y, is held to max_drift (not 20 % of the length): stepping
    # or turning in place (a turn of 90° in 7 steps plans 1.3 cm: its scissors slide the feet's midpoint)
    max_yaw: float = np.radians(10.0)  # rad
    max_drift: float = 0.03  # m
    flat_margin: float = 0.002  # m
    cop_window: float = 0.01  # s: the CoP judged for flat feet is averaged over this (a force plate's low-pass)
    load_fraction: float = 0.05  # of the robot's weight


@dataclass(frozen=True)
class RunResult:
    """One run's verdict and figures, SI units (m, rad, s, N)."""

    walked: bool
    feet_flat: bool
    fell: bool
    fall_time: float | None  # s, table time
    fall_cause: str | None
    peak_tilt: float  # rad from upright
    peak_tilt_time: float  # s
    peak_tilt_direction: str  # forward / back / left / right: where the torso leans
    distance: float  # m, torso x advance
    planned_distance: float  # m, the table's base x advance
    yaw: float  # rad at the end
    lateral_drift: float  # m at the end, vs the plan
    foot_slip: float  # m
    clamp_share: float  # 0..1
    cop_rms: float  # m, CoP vs planned ZMP, time-aligned
    cop_rms_best: float  # m, at the best delay
    cop_lag: float  # s, that delay
    support_margin: float  # m, the smallest margin of the CoP inside the touching soles (the verdict)
    support_margin_time: float | None
    min_cop_margin: float  # m, the smallest own-CoP margin of a loaded sole (negative: never)
    min_cop_margin_time: float | None
    min_cop_margin_side: str | None
    edge_share: float  # share of loaded-sole time with the own CoP closer than flat_margin to an edge
    edge_share_double: float  # the same, in the table's double support (and the hold)
    edge_share_single: float  # the same, for the support sole in single support
    swing_load_share: float  # share of single-support time in which the swing sole carries load
    load_threshold: float  # N
    reasons: tuple[str, ...]  # why it did not walk / the feet were not flat
    ideal: bool
    simulated_time: float  # s, settling included
    params: dict
    side_distance: float = 0.0  # m, torso y travel (+ = left)
    planned_side_distance: float = 0.0  # m, the table's base y travel
    planned_yaw: float = 0.0  # rad, the table's turn (its base_yaw's last row minus its first)

    def to_json(self) -> dict:
        d = asdict(self)
        d["reasons"] = list(self.reasons)

        def clean(v):  # JSON has no NaN: a figure that could not be measured is null
            if isinstance(v, (float, np.floating)):
                return float(v) if np.isfinite(v) else None
            return v

        return {k: clean(v) for k, v in d.items()}


def sole_rectangles(sm: SimModel) -> dict[str, np.ndarray]:
    """(4, 2) bottom-face corners of each sole plate in its sole frame (x fwd, y left), m."""
    mujoco = optional.load("mujoco")

    m = sm.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    out = {}
    for side in ("left", "right"):
        g, b = sm.sole_geom[side], sm.sole_body[side]
        R_b = d.xmat[b].reshape(3, 3)
        R_g = d.geom_xmat[g].reshape(3, 3)
        half = m.geom_size[g]
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        corners = ((d.geom_xpos[g] + (signs * half) @ R_g.T) - d.xpos[b]) @ R_b
        bottom = corners[np.abs(corners[:, 2]) < 1e-6]
        ang = np.arctan2(bottom[:, 1] - bottom[:, 1].mean(), bottom[:, 0] - bottom[:, 0].mean())
        out[side] = bottom[np.argsort(ang), :2]
    return out


def _rot(qpos):
    w, x, y, z = (qpos[:, i] for i in range(3, 7))
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def _lean(R) -> str:
    ax, ay = R[0, 2], R[1, 2]  # the torso's z axis over the ground
    if abs(ax) >= abs(ay):
        return "forward" if ax > 0 else "back"
    return "left" if ay > 0 else "right"


def _margin(rect, p):
    """Distance (m) of points p (K, 2) inside the axis-aligned rectangle ``rect`` (negative: outside)."""
    lo, hi = rect.min(axis=0), rect.max(axis=0)
    return np.minimum(np.minimum(p[:, 0] - lo[0], hi[0] - p[:, 0]), np.minimum(p[:, 1] - lo[1], hi[1] - p[:, 1]))


def _intervals(mask):
    """[start, stop) index pairs of the runs of True in mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def judge_run(trace: Trace, table, rectangles: dict, mass: float, criteria: Criteria | None = None) -> RunResult:
    c = criteria or Criteria()
    t, q = trace.t, trace.qpos
    R = _rot(q)
    tilt = np.arccos(np.clip(R[:, 2, 2], -1.0, 1.0))
    low = q[:, 2] < c.min_height_ratio * trace.start_height
    bad = (tilt > c.max_tilt) | low
    fell = bool(bad.any())
    reasons = []
    fall_time = fall_cause = None
    if fell:
        i = int(np.argmax(bad))
        fall_time = float(t[i])
        if tilt[i] > c.max_tilt:
            fall_cause = f"torso tilted {np.degrees(tilt[i]):.0f}° ({_lean(R[i])})"
        else:
            fall_cause = f"torso dropped to {q[i, 2] / trace.start_height:.0%} of its height"
        reasons.append(f"fell at t = {fall_time:.2f} s: {fall_cause}")
    k = int(np.argmax(tilt))
    i0 = min(int(np.searchsorted(t, 0.0)), len(t) - 1)  # the table's first row (or the last sample)
    base0 = table.base[0]
    planned = float(table.base[-1, 0] - base0[0])
    planned_side = float(table.base[-1, 1] - base0[1])
    distance = float(q[-1, 0] - q[i0, 0])
    side_travel = float(q[-1, 1] - q[i0, 1])
    # the turn from the table's first row (the run is placed turned by the table's first yaw),
    # unwrapped over the run: a turn past 180° counts as such
    heading = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    yaw = float(heading[-1] - heading[i0])
    drift = side_travel - planned_side
    length = float(np.hypot(planned, planned_side))
    # 20 % of the planned displacement's length; a plan that moves less than min_planned_distance
    # (stepping or turning in place) holds x, as y, to max_drift (20 % of nothing is no bound)
    moves = length >= c.min_planned_distance
    tolerance = (1 - c.min_distance_ratio) * length if moves else c.max_drift
    if abs(distance - planned) > tolerance:
        reasons.append(f"covered {distance * 100:.1f} of {planned * 100:.1f} cm in x (tolerance ±{tolerance * 100:.1f} cm)")
    yaws = getattr(table, "base_yaw", np.zeros(len(table.t)))
    planned_yaw = float(yaws[-1] - yaws[0])
    yaw_tolerance = max(c.max_yaw, (1 - c.min_distance_ratio) * abs(planned_yaw))
    if abs(yaw - planned_yaw) > yaw_tolerance:
        reasons.append(f"yaw {np.degrees(yaw):+.1f}° at the end" + (
            f" (planned {np.degrees(planned_yaw):+.1f}°, tolerance ±{np.degrees(yaw_tolerance):.1f}°)" if planned_yaw else ""))
    if abs(drift) > max(c.max_drift, tolerance):
        reasons.append(f"lateral drift {drift * 100:+.1f} cm at the end (covered {side_travel * 100:.1f} of "
                       f"{planned_side * 100:.1f} cm in y)")
    walked = not reasons

    threshold = c.load_fraction * mass * GRAVITY_Z
    after = t >= 0.0
    phase = _phase_at(table, t)
    min_margin, min_t, min_side, slip = np.inf, None, None, 0.0
    edge = {"all": [0, 0], "double": [0, 0], "single": [0, 0]}  # [on an edge, loaded samples]
    swing = [0, 0]  # [swing sole loaded, single-support samples]
    for s, side in enumerate(("left", "right")):
        loaded = trace.sole_force[:, s] > threshold
        for a, b in _intervals(loaded):
            p = trace.sole_pose[a:b, s, :2, 3]
            slip = max(slip, float(np.linalg.norm(p - p[0], axis=1).max()))
        other = "right" if side == "left" else "left"
        swing[0] += int((loaded & after & (phase == other)).sum())
        swing[1] += int((after & (phase == other)).sum())
        use = loaded & after
        if not use.any():
            continue
        Rs, ps = trace.sole_pose[use, s, :, :3], trace.sole_pose[use, s, :, 3]
        cop = np.column_stack([trace.sole_cop[use, s], np.zeros(use.sum())])
        local = np.einsum("kji,kj->ki", Rs, cop - ps)[:, :2]
        m = _margin(rectangles[side], local)
        on = m < c.flat_margin
        for key, sel in (("all", slice(None)), ("double", phase[use] == "double"), ("single", phase[use] == side)):
            edge[key][0] += int(on[sel].sum())
            edge[key][1] += int(np.size(on[sel]))
        j = int(np.argmin(m))
        if m[j] < min_margin:
            min_margin, min_t, min_side = float(m[j]), float(t[use][j]), side
    share = {k: v[0] / v[1] if v[1] else 0.0 for k, v in edge.items()}
    sup, sup_t = _support_margin(trace, rectangles, TOUCH_FORCE, after, c.cop_window)
    feet_flat = bool(sup >= c.flat_margin)
    if not feet_flat and sup_t is not None:
        reasons.append(f"the CoP {max(sup, 0.0) * 1000:.1f} mm from the edge of the touching soles at "
                       f"t = {sup_t:.2f} s (the robot rolls onto an edge of its support)")

    end = trace.duration if fall_time is None else min(trace.duration, fall_time)
    played = (t >= 0.0) & (t <= end)
    clamp_share = float(trace.clamped[(t >= 0.0) & (t <= trace.duration)].mean()) if played.any() else 0.0
    rms, best, lag = _cop_error(t, trace.cop, played, table)
    return RunResult(
        walked=walked, feet_flat=feet_flat, fell=fell, fall_time=fall_time, fall_cause=fall_cause,
        peak_tilt=float(tilt[k]), peak_tilt_time=float(t[k]), peak_tilt_direction=_lean(R[k]),
        distance=distance, planned_distance=planned, yaw=yaw, planned_yaw=planned_yaw, lateral_drift=drift, foot_slip=slip,
        clamp_share=clamp_share, cop_rms=rms, cop_rms_best=best, cop_lag=lag,
        support_margin=sup, support_margin_time=sup_t,
        min_cop_margin=float(min_margin) if np.isfinite(min_margin) else -1.0,
        min_cop_margin_time=min_t, min_cop_margin_side=min_side,
        edge_share=share["all"], edge_share_double=share["double"], edge_share_single=share["single"],
        swing_load_share=swing[0] / swing[1] if swing[1] else 0.0, load_threshold=float(threshold),
        reasons=tuple(reasons), ideal=trace.ideal, simulated_time=float(t[-1] - t[0]),
        params=trace.params.as_dict(), side_distance=side_travel, planned_side_distance=planned_side)


def _smoothed_cop(trace, window: float) -> np.ndarray:
    """(K, 2) the CoP of all contact forces, forces and moments averaged over ``window`` s."""
    dt = float(np.median(np.diff(trace.t))) if len(trace.t) > 1 else 1.0
    n = max(1, int(round(window / dt)))
    if n == 1:
        return trace.cop
    ker = np.ones(n) / n
    force = trace.sole_force.sum(axis=1)
    moment = np.nan_to_num(trace.cop) * force[:, None]
    f = np.convolve(force, ker, mode="same")
    m = np.column_stack([np.convolve(moment[:, i], ker, mode="same") for i in range(2)])
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(f[:, None] > 0, m / f[:, None], np.nan)


def _support_margin(trace, rectangles, threshold, after, window: float = 0.0):
    """(margin, time): the smallest distance (m) of the CoP of all contact forces inside the
    support polygon of the touching soles (any contact force above ``threshold``: each sole's
    forces are in the CoP, so each touching sole is in the polygon) -- their rectangles,
    placed by the soles' poses and projected on the ground, the hull of both in double
    support."""

    loaded = trace.sole_force > threshold  # (K, 2)
    cop = _smoothed_cop(trace, window)
    use = after & loaded.any(axis=1) & np.isfinite(cop[:, 0]) & np.isfinite(trace.cop[:, 0])
    if not use.any():
        return -1.0, None
    pts = []
    for s, side in enumerate(("left", "right")):
        rect = np.column_stack([rectangles[side], np.zeros(4), np.ones(4)])  # (4, 4) homogeneous, sole frame
        world = np.einsum("kij,mj->kmi", trace.sole_pose[use, s], rect)[..., :2]  # (K, 4, 2)
        pts.append(world)
    left, right = loaded[use, 0], loaded[use, 1]
    # a sole that carries no load is replaced by the other's corners (it adds nothing to the hull)
    a = np.where(left[:, None, None], pts[0], pts[1])
    b = np.where(right[:, None, None], pts[1], pts[0])
    m = hull_margin(np.concatenate([a, b], axis=1), cop[use])
    k = int(np.argmin(m))
    return float(m[k]), float(trace.t[use][k])


def _phase_at(table, t) -> np.ndarray:
    """The table's phase at table times t (the row at or before; "double" outside the table)."""
    tt = table.t - table.t[0]
    k = np.clip(np.searchsorted(tt, t, side="right") - 1, 0, len(tt) - 1)
    inside = (t >= 0.0) & (t <= tt[-1])
    return np.where(inside, table.phase[k], "double")


def _cop_error(t, cop, played, table):
    """RMS (m) of CoP - planned ZMP over ``played``; and the best over delays 0..MAX_LAG."""
    tt = table.t - table.t[0]

    def rms(lag):
        ts = t[played] - lag
        ok = np.isfinite(cop[played, 0]) & (ts >= 0.0)
        if not ok.any():
            return np.nan
        zmp = np.column_stack([np.interp(ts[ok], tt, table.zmp[:, i]) for i in range(2)])
        return float(np.sqrt(np.mean(np.sum((cop[played][ok] - zmp) ** 2, axis=1))))

    if not played.any():
        return np.nan, np.nan, 0.0
    lags = np.arange(0.0, MAX_LAG + 1e-9, 0.01)
    errs = np.array([rms(x) for x in lags])
    j = int(np.nanargmin(errs)) if np.isfinite(errs).any() else 0
    return rms(0.0), float(errs[j]), float(lags[j])
