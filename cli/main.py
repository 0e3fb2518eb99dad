"""``hoverkit <command>``: the command-line contract (docs/design.md §8).

Exit codes: :mod:`.exit_codes` (0 answered, 1 a ``--require`` threshold failed, 2 bad input,
3 not answered or an internal error, 130 SIGINT, 143 SIGTERM).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import traceback

from hoverkit.alloc.errors import HoverkitError, SolverError
from hoverkit.alloc.provenance import hoverkit_version

from . import (
    alloc_commands,
    bench_commands,
    force_commands,
    hover_commands,
    plot_commands,
    relaxed_commands,
    report_commands,
    sim_commands,
    study_commands,
    vehicle_commands,
)
from .exit_codes import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_SIGINT,
    EXIT_SIGTERM,
    EXIT_UNANSWERED,
)
from .options import DEFERRED_WARNINGS, CliParser, examples, exit_code_table, one_line
from .provenance import RUN_INPUTS
from .render import PENDING_WARNINGS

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
    report_commands,
    bench_commands,
    study_commands,
]


class Terminated(BaseException):
    """SIGTERM arrived: raised in the main thread so that ``finally`` blocks (an audit's worker
    pool) clean up; a ``BaseException`` so that no ``except Exception`` swallows it."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = CliParser(
        prog="hoverkit",
        description="Can a multirotor hover with every set of failed rotors, and which rotor "
        "commands produce a wanted wrench? Units are SI throughout: N, N m, kg, m, s, rad/s; "
        "angles in deg where an option or column says so. 'hoverkit COMMAND --help' explains "
        "each command, its options and its output.",
        epilog=examples(
            ("hoverkit list", "the bundled vehicles"),
            (
                "hoverkit check tilted-hexarotor --failed 3",
                "does it hover with rotor 3 failed, and by what margin?",
            ),
            ("hoverkit audit octorotor-x --max-failures 2", "every failure set of up to 2 rotors"),
            notes="exit codes:\n" + exit_code_table(),
        ),
        allow_abbrev=False,
    )
    parser.add_argument("--version", action="version", version=f"hoverkit {hoverkit_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns (and, as a console script, exits with) its exit code."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    names = ("hoverkit", getattr(args, "command", None), getattr(args, "bench_kind", None))
    command = " ".join(filter(None, names))
    if extra:  # named by the subcommand that was given them, not by the top-level parser
        print(
            f"{command}: error: unrecognized arguments: {one_line(' '.join(extra))}; "
            f"see '{command} --help'",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    if not getattr(args, "run", None):
        print(
            f"{command}: error: no command given; usage: {command} COMMAND ... "
            f"(see '{command} --help' for the commands)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    DEFERRED_WARNINGS.clear()
    PENDING_WARNINGS.clear()
    RUN_INPUTS.clear()
    try:
        code = _run(args)
        if code != EXIT_BAD_INPUT:  # bad input: its one error line only
            for line in DEFERRED_WARNINGS:
                print(line, file=sys.stderr)
        return code
    finally:
        DEFERRED_WARNINGS.clear()
        PENDING_WARNINGS.clear()
        RUN_INPUTS.clear()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    """The command's handler, its exceptions turned into exit codes and one stderr line."""
    try:
        return int(args.run(args))
    except SolverError as exc:  # a question left unanswered, not bad input
        print(f"hoverkit {args.command}: solver error: {one_line(exc)}", file=sys.stderr)
        return EXIT_UNANSWERED
    except HoverkitError as exc:
        print(f"hoverkit {args.command}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"hoverkit {args.command}: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    except Terminated:
        print(f"hoverkit {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
    except BrokenPipeError:  # e.g. `hoverkit audit ... | head`
        return EXIT_OK
    except Exception as exc:  # a bug: say so in one line, traceback only on request
        if os.environ.get("HOVERKIT_DEBUG"):
            traceback.print_exc()
        print(
            f"hoverkit {args.command}: internal error ({exc.__class__.__name__}: {one_line(exc)}); "
            "set HOVERKIT_DEBUG=1 for the traceback and please report it",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
