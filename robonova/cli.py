"""The ``robonova`` command: argparse subcommands, ``main(argv=None)`` for tests.

Each subcommand is one module of ``robonova/commands/``: it registers its parser and returns
an exit code. Errors a user can cause (``RobonovaError``) print one line and exit non-zero.
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module

from .errors import RobonovaError

#: one module per command, in the order ``robonova --help`` lists them
COMMANDS = ("info", "urdf", "plan", "presets", "plot", "check", "sweep", "preview", "servos", "send", "pose",
            "emulate")


def version() -> str:
    """The installed package's version, from its metadata."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("robonova")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree, not installed
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robonova",
        description="Plan, check, preview and send walks for the Hitec Robonova-I.",
    )
    parser.add_argument("--version", action="version", version=f"robonova {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMANDS:
        import_module(f"robonova.commands.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RobonovaError as e:
        print(f"robonova {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"robonova {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `robonova send --dry-run | head`
        return 0
    except OSError as e:
        where = f" {e.filename}" if getattr(e, "filename", None) else ""
        print(f"robonova {args.command}: error:{where}: {e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
