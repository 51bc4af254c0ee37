"""Command-line arguments more than one command shares: the gait parameters, the check
thresholds, the optimiser's options, ``JOINT=RAD`` assignments and the servo bus."""

from __future__ import annotations

import argparse
import math
import os

from ..errors import InvalidInput
from ..joints import NAMES as JOINT_NAMES
from ..planners import params
from ..planners.optimize import SPEED_ZMP_MARGIN, ZMP_MARGIN
from ..planners.params import DEFAULT_PRESET, INFO, NAMES, load_preset
from ..robot import load
from ..servo.bus import ServoBus
from ..verdict.check import ZMP_MARGIN_RANGE, Thresholds


def number(lo: float | None = None, hi: float | None = None, *, above: bool = False, integer: bool = False,
           unit: str = ""):
    """An argparse ``type``: a finite number (a whole one with ``integer``) in [lo, hi] (or
    (lo, hi] with ``above``), refused with one line naming the bound."""
    u = f" {unit}" if unit else ""

    def parse(text: str):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a {'whole number' if integer else 'number'}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if lo is not None and (v <= lo if above else v < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if above else '>='} {lo:g}{u}, not {text}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}{u}, not {text}")
        return v

    parse.__name__ = "whole number" if integer else "number"
    return parse


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def add_jobs_argument(p, what: str) -> None:
    p.add_argument("--jobs", type=number(1, 4096, integer=True), default=1, metavar="N",
                   help=f"{what} in N processes (default 1; results are identical; at most the CPU count, "
                        f"{cpu_count()} here, unless --jobs-above-cpus)")
    p.add_argument("--jobs-above-cpus", action="store_true", help="allow --jobs above the CPU count")


def jobs(args) -> int:
    n = int(args.jobs)
    if n > cpu_count() and not args.jobs_above_cpus:
        raise InvalidInput(f"--jobs {n}: this machine has {cpu_count()} CPUs; more processes only cost memory "
                           "(pass --jobs-above-cpus to insist)")
    return n


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def gait_help(name: str, default) -> str:
    """A gait flag's help: meaning, thesis symbol and unit, the default preset's value, range."""

    i = INFO[name]
    unit = f" {i.unit}" if i.unit in ("m", "s") else ""
    tag = ", ".join(x for x in (i.symbol, i.unit if i.unit in ("m", "s") else "") if x)
    value = "t_p / 2" if default is None else f"{default:g}{unit}" if isinstance(default, (int, float)) else default
    rng = "" if i.lo is None else f"; range {i.lo:g} to {i.hi:g}{unit}"
    return f"{i.meaning}{f' [{tag}]' if tag else ''}. Default preset: {value}{rng}".replace("%", "%%")


def add_gait_arguments(p) -> None:
    """--preset, --config and one flag per gait parameter (overriding both)."""

    p.add_argument("--preset", default=None, help="a shipped preset (see `robonova presets`; default: default)")
    p.add_argument("--config", help="a TOML file of gait parameters, overriding the preset")
    g = p.add_argument_group("gait parameters (SI units; each overrides the preset and --config)")
    defaults = load_preset(DEFAULT_PRESET).as_dict()
    for name in NAMES:
        h = gait_help(name, defaults[name])
        if name == "steps":
            g.add_argument(_flag(name), type=int, dest=name, metavar="N", help=h)
        elif name == "first_foot":
            g.add_argument(_flag(name), choices=("left", "right"), dest=name, help=h)
        elif name == "turn":  # the one flag in degrees: the users' unit for a turn (SI inside)
            i = INFO[name]
            lo, hi = (math.degrees(x or 0.0) for x in (i.lo, i.hi))
            g.add_argument(_flag(name), type=float, dest=name, metavar="DEG",
                           help=f"{i.meaning}, in degrees (docs/gait.md, \"Turning\"). Default preset: "
                                f"{math.degrees(defaults[name]):g}; range {lo:g} to {hi:g}")
        else:
            g.add_argument(_flag(name), type=float, dest=name, metavar=INFO[name].unit.upper() or "SHARE",
                           help=h)


def gait_params(args):
    """The parameters a command line asks for: preset, then --config, then flags."""

    preset = args.preset or params.DEFAULT_PRESET
    p = params.load_preset(preset)
    if args.config:
        p = params.load_config(args.config, p)
    overrides = {n: getattr(args, n) for n in params.NAMES if getattr(args, n, None) is not None}
    if "turn" in overrides:  # --turn is in degrees (SI inside)
        overrides["turn"] = math.radians(overrides["turn"])
    return (p.replace(**overrides) if overrides else p), preset


def add_threshold_arguments(p) -> None:
    d = Thresholds()
    p.add_argument("--min-limit-margin", type=number(-1.0, 1.0, unit="rad"), default=d.min_limit_margin, metavar="RAD",
                   help=f"smallest distance to a joint limit (default {d.min_limit_margin} rad)")
    p.add_argument("--min-singular", type=number(-1.0, 1.0, unit="m/rad"), default=d.min_singular, metavar="M_PER_RAD",
                   help=f"smallest singular value of a moving limb's Jacobian (default {d.min_singular} m/rad)")
    p.add_argument("--min-zmp-margin", type=number(-0.1, 0.1, unit="m"), default=d.min_zmp_margin, metavar="M",
                   help=f"smallest distance of the ZMP inside the support polygon (default {d.min_zmp_margin} m)")
    p.add_argument("--max-torque-ratio", type=number(0.0, 100.0, above=True), default=d.max_torque_ratio,
                   metavar="SHARE", help="largest share of the torque a servo has at its joint's speed that a joint "
                                         f"may need (default {d.max_torque_ratio})")
    p.add_argument("--min-feet-clearance", type=number(-0.1, 0.1, unit="m"), default=d.min_feet_clearance,
                   metavar="M", help=f"smallest gap between the two soles (default {d.min_feet_clearance} m): "
                                     "the feet never cross or collide")


def thresholds(args):
    return Thresholds(args.min_limit_margin, args.min_singular, args.min_zmp_margin, args.max_torque_ratio,
                      getattr(args, "min_feet_clearance", Thresholds().min_feet_clearance))


def add_optimize_arguments(p) -> None:
    g = p.add_argument_group("optimisation (CasADi + IPOPT; the result is verified with Pinocchio)")
    g.add_argument("--optimize", action="store_true",
                   help="refine the gait parameters under ZMP, limit, speed, torque and bus constraints (forward, "
                        "backward, sideways or --footsteps: the steps are held)")
    g.add_argument("--objective", choices=("margin", "speed", "effort"), default="margin",
                   help="margin (default): the largest smallest ZMP margin at your step length and time; "
                        "speed: the fastest walk meeting the margins (straight ahead only); effort: the least torque "
                        "effort, the mean squared torque ratio (tau / stall torque)^2 of the ten leg joints over the walk")

    d = Thresholds()
    g.add_argument("--zmp-margin", type=number(*ZMP_MARGIN_RANGE, unit="m"), default=None, metavar="M",
                   help=f"the ZMP's smallest distance inside the support polygon (default {ZMP_MARGIN} m for margin "
                        f"and effort: what the servos' lag takes out of a plan's margin in the simulator; "
                        f"{SPEED_ZMP_MARGIN} m, check's, for speed); with --objective margin, which makes that distance "
                        "as large as it can be, only the floor the result must reach")
    g.add_argument("--limit-margin", type=number(0.0, 0.5, unit="rad"), default=d.min_limit_margin, metavar="RAD",
                   help=f"the joints' smallest distance to their limits (default {d.min_limit_margin} rad)")
    g.add_argument("--torque-ratio", type=number(0.05, 1.0), default=d.max_torque_ratio, metavar="SHARE",
                   help="the largest share of the torque a servo has at its joint's speed that a joint may need "
                        f"(default {d.max_torque_ratio}, as `robonova check`)")
    g.add_argument("--verbose", action="store_true", help="show IPOPT's iterations")
    g.add_argument("--keep-best", action="store_true", help="write the best point even if the solve or its verification fails")


def parse_joint_values(items, flag: str) -> dict[str, float]:
    """{joint: rad} from ``["l_knee=0.5", ...]``; an unknown joint or a non-number is refused."""

    values = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or name not in JOINT_NAMES:
            raise InvalidInput(f"{flag} {item!r}: expected JOINT=RAD with a joint of {', '.join(JOINT_NAMES)}")
        try:
            values[name] = float(value)
        except ValueError:
            raise InvalidInput(f"{flag} {item!r}: {value!r} is not a number of radians") from None
        if not math.isfinite(values[name]):
            raise InvalidInput(f"{flag} {item!r}: {value!r} is not a finite number of radians")
    return values


def add_bus_arguments(p, port_required=True) -> None:
    p.add_argument("--port", required=port_required, help="serial port (e.g. /dev/ttyAMA0) or a pyserial URL")
    p.add_argument("--calibration", default="default", help="servo map: a shipped name or a TOML file (default: default)")
    p.add_argument("--no-echo", action="store_true", help="the adapter does not echo what it sends")
    p.add_argument("--timeout", type=number(0.0, 10.0, above=True, unit="s"), default=0.1, metavar="S",
                   help="seconds to wait for an echo/answer (default 0.1)")
    p.add_argument("--speed-byte", type=number(0, 255, integer=True), default=0, metavar="N",
                   help="the speed byte that the 0xE9 position read also writes (default 0; its scale on the "
                        "HSR-8498HB is not verified here: keep the value your servos run with)")


def parse_ids(text: str) -> list[int]:
    ids: list[int] = []
    for part in text.split(",")[:256]:
        a, sep, b = part.partition("-")
        try:
            lo, hi = int(a), int(b) if sep else int(a)
        except ValueError:
            raise InvalidInput(f"--ids {text!r}: expected e.g. 0-31 or 0,5,9") from None
        if not 0 <= lo <= hi <= 127:  # checked before the range is built
            raise InvalidInput(f"--ids {text!r}: servo ids are 0..127, a range low to high")
        ids += range(lo, hi + 1)
    if not ids:
        raise InvalidInput(f"--ids {text!r}: no servo id")
    return sorted(set(ids))


def open_bus(args, baud: int | None = None):
    return ServoBus.open(args.port, echo=not args.no_echo, timeout=args.timeout, baud=baud)


def add_robot_data_argument(p) -> None:
    p.add_argument("--robot-data", metavar="FILE",
                   help="robot data over the shipped robot.toml: a partial file replacing the keys it gives, e.g. "
                        "the servo figures `robonova identify` measured (docs/identify.md)")


def load_robot(args, free_flyer: bool = True):
    """The robot of ``--urdf`` carrying the robot data of ``--robot-data`` (both optional)."""

    return load(getattr(args, "urdf", None), free_flyer=free_flyer, robot_data=getattr(args, "robot_data", None))


def note_robot_data(table, robot, command: str, path=None, file=None) -> str | None:
    """One line on stderr when ``table`` was planned with other robot data than ``robot``
    carries (its sidecar's ``robot_data_sha256``); the line, or None."""
    import sys

    planned = table.meta.get("robot_data_sha256")
    mine = robot.robot_data.sha256
    if not isinstance(planned, str) or planned == mine:
        return None
    which = "the shipped robot data" if robot.robot_data.shipped else f"robot data {robot.robot_data.source}"
    line = (f"robonova {command}: note: {path or 'the table'} was planned with other robot data "
            f"(sha256 {planned[:12]}…) than {which} (sha256 {mine[:12]}…); its servo targets assume the other figures")
    print(line, file=file or sys.stderr)
    return line
