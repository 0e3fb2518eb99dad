"""Fault injection, for tests: :func:`inject_fault` makes every solve of the layer inside a
``with`` block hit an iteration cap, report a given backend status or have its point (or its
infeasibility certificate) moved."""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator
from dataclasses import dataclass


@dataclass(kw_only=True)
class Fault:
    """What :func:`inject_fault` does to every solve; ``solves`` counts the solves it reached."""

    max_iterations: int | None = None
    status: str | None = None
    perturb: float | None = None
    solves: int = 0


_FAULT: contextvars.ContextVar[Fault | None] = contextvars.ContextVar(
    "hoverkit_solver_fault", default=None
)


@contextlib.contextmanager
def inject_fault(
    *, max_iterations: int | None = None, status: str | None = None, perturb: float | None = None
) -> Iterator[Fault]:
    """For tests: make every solve of this layer inside the ``with`` block fail on purpose.

    Parameters
    ----------
    max_iterations : int, optional
        Cap every backend at this many iterations (HiGHS runs without presolve, so the cap
        reaches its simplex).
    status : str, optional
        Replace the backend's status string by this one after the solve (e.g.
        ``"AlmostSolved"``, ``"MaxIterations"``, ``"solved inaccurate"``; a backend's own
        solved string, e.g. ``"Solved"``, lets the residual check alone decide).
    perturb : float, optional
        Add this to every entry of the backend's ``x`` before the residual check, and to every
        entry of its infeasibility certificates before theirs (an infeasible answer's point).

    Yields the :class:`Fault`, whose ``solves`` counts the solves it reached.  The fault is a
    context variable: it follows the current thread (and asyncio task), not worker processes.
    """
    fault = Fault(max_iterations=max_iterations, status=status, perturb=perturb)
    token = _FAULT.set(fault)
    try:
        yield fault
    finally:
        _FAULT.reset(token)


def active_fault() -> Fault | None:
    """The fault of the enclosing :func:`inject_fault` block (``None``: none)."""
    return _FAULT.get()
