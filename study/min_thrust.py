"""The least rotor thrust with which a vehicle tolerates ``K`` failures.

The thrust is scaled, not guessed: every rotor's upper thrust bound is multiplied by one factor
``s`` in the vehicle file (:func:`hoverkit.study.design.scaled_thrust_document`; lower bounds
kept, a hover range from ``hover_margin`` follows the new width) and the answer is given as the
rated thrust-to-weight ``T/W = sum_i T_max,i / (m g)``, which is ``s`` times the base's.

A thrust-to-weight *passes* when every failure set of size ``<= K`` hovers statically
(Michieletto et al. Def. 2-5; through A' for tiltable units) and, if asked, keeps at least
``authority_pct`` % of the intact vehicle's moment authority (control authority,
docs/design.md §3) at that thrust.  Passing is not monotone in thrust in general: a higher
maximum raises the hover range's lower end (``hover_margin`` of a wider range), which can break
the hover of a light vehicle.  So the search scans ``T/W`` on a grid, takes the first bracket
``(fail, pass)`` of consecutive grid points, and bisects inside it to ``tolerance``: the answer
is the least passing ``T/W`` of that bracket to within ``tolerance``.  An interval that passes
narrower than the grid step below the first passing grid point can be missed; the result names
the step, and lists grid points above the answer that fail (``failing_above``), so a
non-monotone case is seen.  Each check analyses one failure set per orbit of the vehicle's
rotor symmetries where that set answers for its orbit (docs/design.md §4 step 8; scaling every
upper bound by one factor keeps the symmetries): passing asks only whether each set hovers and
with what share of the authority.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from hoverkit.alloc.errors import OptionError
from hoverkit.alloc.results import Result
from hoverkit.alloc.symmetry import failure_orbits, rotor_symmetries
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.alloc.vehicle_file import parse_vehicle
from hoverkit.feasibility.audit import (
    answers_its_orbit,
    check_case,
    failure_sets,
    intact_authority,
)

from .design import base_document, scaled_thrust_document
from .row import rated_thrust_to_weight

#: the bisection's default resolution in thrust-to-weight [-]
TOLERANCE = 1e-4
#: grid points of the scan, by default
SCAN_POINTS = 48


@dataclass(frozen=True, kw_only=True)
class MinThrustResult(Result):
    """The least passing thrust-to-weight (see the module docstring).

    ``status``: ``feasible`` (``thrust_to_weight`` found, in ``bracket``, to ``tolerance``),
    ``infeasible`` (no grid point up to ``scan[1]`` passes), ``undetermined`` (a case could not
    be answered: ``reason`` says which).  ``max_thrust_n`` is the per-rotor upper bound at the
    answer for a vehicle whose rotors share one bound (else the largest).
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("feasible", "infeasible", "undetermined")

    vehicle: str
    tolerate: int
    authority_pct: float | None
    status: str
    thrust_to_weight: float | None
    max_thrust_n: float | None
    bracket: tuple[float, float] | None
    tolerance: float
    scan: tuple[float, float]
    scan_step: float
    base_thrust_to_weight: float
    failing_above: tuple[float, ...] = ()
    evaluations: int = 0
    reason: str = ""


class _Undetermined(Exception):
    """A case of the check could not be answered."""


class ThrustCheck:
    """``check(t)``: whether the vehicle at rated thrust-to-weight ``t`` passes (one failure
    set per symmetry orbit, or every set without ``by_symmetry``)."""

    def __init__(
        self,
        base: dict[str, Any],
        source: str,
        tolerate: int,
        authority_pct: float | None,
        *,
        by_symmetry: bool = True,
    ):
        self.base, self.source = base, source
        self.tolerate, self.authority_pct = tolerate, authority_pct
        self.by_symmetry = by_symmetry
        self.base_tw = rated_thrust_to_weight(parse_vehicle(base, source))
        self.evaluations = 0

    def vehicle(self, tw: float) -> Vehicle:
        """The vehicle with its upper thrust bounds scaled to rated thrust-to-weight ``tw``."""
        return parse_vehicle(scaled_thrust_document(self.base, tw / self.base_tw), self.source)

    def __call__(self, tw: float) -> bool:
        self.evaluations += 1
        vehicle = self.vehicle(tw)
        intact = None
        if self.authority_pct is not None:
            intact = intact_authority(vehicle)
        sets = list(failure_sets(vehicle, self.tolerate))
        first_of = {}  # an image -> the first set of its orbit
        if self.by_symmetry:
            orbits = failure_orbits(sets, rotor_symmetries(vehicle))
            first_of = {g: first for first, images in orbits for g in images}
        asked = self.authority_pct is not None
        answering: set[tuple[int, ...]] = set()  # first sets that answer for their orbits
        for failed in sets:  # in failure_sets order, as the check of every set goes
            if first_of.get(failed) in answering:
                continue  # it passes as the first set of its orbit did
            own = vehicle.without(failed)
            case = check_case(own, relaxed=False, force_sets=False, intact=intact, authority=asked)
            if not case.answered:
                raise _Undetermined(f"failure set {failed}: {case.message}")
            if not case.hovers:
                return False
            if asked and failed:
                pct = case.authority.moment_authority_pct if case.authority else None
                if pct is None or pct < self.authority_pct:
                    return False
            if first_of and failed not in first_of and answers_its_orbit(own, case, asked):
                answering.add(failed)
        return True


def min_thrust(
    path_or_name: str | Path,
    *,
    tolerate: int,
    authority_pct: float | None = None,
    scan: tuple[float, float] | None = None,
    scan_points: int = SCAN_POINTS,
    tolerance: float = TOLERANCE,
) -> MinThrustResult:
    """The least rated thrust-to-weight that passes (see the module docstring).

    Parameters
    ----------
    path_or_name : str or Path
        A TOML vehicle file or a bundled name.
    tolerate : int
        ``K``: every failure set of up to ``K`` rotors must hover statically.
    authority_pct : float, optional
        And keep at least this share of the intact vehicle's moment authority [%, 0..100].
    scan : (float, float), optional
        The scanned thrust-to-weight range (default: 1 to twice the base's, at least 4).
    scan_points : int
        Grid points of the scan (>= 2).
    tolerance : float
        Resolution of the bisection in thrust-to-weight [-] (> 0).
    """
    _check_options(tolerate, authority_pct, scan_points, tolerance)
    base, path = base_document(path_or_name)
    check = ThrustCheck(base, str(path), tolerate, authority_pct)
    name = check.vehicle(check.base_tw).name
    lo, hi = scan if scan is not None else (1.0, max(4.0, 2 * check.base_tw))
    if not 0 < lo < hi:
        raise OptionError(f"--scan {lo:g},{hi:g} must be 0 < low < high (thrust-to-weight)")
    grid = np.linspace(lo, hi, scan_points)
    common: dict[str, Any] = {
        "vehicle": name,
        "tolerate": tolerate,
        "authority_pct": authority_pct,
        "tolerance": tolerance,
        "scan": (lo, hi),
        "scan_step": float(grid[1] - grid[0]),
        "base_thrust_to_weight": check.base_tw,
    }

    def without_answer(status: str, reason: str) -> MinThrustResult:
        return MinThrustResult(
            **common,
            status=status,
            thrust_to_weight=None,
            max_thrust_n=None,
            bracket=None,
            evaluations=check.evaluations,
            reason=reason,
        )

    try:
        k = _first_pass(check, grid)
        if k is None:
            return without_answer(
                "infeasible", f"no thrust-to-weight in {lo:g}..{hi:g} passes; widen the scan"
            )
        if k == 0:  # the scan's low end passes already: the answer is at most lo
            bracket = (float(grid[0]), float(grid[0]))
        else:
            bracket = _bisect(check, float(grid[k - 1]), float(grid[k]), tolerance)
        above = tuple(float(t) for t in grid[k + 1 :] if not check(float(t)))
    except _Undetermined as exc:
        return without_answer("undetermined", str(exc))
    return MinThrustResult(
        **common,
        status="feasible",
        thrust_to_weight=bracket[1],
        max_thrust_n=max(r.thrust[1] for r in check.vehicle(bracket[1]).rotors),
        bracket=bracket,
        failing_above=above,
        evaluations=check.evaluations,
        reason="" if k else f"the scan's low end {lo:g} passes; lower it to look below",
    )


def _check_options(tolerate, authority_pct, scan_points, tolerance) -> None:
    """:class:`OptionError` for a bad ``K``, authority share, grid or tolerance."""
    if isinstance(tolerate, bool) or not isinstance(tolerate, int) or tolerate < 0:
        raise OptionError(f"--tolerate {tolerate!r} must be an integer >= 0")
    if authority_pct is not None and not 0 <= authority_pct <= 100:
        raise OptionError(f"--authority {authority_pct!r} must be a percentage within 0..100")
    if scan_points < 2 or not tolerance > 0:
        raise OptionError("scan_points must be >= 2 and tolerance > 0")


def _first_pass(check: ThrustCheck, grid: np.ndarray) -> int | None:
    """The index of the first grid point that passes (``None``: none does)."""
    for k, tw in enumerate(grid):
        if check(float(tw)):
            return k
    return None


def _bisect(check: ThrustCheck, fail: float, ok: float, tolerance: float) -> tuple[float, float]:
    """Shrink ``(fail, ok)`` (``check(fail)`` false, ``check(ok)`` true) to ``tolerance``."""
    while ok - fail > tolerance:
        mid = 0.5 * (fail + ok)
        if check(mid):
            ok = mid
        else:
            fail = mid
    return fail, ok
