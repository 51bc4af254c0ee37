"""``robonova plot``: the figure of a gait table, a send record or a sweep."""

from __future__ import annotations

import sys
from pathlib import Path

from .. import files
from ..figures import check_output, kind_of, plot_file
from ..robot import load


def register(sub) -> None:
    p = sub.add_parser("plot", help="figures of a gait table, a send record or a sweep (PNG, SVG, PDF)")
    p.add_argument("table", help="walk.csv, a record of `robonova send --record`, or a sweep CSV")
    p.add_argument("-o", "--output", help="the figure (default: the table's name with .png)")
    p.add_argument("--margin", default="zmp", choices=("zmp", "joint_limit", "singular", "walked"),
                   help="for a sweep: the margin to map (default: zmp); walked: the share of the robustness "
                        "runs that walked (a sweep with --simulate-runs)")
    p.add_argument("--urdf", help="the URDF the table was planned with")
    p.set_defaults(func=plot)


def plot(args) -> int:
    path = Path(args.table)
    out = check_output(args.output if args.output else path.with_suffix(".png"))
    files.check_writable(out, "-o")
    files.refuse_overwrite(out, [path, path.with_suffix(".json"), args.urdf], "-o")
    robot = load(args.urdf) if kind_of(path) == "gait" else None
    plot_file(path, out, robot=robot, margin=args.margin)
    print(f"wrote {out}", file=sys.stderr)
    return 0
