"""``hoverkit bench KIND``: hoverkit against other solvers, side by side, in one run.

Each kind lives in its own module ``cli/bench_<kind>.py`` exposing ``add_arguments(parser)`` and
``run(args) -> int``; they are imported only when asked for, so the benchmark peers (daqp,
quadprog, ...) stay optional.
"""

from __future__ import annotations

import argparse
import importlib

KINDS = {
    "alloc": "real-time allocator vs daqp, quadprog, OSQP, qpsolvers and pinv",
    "audit": "failure audit of a 12-rotor vehicle vs a straightforward cvxpy formulation",
    "odl": "omnidirectional lift vs per-direction cvxpy sampling",
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``hoverkit bench`` with one sub-subcommand per kind."""
    p = sub.add_parser("bench", help="timings of hoverkit against other solvers")
    kinds = p.add_subparsers(dest="bench_kind", metavar="KIND")
    for kind, text in KINDS.items():
        kp = kinds.add_parser(kind, help=text)
        try:
            module = importlib.import_module(f"hoverkit.cli.bench_{kind}")
        except ModuleNotFoundError as exc:
            if exc.name != f"hoverkit.cli.bench_{kind}":
                raise
            kp.set_defaults(run=_missing(kind))
            continue
        module.add_arguments(kp)
        kp.set_defaults(run=module.run)


def _missing(kind: str):
    def run(args: argparse.Namespace) -> int:
        from hoverkit.alloc.errors import OptionError

        raise OptionError(f"the {kind} benchmark is not available in this version")

    return run
