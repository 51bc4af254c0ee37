"""``robonova plan``: plan (or ``--optimize``) a walk -> gait table (CSV) + metadata (JSON)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import ParameterError
from .args import add_gait_arguments, add_optimize_arguments, add_robot_data_argument, gait_params, load_robot


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan a walk -> gait table (CSV) + metadata (JSON)")
    p.add_argument("-o", "--output", default="walk.csv", help="the gait table to write (default: walk.csv)")
    p.add_argument("--urdf", help="plan for a URDF other than the shipped one")
    add_robot_data_argument(p)
    add_gait_arguments(p)
    add_optimize_arguments(p)
    p.set_defaults(func=plan)


def print_summary(table, out, file=None) -> None:
    file = file or sys.stdout
    s = table.summary
    z, lim, sg, sp, bus = s.min_zmp_margin, s.min_joint_limit_margin, s.min_singular_margin, s.peak_joint_speed, s.bus
    print(f"wrote {out} and {Path(out).with_suffix('.json').name}: {len(table)} samples, "
          f"{s.duration:.2f} s, {s.distance * 100:.1f} cm", file=file)
    print(f"  min ZMP margin        {z.value * 1000:7.1f} mm   at t = {z.t:.3f} s", file=file)
    print(f"  min joint-limit margin{lim.value:8.3f} rad  {lim.joint} at t = {lim.t:.3f} s", file=file)
    print(f"  min singular margin   {sg.value:8.4f} m/rad {sg.limb} at t = {sg.t:.3f} s ({sg.condition})", file=file)
    print(f"  peak joint speed      {sp.value:8.3f} rad/s {sp.joint} (limit {sp.limit:.3f})", file=file)
    print(f"  bus                   {bus.commands_per_s_needed:.0f} of {bus.commands_per_s_available:.1f} "
          f"commands/s at the table's rate{'' if bus.fits else ' (send resamples it)'}", file=file)
    if z.value < 0:
        print(f"warning: the ZMP leaves the support polygon by {-z.value * 1000:.1f} mm at t = {z.t:.3f} s: "
              "this walk would tip; try --optimize", file=sys.stderr)
    if lim.value < 0:
        print(f"warning: {lim.joint} leaves its limits by {-lim.value:.3f} rad at t = {lim.t:.3f} s", file=sys.stderr)


def run_optimize(args, p, robot, preset):
    from ..planners.optimize import Optimizer

    if args.zmp_margin < 0:
        raise ParameterError("--zmp-margin", args.zmp_margin, ">= 0 m")
    opt = Optimizer(robot, limit_margin=args.limit_margin, max_torque_ratio=args.torque_ratio)
    result = opt.solve(p, objective=args.objective, zmp_margin=args.zmp_margin, verbose=args.verbose,
                       keep_best=args.keep_best)
    if args.keep_best and (not result.success or result.verified["zmp_margin"] < args.zmp_margin):
        print(f"warning: keeping the best point found ({result.status}; verified ZMP margin "
              f"{result.verified['zmp_margin'] * 1000:.2f} mm)", file=sys.stderr)
    v = result.verified
    opt_params = {k: round(getattr(result.params, k), 5) for k in ("body_height", "hip_rise", "foot_height",
                  "foot_separation", "body_overshoot", "double_support_time", "weight_shift_time", "step_length",
                  "step_time")}
    print(f"optimized ({args.objective}): {result.status} in {result.iterations} iterations, {result.solve_time:.2f} s; "
          f"verified ZMP margin {v['zmp_margin'] * 1000:.1f} mm (solver's model {result.model_zmp_margin * 1000:.1f} mm)",
          file=sys.stderr)
    print(f"  parameters {opt_params}", file=sys.stderr)
    print(f"  active: {', '.join(result.active) or 'none'}", file=sys.stderr)
    table = result.table.with_meta(preset=preset)
    return table


def plan(args) -> int:
    from .. import files
    from .. import table as gait_table
    from ..planners import plan as planner

    out = Path(args.output)
    if out.suffix.lower() != ".csv":
        raise ParameterError("--output", str(out), "a .csv file (its .json metadata is written beside it)")
    for f in (out, gait_table.sidecar(out)):
        files.check_writable(f, "-o")
        files.refuse_overwrite(f, [args.config, args.urdf, args.robot_data], "-o")
    p, preset = gait_params(args)
    robot = load_robot(args)
    if getattr(args, "optimize", False):
        table = run_optimize(args, p, robot, preset)
    else:
        table = planner.plan(p, robot, preset=preset)
    gait_table.write(table, out)
    print_summary(table, out)
    return 0
