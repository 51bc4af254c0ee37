"""``robonova urdf``: write the URDF from the K-K table and the data files."""

from __future__ import annotations

import sys

from .. import files
from ..robot import urdf_writer


def register(sub) -> None:
    p = sub.add_parser("urdf", help="write the URDF from the K-K table and the data files")
    p.add_argument("-o", "--output", help="file to write (default: standard output)")
    p.add_argument("--masses", help="a mass table (TOML) replacing entries of the shipped one")
    p.add_argument("--robot-data", help="robot data (TOML) over the shipped robot.toml: a partial file, replacing the keys "
                                        "it gives")
    p.add_argument("--calibration", help="servo calibration that sets the joint limits (default: default)")
    p.set_defaults(func=urdf)


def urdf(args) -> int:
    if args.output:
        files.check_writable(args.output, "-o")
        files.refuse_overwrite(args.output, [args.masses, args.robot_data, args.calibration], "-o")
    text = urdf_writer.urdf_string(args.masses, args.robot_data, args.calibration)
    if args.output:
        files.write_text(args.output, text)
        print(f"wrote {args.output} (sha256 {urdf_writer.urdf_hash(text)[:12]})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
