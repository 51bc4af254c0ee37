"""CasADi/IPOPT refinement of the parametrized walk under ZMP, limit, speed and bus constraints.

Decision variables (named, read back by name): body_height, hip_rise, foot_height,
foot_separation, body_overshoot, double_support_time and weight_shift_time (the torso's
sideways-shift timing: shape freedom beyond the thesis's splines); with
``objective="speed"`` also step_length and step_time.

Constraints at collocation instants placed at fixed fractions of every phase (so that an
instant's phase, hence its support polygon, does not change with the parameters): the
point-mass multibody ZMP inside the support polygon (the URDF's sole rectangles; the hull
of both in double support) by the margin, at every instant; leg joints within their limits
by a margin, joint speed within the servo's and the knee short of straight (reach), each
joint's over all instants as one smooth, conservative bound of its minimum (``_ks_min``,
at most 0.002 rad or rad/s conservative: far fewer rows for IPOPT); swing clearance,
feet apart at mid-swing and a whole fraction of the step per sample within the bus
budget, as bounds. The support foot is fixed by construction of the splines.

Every full step is the same motion relative to its support foot, so the problem holds the
first half step, one full step per support side and the last half step, whatever the
number of steps. The result is always verified on the final uniform table with Pinocchio.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import OptimizationError
from ..model import robot_data
from ..summary import Evaluation
from . import plan as planner
from . import walk
from .casadi_model import LEG, SampleModel, SymbolicParams, sample_model, support_margins, task_at
from .casadi_torque import torque_margins
from .params import GaitParams
from .reach import reach_margins

OBJECTIVES = ("margin", "speed", "effort")
#: the ZMP's default margin inside the support polygon (m): what the servos' lag behind their
#: 20 Hz targets takes out of a plan's margin in the simulator (the CoP 15-20 mm RMS from the
#: planned ZMP); with 5 mm, the fastest walks drift and fall in some robustness runs
ZMP_MARGIN = 0.015
TORQUE_BUFFER = 0.03  # of the torque ratio kept in hand for the verification (the graph's point masses, the table's spline)
REACH_BUFFER = 1e-4  # m inside the parameters' reach bounds
#: the knee bent at least this (rad, 17°): the leg's smallest singular value is then about
#: 6 mm/rad, above `robonova check`'s 5 mm/rad (docs/model.md, singularities), and the IK's
#: derivatives stay finite (a straight knee is where they blow up)
KNEE_MIN = 0.3
SHAPE = ("body_height", "hip_rise", "foot_height", "foot_separation", "body_overshoot", "double_support_time",
         "weight_shift_time")
TIMING = ("step_length", "step_time")
#: collocation instants per phase: (double, single, double)
POINTS = (3, 10, 3)
EDGE = 1e-3  # fraction of a phase kept away from its ends (accelerations jump there)
SPEED_SHARE = 0.95  # of the servo's top speed
VERIFY_BUFFER = 0.0005  # m of ZMP margin kept in hand for the verification
TIGHTEN = 3  # re-solves with the bounds tightened by what the verification found short
#: a stance ankle's servo: its torque plus a frame's step of its target (kp |qd| SEND_PERIOD) under
#: this share of the stall torque
ANKLE_SHARE = 0.9
#: the period send streams the ten leg servos at (its share of the bus, robot.toml [bus])
SEND_PERIOD = 10 / (robot_data.load().bus.send_share * robot_data.load().bus.commands_per_s)
#: the second start of a cold solve: the shape that the shipped walks find best (docs/optimizer.md)
REFERENCE_SHAPE = {"body_height": lambda p: 0.18, "hip_rise": lambda p: 0.0,
                   "double_support_time": lambda p: 0.6 * p.step_time, "weight_shift_time": lambda p: 0.5 * p.step_time}


@dataclass(frozen=True)
class Bounds:
    body_height: tuple = (0.12, 0.196)
    hip_rise: tuple = (0.0, 0.02)
    foot_height: tuple = (0.01, 0.04)  # swing clearance >= 1 cm
    # the torso at least over the support foot: a sideways shift that lags its servos' targets
    # otherwise leaves the robot leaning onto the support foot's inner edge (the simulator)
    body_overshoot: tuple = (0.0, 0.03)
    double_support_fraction: tuple = (0.05, 0.8)
    weight_shift_fraction: tuple = (0.1, 0.5)
    step_length: tuple = (0.005, 0.08)
    step_time: tuple = (0.3, 2.0)
    min_single_support: float = 0.15  # s, for the swing


@dataclass
class Result:
    table: object
    params: GaitParams
    initial: GaitParams
    objective: str
    status: str
    success: bool
    iterations: int
    solve_time: float
    model_zmp_margin: float
    evaluation: Evaluation  # the final table's, from which ``verified`` comes
    active: list = field(default_factory=list)
    verified: dict = field(default_factory=dict)
    found: dict = field(default_factory=dict, repr=False)  # the solver's point (warm starts)
    blocking: str = ""  # why it failed, when it did
    tightened: int = 0  # re-solves with the bounds tightened by the verification's shortfall

    def meta(self) -> dict:
        return {"objective": self.objective, "status": self.status, "iterations": self.iterations,
                "solve_time_s": self.solve_time, "model_min_zmp_margin": self.model_zmp_margin,
                "optimized": {k: getattr(self.params, k) for k in SHAPE + TIMING},
                "initial": {k: getattr(self.initial, k) for k in SHAPE + TIMING},
                "active_constraints": self.active, "verified": self.verified, "tightened": self.tightened,
                "rotational_inertia_in_solver": False}


def _phase_instants():
    """(phase index 0/1/2, fraction in the phase) of every collocation instant of a segment."""
    out = []
    for ph, n in enumerate(POINTS):
        out += [(ph, EDGE + (1 - 2 * EDGE) * k / (n - 1)) for k in range(n)]
    return out


class Optimizer:
    """Builds the CasADi problem once per robot and objective; ``solve`` can be called again
    (warm: from the previous solution)."""

    def __init__(self, robot_ff, limit_margin: float = 0.035, bounds: Bounds | None = None,
                 max_torque_ratio: float = 0.8, servo=None):
        from ..model.robot_data import load

        self.robot = robot_ff
        self.limit_margin = limit_margin
        self.bounds = bounds or Bounds()
        self.max_torque_ratio = max_torque_ratio
        self.servo = servo or load().servo
        self.model: SampleModel = sample_model(robot_ff, servo=self.servo)
        self._problems: dict[tuple, dict] = {}
        self._last: dict[int, dict] = {}
        rl, rr = robot_ff.sole_rectangle("left"), robot_ff.sole_rectangle("right")
        self.rect = {"left": rl, "right": rr}

    # --- the problem --------------------------------------------------------------------

    def _graph(self, p0: GaitParams, names):
        """The constraints as one graph: task splines at every collocation instant (SX) ->
        the per-instant model mapped over the instants (one ``map`` node) -> constraint
        groups (SX). Returns G(theta, fixed) -> (zmp, limits, speed, reach, qd_sq)."""
        import casadi as ca

        theta = {n: ca.SX.sym(n) for n in names}
        fixed = {n: ca.SX.sym(n) for n in TIMING + ("margin", "torque_ratio") if n not in theta}
        p = SymbolicParams(p0, **theta, **{k: v for k, v in fixed.items() if k in TIMING})
        th_in = ca.vertcat(*[theta[n] for n in names])
        fx_in = ca.vertcat(*fixed.values())
        # one instant as a function of (kind, sig, phase start/length coefficients, fraction),
        # mapped over every collocation instant
        c = ca.SX.sym("c", 7)
        kind, sig, a0, a1, b0, b1, frac = (c[i] for i in range(7))
        tp, tds = p.step_time, p.double_support_time
        tau = a0 * tp + a1 * tds + frac * (b0 * tp + b1 * tds)
        (b, ls, rs), (bd, lsd, rsd), (bdd, lsdd, rsdd) = task_at(p, kind, sig, 0.0, tau)
        one = ca.Function("walk_instant", [th_in, fx_in, c],
                          [ca.vertcat(ls - b, rs - b), ca.vertcat(lsd - bd, rsd - bd),
                           ca.vertcat(lsdd - bdd, rsdd - bdd), b, bdd, ls[:2], rs[:2]])
        phase_coef = {0: (0, 0, 0, 0.5), 1: (0, 0.5, 1, -1), 2: (1, -0.5, 0, 0.5)}
        C, where, contact = [], [], []
        for kind_k, support in self._segments(p0):
            sig_k = 1.0 if support == "left" else -1.0
            for ph, frac_k in _phase_instants():
                C.append([kind_k, sig_k, *phase_coef[ph], frac_k])
                where.append((ph, support))
                contact.append([1.0, 1.0] if ph != 1 else [float(support == "left"), float(support == "right")])
        n = len(where)
        C_dm = ca.DM(np.array(C).T)
        contact_dm = ca.DM(np.array(contact).T)
        task_map = one.map(n)
        # constraints from the per-instant outputs
        zmp_s, q_s, qd_s, c6_s = ca.SX.sym("zmp", 2, n), ca.SX.sym("q", 10, n), ca.SX.sym("qd", 10, n), ca.SX.sym("c6", 2, n)
        tau_s = ca.SX.sym("tau", 10, n)
        ls_s, rs_s = ca.SX.sym("ls", 2, n), ca.SX.sym("rs", 2, n)
        margin = fixed["margin"]
        lo = np.array([self.robot.lower[self.robot.joint_names.index(j)] for j in _LEGS])
        hi = np.array([self.robot.upper[self.robot.joint_names.index(j)] for j in _LEGS])
        vmax = SPEED_SHARE * float(self.robot.velocity_limit.min())
        zmp_rows = []
        for k, (ph, support) in enumerate(where):
            zmp_rows += support_margins(zmp_s[:, k], ph != 1, support, {"left": ls_s[:, k], "right": rs_s[:, k]},
                                        self.rect, margin)
        # per joint over all instants, a Kreisselmeier-Steinhauser lower bound of the smallest
        # slack (conservative by at most log(n) / KS_RHO): 10 rows a group instead of 10 n
        g_lim = ca.vertcat(_ks_min(q_s - (lo + self.limit_margin)), _ks_min((hi - self.limit_margin) - q_s))
        g_spd = ca.vertcat(_ks_min(vmax - qd_s), _ks_min(vmax + qd_s))
        g_rch = _ks_min(np.cos(KNEE_MIN) - c6_s)  # the knee bent: away from its singularity
        # torque: |tau| under the ratio of what the servo has at that speed, each joint's worst
        # instant (in N·m; the graph's ratio leaves TORQUE_BUFFER for its approximation)
        g_trq = _ks_min(torque_margins(tau_s, qd_s, self.servo, fixed["torque_ratio"]) * 0.25)
        g_trq = ca.vertcat(g_trq, self._ankle_rows(tau_s, qd_s, np.array(contact).T) * 0.25)
        effort = ca.sumsqr(tau_s / self.servo.stall_torque()) / (n * 10)
        cons = ca.Function("walk_constraints", [zmp_s, q_s, qd_s, c6_s, tau_s, ls_s, rs_s, fx_in],
                           [ca.vertcat(*zmp_rows), g_lim, g_spd, g_rch, g_trq, effort])
        # the instants are independent: evaluated on up to 4 threads (same results as serial)
        mapped = self.model.F.map(n, "thread", max(1, min(4, os.cpu_count() or 1)))
        th_mx, fx_mx = ca.MX.sym("theta", th_in.shape[0]), ca.MX.sym("fixed", fx_in.shape[0])
        x, xd, xdd, b, bdd, ls, rs = task_map(ca.repmat(th_mx, 1, n), ca.repmat(fx_mx, 1, n), C_dm)
        zmp, _, q, qd, c6, tau_legs = mapped(x, xd, xdd, b, bdd, contact_dm)
        out = cons(zmp, q, qd, c6, tau_legs, ls, rs, fx_mx)
        G = ca.Function("walk", [th_mx, fx_mx], list(out), ["theta", "fixed"],
                        ["zmp", "limits", "speed", "reach", "torque", "effort"])
        return G, list(fixed)

    def _ankle_rows(self, tau_s, qd_s, contact):
        """Each ankle joint of a foot on the ground (contact (2, n)), over its instants: the
        servo's torque plus what a frame's step of its target asks, kp |qd| / frame rate, under
        ``ANKLE_SHARE`` of the stall torque (as KS lower bounds of the four sign rows). A stance
        ankle that saturates cannot hold its foot's CoP: the foot rolls (docs/optimizer.md)."""
        import casadi as ca

        cap = ANKLE_SHARE * self.servo.stall_torque()
        step = self.servo.position_gain * SEND_PERIOD
        rows = []
        for k, side in enumerate(("left", "right")):
            on = np.flatnonzero(contact[k] > 0.5)
            for name in ("ankle_pitch", "ankle_roll"):
                j = LEG["left" if k == 0 else "right"].index(f"{side[0]}_{name}") + 5 * k
                tau, qd = tau_s[j, on], qd_s[j, on]
                for a in (1, -1):
                    for b in (1, -1):
                        rows.append(_ks_min(cap - a * tau - b * step * qd))
        return ca.vertcat(*rows)

    def _build(self, p0: GaitParams, objective: str):
        import casadi as ca

        key = (objective, p0.first_foot, p0.steps > 0, p0.steps % 2, p0.hip_half_width)  # what shapes the graph
        if key in self._problems:
            return self._problems[key]
        names = SHAPE + (TIMING if objective == "speed" else ())
        G, fixed_names = self._graph(p0, names)
        opti = ca.Opti()
        var = {n: opti.variable() for n in names}
        margin = opti.variable()  # the smallest ZMP margin (maximised by "margin")
        par = {n: opti.parameter() for n in [f for f in fixed_names if f != "margin"] + ["steps", "zmp_margin"]}
        fixed = ca.vertcat(*[margin if f == "margin" else par[f] for f in fixed_names])
        g_zmp, g_lim, g_spd, g_rch, g_trq, effort = G(ca.vertcat(*[var[n] for n in names]), fixed)
        for g in (g_zmp, g_lim, g_spd, g_rch, g_trq):
            opti.subject_to(g >= 0)
        for g in reach_margins(_Sym(var, par, p0), sqrt=ca.sqrt, hypot=lambda a, b: ca.sqrt(a * a + b * b)):
            opti.subject_to(g >= REACH_BUFFER)  # the parameters' own reach bounds (planners.reach)
        # bounds: reach, clearance, feet apart at mid-swing, phase lengths (with the step time)
        tp = var["step_time"] if "step_time" in var else par["step_time"]
        for n, (lo, hi) in self._boxes(p0, tp).items():
            if n in var:
                opti.subject_to(var[n] >= lo)
                opti.subject_to(var[n] <= hi)
        opti.subject_to(tp - var["double_support_time"] >= self.bounds.min_single_support)
        opti.subject_to(margin >= par["zmp_margin"])
        scale = {n: (0.1 if n in ("double_support_time", "weight_shift_time", "step_time") else 0.01) for n in names}
        ref = {n: opti.parameter() for n in names}
        reg = sum(((var[n] - ref[n]) / scale[n]) ** 2 for n in names) * 1e-4
        if objective == "margin":
            J = -margin / 0.001 + reg
        elif objective == "speed":
            steps = par["steps"]
            J = -((steps + 1) * var["step_length"] / ((steps + 2) * var["step_time"])) / 0.01 + reg
        else:
            J = effort / 0.01 + reg
        opti.minimize(J)
        prob = dict(opti=opti, var=var, par=par, ref=ref, margin=margin, G=G, fixed_names=fixed_names,
                    g=dict(zmp=g_zmp, limits=g_lim, speed=g_spd, reach=g_rch, torque=g_trq), names=names)
        self._problems[key] = prob
        return prob

    def model_margins(self, p: GaitParams) -> dict:
        """The solver's model evaluated at parameters ``p``: each constraint group's minimum."""
        prob = self._build(p, "margin")
        vals = [getattr(p, n) if getattr(p, n) is not None else p.step_time / 2 for n in prob["names"]]
        fixed = [{"margin": 0.0, "torque_ratio": self.max_torque_ratio}.get(f) if f in ("margin", "torque_ratio")
                 else getattr(p, f) for f in prob["fixed_names"]]
        out = prob["G"](vals, fixed)
        return {k: float(np.min(np.asarray(v))) for k, v in zip(("zmp", "limits", "speed", "reach", "torque"), out[:5])}

    @staticmethod
    def _segments(p0):
        """(kind, support side) of the modelled segments. Each is modelled around its own
        support foot at the origin: margins, limits and speeds do not change with where on
        the floor a step is taken."""
        first_support = "right" if p0.first_foot == "left" else "left"
        other = "left" if first_support == "right" else "right"
        segs = [(walk.START, first_support)]
        if p0.steps > 0:  # a full step on each support side (the others repeat them)
            segs += [(walk.FULL, other), (walk.FULL, first_support)]
        segs.append((walk.END, other if p0.steps % 2 == 0 else first_support))
        return segs

    # --- solving ------------------------------------------------------------------------

    def solve(self, p0: GaitParams, objective: str = "margin", zmp_margin: float = ZMP_MARGIN, verbose: bool = False,
              keep_best: bool = False, warm: bool = True, max_iter: int = 200) -> Result:
        """The best walk for ``objective`` from ``p0``, planned and verified on its final table.

        Cold (``warm=False``, or no earlier solve), the problem is solved from two starts, the
        given parameters and ``REFERENCE_SHAPE`` (the solver is local: with the torque rows, a
        start such as the thesis's short double support can lead it to a worse optimum), and the
        better verified result is kept. Each is then verified with Pinocchio on the uniform
        table (every sample, the table's own torques); where the verified ZMP margin or torque
        ratio falls short of the request, the solver's own bounds are tightened by the shortfall
        and it re-solves warm, up to ``TIGHTEN`` times. Warm, it starts from the last solution.
        """
        if objective not in OBJECTIVES:
            raise OptimizationError(f"unknown objective {objective!r}; objectives: {', '.join(OBJECTIVES)}")
        prob = self._build(p0, objective)
        guess = self._last.get(id(prob)) if warm else None
        start = {n: getattr(p0, n) for n in prob["names"]}
        if start["weight_shift_time"] is None:
            start["weight_shift_time"] = p0.step_time / 2
        starts = [self._inside_bounds(start, p0)]
        if guess is None:
            ref = self._inside_bounds({**start, **{n: f(p0) for n, f in REFERENCE_SHAPE.items()}}, p0)
            if max(abs(ref[n] - starts[0][n]) for n in ref) > 1e-6:
                starts.append(ref)
        best = None
        for s in starts:
            result = self._solve_verified(prob, p0, s, guess, objective, zmp_margin, verbose, max_iter)
            if best is None or _better(result, best, objective, zmp_margin, self.max_torque_ratio):
                best = result
            guess = None
        assert best is not None
        if not best.success and not keep_best:
            raise OptimizationError(f"no {objective} walk found ({best.status}, {best.iterations} iterations): "
                                    f"{best.blocking}")
        self._last[id(prob)] = best.found
        best.table.meta.update(planner="optimized", optimizer=best.meta())
        if not keep_best:
            self._check_verified(best, zmp_margin)
        return best

    def _solve_verified(self, prob, p0, start, guess, objective, zmp_margin, verbose, max_iter) -> Result:
        """Solve from ``start`` (or warm from ``guess``), plan, verify; tighten and re-solve
        while the verified table falls short of the request."""
        # "margin" maximises the margin with no floor, then compares; the others hold a floor
        zmp_floor = -1.0 if objective == "margin" else zmp_margin + VERIFY_BUFFER
        ratio = self.max_torque_ratio - TORQUE_BUFFER
        total_time, total_iter = 0.0, 0
        for attempt in range(TIGHTEN + 1):
            ok, status, iterations, solve_time, found, value = self._solve_once(
                prob, p0, start, guess, zmp_floor, ratio, verbose, max_iter)
            total_time += solve_time
            total_iter += iterations
            blocking = ""
            if ok and objective == "margin" and found["_margin"] < zmp_margin:
                ok, status = False, "Infeasible_Margin"
                blocking = (f"the ZMP margin is the blocking constraint: the largest this walk allows is "
                            f"{found['_margin'] * 1000:.1f} mm (solver's model), {zmp_margin * 1000:.1f} mm were "
                            "requested; free the step length and time with --objective speed, or ask for less")
            elif not ok:
                blocking = self._blocking(prob, value, zmp_margin)
            params = p0.replace(**{n: found[n] for n in prob["names"]}, sample_period=self._period(p0, found))
            active = self._active(prob, value, found, p0) if ok else []
            table, evaluation = planner.plan_evaluated(params, self.robot, preset=None)
            s = table.summary
            assert s is not None  # plan_evaluated always summarises (an invariant, not an input check)
            verified = {"zmp_margin": s.min_zmp_margin.value, "joint_limit_margin": s.min_joint_limit_margin.value,
                        "singular_margin": s.min_singular_margin.value, "peak_joint_speed": s.peak_joint_speed.value,
                        "peak_torque_ratio": s.peak_torque_ratio.value, "peak_torque_joint": s.peak_torque_ratio.joint,
                        "bus_fits": s.bus.fits}
            result = Result(table, params, p0, objective, status, ok, total_iter, total_time, found["_margin"],
                            evaluation, active, verified, found=found, blocking=blocking, tightened=attempt)
            short_zmp = zmp_margin - verified["zmp_margin"] if objective != "margin" else 0.0
            over = verified["peak_torque_ratio"] - self.max_torque_ratio
            if not ok or (short_zmp <= 0 and over <= 0) or attempt == TIGHTEN:
                return result
            zmp_floor += max(0.0, short_zmp) + VERIFY_BUFFER  # the table's ZMP is below the model's by about this
            ratio -= max(0.0, over) + 0.01
            guess, start = found, None
        return result

    def _solve_once(self, prob, p0, start, guess, zmp_floor, ratio, verbose, max_iter):
        opti, var, par = prob["opti"], prob["var"], prob["par"]
        initial = guess if guess is not None else start
        for n, v in var.items():
            opti.set_initial(v, initial[n])
            opti.set_value(prob["ref"][n], initial[n])
        for n in par:
            if n in TIMING:
                opti.set_value(par[n], getattr(p0, n))
        opti.set_value(par["steps"], p0.steps)
        opti.set_value(par["zmp_margin"], zmp_floor)
        opti.set_value(par["torque_ratio"], ratio)
        opti.set_initial(prob["margin"], guess["_margin"] if guess else 0.0)
        mode = (verbose, guess is not None, max_iter)
        if prob.get("mode") != mode:  # (re)creating the solver costs a second: only on change
            opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": verbose, "ipopt.sb": "yes",
                    "ipopt.max_iter": max_iter, "ipopt.tol": 1e-7, "ipopt.acceptable_tol": 1e-5,
                    "ipopt.hessian_approximation": "limited-memory", "show_eval_warnings": False}
            if guess is not None:
                opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
                             "ipopt.warm_start_bound_push": 1e-7, "ipopt.warm_start_mult_bound_push": 1e-7,
                             "ipopt.warm_start_slack_bound_push": 1e-7})
            opti.solver("ipopt", opts)
            prob["mode"] = mode
        # the duals too: a cold solve must not inherit an earlier one's (results independent of history)
        opti.set_initial(opti.lam_g, guess["_lam_g"] if guess is not None else 0)
        t0 = time.perf_counter()
        try:
            ok, value = True, opti.solve().value
        except RuntimeError:
            ok, value = False, opti.debug.value
        stats = opti.stats()
        solve_time = time.perf_counter() - t0
        status = str(stats.get("return_status", "unknown"))
        iterations = int(stats.get("iter_count", -1))
        found = self._inside_bounds({n: float(value(v)) for n, v in var.items()}, p0)  # IPOPT's tolerance
        found["_margin"] = float(value(prob["margin"]))
        found["_lam_g"] = np.asarray(value(opti.lam_g)).ravel()
        found["_J"] = float(value(opti.f))
        return ok, status, iterations, solve_time, found, value

    def _boxes(self, p0, tp) -> dict:
        """Each decision variable's (lower, upper) bound, for a step time tp."""
        bd = self.bounds
        width = float(np.ptp(self.rect["left"][:, 1]))
        return {"body_height": bd.body_height, "hip_rise": bd.hip_rise, "foot_height": bd.foot_height,
                "foot_separation": (width + 0.002, 2 * p0.hip_half_width + 0.02), "body_overshoot": bd.body_overshoot,
                "double_support_time": tuple(f * tp for f in bd.double_support_fraction),
                "weight_shift_time": tuple(f * tp for f in bd.weight_shift_fraction),
                "step_length": bd.step_length, "step_time": bd.step_time}

    def _inside_bounds(self, start, p0):
        """Values moved just inside the bounds (the thesis's d_p sits on one; IPOPT may step
        a hair past)."""
        tp = start.get("step_time", p0.step_time)
        if "step_time" in start:  # the step time first: the phases' bounds are fractions of it
            tp = float(np.clip(tp, *self.bounds.step_time))
        box = self._boxes(p0, tp)
        out = {n: float(np.clip(v, *box[n])) for n, v in start.items()}
        if "step_time" in out:
            out["step_time"] = tp
        return out

    def _period(self, p0, found) -> float:
        """The user's sample period if the bus carries it within send's share, else the shortest
        whole fraction of the step that it does (10 leg servos a sample): send then streams the
        table at its own rate, without resampling it."""
        tp = found.get("step_time", p0.step_time)
        shortest = SEND_PERIOD  # the ten leg servos move every sample, at send's share of the bus
        n = round(tp / p0.sample_period)
        if abs(n * p0.sample_period - tp) < 1e-9 and p0.sample_period >= shortest:
            return p0.sample_period
        n = max(4, math.floor(tp / shortest))
        return tp / n

    def _blocking(self, prob, value, zmp_margin) -> str:
        g = {k: np.asarray(value(v)).ravel() for k, v in prob["g"].items()}
        worst = min(g, key=lambda k: g[k].min())
        margin = float(value(prob["margin"]))
        if g["zmp"].min() < -1e-6 or margin < zmp_margin:
            best = margin + g["zmp"].min()
            return (f"the ZMP margin is the blocking constraint: the best point found keeps the ZMP "
                    f"{best * 1000:.1f} mm inside the support polygon, {zmp_margin * 1000:.1f} mm were requested")
        names = {"limits": "a joint limit", "speed": "the servos' speed", "reach": "the legs' reach"}
        return f"{names.get(worst, worst)} is the blocking constraint (violated by {-g[worst].min():.4g})"

    def _active(self, prob, value, found, p0) -> list:
        tol = 1e-5
        out = []
        for k, v in prob["g"].items():
            gv = np.asarray(value(v)).ravel()
            n = int(np.sum(gv < tol))
            if n:
                out.append(f"{k} ({n} at their bound)")
        box = self._boxes(p0, found.get("step_time", p0.step_time))
        for n in prob["names"]:
            lo, hi = box[n]
            if min(abs(found[n] - lo), abs(found[n] - hi)) < 1e-6:
                out.append(f"bound {n} = {found[n]:.4g}")
        return out

    def _check_verified(self, r: Result, zmp_margin: float) -> None:
        v = r.verified
        if v["zmp_margin"] < zmp_margin - 1e-9:
            raise OptimizationError(
                f"verification failed: Pinocchio's ZMP margin on the final table is {v['zmp_margin'] * 1000:.2f} mm, "
                f"below the requested {zmp_margin * 1000:.2f} mm (the solver's point-mass model said "
                f"{r.model_zmp_margin * 1000:.2f} mm); use --keep-best to write it anyway")
        if v["joint_limit_margin"] < 0:
            raise OptimizationError(f"verification failed: a joint leaves its limits by {-v['joint_limit_margin']:.4f} rad")
        if not v["bus_fits"]:
            raise OptimizationError("verification failed: the table's sample rate does not fit the bus")
        if v["peak_torque_ratio"] > self.max_torque_ratio:
            raise OptimizationError(
                f"verification failed: {v['peak_torque_joint']} needs {v['peak_torque_ratio']:.3f} of the torque its "
                f"servo has (at most {self.max_torque_ratio} requested); use --keep-best to write it anyway")


def _better(a: Result, b: Result, objective: str, zmp_margin: float, ratio: float) -> bool:
    """Whether result ``a`` beats ``b``: a verified pass beats a failure; among passes the
    objective decides (the verified margin, the walk's speed, the solver's effort)."""
    def passes(r):
        v = r.verified
        return r.success and v["peak_torque_ratio"] <= ratio and v["zmp_margin"] >= zmp_margin and v["bus_fits"]

    if passes(a) != passes(b):
        return passes(a)
    if not passes(a):  # both fail: the smaller shortfall
        def short(r):
            return max(0.0, zmp_margin - r.verified["zmp_margin"]) * 100 + max(0.0, r.verified["peak_torque_ratio"] - ratio)

        return short(a) < short(b)
    if objective == "margin":
        return a.verified["zmp_margin"] > b.verified["zmp_margin"]
    if objective == "speed":
        return a.params.distance / a.params.duration > b.params.distance / b.params.duration
    return a.found["_J"] < b.found["_J"]


class _Sym:
    """The gait parameters as the solver sees them: its variables, its parameters, else p0."""

    def __init__(self, var, par, p0):
        self._var, self._par, self._p0 = var, par, p0

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        return self._var.get(name, self._par.get(name, getattr(self._p0, name)))


KS_RHO = 2000.0  # per rad (or rad/s): conservative by at most log(64) / 2000 = 0.002


def _ks_min(g):
    """Per row of g (rows x instants), a smooth lower bound of the row's minimum:
    m - log(sum(exp(-rho (g - m)))) / rho with m the row minimum (for the exponent's range;
    the value and its gradient do not depend on m)."""
    import casadi as ca

    rows = []
    for r in range(g.shape[0]):
        row = g[r, :]
        m = ca.mmin(row)
        rows.append(m - ca.log(ca.sum2(ca.exp(-KS_RHO * (row - m)))) / KS_RHO)
    return ca.vertcat(*rows)


_LEGS = LEG["left"] + LEG["right"]  # the order of the instant model's q outputs


def optimize(p: GaitParams, robot_ff, objective: str = "margin", zmp_margin: float = ZMP_MARGIN, verbose=False,
             keep_best=False) -> Result:
    """One-shot: build and solve (cold)."""
    return Optimizer(robot_ff).solve(p, objective, zmp_margin, verbose, keep_best)
