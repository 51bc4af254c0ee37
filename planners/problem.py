"""The optimiser's constraints as one CasADi graph of mapped, compiled functions.

theta (the decision variables), fixed (the other parameters) -> the task splines at every
collocation instant (``walk_instant``, mapped) -> the instant model (``robonova_instant``:
IK, CoM, ZMP, leg torques; mapped) -> the support-polygon rows (``support_left``,
``support_right``, ``support_double``: one function per kind of support, each mapped over its
instants) and each instant's joint slacks (``joint_slacks``: limits, speed, reach, torque,
stance ankles; mapped) -> each joint's worst instant as one smooth lower bound
(``worst_instant``). Every piece is an SX function compiled to C once
(``planners.codegen``); the graph between them holds no per-instant Python loops.

The collocation instants sit at fixed fractions of every phase (an instant's phase, hence its
support polygon, does not change with the parameters). A step that is the same motion relative
to its support foot as an earlier one repeats it, so the graph holds each new step once
(``planners.collocation``: for a walk straight ahead the first half step, one full step per support side and
the last half step, whatever the number of steps; a footstep plan's steps with their lift-off
and landing as constants; docs/optimizer.md, "Walks in every direction").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import optional
from ..robot import robot_data
from . import codegen
from .casadi_model import LEG, SymbolicParams, support_margins, task_at
from .casadi_torque import torque_margins
from .collocation import _LAGGED, COEFFICIENTS, Instants, instants
from .reach import reach_margins

SPEED_SHARE = 0.95  # of the servo's top speed
#: the knee bent at least this (rad, 17°): the leg's smallest singular value is then about
#: 6 mm/rad, above `robonova check`'s 5 mm/rad (docs/model.md, "Singularities"), and the IK's
#: derivatives stay finite (a straight knee is where they blow up)
KNEE_MIN = 0.3
#: a stance ankle's servo: its torque plus a frame's step of its target (kp |qd| send_period) under
#: this share of the stall torque
ANKLE_SHARE = 0.9


def send_period(bus=None) -> float:
    """The period send streams the ten leg servos at (its share of the bus: the robot data's
    ``[bus]``, the robot's ``robot.bus``; None: the shipped figures)."""
    bus = bus or robot_data.load().bus
    return 10 / (bus.send_share * bus.commands_per_s)


KS_RHO = 2000.0  # per rad (or rad/s): conservative by at most log(64) / 2000 = 0.002
TIMING = ("step_length", "step_time")
#: the decision variables of every objective (speed adds TIMING)
SHAPE = ("body_height", "hip_rise", "foot_height", "foot_separation", "body_overshoot", "double_support_time",
         "weight_shift_time")
_LEGS = LEG["left"] + LEG["right"]  # the order of the instant model's q outputs
_MASKED = 1e3  # added to the slack of an instant a row does not hold (exp(-KS_RHO 1e3) is 0)
#: a point inside the instant model's domain (both soles 17 cm under the hips, moving slowly),
#: where a compiled library is checked against it
_F_PROBE = ([0.0, 0.033, -0.17, 0.0, -0.033, -0.17], [0.01] * 6, [0.02] * 6, [0.0, 0.0, 0.19], [0.0, 0.0, 0.1],
            [1.0, 1.0], [0.1, 0.2])


def task_function(p0, names):
    """``walk_instant``(theta, fixed, c) -> (x, xd, xdd, base, base_dd, l_sole_xy, r_sole_xy, yaw):
    one instant of a step in its yaw frame (``casadi_model.task_at``; yaw: ψ̇, ψ̈), c its
    ``COEFFICIENTS`` (the step's geometry, turn and timing, the phase, the fraction in it, 1 for
    the motion ``zmp_lag`` earlier). Returns the function and the fixed inputs' names."""
    ca = optional.load("casadi")

    theta = {n: ca.SX.sym(n) for n in names}
    fixed = {n: ca.SX.sym(n) for n in TIMING + ("margin", "torque_ratio", "zmp_lag", "lag_margin", "ankle_share",
                                                "torque_floor") if n not in theta}
    shared = {**theta, **{k: v for k, v in fixed.items() if k in TIMING}}
    p = SymbolicParams(p0, **shared)
    c = ca.SX.sym("c", len(COEFFICIENTS))
    k = {name: c[i] for i, name in enumerate(COEFFICIENTS)}
    # the step's own times, or the parameters' (which may be variables)
    tp = k["step_time_per"] * p.step_time + k["step_time_own"]
    tds = k["double_support_per"] * p.double_support_time + k["double_support_own"]
    step = SymbolicParams(p0, **{**shared, "step_time": tp, "double_support_time": tds})
    L = p.step_length
    start = (k["start_x"] + k["start_x_per_length"] * L, k["start_y"])
    land = (k["land_x"] + k["land_x_per_length"] * L, k["land_y"])
    # a lagged instant is the motion zmp_lag earlier (never before its step's start)
    pre = k["pre"]  # a turning step's scissor first (docs/gait.md, "Turning"), its cut held per l_c
    tau = ca.fmax(k["a_pre"] * pre + k["a0"] * tp + k["a1"] * tds
                  + k["frac"] * (k["b_pre"] * pre + k["b0"] * tp + k["b1"] * tds) - k["lagged"] * fixed["zmp_lag"], 0.0)
    tasks, bdd, yaw = task_at(step, k["sig"], start, land, tau, turn=k["turn"], cut=k["cut_per_width"] * p.hip_half_width,
                              pre=pre)
    (b, ls, rs), (bd, lsd, rsd), (_, lsdd, rsdd) = tasks
    bdd_rel = tasks[2][0]
    th_in, fx_in = ca.vertcat(*theta.values()), ca.vertcat(*fixed.values())
    f = ca.Function("walk_instant", [th_in, fx_in, c],
                    [ca.vertcat(ls - b, rs - b), ca.vertcat(lsd - bd, rsd - bd),
                     ca.vertcat(lsdd - bdd_rel, rsdd - bdd_rel), b, bdd, ls[:2], rs[:2], yaw])
    return f, list(fixed)


def support_functions(rect: dict) -> dict:
    """The support-polygon rows (>= 0 inside by the margin) of one instant, per kind of
    support: ``support_left``/``support_right``(zmp, sole, margin) (the sole's rectangle),
    ``support_double``(zmp, l_sole, r_sole, margin) (the hull of both)."""
    ca = optional.load("casadi")

    zmp, ls, rs, m = ca.SX.sym("zmp", 2), ca.SX.sym("l_sole", 2), ca.SX.sym("r_sole", 2), ca.SX.sym("margin")
    out = {"double": ca.Function("support_double", [zmp, ls, rs, m],
                                 [ca.vertcat(*support_margins(zmp, True, "left", {"left": ls, "right": rs}, rect, m))])}
    for side in ("left", "right"):
        sole = ca.SX.sym("sole", 2)
        out[side] = ca.Function(f"support_{side}", [zmp, sole, m],
                                [ca.vertcat(*support_margins(zmp, False, side, {side: sole}, rect, m))])
    return out


def slack_function(lower, upper, limit_margin: float, speed: float, servo, period: float | None = None):
    """``joint_slacks``(q, qd, c6, tau, contact, ratio, ankle_share, torque_floor) -> the rows of
    one instant, each >= 0 where it holds: joint limits (20), speed (20), the knee bent (2),
    torque under the ratio of what the servo has at that speed, less ``torque_floor`` N·m times
    (q̇ / no-load speed)² (kept in hand where the servo has little torque left; 0 unless a re-solve
    raises it, docs/optimizer.md, "Solving") (20, x 0.25), the stance ankles (16: torque plus a frame's
    step of the target under ``ankle_share`` (``ANKLE_SHARE`` by default) of the stall torque, for each sign; +_MASKED where
    that foot is in the air) and the instant's sum of squared torque ratios (1)."""
    ca = optional.load("casadi")

    q, qd, tau = ca.SX.sym("q", 10), ca.SX.sym("qd", 10), ca.SX.sym("tau", 10)
    c6, contact, ratio = ca.SX.sym("c6", 2), ca.SX.sym("contact", 2), ca.SX.sym("ratio")
    share, floor = ca.SX.sym("ankle_share"), ca.SX.sym("torque_floor")
    w = (qd / servo.no_load_speed()) ** 2
    rows = [q - (np.asarray(lower) + limit_margin), (np.asarray(upper) - limit_margin) - q, speed - qd, speed + qd,
            np.cos(KNEE_MIN) - c6, (torque_margins(tau, qd, servo, ratio) - floor * ca.vertcat(w, w)) * 0.25]
    cap, step = share * servo.stall_torque(), servo.position_gain * (send_period() if period is None else period)
    for k, side in enumerate(("left", "right")):
        for name in ("ankle_pitch", "ankle_roll"):
            j = LEG[side].index(f"{side[0]}_{name}") + 5 * k
            for a in (1, -1):
                for b in (1, -1):
                    rows.append(cap - a * tau[j] - b * step * qd[j] + (1 - contact[k]) * _MASKED)
    rows.append(ca.sumsqr(tau / servo.stall_torque()))
    return ca.Function("joint_slacks", [q, qd, c6, tau, contact, ratio, share, floor], [ca.vertcat(*rows)])


def worst_function(n: int):
    """``worst_instant``(s (n)) -> the smooth minimum of one row's n instants,
    m - log(sum(exp(-rho (s - m)))) / rho with m the row's minimum: a lower bound of it by at
    most log(n) / rho (the value and its gradient do not depend on m, which only keeps the
    exponents in range). Mapped over the rows: one small function, not one per row."""
    ca = optional.load("casadi")

    s = ca.SX.sym("s", n)
    m = ca.mmin(s)
    return ca.Function("worst_instant", [s], [m - ca.log(ca.sum1(ca.exp(-KS_RHO * (s - m)))) / KS_RHO])


#: the joint of each stance-ankle row (both signs of torque and rate, per foot and joint)
ANKLE_JOINTS = tuple(f"{side[0]}_{name}" for side in ("left", "right") for name in ("ankle_pitch", "ankle_roll")
                     for _ in range(4))


@dataclass(frozen=True)
class Graph:
    """The constraint graph: ``G``(theta, fixed) -> (zmp, limits, speed, reach, torque, effort,
    slacks), the fixed inputs' names (TIMING not in the variables, then margin and
    torque_ratio), the instants, and the instant of each ZMP row."""

    G: Any
    fixed_names: list
    instants: Instants
    zmp_instant: np.ndarray
    lag_instant: np.ndarray  # the instant of each lagged-ZMP row


def row_joint(group: str, row: int) -> str:
    """The joint a row of a folded group is about (``GROUPS`` order; torque: 20 torque rows,
    then 16 stance-ankle rows)."""
    if group == "reach":
        return ("l_knee", "r_knee")[row]
    if group == "torque" and row >= 20:
        return ANKLE_JOINTS[row - 20]
    return _LEGS[row % 10]


def slack_row(group: str, row: int) -> int:
    """The row of ``joint_slacks`` that a row of a folded group folds."""
    first = {"limits": 0, "speed": 20, "reach": 40, "torque": 42}[group]
    return first + row


@dataclass
class Problem:
    """One optimisation problem, built once per kind of walk and kept: the NLP
    (``nlp``(x, p) -> f, g), its constraint groups (``groups``(x, p)), the graph, the decision
    variables' and the fixed parameters' names, its row count and its IPOPT solvers (one per
    mode, created once)."""

    nlp: Any
    groups: Any
    graph: Graph
    names: tuple
    par_names: list
    ng: int
    objective: str = "margin"
    solvers: dict = field(default_factory=dict)
    own: tuple = ()  # the footstep plan's own step times (``collocation.own_times``)

    @property
    def footsteps(self):
        """The footstep plan the problem is of (None: the parametrized walk)."""
        return self.graph.instants.footsteps


def build(robot, model_F, servo, rect, limit_margin: float, p0, names, compile: bool = True, notify=None,
          lagged: bool = False, footsteps=None) -> Graph:
    """The constraint graph of walks like ``p0`` (``Graph``), or of the footstep plan
    ``footsteps`` with ``p0``'s shape and timing; ``lagged``: with the rows of the
    servo-lag-aware ZMP (else its output is empty)."""
    ca = optional.load("casadi")

    at = instants(p0, footsteps)
    n = at.n
    task, fixed_names = task_function(p0, names)
    lo = np.array([robot.lower[robot.joint_names.index(j)] for j in _LEGS])
    hi = np.array([robot.upper[robot.joint_names.index(j)] for j in _LEGS])
    slacks = slack_function(lo, hi, limit_margin, SPEED_SHARE * float(robot.velocity_limit.min()), servo,
                            send_period(robot.bus))
    rows = slacks.size1_out(0) - 1
    worst = worst_function(n)
    sup = support_functions(rect)
    pieces = [task, model_F, sup["left"], sup["right"], sup["double"], slacks, worst]
    if compile:
        probes = [None, _F_PROBE, None, None, None, None, None]
        pieces = codegen.compiled(pieces, notify=notify, probes=probes)
    task, F, sup_l, sup_r, sup_d, slacks, worst = pieces
    sup = {"left": sup_l, "right": sup_r, "double": sup_d}

    th, fx = ca.MX.sym("theta", len(names)), ca.MX.sym("fixed", len(fixed_names))
    x, xd, xdd, b, bdd, ls, rs, yaw = task.map(n)(ca.repmat(th, 1, n), ca.repmat(fx, 1, n), ca.DM(at.coefficients))
    model = F.map(n) if compile else F.map(n, "thread", 2)
    zmp, _, q, qd, c6, tau = model(x, xd, xdd, b, bdd, ca.DM(at.contact), yaw)
    margin, ratio = fx[fixed_names.index("margin")], fx[fixed_names.index("torque_ratio")]
    lag_margin = fx[fixed_names.index("lag_margin")]
    # the support rows, each kind of support mapped over its instants, then put back in
    # instant order (4 rows a single-support instant, 6 a double-support one)
    parts, order = [], []
    for kind in ("left", "right", "double"):
        idx = [k for k, s in enumerate(at.support) if s == kind]
        if not idx:
            continue
        m_k = ca.repmat(margin, 1, len(idx))
        args = (zmp[:, idx], ls[:, idx], rs[:, idx], m_k) if kind == "double" else \
            (zmp[:, idx], (ls if kind == "left" else rs)[:, idx], m_k)
        parts.append(ca.vec(sup[kind].map(len(idx))(*args)))
        width = 6 if kind == "double" else 4
        order += [(k, r) for k in idx for r in range(width)]
    position = {kr: i for i, kr in enumerate(order)}
    g_zmp = ca.vertcat(*parts)[[position[kr] for kr in sorted(order)]]
    zmp_instant = np.array([k for k, _ in sorted(order)])
    # the servo-lag-aware ZMP: at each single-support instant, the ZMP of the motion zmp_lag
    # earlier (what the lagging servos reach) inside that instant's support sole, by lag_margin
    single = [k for k, s in enumerate(at.support) if s != "double"] if lagged else []
    lag_parts, lag_instant = [], []
    for side in ("left", "right"):
        idx = [k for k in single if at.support[k] == side]
        if not idx:
            continue
        C = at.coefficients[:, idx].copy()
        C[_LAGGED, :] = 1.0
        xl, xdl, xddl, bl, bddl, _, _, yl = task.map(len(idx))(ca.repmat(th, 1, len(idx)),
                                                               ca.repmat(fx, 1, len(idx)), ca.DM(C))
        zl = (F.map(len(idx)) if compile else F.map(len(idx), "thread", 2))(xl, xdl, xddl, bl, bddl,
                                                                             ca.DM(at.contact[:, idx]), yl)[0]
        sole = (ls if side == "left" else rs)[:, idx]
        lag_parts.append(ca.vec(sup[side].map(len(idx))(zl, sole, ca.repmat(lag_margin, 1, len(idx)))))
        lag_instant += [k for k in idx for _ in range(4)]
    share, floor = fx[fixed_names.index("ankle_share")], fx[fixed_names.index("torque_floor")]
    S = slacks.map(n)(q, qd, c6, tau, ca.DM(at.contact), ca.repmat(ratio, 1, n), ca.repmat(share, 1, n),
                      ca.repmat(floor, 1, n))
    ks = worst.map(rows)(S[:rows, :].T).T
    effort = ca.sum2(S[rows, :]) / (n * 10)
    g_trq = ca.vertcat(ks[42:62], ks[62:78] * 0.25)
    g_lag = ca.vertcat(*lag_parts) if lag_parts else ca.MX(0, 1)
    G = ca.Function("walk", [th, fx], [g_zmp, ks[0:20], ks[20:40], ks[40:42], g_trq, effort, S[:rows, :], g_lag],
                    ["theta", "fixed"], ["zmp", "limits", "speed", "reach", "torque", "effort", "slacks", "lag"])
    return Graph(G, fixed_names, at, zmp_instant, np.array(lag_instant))


def assemble(graph: Graph, names, p0, objective: str, boxes, min_single_support: float, reach_buffer: float,
             own=()) -> Problem:
    """The NLP of ``objective`` over the variables ``names`` (then the smallest ZMP margin):
    every row of ``graph``, the parameters' reach bounds (``planners.reach``, ``reach_buffer``
    inside), the variables' bounds (``boxes``(step time) -> {name: (lower, upper)}), single
    support at least ``min_single_support``, the margin at least its floor, and the objective
    with its small pull towards the start (docs/optimizer.md, "Objectives"). ``own``: the
    footstep plan's own step times (``collocation.own_times``): the timing variables' bounds and single
    support hold for each step time they are used with."""
    ca = optional.load("casadi")

    fixed_names = graph.fixed_names
    # x: the decision variables, then the smallest ZMP margin (maximised by "margin")
    X = ca.MX.sym("x", len(names) + 1)
    var = {n: X[i] for i, n in enumerate(names)}
    margin = X[len(names)]
    par_names = [f for f in fixed_names if f != "margin"] + ["steps", "zmp_margin"] + [f"ref_{n}" for n in names]
    P = ca.MX.sym("p", len(par_names))
    par = {n: P[i] for i, n in enumerate(par_names)}
    fixed = ca.vertcat(*[margin if f == "margin" else par[f] for f in fixed_names])
    g_zmp, g_lim, g_spd, g_rch, g_trq, effort, slacks, g_lag = graph.G(ca.vertcat(*[var[n] for n in names]), fixed)
    rows = [g_zmp, g_lim, g_spd, g_rch, g_trq, g_lag]  # every row >= 0
    # the parameters' own reach bounds (planners.reach)
    rows += [g - reach_buffer for g in reach_margins(_Sym(var, par, p0), sqrt=ca.sqrt,
                                                     hypot=lambda a, b: ca.sqrt(a * a + b * b))]
    # bounds: reach, clearance, feet apart at mid-swing, phase lengths (with the step time)
    tp = var["step_time"] if "step_time" in var else par["step_time"]
    for n, (lo, hi) in boxes(tp).items():
        if n in var:
            rows += [var[n] - lo, hi - var[n]]
    rows.append(tp - var["double_support_time"] - min_single_support)
    for tp_k, shared_tds in own:  # a footstep plan's steps with their own step time
        for n, (lo, hi) in boxes(tp_k).items():
            if n == "weight_shift_time" or (n == "double_support_time" and shared_tds):
                rows += [var[n] - lo, hi - var[n]]
        if shared_tds:
            rows.append(tp_k - var["double_support_time"] - min_single_support)
    rows.append(margin - par["zmp_margin"])
    scale = {n: (0.1 if n in ("double_support_time", "weight_shift_time", "step_time") else 0.01) for n in names}
    reg = sum(((var[n] - par[f"ref_{n}"]) / scale[n]) ** 2 for n in names) * 1e-4
    if objective == "margin":
        J = -margin / 0.001 + reg
    elif objective == "speed":
        J = -((par["steps"] + 1) * var["step_length"] / ((par["steps"] + 2) * var["step_time"])) / 0.01 + reg
    else:
        J = effort / 0.01 + reg
    g = ca.vertcat(*rows)
    return Problem(nlp=ca.Function("robonova_nlp", [X, P], [J, g], ["x", "p"], ["f", "g"]),
                   groups=ca.Function("groups", [X, P], [g_zmp, g_lim, g_spd, g_rch, g_trq, g_lag, slacks]),
                   graph=graph, names=names, par_names=par_names, ng=g.shape[0], objective=objective,
                   own=tuple(own))


class _Sym:
    """The gait parameters as the solver sees them: its variables, its parameters, else p0."""

    def __init__(self, var, par, p0):
        self._var, self._par, self._p0 = var, par, p0

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return self._var.get(name, self._par.get(name, getattr(self._p0, name)))
