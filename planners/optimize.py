"""CasADi/IPOPT refinement of the parametrized walk under ZMP, limit, speed and bus constraints.

Decision variables (named, read back by name): body_height, hip_rise, foot_height,
foot_separation, body_overshoot, double_support_time and weight_shift_time (the torso's
sideways-shift timing: shape freedom beyond the thesis's splines); with
``objective="speed"`` also step_length and step_time.

Objectives: ``margin``, the largest smallest ZMP margin; ``speed``, the fastest walk; ``effort``,
the least torque effort, the mean squared torque ratio (tau / stall torque)^2 of the ten leg
joints over the instants (``planners.problem``'s ``effort`` output; docs/optimizer.md).

Constraints at collocation instants placed at fixed fractions of every phase (so that an
instant's phase, hence its support polygon, does not change with the parameters): the
point-mass multibody ZMP inside the support polygon (the URDF's sole rectangles; the hull
of both in double support) by the margin, at every instant; leg joints within their limits
by a margin, joint speed within the servo's and the knee short of straight (reach), each
joint's over all instants as one smooth, conservative bound of its minimum (the
Kreisselmeier-Steinhauser function, ``planners.problem.worst_function``: at most 0.002 rad or
rad/s conservative, far fewer rows for IPOPT); joint torques under the servo's torque-speed
line, the stance ankles short of saturation; swing clearance,
feet apart at mid-swing and a whole fraction of the step per sample within the bus
budget, as bounds. The support foot is fixed by construction of the splines.

The walk may go forward, backward, sideways or turning, or be a footstep plan: its steps (dx, dy,
dtheta, their own times; a turning step's scissor) are held, each step that is a new motion
relative to its support foot modelled once
(for a walk straight ahead: the first half step, one full step per support side and the last
half step, whatever the number of steps; docs/optimizer.md, "Walks in every direction"). The
graph is ``planners.problem``'s, compiled to C once and cached (``planners.codegen``). The
result is always verified on the final uniform table with Pinocchio.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import optional
from ..errors import InvalidInput, OptimizationError, OutOfReach, ParameterError
from ..verdict.check import Thresholds
from . import codegen, collocation, problem
from . import footsteps as fs
from . import plan as planner
from .casadi_model import SampleModel, point_masses, sample_model
from .params import GaitParams
from .problem import SHAPE, TIMING, send_period
from .solution import Active, Attempt, Beaten, Infeasible, Point, Result

GROUPS = ("zmp", "limits", "speed", "reach", "torque", "lag")  # the constraint groups of the graph, in its order

OBJECTIVES = ("margin", "speed", "effort")
#: the ZMP's default margin inside the support polygon (m): what the servos' lag behind their
#: 20 Hz targets takes out of a plan's margin in the simulator (the CoP 15-20 mm RMS from the
#: planned ZMP); with 5 mm, the fastest walks drift and fall in some robustness runs
ZMP_MARGIN = 0.015
#: the speed objective's default ZMP floor: check's own 5 mm. Measured in the simulator
#: (docs/optimizer.md, "Fast walks judged by the simulator"), the 15 mm floor does not keep a fast
#: walk standing: the stance ankles' share does. At 5 mm the fastest walk is 9 % faster and walks
#: as often.
SPEED_ZMP_MARGIN = 0.005
#: the servos' lag (s) of the servo-lag-aware ZMP: the CoP in the simulator follows the planned
#: ZMP best about this much behind (docs/simulation.md, "The verdict (`robonova/sim/metrics.py`, `RunResult`)")
ZMP_LAG = 0.05
TORQUE_BUFFER = 0.03  # of the torque ratio kept in hand for the verification (the graph's point masses, the table's spline)
REACH_BUFFER = 1e-4  # m inside the parameters' reach bounds
VERIFY_BUFFER = 0.0005  # m of ZMP margin kept in hand for the verification
TIGHTEN = 3  # re-solves with the bounds tightened by what the verification found short
#: a verified torque ratio over the request by more than this share of it is an absolute error
#: of the solver's torque where the servo has little left (a swing joint near its no-load speed):
#: the re-solve keeps that torque, plus TORQUE_FLOOR_STEP (N·m), in hand in every torque row
ABSOLUTE_EXCESS = 0.5
TORQUE_FLOOR_STEP = 0.002
#: the iterations the second start of a cold solve gets: this many times the first's, at
#: least SECOND_START_MIN (the thesis's start runs out of 200 iterations otherwise: 20 s; a
#: start that needs more than the reference took does not beat it in the shipped walks, and
#: its budget is most of a whole-process `plan --optimize`: docs/optimizer.md, "Solving")
SECOND_START_SHARE = 1
SECOND_START_MIN = 15
#: the second start of a cold solve: the shape that the shipped walks find best (docs/optimizer.md)
REFERENCE_SHAPE = {"body_height": lambda p: 0.18, "hip_rise": lambda p: 0.0,
                   "double_support_time": lambda p: 0.6 * p.step_time, "weight_shift_time": lambda p: 0.5 * p.step_time}


@dataclass(frozen=True)
class Bounds:
    # the legs kept 6 mm short of straight (0.1963 m): nearer, the effort objective's tall walks
    # land the swing sole short behind its lagging servos and the CoP rolls onto the stance
    # sole's edge at touchdown (the simulator; docs/optimizer.md)
    body_height: tuple = (0.12, 0.19)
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


def _finite(name: str, value, lo: float, hi: float) -> None:
    """An ``InvalidInput`` naming ``name`` unless ``value`` is a finite number in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise InvalidInput(f"{name} = {value!r} must be a finite number in [{lo:g}, {hi:g}]")

class Optimizer:
    """Builds the problem once per robot and kind of walk (``planners.problem``, compiled to C
    on first use and cached); ``solve`` can be called again: warm, from the previous solution,
    with the solvers kept (one per mode: cold, warm, verbose), never re-created.

    ``compile=False`` (or ``ROBONOVA_COMPILE=0``): CasADi's interpreter (the same results).
    ``notify``: where the one-time compilation's lines go (default stderr)."""

    def __init__(self, robot_ff, limit_margin: float = Thresholds.min_limit_margin, bounds: Bounds | None = None,
                 max_torque_ratio: float = Thresholds.max_torque_ratio, servo=None, compile: bool = True, notify=None,
                 zmp_lag: float = ZMP_LAG, lag_margin: float | None = None,
                 ankle_share: float = problem.ANKLE_SHARE):
        _finite("limit_margin", limit_margin, 0.0, 0.5)
        _finite("max_torque_ratio", max_torque_ratio, 0.0, 100.0)
        self.robot = robot_ff
        self.limit_margin = limit_margin
        self.bounds = bounds or Bounds()
        self.max_torque_ratio = max_torque_ratio
        _finite("zmp_lag", zmp_lag, 0.0, 0.2)
        if lag_margin is not None:
            _finite("lag_margin", lag_margin, -0.05, 0.05)
        #: the servo-lag-aware ZMP: the lag (s) and the margin (m; None: no lagged rows)
        self.zmp_lag, self.lag_margin = zmp_lag, lag_margin
        _finite("ankle_share", ankle_share, 0.0, 10.0)
        self.ankle_share = ankle_share  # the stance ankles' share of the stall torque (problem.ANKLE_SHARE)
        self.servo = servo or robot_ff.servo  # the robot's data
        self.compile = compile
        self.notify = notify
        if compile and os.environ.get(codegen.COMPILE_ENV, "1") != "0":  # the instant model, from the cache
            F = codegen.memo("robonova_instant", f"{robot_ff.hash} {robot_ff.free_flyer} {self.servo!r}",
                             lambda: sample_model(robot_ff, servo=self.servo).F)
            self.model: SampleModel = SampleModel(F, float(sum(m for _, m, _ in point_masses(robot_ff))))
        else:
            self.model = sample_model(robot_ff, servo=self.servo)
        self._problems: dict[tuple, problem.Problem] = {}
        self._last: dict[int, Point | None] = {}
        rl, rr = robot_ff.sole_rectangle("left"), robot_ff.sole_rectangle("right")
        self.rect = {"left": rl, "right": rr}

    # --- the problem --------------------------------------------------------------------

    def _graph(self, p0: GaitParams, names, objective: str = "margin", footsteps=None) -> problem.Graph:
        """The constraint graph of walks like ``p0`` (``planners.problem.build``), or of the
        footstep plan ``footsteps``."""
        return problem.build(self.robot, self.model.F, self.servo, self.rect, self.limit_margin, p0, names,
                             compile=self.compile, notify=self.notify,
                             lagged=self.lag_margin is not None and objective != "margin", footsteps=footsteps)

    def _build(self, p0: GaitParams, objective: str, footsteps=None) -> problem.Problem:
        plan = footsteps.closed() if footsteps is not None else None
        # what shapes the graph: the modelled steps (the parametrized walk's in units of its
        # step length, so one problem serves every step length and number of steps)
        key = (objective, p0.hip_half_width, plan, tuple(m.motion for m in collocation.segments(p0, plan)))
        if key in self._problems:
            return self._problems[key]
        names = SHAPE + (TIMING if objective == "speed" else ())
        graph = self._graph(p0, names, objective, plan)
        own = collocation.own_times(plan)
        prob = problem.assemble(graph, names, p0, objective, lambda tp: self._boxes(p0, tp),
                                self.bounds.min_single_support, REACH_BUFFER, own=own)
        self._problems[key] = prob
        return prob

    def prepare(self, p0: GaitParams, objective: str = "margin", footsteps=None) -> None:
        """Build the problem of walks like ``p0`` (or of the footstep plan ``footsteps``) now
        (compiling it on first use), not at the first ``solve``."""
        self._build(p0, objective, footsteps)

    def _solver(self, prob: problem.Problem, verbose: bool, warm: bool, max_iter: int):
        """The IPOPT solver of a mode, created once (creating one costs a good part of a solve)."""
        ca = optional.load("casadi")

        mode = (verbose, warm, max_iter)
        if mode not in prob.solvers:
            opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": verbose, "ipopt.sb": "yes",
                    "ipopt.max_iter": max_iter, "ipopt.tol": 1e-7, "ipopt.acceptable_tol": 1e-5,
                    "ipopt.hessian_approximation": "limited-memory", "show_eval_warnings": False}
            if warm:
                opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-5,
                             "ipopt.warm_start_bound_push": 1e-7, "ipopt.warm_start_mult_bound_push": 1e-7,
                             "ipopt.warm_start_slack_bound_push": 1e-7})
            prob.solvers[mode] = ca.nlpsol(f"robonova_{'warm' if warm else 'cold'}", "ipopt", prob.nlp, opts)
        return prob.solvers[mode]

    # --- solving ------------------------------------------------------------------------

    def solve(self, p0: GaitParams, objective: str = "margin", zmp_margin: float | None = None, verbose: bool = False,
              keep_best: bool = False, warm: bool = True, max_iter: int = 200, footsteps=None) -> Result:
        """The best walk for ``objective`` from ``p0``, planned and verified on its final table.

        The walk is the parametrized walk of ``p0`` (forward, backward, sideways or turning), or the
        footstep plan ``footsteps`` (a ``footsteps.FootstepPlan``) with ``p0``'s shape and
        timing. Its steps (their dx, dy, dθ and their own times; a turning step's scissor, with
        ``scissor_time`` and ``slip_ratio``) are held; ``margin`` and ``effort`` free the shape
        (``SHAPE``), ``speed`` the step length and time too, so it takes only a walk straight
        ahead (docs/optimizer.md, "Walks in every direction").

        Cold (``warm=False``, or no earlier solve), the problem is solved from two starts,
        ``REFERENCE_SHAPE`` and the given parameters (the solver is local: with the torque rows,
        a start such as the thesis's short double support can lead it to a worse optimum, or
        none in 200 iterations), the second with ``SECOND_START_SHARE`` times the iterations
        the first took (at least ``SECOND_START_MIN``) when the first succeeded, and the better
        verified result is kept. Each is then verified with Pinocchio on the uniform
        table (every sample, the table's own torques); where the verified ZMP margin or torque
        ratio falls short of the request, the solver's own bounds are tightened by the shortfall
        and it re-solves warm, up to ``TIGHTEN`` times. Warm, it starts from the last solution.

        A point outside the planner's own bounds (the legs' reach, a parameter's range) is never
        returned: when no start gives one inside them, ``OptimizationError`` says in one line that
        the walk asked for has no feasible optimum and which bound stops it.
        """
        if objective not in OBJECTIVES:
            raise OptimizationError(f"unknown objective {objective!r}; objectives: {', '.join(OBJECTIVES)}")
        zmp_margin = default_zmp_margin(objective) if zmp_margin is None else zmp_margin
        _finite("zmp_margin", zmp_margin, -0.05, 0.05)
        if not isinstance(p0, GaitParams):
            raise InvalidInput(f"p0 must be GaitParams, not {type(p0).__name__}")
        _refuse_speed(p0, objective, footsteps)
        if footsteps is not None:
            if not isinstance(footsteps, fs.FootstepPlan):
                raise InvalidInput(f"footsteps must be a footsteps.FootstepPlan, not {type(footsteps).__name__}")
            fs.validate(footsteps, p0)
        prob = self._build(p0, objective, footsteps)
        guess = self._last.get(id(prob)) if warm else None
        start = {n: getattr(p0, n) for n in prob.names}
        if start["weight_shift_time"] is None:
            start["weight_shift_time"] = p0.step_time / 2
        starts = [self._inside_bounds(start, p0, prob.own)]
        if guess is None:
            ref = self._inside_bounds({**start, **{n: f(p0) for n, f in REFERENCE_SHAPE.items()}}, p0, prob.own)
            if max(abs(ref[n] - starts[0][n]) for n in ref) > 1e-6:
                starts.insert(0, ref)  # first: it converges in a few iterations
        best: Result | None = None
        infeasible: list[str] = []
        budget = max_iter
        for s in starts:
            try:
                result = self._solve_verified(prob, p0, s, guess, objective, zmp_margin, verbose, budget,
                                              beaten=best is not None and _passes(best, zmp_margin, self.max_torque_ratio))
            except Beaten:  # it did not converge, and a verified pass is kept: not worth planning
                continue
            except Infeasible as e:
                infeasible.append(e.reason)
                guess = None
                continue
            if best is None or _better(result, best, objective, zmp_margin, self.max_torque_ratio):
                best = result
            guess = None
            if result.success:  # the other start gets a few times the iterations this one took
                budget = min(max_iter, max(SECOND_START_MIN, SECOND_START_SHARE * result.iterations))
        if best is None:
            raise OptimizationError(f"no feasible {objective} walk for {_asked(p0, objective, footsteps)}: "
                                    f"{infeasible[0]}")
        if not best.success and not keep_best:
            raise OptimizationError(f"no {objective} walk found ({best.status}, {best.iterations} iterations): "
                                    f"{best.blocking}")
        self._last[id(prob)] = best.found
        best.table.meta.update(planner="optimized", optimizer=best.meta())
        if not keep_best:
            self._check_verified(best, zmp_margin)
        return best

    def _solve_verified(self, prob: problem.Problem, p0, start, guess: Point | None, objective, zmp_margin, verbose,
                        max_iter, beaten: bool = False) -> Result:
        """Solve from ``start`` (or warm from ``guess``), plan, verify; tighten and re-solve
        while the verified table falls short of the request (``Infeasible`` when the point is
        outside the planner's own bounds; ``Beaten``, unplanned, when the solve does not
        converge and ``beaten`` says a verified pass is already kept: a failure never beats it)."""
        # "margin" maximises the margin with no floor, then compares; the others hold a floor
        zmp_floor = -1.0 if objective == "margin" else zmp_margin + VERIFY_BUFFER
        ratio = self.max_torque_ratio - TORQUE_BUFFER
        torque_floor = 0.0  # N·m kept in hand in every torque row (raised by a re-solve only)
        total_time, total_iter = 0.0, 0
        previous: Result | None = None  # the verified result a re-solve tightens
        for attempt in range(TIGHTEN + 1):
            a = self._solve_once(prob, p0, start, guess, zmp_floor, ratio, verbose, max_iter, torque_floor)
            if beaten and not a.ok:
                raise Beaten
            if previous is not None and not a.ok:  # a re-solve that fails: the verified result it tightened
                return previous
            total_time += a.solve_time
            total_iter += a.iterations
            ok, status, found = a.ok, a.status, a.point
            blocking = ""
            if ok and objective == "margin" and found.margin < zmp_margin:
                ok, status = False, "Infeasible_Margin"
                blocking = (f"the ZMP margin is the blocking constraint: the largest this walk allows is "
                            f"{found.margin * 1000:.1f} mm (solver's model), {zmp_margin * 1000:.1f} mm were "
                            "requested; free the step length and time with --objective speed, or ask for less")
            elif not ok:
                blocking = self._blocking(a.value, zmp_margin, zmp_free=objective == "margin")
            try:
                params, table, evaluation = self._plan(p0, found.values, a, prob)
            except Infeasible:
                if previous is None:
                    raise
                return previous
            active = self._active(prob, a.value, found.values, params, prob.own) if ok else []
            summary = table.summary
            assert summary is not None  # plan_evaluated always summarises (an invariant, not an input check)
            result = Result(table, params, p0, objective, status, ok, total_iter, total_time, found.margin,
                            evaluation, summary, active, found=found, blocking=blocking, tightened=attempt)
            short_zmp = zmp_margin - _zmp(summary) if objective != "margin" else 0.0
            over = float(summary.peak_torque_ratio.ratio) - self.max_torque_ratio
            if not ok or (short_zmp <= 0 and over <= 0) or attempt == TIGHTEN:
                return result
            peak = summary.peak_torque_ratio
            if over > ABSOLUTE_EXCESS * self.max_torque_ratio:
                # far over the ratio: no few-percent error of the solver's torques, but a small
                # absolute one where the servo has little torque left (a swing joint near its
                # no-load speed, docs/optimizer.md, "Solving"): that much torque is kept in hand
                # there (the rows' floor is weighted by the speed share squared)
                excess = abs(peak.torque) - self.max_torque_ratio * peak.available + TORQUE_FLOOR_STEP
                share = 1 - (peak.available + self.servo.friction_loss) / peak.stall  # |q̇| / no-load speed there
                torque_floor += excess / max(0.5, min(1.0, share)) ** 2
                over = 0.0
            zmp_floor, ratio = tightened(zmp_floor, ratio, short_zmp, over)
            previous = result
            guess, start = found, None
        return result

    def _plan(self, p0: GaitParams, values: dict, a: Attempt, prob: problem.Problem | None = None):
        """The point's parameters, planned (the walk of ``prob``: its footstep plan, if any) and
        evaluated; ``Infeasible`` (one line, which bound) when it lies outside the planner's own bounds."""
        footsteps, own = (prob.footsteps, prob.own) if prob is not None else (None, ())
        try:
            params = p0.replace(**values, sample_period=self._period(p0, values, own, _turns(p0, footsteps)))
            return (params, *planner.plan_evaluated(params, self.robot, preset=None, footsteps=footsteps))
        except ParameterError as e:
            value = e.value if isinstance(e.value, (int, float)) else float("nan")
            why = f"{e.name} {value:.4g} must be {e.bound}"
        except OutOfReach as e:
            excess = f" by {e.excess * 1000:.2f} mm" if isinstance(e.excess, (int, float)) else ""
            why = f"the {e.side} leg would be out of reach{excess} (lower step_length or body_height)"
        state = "the solver's best point" if not a.ok else "the solver's optimum"
        bounds = [str(x) for x in self._active(None, None, values, p0, own)]
        at = f" (at {', '.join(bounds)})" if bounds else ""
        raise Infeasible(f"{state}{at} is outside the planner's bounds: {why}")

    def _solve_once(self, prob: problem.Problem, p0, start, guess: Point | None, zmp_floor, ratio, verbose,
                    max_iter, torque_floor: float = 0.0) -> Attempt:
        initial = guess.values if guess is not None else start
        names = prob.names
        lag_floor = -1.0 if self.lag_margin is None or prob.objective == "margin" else self.lag_margin
        fixed = {"steps": p0.steps, "zmp_margin": zmp_floor, "torque_ratio": ratio,
                 "zmp_lag": self.zmp_lag, "ankle_share": self.ankle_share,
                 "lag_margin": lag_floor, "torque_floor": torque_floor,
                 **{n: getattr(p0, n) for n in TIMING}, **{f"ref_{n}": initial[n] for n in names}}
        p = [fixed[n] for n in prob.par_names]
        x0 = [initial[n] for n in names] + [guess.margin if guess is not None else 0.0]
        solver = self._solver(prob, verbose, guess is not None, max_iter)
        # the duals too: a cold solve must not inherit an earlier one's (results independent of history)
        lam_g0 = guess.lam_g if guess is not None else np.zeros(prob.ng)
        t0 = time.perf_counter()
        res = solver(x0=x0, p=p, lbg=0, ubg=np.inf, lam_g0=lam_g0, lam_x0=0)
        solve_time = time.perf_counter() - t0
        stats = solver.stats()
        if stats.get("return_status") == "User_Requested_Stop":  # IPOPT caught a Ctrl-C: pass it on
            raise KeyboardInterrupt
        x = np.asarray(res["x"]).ravel()
        values = self._inside_bounds({n: float(x[i]) for i, n in enumerate(names)}, p0, prob.own)  # IPOPT's tolerance
        point = Point(values, float(x[len(names)]), np.asarray(res["lam_g"]).ravel(), float(res["f"]))
        out = prob.groups(x, p)
        value: dict[str, Any] = {k: np.asarray(v).ravel() for k, v in zip(GROUPS, out)}
        value["slacks"] = np.asarray(out[len(GROUPS)])
        value["margin"] = point.margin
        return Attempt(bool(stats.get("success", False)), str(stats.get("return_status", "unknown")),
                       int(stats.get("iter_count", -1)), solve_time, point, value)

    def _boxes(self, p0, tp, own=()) -> dict:
        """Each decision variable's (lower, upper) bound, for a step time tp (and the footstep
        plan's own step times ``own``, ``collocation.own_times``: the timing variables' bounds then
        hold for each step time they are used with)."""
        bd = self.bounds
        width = float(np.ptp(self.rect["left"][:, 1]))
        out = {"body_height": bd.body_height, "hip_rise": bd.hip_rise, "foot_height": bd.foot_height,
               "foot_separation": (width + 0.002, 2 * p0.hip_half_width + 0.02), "body_overshoot": bd.body_overshoot,
               "double_support_time": tuple(f * tp for f in bd.double_support_fraction),
               "weight_shift_time": tuple(f * tp for f in bd.weight_shift_fraction),
               "step_length": bd.step_length, "step_time": bd.step_time}
        for tp_k, shared_tds in own:
            for n, fractions in (("weight_shift_time", bd.weight_shift_fraction),
                                 ("double_support_time", bd.double_support_fraction)):
                if n == "weight_shift_time" or shared_tds:
                    lo, hi = out[n]
                    out[n] = (max(lo, fractions[0] * tp_k), min(hi, fractions[1] * tp_k))
        return out

    def _inside_bounds(self, start, p0, own=()):
        """Values moved just inside the bounds (the thesis's d_p sits on one; IPOPT may step
        a hair past)."""
        tp = start.get("step_time", p0.step_time)
        if "step_time" in start:  # the step time first: the phases' bounds are fractions of it
            tp = float(np.clip(tp, *self.bounds.step_time))
        box = self._boxes(p0, tp, own)
        out = {n: float(np.clip(v, *box[n])) for n, v in start.items()}
        if "step_time" in out:
            out["step_time"] = tp
        return out

    def _period(self, p0, found, own=(), turns: bool = False) -> float:
        """The user's sample period if the bus carries it within send's share, else the shortest
        whole fraction of the step that it does (10 leg servos a sample), and of every step time
        of a footstep plan (``own``) and of the scissor's time if the walk ``turns``: send then
        streams the table at its own rate, without resampling it."""
        tp = found.get("step_time", p0.step_time)
        times = [tp] + [t for t, _ in own] + ([p0.scissor_time] if turns else [])
        shortest = send_period(self.robot.bus)  # the ten leg servos move every sample, at send's share of the bus

        def whole(period: float) -> bool:
            return all(abs(round(t / period) * period - t) < 1e-9 and round(t / period) >= 4 for t in times)

        if whole(p0.sample_period) and p0.sample_period >= shortest:
            return p0.sample_period
        for n in range(max(4, math.floor(tp / shortest)), 3, -1):
            if whole(tp / n):
                return tp / n
        raise OptimizationError(f"no sample period of at least {shortest:.4f} s (the bus's) is a whole fraction of "
                                f"every step time ({', '.join(f'{t:g}' for t in sorted(set(times)))} s): give the "
                                "steps step times with a common fraction")

    def _blocking(self, value, zmp_margin, zmp_free: bool = False) -> str:
        """The constraint group that stops a solve that did not converge, in words. ``zmp_free``:
        the margin had no floor (the margin objective), so the ZMP rows cannot be what is
        infeasible: the tightest other group is named."""
        g = {k: value[k] for k in GROUPS if value[k].size}  # "lag" is empty without its rows
        worst = min(g, key=lambda k: g[k].min())
        margin = value["margin"]
        if zmp_free:
            worst = min((k for k in g if k != "zmp"), key=lambda k: g[k].min())
        elif g["zmp"].min() < -1e-6 or margin < zmp_margin:
            best = margin + g["zmp"].min()
            return (f"the ZMP margin is the blocking constraint: the best point found keeps the ZMP "
                    f"{best * 1000:.1f} mm inside the support polygon, {zmp_margin * 1000:.1f} mm were requested")
        names = {"limits": "a joint limit", "speed": "the servos' speed", "reach": "the legs' reach",
                 "lag": "the servo-lag-aware ZMP", "torque": "the torque a servo has"}
        if worst == "lag":
            return f"the servo-lag-aware ZMP is the blocking constraint (violated by {-g['lag'].min() * 1000:.1f} mm)"
        row = int(np.argmin(g[worst]))
        by = f"violated by {-g[worst].min():.4g}" if g[worst].min() < -1e-6 else "at its bound"
        return f"{names.get(worst, worst)} is the blocking constraint ({problem.row_joint(worst, row)}, {by})"

    def _active(self, prob: problem.Problem | None, value, found, params: GaitParams, own=()) -> list[Active]:
        """The constraints at their bound at the solver's point: each folded row (its joint and
        its worst instant's table time), the ZMP rows (the instant's time), the variables' bounds."""
        tol = 1e-5
        out: list[Active] = []
        if prob is not None:
            graph = prob.graph
            times = collocation.instant_times(params, graph.instants)
            seen = set()
            for r in np.flatnonzero(value["zmp"] < tol):
                k = int(graph.zmp_instant[r])
                if k not in seen:
                    seen.add(k)
                    out.append(Active("zmp", "", float(times[k])))
            for r in np.flatnonzero(value["lag"] < tol):
                k = int(graph.lag_instant[r])
                if k not in seen:
                    seen.add(k)
                    out.append(Active("lagged zmp", "", float(times[k])))
            for group in ("limits", "speed", "reach", "torque"):
                for r in np.flatnonzero(value[group] < tol):
                    k = int(np.argmin(value["slacks"][problem.slack_row(group, int(r))]))
                    name = "ankle" if group == "torque" and r >= 20 else group
                    out.append(Active(name, problem.row_joint(group, int(r)), float(times[k])))
        unique: list[Active] = []
        for x in out:  # the rows of both signs of one joint at one instant: once
            if not any(u.name == x.name and u.joint == x.joint and u.t is not None and x.t is not None
                       and abs(u.t - x.t) < 1e-6 for u in unique):
                unique.append(x)
        out = unique
        box = self._boxes(params, found.get("step_time", params.step_time), own)
        for n in found:
            lo, hi = box[n]
            if min(abs(found[n] - lo), abs(found[n] - hi)) < 1e-6:
                out.append(Active("bound", f"{n} = {found[n]:.4g}"))
        return out

    def _check_verified(self, r: Result, zmp_margin: float) -> None:
        v = r.verified
        if _zmp(v) < zmp_margin - 1e-9:
            raise OptimizationError(
                f"verification failed: Pinocchio's ZMP margin on the final table is {_zmp(v) * 1000:.2f} mm, "
                f"below the requested {zmp_margin * 1000:.2f} mm (the solver's point-mass model said "
                f"{r.model_zmp_margin * 1000:.2f} mm); use --keep-best to write it anyway")
        if v.min_joint_limit_margin.value < 0:
            raise OptimizationError(f"verification failed: {v.min_joint_limit_margin.joint} leaves its limits by "
                                    f"{-v.min_joint_limit_margin.value:.4f} rad")
        if not v.bus.fits:
            raise OptimizationError("verification failed: the table's sample rate does not fit the bus")
        speed = float(self.robot.velocity_limit.min())
        if v.peak_joint_speed.value > speed:  # the largest step between samples, as check and send measure it
            raise OptimizationError(f"verification failed: {v.peak_joint_speed.joint} steps at "
                                    f"{v.peak_joint_speed.value:.2f} rad/s between samples, faster than the servos' "
                                    f"{speed:.2f} rad/s")
        if v.peak_torque_ratio.ratio > self.max_torque_ratio:
            raise OptimizationError(
                f"verification failed: {v.peak_torque_ratio.joint} needs {v.peak_torque_ratio.ratio:.3f} of the torque "
                f"its servo has (at most {self.max_torque_ratio} requested); use --keep-best to write it anyway")


def default_zmp_margin(objective: str) -> float:
    """The ZMP floor an objective uses unless told: ``SPEED_ZMP_MARGIN`` for ``speed``,
    ``ZMP_MARGIN`` for the others."""
    return SPEED_ZMP_MARGIN if objective == "speed" else ZMP_MARGIN


def tightened(zmp_floor: float, ratio: float, short_zmp: float, over: float) -> tuple[float, float]:
    """The solver's ZMP floor and torque ratio after a verification that found the table short:
    the floor up by the ZMP shortfall + ``VERIFY_BUFFER``, the ratio down by the excess + 0.01,
    each only where the table is short (never looser than before: a walk at its torque bound whose
    ZMP fell short keeps its ratio, docs/optimizer.md, "Solving")."""
    floor = zmp_floor + short_zmp + VERIFY_BUFFER if short_zmp > 0 else zmp_floor
    return floor, ratio - (over + 0.01) if over > 0 else ratio


def _asked(p0: GaitParams, objective: str, footsteps=None) -> str:
    """The walk asked for, in a few words (the variables the objective does not free)."""
    if objective == "speed":
        return f"{p0.steps} steps"
    if footsteps is not None:
        return f"the footstep plan's {len(footsteps.steps)} steps and step_time {p0.step_time:.2f} s"
    side = f", side_step {p0.side_step * 1000:.1f} mm" if p0.side_step else ""
    side += f", turn {math.degrees(p0.turn):.1f}° a step" if p0.turn else ""
    return f"step_length {p0.step_length * 1000:.1f} mm{side} and step_time {p0.step_time:.2f} s"


def _refuse_speed(p0: GaitParams, objective: str, footsteps) -> None:
    """The speed objective frees the step length (within its forward bounds): a walk backward,
    sideways, turning or of a footstep plan, whose steps are held, is refused in one line."""
    if objective != "speed":
        return
    walk = ("a footstep plan" if footsteps is not None else "a walk backward" if p0.step_length < 0
            else "side steps" if p0.side_step != 0 else "a walk that turns" if p0.turn != 0 else None)
    if walk is not None:
        raise ParameterError("objective", "speed", f"margin or effort for {walk}: speed frees step_length and "
                             "step_time (a walk straight ahead only), the others hold each step's dx, dy and dtheta")


def _turns(p0: GaitParams, footsteps) -> bool:
    """Whether the walk (the footstep plan's, else the parametrized walk of ``p0``) turns."""
    steps = footsteps.steps if footsteps is not None else (fs.Step(dtheta=p0.turn),)
    return any(s.dtheta != 0 for s in steps)


def _zmp(v) -> float:
    """The verified table's smallest ZMP margin (m; ``Report.min_zmp_margin.value``, None where no
    foot is on the ground: minus infinity, below any floor)."""
    value = v.min_zmp_margin.value
    return float("-inf") if value is None else float(value)


def _passes(r: Result, zmp_margin: float, ratio: float) -> bool:
    """Whether ``r`` converged and its verified table meets the request (``_better``'s pass)."""
    v = r.verified
    return r.success and v.peak_torque_ratio.ratio <= ratio and _zmp(v) >= zmp_margin and v.bus.fits


def _better(a: Result, b: Result, objective: str, zmp_margin: float, ratio: float) -> bool:
    """Whether result ``a`` beats ``b``: a verified pass beats a failure; among passes the
    objective decides (the verified margin, the walk's speed, the solver's effort)."""
    def passes(r: Result) -> bool:
        return _passes(r, zmp_margin, ratio)

    if passes(a) != passes(b):
        return passes(a)
    if not passes(a):  # both fail: the smaller shortfall
        def short(r: Result) -> float:
            v = r.verified
            return max(0.0, zmp_margin - _zmp(v)) * 100 + max(0.0, v.peak_torque_ratio.ratio - ratio)

        return short(a) < short(b)
    if objective == "margin":
        return _zmp(a.verified) > _zmp(b.verified)
    if objective == "speed":
        return a.params.distance / a.params.duration > b.params.distance / b.params.duration
    assert a.found is not None and b.found is not None
    return a.found.objective < b.found.objective


def optimize(p: GaitParams, robot_ff, objective: str = "margin", zmp_margin: float | None = None, verbose=False,
             keep_best=False) -> Result:
    """One-shot: build and solve (cold)."""
    return Optimizer(robot_ff).solve(p, objective, zmp_margin, verbose, keep_best)
