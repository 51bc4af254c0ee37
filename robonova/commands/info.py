"""``robonova info``: the model: joints, limits, masses, total mass."""

from __future__ import annotations

import numpy as np

from ..robot import load, masses


def register(sub) -> None:
    p = sub.add_parser("info", help="print the model: joints, limits, masses, total mass")
    p.add_argument("--urdf", help="a URDF other than the shipped one")
    p.set_defaults(func=info)


def info(args) -> int:
    robot = load(args.urdf)
    print(f"Robonova-I model: {robot.urdf_path}")
    print(f"sha256 {robot.hash}")
    print(f"\n{'joint':<18} {'lower rad':>10} {'upper rad':>10} {'lower deg':>10} {'upper deg':>10}")
    for j, (lo, hi) in robot.limits().items():
        print(f"{j:<18} {lo:>10.4f} {hi:>10.4f} {np.degrees(lo):>10.1f} {np.degrees(hi):>10.1f}")
    print(f"velocity limit {robot.velocity_limit[0]:.4f} rad/s, effort limit {robot.effort_limit[0]:.4f} N·m (every joint)")
    print(f"\n{'link':<14} {'mass kg':>8}  source")
    for link, e in masses.load().items():
        print(f"{link:<14} {e.mass:>8.3f}  {e.source}")
    print(f"\ntotal mass {robot.mass:.3f} kg")
    for side in ("left", "right"):
        r = robot.sole_rectangle(side)
        print(f"{side} sole rectangle {np.ptp(r[:, 0]) * 1000:.0f} x {np.ptp(r[:, 1]) * 1000:.0f} mm")
    return 0
