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
from dataclasses import dataclass
from typing import Any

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
    """One failure set and its static-hover result (``relaxed`` is filled by the relaxed-hover
    fallback when static hover fails)."""

    failed: tuple[int, ...]
    static: StaticHoverResult
    relaxed: Any = None

    @property
    def verdict(self) -> str:
        """``"static"``, ``"relaxed"`` or ``"none"``."""
        if self.static.feasible:
            return "static"
        if self.relaxed is not None and getattr(self.relaxed, "feasible", False):
            return "relaxed"
        return "none"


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
        hover = sum(c.static.feasible for c in singles)
        if hover == len(singles):
            return "fully robust"
        return "partially robust" if hover else "fully vulnerable"

    @property
    def tolerates_failures(self) -> int:
        """Largest ``k`` such that every failure set of size ``<= k`` hovers statically."""
        k = -1
        for size in range(0, self.max_failures + 1):
            cases = [c for c in self.cases if len(c.failed) == size]
            if not cases or not all(c.static.feasible for c in cases):
                break
            k = size
        return k

    @property
    def worst_case(self) -> AuditCase:
        """The failure case with the smallest margin (an infeasible one before any feasible one;
        the healthy vehicle only when no failure was audited)."""

        def key(case: AuditCase):
            m = case.static.margin_n
            return (case.static.feasible, -math.inf if m is None else round(m, 9))

        failures = [c for c in self.cases if c.failed] or list(self.cases)
        return min(failures, key=key)

    def counts(self) -> dict[str, int]:
        """How many cases hover statically, only relaxed, or not at all."""
        out = {"static": 0, "relaxed": 0, "none": 0}
        for case in self.cases:
            out[case.verdict] += 1
        return out


def _check_one(args: tuple[Vehicle, tuple[int, ...], dict, bool]) -> AuditCase:
    """Static hover of one failure set and, where it fails, the relaxed-hover fallback."""
    vehicle, failed, options, relaxed = args
    smaller = vehicle.without(failed)
    static = static_hover(smaller, **options)
    spin = None
    if relaxed and not static.feasible:
        from .relaxed import relaxed_hover

        spin = relaxed_hover(smaller)
    return AuditCase(failed, static, spin)


def audit(
    vehicle: Vehicle,
    *,
    max_failures: int = 1,
    jobs: int | None = None,
    solver: str = "highs",
    relaxed: bool = True,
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
    progress : callable, optional
        ``progress(done, total)`` after each case (the CLI draws its bar with it).
    """
    if isinstance(max_failures, bool) or not isinstance(max_failures, int) or max_failures < 0:
        raise OptionError(f"max_failures {max_failures!r} must be an integer >= 0")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise OptionError(f"jobs {jobs!r} must be an integer >= 1")
    sets = list(failure_sets(vehicle, max_failures))
    options = {"solver": solver}
    jobs = jobs or os.cpu_count() or 1
    tasks = [(vehicle, failed, options, relaxed) for failed in sets]
    results: list[AuditCase] = []
    if jobs == 1 or len(sets) < (8 if relaxed else 32):  # a pool costs ~0.1 s to start
        for k, task in enumerate(tasks, start=1):
            results.append(_check_one(task))
            if progress:
                progress(k, len(tasks))
    else:
        import multiprocessing

        chunk = max(1, len(tasks) // (jobs * 8))
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            for k, result in enumerate(pool.map(_check_one, tasks, chunksize=chunk), start=1):
                results.append(result)
                if progress:
                    progress(k, len(tasks))
    return AuditResult(vehicle=vehicle.name, max_failures=max_failures, cases=tuple(results))
