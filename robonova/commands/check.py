"""``robonova check``: judge gait tables (margins, ZMP, speed, torque, bus, FK)."""

from __future__ import annotations

import sys

from .. import table as gait_table
from ..errors import RobonovaError
from ..files import to_json
from ..verdict.check import SCHEMA, SCHEMA_VERSION, judge
from ..verdict.summary import evaluate
from .args import add_robot_data_argument, add_threshold_arguments, load_robot, note_robot_data, thresholds


def register(sub) -> None:
    p = sub.add_parser("check", help="joint-limit, singularity, ZMP, speed, torque, bus and FK checks of gait tables",
                       description="Exit 0 when every table passes, 1 when one fails, 2 when one cannot be read.")
    p.add_argument("tables", nargs="+", help="gait tables (walk.csv with walk.json beside it)")
    p.add_argument("--json", action="store_true", help="print the reports as JSON (schema robonova-check v3)")
    p.add_argument("--urdf", help="the URDF the tables were planned with")
    add_robot_data_argument(p)
    add_threshold_arguments(p)
    p.set_defaults(func=check)


def _print_report(r: dict, th, file) -> None:
    status = "PASS" if r["ok"] else "FAIL"
    print(f"{r['file']}: {status}", file=file)
    print(f"  {'joint':<18} {'min limit margin':>17} {'at t':>8} {'peak speed':>11} {'peak torque':>12} "
          f"{'of available':>12} {'at t':>8}", file=file)
    for j, v in r["joints"].items():
        flag = " <" if v["min_limit_margin"] < th.min_limit_margin else ""
        ratio = v["peak_torque_ratio"]
        flag += " <" if ratio is None or ratio > th.max_torque_ratio else ""
        share = f"{ratio:>12.2f}" if ratio is not None else f"{'none left':>12}"
        print(f"  {j:<18} {v['min_limit_margin']:>13.4f} rad {v['t']:>7.3f}s {v['peak_speed']:>7.3f} r/s "
              f"{v['peak_torque']:>8.3f} N·m {share} {v['t_peak_torque_ratio']:>7.3f}s{flag}", file=file)
    for limb, v in r["limbs"].items():
        held = "" if v["moving"] else " (held still: not judged)"
        print(f"  {limb:<10} min singular {v['min_singular_margin']:.4f} m/rad at t = {v['t']:.3f} s, "
              f"{v['condition']}{held}", file=file)
    z, sp = r["min_zmp_margin"], r["peak_joint_speed"]
    zmp = "none (no foot on the ground)" if z["value"] is None else f"{z['value'] * 1000:+.1f} mm at t = {z['t']:.3f} s"
    print(f"  ZMP margin {zmp}; peak speed {sp['value']:.3f} "
          f"of {sp['limit']:.3f} rad/s ({sp['joint']}); bus {r['bus']['commands_per_s_needed']:.0f} of "
          f"{r['bus']['commands_per_s_available']:.1f} commands/s; FK error {r['fk_error_m']:.1e} m", file=file)
    tq = r["peak_torque_ratio"]
    if tq["value"] is None:
        print(f"  peak torque: none left for {tq['joint']}, which needs {tq['speed']:.2f} rad/s at t = {tq['t']:.3f} s; "
              f"the servo does {tq['no_load_speed']:.2f} unloaded (stall {tq['stall']:.3f} N·m)", file=file)
    else:
        print(f"  peak torque {tq['value']:.2f} of what the servo has ({tq['joint']} at t = {tq['t']:.3f} s: "
              f"{abs(tq['torque']):.3f} of {tq['available']:.3f} N·m; stall {tq['stall']:.3f} N·m)", file=file)
    fc = r.get("min_feet_clearance")
    if fc:
        print(f"  feet clearance {fc['value'] * 1000:+.1f} mm at t = {fc['t']:.3f} s "
              "(the soles' smallest gap; negative: they overlap or cross)", file=file)
    for f in r["failures"]:
        print(f"  FAIL {f['check']}: {f['message']}", file=file)


def check(args) -> int:
    robot = load_robot(args)
    th = thresholds(args)
    reports, unusable = [], False
    for path in args.tables:
        try:
            table = gait_table.read(path, model_hash=robot.hash)
            note_robot_data(table, robot, "check", path)
            s = table.summary  # a planned walk's distance and steps, as its sidecar records them
            report = judge(evaluate(robot, table), th, table.duration, s.distance if s else None, s.steps if s else None)
            reports.append({"file": str(path), "ok": report.ok, **report.to_json()})
        except RobonovaError as e:
            unusable = True
            reports.append({"file": str(path), "ok": False, "error": str(e)})
            print(f"robonova check: error: {e}", file=sys.stderr)
    if args.json:
        print(to_json({"schema": SCHEMA, "version": SCHEMA_VERSION, "thresholds": th.as_dict(),
                       "ok": all(r["ok"] for r in reports), "tables": reports}, indent=2))
    else:
        for r in reports:
            if "error" not in r:
                _print_report(r, th, sys.stdout)
    if unusable:
        return 2
    return 0 if all(r["ok"] for r in reports) else 1
