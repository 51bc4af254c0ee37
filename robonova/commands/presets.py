"""``robonova presets``: the shipped gait presets and their parameters; ``NAME -o FILE`` writes
one as a TOML file to edit and plan with (``robonova plan --config FILE``)."""

from __future__ import annotations

import sys

from .. import files
from ..errors import InvalidInput
from ..planners import params
from ..tune.session import preset_toml


def register(sub) -> None:
    p = sub.add_parser("presets", help="list the shipped gait presets and their parameters",
                       description="List the shipped gait presets (or one), each parameter with its unit. "
                                   "With -o, write the preset as a TOML file to edit: "
                                   "`robonova plan --config FILE` plans it.")
    p.add_argument("name", nargs="?", help="one preset (default: all)")
    p.add_argument("-o", "--output", metavar="FILE",
                   help="write the preset NAME as a TOML gait file (for `robonova plan --config FILE`)")
    p.set_defaults(func=presets)


def value_text(name: str, v) -> str:
    """A parameter's value as a user reads it: its unit, and what an unset one means."""

    info = params.INFO[name]
    if v is None:  # the meaning ends "(unset: what the walk does then)"
        _, _, unset = info.meaning.partition("(unset: ")
        return f"unset: {unset.rstrip(')') or 'the planner chooses'}"
    if isinstance(v, float):
        return f"{v:.4g} {info.unit}" if info.unit in ("m", "s") else f"{v:.4g}"
    return str(v)

def presets(args) -> int:
    if args.output and not args.name:
        raise InvalidInput("presets -o FILE writes one preset: name it (e.g. `robonova presets default -o my-gait.toml`)")
    names = [args.name] if args.name else params.presets()
    for name in names:
        p = params.load_preset(name)  # an unknown name: one line listing the shipped ones
        if args.output:
            files.check_writable(args.output, "-o")
            text = preset_toml(p, f"{params.preset_description(name)} (written by `robonova presets {name}`)")
            files.write_text(args.output, text)
            print(f"wrote {args.output}: preset {name} (plan it with `robonova plan --config {args.output}`)",
                  file=sys.stderr)
            return 0
        print(f"{name}: {params.preset_description(name)}")
        for k, v in p.as_dict().items():
            print(f"    {k:<20} {value_text(k, v)}")
    return 0
