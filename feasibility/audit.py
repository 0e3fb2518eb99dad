"""Failure audits: static hover for every failure set up to ``k`` rotors, and robustness classes.

Michieletto et al. Def. 2-5: a vehicle is ``{k}``-loss robust when it still hovers statically with
rotor ``k`` failed; *fully robust* when that holds for every rotor, *partially robust* for at
least one, *fully vulnerable* for none.  ``tolerates_failures`` is the largest ``k`` such that
every failure set of size ``<= k`` hovers (``-1``: not even the healthy vehicle hovers).
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from hoverkit.alloc import OptionError, Vehicle

from .static_hover import StaticHoverResult, static_hover

ROBUSTNESS = ("fully robust", "partially robust", "fully vulnerable")


def failure_sets(vehicle: Vehicle, max_failures: int) -> Iterator[tuple[int, ...]]:
    """Failure sets of size 0..``max_failures`` in a deterministic order: by size, then by ids
    (lexicographic); never every rotor."""
    for size in range(0, min(max_failures, vehicle.n - 1) + 1):
        yield from itertools.combinations(vehicle.ids, size)


@dataclass(frozen=True)
class AuditCase:
    """Everything hoverkit says about one failure set.

    ``static`` is the fixed-rotor static hover (tiltable units at their nominal axes);
    ``tiltable`` the static hover through the vector allocation matrix A' for vehicles with
    tiltable units (Hamandi et al. eq. 15-17); ``force_sets`` the ODL, hover class, moment
    margin, CSH and LHI; ``relaxed`` the spinning hover looked for where static hover fails.
    """

    failed: tuple[int, ...]
    static: StaticHoverResult
    relaxed: Any = None
    tiltable: Any = None
    force_sets: Any = None

    @property
    def hovers(self) -> bool:
        """Whether it hovers statically (through A' when the vehicle has tiltable units)."""
        return self.tiltable.feasible if self.tiltable is not None else self.static.feasible

    @property
    def verdict(self) -> str:
        """``"static"``, ``"relaxed"`` or ``"none"``."""
        if self.hovers:
            return "static"
        if self.relaxed is not None and getattr(self.relaxed, "feasible", False):
            return "relaxed"
        return "none"


def check_case(
    vehicle: Vehicle, *, solver: str = "highs", relaxed: bool = True, force_sets: bool = True
) -> AuditCase:
    """Analyse one vehicle (already ``without`` its failed rotors).

    Parameters
    ----------
    solver : str
        LP backend of the static-hover certificates.
    relaxed : bool
        Look for a relaxed (spinning) hover where static hover fails.
    force_sets : bool
        Add the force-set summary (ODL, class, moment margin, CSH, LHI); for vehicles with
        tiltable units it also gives the static hover through A'.
    """
    static = static_hover(vehicle, solver=solver)
    tilt = summary = None
    if force_sets:
        from .hover_class import force_set_summary

        hover_u = None
        if static.feasible and not vehicle.tiltable:
            hover_u = np.array([static.u[i] for i in vehicle.ids])
        summary = force_set_summary(vehicle, hover_u=hover_u)
        tilt = summary.tiltable_hover
    elif vehicle.tiltable:
        from .tiltable import tiltable_static_hover

        tilt = tiltable_static_hover(vehicle)
    case = AuditCase(tuple(sorted(vehicle.failed)), static, None, tilt, summary)
    if relaxed and not case.hovers:
        from .relaxed import relaxed_hover

        case = replace(case, relaxed=relaxed_hover(vehicle))
    return case


@dataclass(frozen=True)
class AuditResult:
    """Every case of an audit and its summary."""

    vehicle: str
    max_failures: int
    cases: tuple[AuditCase, ...]

    @property
    def robustness(self) -> str | None:
        """Michieletto's class over single failures (``None`` if they were not audited)."""
        singles = [c for c in self.cases if len(c.failed) == 1]
        if not singles:
            return None
        hover = sum(c.hovers for c in singles)
        if hover == len(singles):
            return "fully robust"
        return "partially robust" if hover else "fully vulnerable"

    @property
    def tolerates_failures(self) -> int:
        """Largest ``k`` such that every failure set of size ``<= k`` hovers statically."""
        k = -1
        for size in range(0, self.max_failures + 1):
            cases = [c for c in self.cases if len(c.failed) == size]
            if not cases or not all(c.hovers for c in cases):
                break
            k = size
        return k

    @property
    def worst_case(self) -> AuditCase:
        """The failure case with the smallest margin (an infeasible one before any feasible one;
        the healthy vehicle only when no failure was audited)."""

        def key(case: AuditCase):
            m = case.static.margin_n
            if case.tiltable is not None:  # no margin through A': rank by the ODL
                m = case.force_sets.odl_n if case.force_sets is not None else None
            return (case.hovers, -math.inf if m is None else round(m, 9))

        failures = [c for c in self.cases if c.failed] or list(self.cases)
        return min(failures, key=key)

    def counts(self) -> dict[str, int]:
        """How many cases hover statically, only relaxed, or not at all."""
        out = {"static": 0, "relaxed": 0, "none": 0}
        for case in self.cases:
            out[case.verdict] += 1
        return out


_SHARED: dict[str, Any] = {}  # the vehicle and options, inherited by forked workers


def _check_shared(failed: tuple[int, ...]) -> AuditCase:
    return check_case(_SHARED["vehicle"].without(failed), **_SHARED["options"])


def audit(
    vehicle: Vehicle,
    *,
    max_failures: int = 1,
    jobs: int | None = None,
    solver: str = "highs",
    relaxed: bool = True,
    force_sets: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> AuditResult:
    """Static hover for every failure set of size ``<= max_failures``.

    Parameters
    ----------
    vehicle : Vehicle
        The healthy vehicle.
    max_failures : int
        Largest failure set audited (>= 0).
    jobs : int, optional
        Worker processes (default: the machine's cores; 1 runs in this process).
    solver : str
        LP backend for the certificates.
    relaxed : bool
        Where static hover fails, look for a relaxed (spinning) hover (Mueller & D'Andrea;
        :func:`hoverkit.feasibility.relaxed.relaxed_hover`), so each case's verdict is
        ``static``, ``relaxed`` or ``none``.
    force_sets : bool
        Add each case's ODL, hover class, moment margin, CSH and LHI (and, for tiltable units,
        the static hover through A').
    progress : callable, optional
        ``progress(done, total)`` after each case (the CLI draws its bar with it).
    """
    if isinstance(max_failures, bool) or not isinstance(max_failures, int) or max_failures < 0:
        raise OptionError(f"max_failures {max_failures!r} must be an integer >= 0")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise OptionError(f"jobs {jobs!r} must be an integer >= 1")
    sets = list(failure_sets(vehicle, max_failures))
    options = {"solver": solver, "relaxed": relaxed, "force_sets": force_sets}
    jobs = jobs or os.cpu_count() or 1
    total = len(sets)
    # the healthy vehicle first, in this process: it also loads the compiled kernels that the
    # forked workers then inherit
    results = [check_case(vehicle.without(sets[0]), **options)]
    if progress:
        progress(1, total)
    rest = sets[1:]
    if jobs == 1 or len(rest) < (8 if relaxed else 32):  # a pool costs ~0.1 s to start
        for failed in rest:
            results.append(check_case(vehicle.without(failed), **options))
            if progress:
                progress(len(results), total)
    else:
        import multiprocessing

        _SHARED.update(vehicle=vehicle, options=options)
        try:
            chunk = max(1, len(rest) // (jobs * 4))
            context = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
                for result in pool.map(_check_shared, rest, chunksize=chunk):
                    results.append(result)
                    if progress:
                        progress(len(results), total)
        finally:
            _SHARED.clear()
    return AuditResult(vehicle=vehicle.name, max_failures=max_failures, cases=tuple(results))
