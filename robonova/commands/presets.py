"""``robonova presets``: the shipped gait presets and their parameters."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("presets", help="list the shipped gait presets and their parameters")
    p.set_defaults(func=presets)


def presets(args) -> int:
    from ..planners import params

    for name in params.presets():
        p = params.load_preset(name)
        print(f"{name}: {params.preset_description(name)}")
        for k, v in p.as_dict().items():
            print(f"    {k:<20} {v}")
    return 0
