"""``robonova plan``: plan (or ``--optimize``) a walk -> gait table (CSV) + metadata (JSON)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from .. import files
from .. import table as gait_table
from ..errors import ParameterError
from ..planners import footsteps
from ..planners import plan as planner
from ..planners.optimize import Optimizer, default_zmp_margin
from ..planners.params import INFO
from ..verdict.check import Thresholds, judge
from ..verdict.summary import evaluate
from .args import add_gait_arguments, add_optimize_arguments, add_robot_data_argument, gait_params, load_robot
from .presets import value_text


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan a walk -> gait table (CSV) + metadata (JSON)",
                       description="Plan (or --optimize) a walk and write its gait table and metadata. The written "
                                   "table is then judged as `robonova check` judges it, with check's default "
                                   "thresholds: each check it fails gets one warning line on stderr, and the table "
                                   "is written and the exit status is 0 all the same (2: unusable input; 1: "
                                   "--optimize found no verified walk).")
    p.add_argument("-o", "--output", default="walk.csv", help="the gait table to write (default: walk.csv)")
    p.add_argument("--urdf", help="plan for a URDF other than the shipped one")
    p.add_argument("--footsteps", metavar="FILE",
                   help="plan a footstep plan (TOML: one [[step]] per step, each with its own dx, dy and optionally "
                        "step_time, double_support_time; docs/gait.md) with the gait parameters' shape and timing, "
                        "instead of steps equal steps")
    add_robot_data_argument(p)
    add_gait_arguments(p)
    add_optimize_arguments(p)
    p.set_defaults(func=plan)


def print_summary(table, out, file=None) -> None:
    file = file or sys.stdout
    s = table.summary
    z, lim, sg, sp, bus = s.min_zmp_margin, s.min_joint_limit_margin, s.min_singular_margin, s.peak_joint_speed, s.bus
    turn = float(table.base_yaw[-1] - table.base_yaw[0])
    print(f"wrote {out} and {Path(out).with_suffix('.json').name}: {len(table)} samples, "
          f"{s.duration:.2f} s, {s.distance * 100:.1f} cm" + (f", turning {math.degrees(turn):+.1f}°" if turn else ""),
          file=file)
    print(f"  min ZMP margin        {z.value * 1000:7.1f} mm   at t = {z.t:.3f} s", file=file)
    print(f"  min joint-limit margin{lim.value:8.3f} rad  {lim.joint} at t = {lim.t:.3f} s", file=file)
    print(f"  min singular margin   {sg.value:8.4f} m/rad {sg.limb} at t = {sg.t:.3f} s ({sg.condition})", file=file)
    print(f"  peak joint speed      {sp.value:8.3f} rad/s {sp.joint} (limit {sp.limit:.3f})", file=file)
    print(f"  peak torque ratio     {torque_ratio_text(s.peak_torque_ratio)}", file=file)
    print(f"  bus                   {bus.commands_per_s_needed:.0f} of {bus.commands_per_s_available:.1f} "
          f"commands/s at the table's rate{'' if bus.fits else ' (send resamples it)'}", file=file)


def torque_ratio_text(tq) -> str:
    """The peak torque ratio, its joint and time, said in words (docs/torque.md)."""
    where = f"{tq.joint} at t = {tq.t:.3f} s"
    if tq.value is None:  # past the speed where the servo has no torque left: no ratio exists
        return f"none: {tq.text()} (no torque left at that speed)"
    return f"{tq.value:8.2f}     of what its servo has: {where} needs {abs(tq.torque):.3f} of {tq.available:.3f} N·m"


def warn_failures(report, file=None) -> int:
    """One stderr line per check ``report`` fails, as ``robonova check`` words it: the worst
    failure of that check, and how many more; returns the number of failing checks."""
    file = file or sys.stderr
    by_check: dict[str, list] = {}
    for f in report.failures:
        by_check.setdefault(f.check, []).append(f)
    for check, fs in by_check.items():
        worst = max(fs, key=lambda f: abs(f.value - f.threshold) / max(abs(f.threshold), 1e-12))
        others = sorted({f.name for f in fs} - {worst.name})
        more = f" (also {', '.join(others)})" if others else ""
        hint = "; try --optimize" if check == "zmp" else ""
        print(f"warning: fails check {check}: {worst.message}{more}{hint}", file=file)
    return len(by_check)


OPTIMIZED = ("body_height", "hip_rise", "foot_height", "foot_separation", "body_overshoot", "double_support_time",
             "weight_shift_time", "step_length", "step_time")


def param_text(name: str, v) -> str:
    """A gait parameter's value to the optimiser's resolution, with its unit (0.1 mm, 1 ms)."""

    unit = INFO[name].unit
    if not isinstance(v, float) or unit not in ("m", "s"):
        return value_text(name, v)
    return f"{v:.4f} m" if unit == "m" else f"{v:.3f} s"


def params_text(new, old) -> str:
    """``name value unit`` of each optimised parameter, and what it was where it changed."""
    out = []
    for k in OPTIMIZED:
        a, b = getattr(new, k), getattr(old, k)
        was = "" if param_text(k, a) == param_text(k, b) else f" (was {param_text(k, b)})"
        out.append(f"{k} {param_text(k, a)}{was}")
    return ", ".join(out)


def run_optimize(args, p, robot, preset, steps=None):
    """``--optimize``: the walk of ``p`` (or the footstep plan ``steps``), its steps held and
    its shape optimised (docs/optimizer.md); ``--objective speed`` refuses a walk backward,
    sideways or of a footstep plan in one line (``Optimizer.solve``)."""
    zmp_margin = default_zmp_margin(args.objective) if args.zmp_margin is None else args.zmp_margin
    if zmp_margin < 0:
        raise ParameterError("--zmp-margin", zmp_margin, ">= 0 m")
    opt = Optimizer(robot, limit_margin=args.limit_margin, max_torque_ratio=args.torque_ratio)
    result = opt.solve(p, objective=args.objective, zmp_margin=zmp_margin, verbose=args.verbose,
                       keep_best=args.keep_best, footsteps=steps)
    v = result.verified
    if args.keep_best and (not result.success or v.min_zmp_margin.value < zmp_margin):
        print(f"warning: keeping the best point found ({result.status}; verified ZMP margin "
              f"{v.min_zmp_margin.value * 1000:.2f} mm)", file=sys.stderr)
    print(f"optimized ({args.objective}): {result.status} in {result.iterations} iterations, {result.solve_time:.2f} s; "
          f"verified ZMP margin {v.min_zmp_margin.value * 1000:.1f} mm (solver's model {result.model_zmp_margin * 1000:.1f} mm), "
          f"peak torque {v.peak_torque_ratio.text()}",
          file=sys.stderr)
    if args.objective == "margin" and args.zmp_margin is not None:
        print(f"  note: --objective margin makes the ZMP margin as large as it can be; --zmp-margin "
              f"{zmp_margin * 1000:.1f} mm is only the floor it had to reach (it reached "
              f"{v.min_zmp_margin.value * 1000:.1f} mm)", file=sys.stderr)
    print(f"  parameters: {params_text(result.params, p)}", file=sys.stderr)
    print(f"  limited by: {', '.join(str(a) for a in result.active) or 'nothing at its bound'}", file=sys.stderr)
    table = result.table.with_meta(preset=preset)
    return table


def plan(args) -> int:
    out = Path(args.output)
    if out.suffix.lower() != ".csv":
        raise ParameterError("--output", str(out), "a .csv file (its .json metadata is written beside it)")
    for f in (out, gait_table.sidecar(out)):
        files.check_writable(f, "-o")
        files.refuse_overwrite(f, [args.config, args.urdf, args.robot_data, getattr(args, "footsteps", None)], "-o")
    p, preset = gait_params(args)
    steps = None
    if getattr(args, "footsteps", None):
        steps = footsteps.load(args.footsteps, p)
    robot = load_robot(args)
    if getattr(args, "optimize", False):
        table = run_optimize(args, p, robot, preset, steps)
    else:
        table = planner.plan(p, robot, preset=preset, footsteps=steps)
    gait_table.write(table, out)
    print_summary(table, out)
    judge_written(out, robot)
    return 0


def judge_written(out, robot) -> None:
    """Warn of each check the table written at ``out`` fails, read back and judged exactly as
    ``robonova check out`` judges it (its default thresholds)."""

    written = gait_table.read(out, model_hash=robot.hash)
    warn_failures(judge(evaluate(robot, written), Thresholds()))
