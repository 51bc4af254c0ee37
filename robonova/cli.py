"""The ``robonova`` command: argparse subcommands, ``main(argv=None)`` for tests.

Each subcommand is one module of ``robonova/commands/``: it registers its parser and returns
an exit code. Errors a user can cause (``RobonovaError``) print one line and exit non-zero.
"""

from __future__ import annotations

import argparse
import signal
import sys
from importlib import import_module

from .errors import InvalidInput, RobonovaError

#: one module per command, in the order ``robonova --help`` lists them
COMMANDS = ("info", "urdf", "plan", "presets", "plot", "check", "sweep", "search", "simulate", "preview", "servos", "send",
            "pose", "emulate", "identify", "tune")


def version() -> str:
    """The installed package's version, from its metadata."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version("robonova")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree, not installed
        return "(not installed)"


class UsageError(InvalidInput):
    """A command line argparse refuses (unknown flag, missing argument, bad value)."""


class Parser(argparse.ArgumentParser):
    """argparse, with its errors as one-line ``UsageError``s instead of a usage dump."""

    def error(self, message):
        raise UsageError(f"{message} (see `{self.prog} --help`)")


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised where the program is, like KeyboardInterrupt for SIGINT:
    files being written are discarded on the way out (``robonova.files``)."""

    def __init__(self, signum: int):
        self.signum = signum
        super().__init__(signal.Signals(signum).name)


def _terminate(signum, frame):
    raise Terminated(signum)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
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
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(f"robonova: error: {e}", file=sys.stderr)
        return e.exit_code
    handlers = {}
    for s in (signal.SIGTERM, signal.SIGHUP):
        try:
            handlers[s] = signal.signal(s, _terminate)
        except ValueError:  # not the main thread (a test's worker): leave them
            break
    try:
        return int(args.func(args) or 0)
    except RobonovaError as e:
        print(f"robonova {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"robonova {args.command}: interrupted", file=sys.stderr)
        return 130
    except Terminated as e:
        print(f"robonova {args.command}: stopped by {e}", file=sys.stderr)
        return 128 + e.signum
    except BrokenPipeError:  # e.g. `robonova send --dry-run | head`
        return 0
    except OSError as e:
        where = f" {e.filename}:" if getattr(e, "filename", None) else ""
        print(f"robonova {args.command}: error:{where} {e.strerror or e}", file=sys.stderr)
        return 2
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
