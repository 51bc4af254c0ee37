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
from ..summary import Evaluation, bus_capacity
from . import plan as planner
from . import walk
from .casadi_model import LEG, SampleModel, SymbolicParams, sample_model, support_margins, task_at
from .params import GaitParams

OBJECTIVES = ("margin", "speed", "effort")
SHAPE = ("body_height", "hip_rise", "foot_height", "foot_separation", "body_overshoot", "double_support_time",
         "weight_shift_time")
TIMING = ("step_length", "step_time")
#: collocation instants per phase: (double, single, double)
POINTS = (3, 10, 3)
EDGE = 1e-3  # fraction of a phase kept away from its ends (accelerations jump there)
SPEED_SHARE = 0.95  # of the servo's top speed
VERIFY_BUFFER = 0.0005  # m of ZMP margin kept in hand for the verification


@dataclass(frozen=True)
class Bounds:
    body_height: tuple = (0.12, 0.196)
    hip_rise: tuple = (0.0, 0.02)
    foot_height: tuple = (0.01, 0.04)  # swing clearance >= 1 cm
    body_overshoot: tuple = (-0.01, 0.03)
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

    def meta(self) -> dict:
        return {"objective": self.objective, "status": self.status, "iterations": self.iterations,
                "solve_time_s": self.solve_time, "model_min_zmp_margin": self.model_zmp_margin,
                "optimized": {k: getattr(self.params, k) for k in SHAPE + TIMING},
                "initial": {k: getattr(self.initial, k) for k in SHAPE + TIMING},
                "active_constraints": self.active, "verified": self.verified,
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

    def __init__(self, robot_ff, limit_margin: float = 0.035, bounds: Bounds = Bounds()):
        self.robot = robot_ff
        self.limit_margin = limit_margin
        self.bounds = bounds
        self.model: SampleModel = sample_model(robot_ff)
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
        fixed = {n: ca.SX.sym(n) for n in TIMING + ("margin",) if n not in theta}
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
        C, where = [], []
        for kind_k, support in self._segments(p0):
            sig_k = 1.0 if support == "left" else -1.0
            for ph, frac_k in _phase_instants():
                C.append([kind_k, sig_k, *phase_coef[ph], frac_k])
                where.append((ph, support))
        n = len(where)
        C_dm = ca.DM(np.array(C).T)
        task_map = one.map(n)
        # constraints from the per-instant outputs
        zmp_s, q_s, qd_s, c6_s = ca.SX.sym("zmp", 2, n), ca.SX.sym("q", 10, n), ca.SX.sym("qd", 10, n), ca.SX.sym("c6", 2, n)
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
        g_rch = _ks_min(1 - 1e-6 - c6_s)
        qd_sq = ca.sumsqr(qd_s) / (n * 10)
        cons = ca.Function("walk_constraints", [zmp_s, q_s, qd_s, c6_s, ls_s, rs_s, fx_in],
                           [ca.vertcat(*zmp_rows), g_lim, g_spd, g_rch, qd_sq])
        # the instants are independent: evaluated on up to 4 threads (same results as serial)
        mapped = self.model.F.map(n, "thread", max(1, min(4, os.cpu_count() or 1)))
        th_mx, fx_mx = ca.MX.sym("theta", th_in.shape[0]), ca.MX.sym("fixed", fx_in.shape[0])
        x, xd, xdd, b, bdd, ls, rs = task_map(ca.repmat(th_mx, 1, n), ca.repmat(fx_mx, 1, n), C_dm)
        zmp, _, q, qd, c6 = mapped(x, xd, xdd, b, bdd)
        out = cons(zmp, q, qd, c6, ls, rs, fx_mx)
        G = ca.Function("walk", [th_mx, fx_mx], list(out), ["theta", "fixed"],
                        ["zmp", "limits", "speed", "reach", "qd_sq"])
        return G, list(fixed)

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
        g_zmp, g_lim, g_spd, g_rch, qd_sq = G(ca.vertcat(*[var[n] for n in names]), fixed)
        for g in (g_zmp, g_lim, g_spd, g_rch):
            opti.subject_to(g >= 0)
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
            J = qd_sq + reg
        opti.minimize(J)
        prob = dict(opti=opti, var=var, par=par, ref=ref, margin=margin, G=G, fixed_names=fixed_names,
                    g=dict(zmp=g_zmp, limits=g_lim, speed=g_spd, reach=g_rch), names=names)
        self._problems[key] = prob
        return prob

    def model_margins(self, p: GaitParams) -> dict:
        """The solver's model evaluated at parameters ``p``: each constraint group's minimum."""
        prob = self._build(p, "margin")
        vals = [getattr(p, n) if getattr(p, n) is not None else p.step_time / 2 for n in prob["names"]]
        fixed = [0.0 if f == "margin" else getattr(p, f) for f in prob["fixed_names"]]
        out = prob["G"](vals, fixed)
        return {k: float(np.min(np.asarray(v))) for k, v in zip(("zmp", "limits", "speed", "reach"), out[:4])}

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

    def solve(self, p0: GaitParams, objective: str = "margin", zmp_margin: float = 0.005, verbose: bool = False,
              keep_best: bool = False, warm: bool = True, max_iter: int = 200) -> Result:
        if objective not in OBJECTIVES:
            raise OptimizationError(f"unknown objective {objective!r}; objectives: {', '.join(OBJECTIVES)}")
        prob = self._build(p0, objective)
        opti, var, par = prob["opti"], prob["var"], prob["par"]
        start = {n: getattr(p0, n) for n in prob["names"]}
        if start["weight_shift_time"] is None:
            start["weight_shift_time"] = p0.step_time / 2
        start = self._inside_bounds(start, p0)
        guess = self._last.get(id(prob)) if warm else None
        for n, v in var.items():
            opti.set_initial(v, guess[n] if guess else start[n])
            opti.set_value(prob["ref"][n], start[n])
        for n in par:
            if n in TIMING:
                opti.set_value(par[n], getattr(p0, n))
        opti.set_value(par["steps"], p0.steps)
        # "margin" maximises the margin with no floor, then compares; the others hold a floor
        internal = -1.0 if objective == "margin" else zmp_margin + VERIFY_BUFFER
        opti.set_value(par["zmp_margin"], internal)
        opti.set_initial(prob["margin"], guess["_margin"] if guess else 0.0)
        mode = (verbose, bool(guess), max_iter)
        if prob.get("mode") != mode:  # (re)creating the solver costs a second: only on change
            opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": verbose, "ipopt.sb": "yes",
                    "ipopt.max_iter": max_iter, "ipopt.tol": 1e-7, "ipopt.acceptable_tol": 1e-5,
                    "ipopt.hessian_approximation": "limited-memory", "show_eval_warnings": False}
            if guess:
                opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
                             "ipopt.warm_start_bound_push": 1e-7, "ipopt.warm_start_mult_bound_push": 1e-7,
                             "ipopt.warm_start_slack_bound_push": 1e-7})
            opti.solver("ipopt", opts)
            prob["mode"] = mode
        # the duals too: a cold solve must not inherit an earlier one's (results independent of history)
        opti.set_initial(opti.lam_g, guess["_lam_g"] if guess else 0)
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
        if ok and objective == "margin" and found["_margin"] < zmp_margin:
            ok, status = False, "Infeasible_Margin"
            blocking = (f"the ZMP margin is the blocking constraint: the largest this walk allows is "
                        f"{found['_margin'] * 1000:.1f} mm (solver's model), {zmp_margin * 1000:.1f} mm were requested; "
                        "free the step length and time with --objective speed, or ask for less")
        elif not ok:
            blocking = self._blocking(prob, value, zmp_margin)
        if not ok:
            if not keep_best:
                raise OptimizationError(f"no {objective} walk found ({status}, {iterations} iterations): {blocking}")
        self._last[id(prob)] = found
        params = p0.replace(**{n: found[n] for n in prob["names"]}, sample_period=self._period(p0, found))
        active = self._active(prob, value, found, p0) if ok else []
        table, evaluation = planner.plan_evaluated(params, self.robot, preset=None)
        s = table.summary
        assert s is not None  # plan_evaluated always summarises (an invariant, not an input check)
        verified = {"zmp_margin": s.min_zmp_margin.value, "joint_limit_margin": s.min_joint_limit_margin.value,
                    "singular_margin": s.min_singular_margin.value, "peak_joint_speed": s.peak_joint_speed.value,
                    "bus_fits": s.bus.fits}
        result = Result(table, params, p0, objective, status, ok, iterations, solve_time, found["_margin"], evaluation,
                        active, verified)
        table.meta.update(planner="optimized", optimizer=result.meta())
        if not keep_best:
            self._check_verified(result, zmp_margin)
        return result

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
        box = self._boxes(p0, start.get("step_time", p0.step_time))
        return {n: float(np.clip(v, *box[n])) for n, v in start.items()}

    def _period(self, p0, found) -> float:
        """The user's sample period if the bus carries it, else the shortest whole fraction of
        the step that it does (10 leg servos a sample)."""
        tp = found.get("step_time", p0.step_time)
        shortest = 10 / bus_capacity()  # the ten leg servos move every sample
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


def optimize(p: GaitParams, robot_ff, objective: str = "margin", zmp_margin: float = 0.005, verbose=False,
             keep_best=False) -> Result:
    """One-shot: build and solve (cold)."""
    return Optimizer(robot_ff).solve(p, objective, zmp_margin, verbose, keep_best)
