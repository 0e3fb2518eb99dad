"""``hoverkit <command>``: the command-line contract of DESIGN.md.

Exit codes: 0 the question was answered (whatever the verdict); 1 a ``--require`` threshold
failed; 2 bad input (one message on stderr, no traceback, nothing written); 3 some question could
not be answered -- a solver error or an undetermined case (``check`` and ``audit`` still print
their report or JSON whole) -- or an internal error (one line on stderr).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from importlib import metadata

from hoverkit.alloc import HoverkitError, SolverError

from . import (
    alloc_commands,
    bench_commands,
    force_commands,
    hover_commands,
    plot_commands,
    relaxed_commands,
    sim_commands,
    vehicle_commands,
)

# Each module registers its subcommands with ``register(subparsers)``; a command's handler
# returns the exit code.
COMMAND_MODULES = [
    vehicle_commands,
    alloc_commands,
    hover_commands,
    relaxed_commands,
    force_commands,
    plot_commands,
    sim_commands,
    bench_commands,
]

EXIT_OK, EXIT_REQUIREMENT, EXIT_BAD_INPUT, EXIT_UNANSWERED = 0, 1, 2, 3
EXIT_INTERNAL = EXIT_UNANSWERED  # a bug is a question left unanswered too


def version() -> str:
    """The installed distribution's version."""
    try:
        return metadata.version("hoverkit")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="hoverkit",
        description="Can a multirotor hover with every set of failed rotors, and which rotor "
        "commands produce a wanted wrench?",
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"hoverkit {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns (and, as a console script, exits with) its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "run", None):
        parser.print_help(sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args.run(args))
    except SolverError as exc:  # a question left unanswered, not bad input
        print(f"hoverkit {args.command}: solver error: {exc}", file=sys.stderr)
        return EXIT_UNANSWERED
    except HoverkitError as exc:
        print(f"hoverkit {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"hoverkit {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `hoverkit audit ... | head`
        return EXIT_OK
    except Exception as exc:  # a bug: say so in one line, traceback only on request
        if os.environ.get("HOVERKIT_DEBUG"):
            traceback.print_exc()
        print(
            f"hoverkit {args.command}: internal error ({exc.__class__.__name__}: {exc}); "
            "set HOVERKIT_DEBUG=1 for the traceback and please report it",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
