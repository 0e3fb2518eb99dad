"""Failure audits: static hover for every failure set up to ``k`` rotors, and robustness classes.

Michieletto et al. Def. 2-5: a vehicle is ``{k}``-loss robust when it still hovers statically with
rotor ``k`` failed; *fully robust* when that holds for every rotor, *partially robust* for at
least one, *fully vulnerable* for none.  ``tolerates_failures`` is the largest ``k`` such that
every failure set of size ``<= k`` hovers (``-1``: not even the healthy vehicle hovers).

Every case is isolated: an analysis that raises (static hover, force sets, relaxed hover, the
hover through A') makes that case's status ``"solver_error"`` with the message, and the other
cases still run, in worker processes too.  A case whose hover question has no answer
(``"solver_error"`` or ``"undetermined"``) never counts as "does not hover": the summaries say
what the answered cases decide and flag what the others could change (see
:class:`AuditResult`).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from multiprocessing.context import BaseContext
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from hoverkit.arguments import count
from hoverkit.errors import OptionError, RotorIdError, VehicleFileError
from hoverkit.feasibility.authority.best_hover import BestHover, best_hover
from hoverkit.feasibility.authority.grading import (
    RequirementGrade,
    grade,
    with_required_accelerations,
)
from hoverkit.feasibility.authority.moment_set import (
    ControlAuthority,
    control_authority,
)
from hoverkit.feasibility.static.verdict import (
    StaticHoverResult,
    analysis_error,
    static_hover,
    witness_is_pinned,
)
from hoverkit.feasibility.vocabulary import DEFAULT_MARGINAL_BELOW_PCT, VERDICTS
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.symmetry import failure_orbits, rotor_symmetries
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import equal_to_round_off
from hoverkit.numerics.tolerances import WORST_TIE_RTOL
from hoverkit.results import UNANSWERED, Result, jsonable

if TYPE_CHECKING:
    from hoverkit.feasibility.authority.classes import ForceSetSummary
    from hoverkit.feasibility.relaxed.results import RelaxedHoverResult
    from hoverkit.feasibility.tiltable.hover import TiltableHoverResult

ANSWERED = ("feasible", "infeasible")  # hover statuses that answer the question
UNANSWERED_VERDICTS = ("solver_error", "undetermined")  # verdicts that tell nothing
# bad input, not a failure of the analysis: these still propagate (exit code 2 on the CLI)
USAGE_ERRORS = (OptionError, RotorIdError, VehicleFileError)


def failed_label(failed: Iterable[int]) -> str:
    """A failure set as every table, message and report prints it: ``"3"``, ``"3,6"`` (ids in
    increasing order, comma-separated, no spaces) or ``"none"`` for the intact vehicle -- the
    one text of a failure set (``--failed 3,6`` reads it back)."""
    ids = sorted(int(i) for i in failed)
    return ",".join(map(str, ids)) if ids else "none"


def failure_sets(vehicle: Vehicle, max_failures: int) -> Iterator[tuple[int, ...]]:
    """Failure sets of size 0..``max_failures`` in a deterministic order: by size, then by ids
    (lexicographic); never every rotor."""
    for size in range(0, min(max_failures, vehicle.n - 1) + 1):
        yield from itertools.combinations(vehicle.ids, size)


@dataclass(frozen=True, kw_only=True)
class AuditCase(Result):
    """Everything hoverkit says about one failure set.

    ``static`` is the fixed-rotor static hover (tiltable units at their nominal axes);
    ``tiltable`` the static hover through the vector allocation matrix A' for vehicles with
    tiltable units (Hamandi et al. eq. 15-17); ``force_sets`` the ODL, hover class, moment
    margin, CSH and LHI; ``relaxed`` the spinning hover looked for where static hover fails;
    ``authority`` the control authority at the case's static hover (its witness: constant set
    and direction; ``None`` for a case that does not hover), relative to the intact vehicle's.
    ``errors`` lists ``(step, message)`` for every analysis that raised (its result is then
    missing); ``through_tilt`` says that the verdict is the hover through A'.
    ``symmetric_images`` lists the other failure sets this case answers for in an audit
    ``by_symmetry``: images of ``failed`` under the vehicle's rotor symmetries whose verdict,
    bound margin and moment authority are this case's (:mod:`hoverkit.model.symmetry`,
    :func:`answers_its_orbit`).
    ``grade`` is the case graded against the audit's flight requirements
    (:mod:`hoverkit.feasibility.authority.grading`; ``None`` when none were given): the JSON's
    ``requirements``.  It is the grade at the case's **best hover** (``best``,
    :mod:`hoverkit.feasibility.authority.best_hover`) when that was searched and beats the
    largest-bound-margin witness, else the witness's (:attr:`RequirementGrade.hover` says
    which): the verdict is the largest binding margin over the static hovers (docs/design.md
    §3).  ``witness_grade`` keeps the grade at the witness beside it (``None``: the same as
    ``grade``), the JSON's ``witness_requirements``.

    ``to_dict()`` is the JSON object of ``hoverkit check`` (one per case in ``hoverkit audit``,
    docs/design.md §8): the keys of :attr:`_dict_fields`, then those of the force-set summary.
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("feasible", "infeasible", *sorted(UNANSWERED))
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "vehicle",
        "failed",
        "status",
        "message",
        "static_hover",
        "ranks",
        "thrust_to_weight",
        "hover_direction",
        "weight_n",
        "verdict",
        "relaxed_hover",
        "marginal",
        "control_authority",
        "requirements",
        "witness_requirements",
        "best_hover",
    )

    failed: tuple[int, ...]
    static: StaticHoverResult
    relaxed: RelaxedHoverResult | None = None
    tiltable: TiltableHoverResult | None = None
    force_sets: ForceSetSummary | None = None
    errors: tuple[tuple[str, str], ...] = ()
    through_tilt: bool = False
    authority: ControlAuthority | None = None
    symmetric_images: tuple[tuple[int, ...], ...] = ()
    grade: RequirementGrade | None = None
    best: BestHover | None = None
    witness_grade: RequirementGrade | None = None

    @property
    def answers_for(self) -> tuple[tuple[int, ...], ...]:
        """The failure sets this case answers: its own, then its symmetric images."""
        return (self.failed, *self.symmetric_images)

    @property
    def hover_status(self) -> str:
        """Status of the static-hover question: ``"feasible"``, ``"infeasible"``,
        ``"solver_error"`` or ``"undetermined"`` (through A' for tiltable units)."""
        if self.through_tilt or self.tiltable is not None:
            return self.tiltable.status if self.tiltable is not None else "solver_error"
        return self.static.status

    @property
    def answered(self) -> bool:
        """Whether the static-hover question has an answer (hovers or provably not)."""
        return self.hover_status in ANSWERED

    @property
    def hovers(self) -> bool:
        """Whether it hovers statically (through A' when the vehicle has tiltable units)."""
        return self.hover_status == "feasible"

    @property
    def status(self) -> str:
        """The row's status: the hover status, or ``"solver_error"`` when any analysis of the
        case raised (``message`` says which and why)."""
        if self.errors and self.hover_status in ANSWERED:
            return "solver_error"
        return self.hover_status

    @property
    def complete(self) -> bool:
        """Whether every analysis of the case gave an answer (``status`` feasible/infeasible)."""
        return self.status in ANSWERED

    @property
    def message(self) -> str:
        """What could not be answered and why (empty for a complete case)."""
        parts = [f"{step} raised {text}" for step, text in self.errors]
        if not parts and not self.answered:
            result = self.tiltable if self.tiltable is not None else self.static
            reason = getattr(result, "reason", "") or ""
            evidence = getattr(result, "evidence", None) or {}
            detail = evidence.get("message") or evidence.get("note") or ""
            parts.append(
                f"static hover {self.hover_status}"
                + (f" ({reason})" if reason else "")
                + (f": {detail}" if detail else "")
            )
        return "; ".join(parts)

    @property
    def verdict(self) -> str:
        """``"static"``, ``"relaxed"``, ``"none"``, or, when that cannot be told,
        ``"solver_error"`` / ``"undetermined"``."""
        if not self.answered:
            return self.hover_status if self.hover_status in VERDICTS else "solver_error"
        if self.hovers:
            return "static"
        if self.relaxed is not None and self.relaxed.feasible:
            return "relaxed"
        if any(step == "relaxed hover" for step, _ in self.errors):
            return "solver_error"  # static hover fails; whether a spinning one exists is unknown
        return "none"

    @property
    def marginal(self) -> bool:
        """Whether the case hovers with a moment authority below the threshold share of the
        intact vehicle's (:attr:`ControlAuthority.marginal`)."""
        return self.hovers and self.authority is not None and self.authority.marginal

    @property
    def moment_authority_nm(self) -> float | None:
        """The inscribed radius of the moment set at the hover [N m] (``None``: no hover)."""
        return None if self.authority is None else self.authority.moment_authority_nm

    @property
    def requirements(self) -> RequirementGrade | None:
        """The case graded against the flight requirements, at its best hover when that was
        searched and beats the witness (``None``: none were given)."""
        return self.grade

    @property
    def witness_requirements(self) -> RequirementGrade | None:
        """The case graded at its largest-bound-margin hover (the witness), beside
        :attr:`requirements` (the same grade when the best hover coincides with the witness or
        was not searched; ``None``: no requirements)."""
        return self.grade if self.witness_grade is None else self.witness_grade

    @property
    def best_hover(self) -> BestHover | None:
        """The static hover that best meets the flight requirements, beside the
        largest-bound-margin one (:mod:`hoverkit.feasibility.authority.best_hover`; ``None``
        without requirements or a graded static hover)."""
        return self.best

    @property
    def meets_requirements(self) -> bool | None:
        """Whether it hovers statically and meets the flight requirements (``None``: none
        were given)."""
        return None if self.grade is None else self.grade.meets_requirements

    @property
    def flies(self) -> bool:
        """Whether it hovers statically and, when requirements were given, meets them: what
        the robustness class and ``tolerates_failures`` count."""
        return self.hovers and (self.grade is None or self.grade.meets_requirements)

    @property
    def graded(self) -> bool:
        """Whether :attr:`flies` is an answer: the hover question is answered and, for a
        hover graded against requirements, its grade is known."""
        if not self.answered:
            return False
        return not (self.hovers and self.grade is not None and self.grade.status != "ok")

    # --- the JSON object's entries (docs/design.md §8) ---------------------------------------

    @property
    def vehicle(self) -> str:
        """The vehicle's name."""
        return self.static.vehicle

    @property
    def ranks(self) -> dict[str, int | None]:
        """``rank F2`` (``"moment"``) and ``rank [F1; F2]`` (``"wrench"``)."""
        return {"moment": self.static.moment_rank, "wrench": self.static.wrench_rank}

    @property
    def thrust_to_weight(self) -> float | None:
        """Largest thrust with every rotor within H over the weight (static analysis)."""
        return self.static.thrust_to_weight

    @property
    def hover_direction(self) -> tuple[float, float, float] | None:
        """The static analysis's preferential direction (body frame)."""
        return self.static.hover_direction

    @property
    def weight_n(self) -> float:
        """``m g`` [N]."""
        return self.static.weight_n

    @property
    def control_authority(self) -> ControlAuthority | None:
        """The control authority at the static hover (``None`` when it does not hover)."""
        return self.authority

    @property
    def relaxed_hover(self) -> RelaxedHoverResult | None:
        """The relaxed hover looked for (``None`` when not looked for)."""
        return self.relaxed

    @property
    def static_hover(self) -> dict[str, Any]:
        """The verdict's JSON object: the fixed-rotor static hover, or, for a vehicle with
        tiltable units, the hover through A' (the fixed-servo analysis kept under
        ``fixed_servos``)."""
        static = self.static.to_dict()
        if self.through_tilt and self.tiltable is None:  # the hover through A' raised
            return {
                "feasible": False,
                "status": "solver_error",
                "reason": "analysis_error",
                "u": None,
                "hover_direction": None,
                "bound_margin_n": None,
                "bound_margin_fraction": None,
                "constant_set": {},
                "through": "vector allocation matrix A'",
                "fixed_servos": static,
            }
        if self.tiltable is None:
            return static
        t = self.tiltable.to_dict()
        return {
            "feasible": self.tiltable.feasible,
            "status": t["status"],
            "reason": t["reason"] or None,
            "u": t["thrust_n"],
            "alpha_deg": t["alpha_deg"],
            "beta_deg": t["beta_deg"],
            "hover_direction": t["direction"],
            "roll_deg": t["roll_deg"],
            "pitch_deg": t["pitch_deg"],
            "bound_margin_n": None,
            "bound_margin_fraction": None,
            "constant_set": {},
            "through": "vector allocation matrix A'",
            "check": {
                "residual_force_n": t["residual_force_n"],
                "residual_moment_nm": t["residual_moment_nm"],
            },
            "fixed_servos": static,
        }

    def to_dict(self) -> dict[str, Any]:
        """The base's object (``message`` ``null`` when empty), then the force-set keys."""
        record = super().to_dict()
        record["message"] = record["message"] or None
        if self.symmetric_images:
            record["symmetric_images"] = [list(f) for f in self.symmetric_images]
        if self.force_sets is not None:
            record |= jsonable(self.force_sets.to_dict())
        return record


#: The static hover's JSON keys under their report names: the margin is the distance of the
#: controlled thrusts from their hover bounds, not a control authority.
def _describe(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{exc.__class__.__name__}: {text[0]}" if text else exc.__class__.__name__


def check_marginal_below(pct: float) -> float:
    """``pct`` as a float when it is a share 0..100 [%], else :class:`OptionError`."""
    if isinstance(pct, bool) or not isinstance(pct, int | float) or not 0 <= pct <= 100:
        raise OptionError(f"marginal_below_pct {pct!r} must be a percentage within 0..100")
    return float(pct)


def hover_authority(
    vehicle: Vehicle,
    case: AuditCase,
    *,
    intact: ControlAuthority | None = None,
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT,
) -> ControlAuthority | None:
    """The control authority at ``case``'s static hover: the direction and constant set of its
    witness (the hover through A' for tiltable units); ``None`` when it does not hover.  The
    percentages are relative to ``intact`` (to the case itself when it has no failed rotor and
    no ``intact`` is given)."""
    if not case.hovers:
        return None
    if case.tiltable is not None:
        result = control_authority(vehicle, case.tiltable.direction)
    else:
        s = case.static
        result = control_authority(vehicle, s.hover_direction, constant_set=s.constant_set)
    if intact is None and not case.failed:
        intact = result
    return result.relative_to(intact, marginal_below_pct)


def intact_authority(vehicle: Vehicle, *, solver: str = "highs") -> ControlAuthority | None:
    """The intact ``vehicle``'s control authority at its own static hover (``None`` when it
    does not hover or the question was not answered): the reference of a case's percentages."""
    case = check_case(vehicle, solver=solver, relaxed=False, force_sets=False)
    return case.authority if case.complete else None


def check_case(
    vehicle: Vehicle,
    *,
    solver: str = "highs",
    relaxed: bool = True,
    force_sets: bool = True,
    intact: ControlAuthority | None = None,
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT,
    authority: bool = True,
    requirements: FlightRequirements | None = None,
    best: bool = True,
) -> AuditCase:
    """Analyse one vehicle (already ``without`` its failed rotors).

    An analysis step that raises does not propagate (except bad input: :data:`USAGE_ERRORS`):
    the case records ``(step, message)`` in ``errors`` and its status becomes
    ``"solver_error"``; the other steps still run.

    Parameters
    ----------
    solver : str
        LP backend of the static-hover certificates.
    relaxed : bool
        Look for a relaxed (spinning) hover where static hover fails.
    force_sets : bool
        Add the force-set summary (ODL, class, moment margin, CSH, LHI); for vehicles with
        tiltable units it also gives the static hover through A'.
    intact : ControlAuthority, optional
        The intact vehicle's control authority: the reference of the case's (see
        :func:`hover_authority`, :func:`intact_authority`).
    marginal_below_pct : float
        A hover with a moment authority below this share of the intact vehicle's is marginal
        [%, 0..100].
    authority : bool
        Compute the control authority of a hovering case (``False``: ``authority`` stays
        ``None``, e.g. for a design sweep that needs the verdicts only).
    requirements : FlightRequirements, optional
        Grade the case against these (``grade``; the authority is then computed whatever
        ``authority`` says: the requirements are read off it).  ``None`` or an empty set: no
        grade.
    best : bool
        With requirements, also find the static hover that best meets them (``best``,
        :func:`~hoverkit.feasibility.authority.best_hover.best_hover`; fixed rotors).
    """
    marginal_below_pct = check_marginal_below(marginal_below_pct)
    requirements = check_requirements(requirements)
    authority = authority or requirements is not None
    errors: list[tuple[str, str]] = []

    def attempt(step: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except USAGE_ERRORS:
            raise
        except Exception as exc:  # noqa: BLE001 - isolated: becomes the case's message
            errors.append((step, _describe(exc)))
            return None

    static = attempt("static hover", lambda: static_hover(vehicle, solver=solver))
    if static is None:
        static = analysis_error(vehicle, solver, errors[-1][1])
    tilt = summary = None
    if force_sets:
        from hoverkit.feasibility.authority.classes import force_set_summary

        hover_u = None
        if static.feasible and not vehicle.tiltable:
            hover_u = np.array([static.u[i] for i in vehicle.ids])
        summary = attempt("force sets", lambda: force_set_summary(vehicle, hover_u=hover_u))
        if summary is not None:
            tilt = summary.tiltable_hover
    if vehicle.tiltable and summary is None:  # no force sets (skipped or failed): A' alone
        from hoverkit.feasibility.tiltable.hover import tiltable_static_hover

        tilt = attempt("tiltable hover", lambda: tiltable_static_hover(vehicle))
    case = AuditCase(
        failed=tuple(sorted(vehicle.failed)),
        static=static,
        tiltable=tilt,
        force_sets=summary,
        through_tilt=bool(vehicle.tiltable),
    )
    if relaxed and case.answered and not case.hovers:
        from hoverkit.feasibility.relaxed.hover import relaxed_hover

        case = replace(case, relaxed=attempt("relaxed hover", lambda: relaxed_hover(vehicle)))
    if authority and case.hovers:
        found = attempt(
            "control authority",
            lambda: hover_authority(
                vehicle, case, intact=intact, marginal_below_pct=marginal_below_pct
            ),
        )
        case = replace(case, authority=found)
    if requirements is not None:
        if case.authority is not None:
            graded = with_required_accelerations(case.authority, requirements)
            case = replace(case, authority=graded)
        case = replace(case, grade=grade(case.authority, requirements, hovers=case.hovers))
        if best and case.grade.status == "ok" and not vehicle.tiltable:
            found = attempt("best hover", lambda: case_best_hover(vehicle, case, requirements))
            case = graded_at_best_hover(replace(case, best=found))
    return replace(case, errors=tuple(errors))


def graded_at_best_hover(case: AuditCase) -> AuditCase:
    """``case`` graded at its best hover when that was searched and does not coincide with the
    witness (beats it by more than ``BEST_HOVER_COINCIDE_RTOL``, the stated tie rule of
    :mod:`~hoverkit.feasibility.authority.best_hover`): ``grade`` becomes the best hover's,
    ``witness_grade`` keeps the witness's.  Otherwise ``case`` as it is (the witness's grade
    is the verdict)."""
    b = case.best
    if b is None or b.status != "ok" or b.coincides or b.grade is None:
        return case
    return replace(case, grade=b.grade, witness_grade=case.witness_requirements)


def case_best_hover(
    vehicle: Vehicle, case: AuditCase, requirements: FlightRequirements
) -> BestHover:
    """The hover of ``case`` (graded against ``requirements``) that best meets them, its
    static-hover witness the first candidate."""
    a = case.authority
    mine = set(vehicle.ids) == set(case.static.u or ())  # an image carries its first's static
    return best_hover(
        vehicle,
        requirements,
        witness_direction=a.direction,
        witness_constant_set=a.constant_set,
        witness_u=case.static.u if mine else None,
        witness_grade=case.witness_requirements,
    )


def graded_at_best_hovers(vehicle: Vehicle, result: AuditResult) -> AuditResult:
    """``result`` (graded at the witnesses, no best hover searched) graded at the best hovers
    where they can change the least binding margin: a sweep's rule (docs/design.md §3, "the
    best hover").

    The graded hovering failure cases are taken in order of witness margin (least first, then
    the audit's order) and each is searched (:func:`case_best_hover`, at the hover of its
    ``authority``: an image's mapped direction and held rotors) and graded at its best hover
    (:func:`graded_at_best_hover`) while its witness margin is below the least best-hover
    margin found so far; the others cannot lower it (a best hover's margin is at least its
    witness's).  So the least binding margin over the cases, its case, requirement and value,
    and whether every case meets the requirements are those of a search of every case; a case
    left unsearched keeps its witness's grade, a lower bound (the graded class and tolerance
    count it as its witness grades it).  The intact case is searched when its witness misses
    the requirements."""
    requirements = result.requirements
    if requirements is None or vehicle.tiltable:
        return result
    cases = list(result.cases)
    todo = [
        k
        for k, c in enumerate(cases)
        if c.hovers
        and c.grade is not None
        and c.grade.status == "ok"
        and c.authority is not None
        and c.best is None
    ]
    ranked = [k for k in todo if cases[k].failed] or todo  # the cases of the least margin
    intact = [k for k in todo if k not in ranked and not cases[k].meets_requirements]
    ranked.sort(key=lambda k: cases[k].grade.binding_relative_margin)
    least = math.inf
    for k in [*intact, *ranked]:
        case = cases[k]
        if k in ranked and case.grade.binding_relative_margin >= least:
            break
        try:
            found = case_best_hover(vehicle.without(case.failed), case, requirements)
        except USAGE_ERRORS:
            raise
        except Exception as exc:  # noqa: BLE001 - isolated: the witness's grade stands
            cases[k] = replace(case, errors=(*case.errors, ("best hover", _describe(exc))))
            continue
        cases[k] = graded_at_best_hover(replace(case, best=found))
        if k in ranked:
            least = min(least, cases[k].grade.binding_relative_margin)
    return replace(result, cases=tuple(cases))


def check_requirements(requirements: FlightRequirements | None) -> FlightRequirements | None:
    """``requirements`` when it requires something, ``None`` for none or an empty set;
    :class:`OptionError` for anything but a :class:`FlightRequirements`."""
    if requirements is None:
        return None
    if not isinstance(requirements, FlightRequirements):
        raise OptionError(
            f"requirements {requirements!r} must be a FlightRequirements (or None for none)"
        )
    return None if requirements.empty else requirements


def error_case(vehicle: Vehicle, failed: tuple[int, ...], step: str, message: str) -> AuditCase:
    """The row of a failure set whose analysis could not run at all (e.g. its worker process
    ended): status ``"solver_error"`` with ``message``."""
    failed_vehicle = vehicle.without(failed)
    return AuditCase(
        failed=tuple(sorted(failed)),
        static=analysis_error(failed_vehicle, "-", message),
        errors=((step, message),),
        through_tilt=bool(vehicle.tiltable),
    )


@dataclass(frozen=True, kw_only=True)
class AuditResult(Result):
    """Every case of an audit and its summary.

    Cases that could not be answered (``status`` ``solver_error`` / ``undetermined``) never count
    as "does not hover":

    - ``robustness`` is ``"undetermined"`` when the unanswered single failures could change
      the class (e.g. 3 of 6 hover, 3 unanswered: partially or fully robust);
    - ``tolerates_failures`` is the largest ``k`` such that every failure set of size ``<= k``
      was answered and hovers: exact when some set of size ``k + 1`` was answered and does not
      hover (or ``k = n - 1``), else a lower bound (``tolerates_failures_exact`` false): every
      audited set hovers (the true count may be higher: "tolerates >= k (checked up to K)"), or
      a set of size ``k + 1`` could not be answered;
    - ``worst_case`` is the worst *answered* case (``worst_case_exact`` false when an unanswered
      one could be worse): a case that does not hover statically ranks below every hover (one
      with no hover of any kind below one with a relaxed hover), and among hovers the one with
      the least control authority -- the radius of the largest ball of moments at its hover,
      :attr:`AuditCase.moment_authority_nm`, the moment available in every direction at once
      (the bound margin breaks ties); ``least_authority_case`` is that hover even when a case
      does not hover, and ``marginal_cases`` the hovers below ``marginal_below_pct`` % of the
      intact vehicle's authority;
    - ``counts()`` counts the unanswered cases apart.

    With flight ``requirements`` (:class:`~hoverkit.model.requirements.FlightRequirements`)
    ``robustness`` and ``tolerates_failures`` count a case only when it hovers statically
    **and** meets them (:attr:`AuditCase.flies`; a hover whose grade is unknown counts as
    unanswered), and today's static-only answers stay beside them as ``static_robustness``,
    ``static_tolerates_failures`` and ``static_tolerates_failures_exact`` (equal to the others
    without requirements); ``requirement_worst_case`` is the hovering failure case with the
    least relative margin to its binding requirement.

    An audit ``by_symmetry`` holds one case per orbit of failure sets: each case counts for
    every set in :attr:`AuditCase.answers_for` (in the class, the counts, the marginal and the
    unanswered sets), and ``worst_case`` is the first set of its orbit.

    An interrupted audit (:class:`AuditInterrupted`) keeps the cases it finished in ``cases``
    and lists the failure sets it did not run in ``not_run``; ``complete`` is false and every
    summary above counts a set not run as an unanswered case.

    ``status`` is ``"answered"`` (every case is) or ``"not_answered"``: a summary of the cases'
    statuses, not a status of one question.
    ``to_dict()`` is the JSON object of ``hoverkit audit`` (docs/design.md §8): the keys of
    :attr:`_dict_fields`, then the worst case, the counts and the unanswered cases.
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("answered", "not_answered")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "vehicle",
        "max_failures",
        "checked_up_to",
        "status",
        "cases",
        "robustness",
        "tolerates_failures",
        "tolerates_failures_exact",
        "static_robustness",
        "static_tolerates_failures",
        "static_tolerates_failures_exact",
        "requirements",
        "complete",
        "not_run",
    )

    vehicle: str
    max_failures: int
    cases: tuple[AuditCase, ...]
    rotors: int = 0
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT
    not_run: tuple[tuple[int, ...], ...] = ()
    rotor_ids: tuple[int, ...] = ()
    requirements: FlightRequirements | None = None

    def in_audit_order(self, sets) -> list[tuple[int, ...]]:
        """Failure ``sets`` in :func:`failure_sets` order (by size, then by the rotors' column
        positions, ``rotor_ids``): the order of the lists of a by-symmetry audit's sets."""
        position = {rid: k for k, rid in enumerate(self.rotor_ids)}
        return sorted(sets, key=lambda f: (len(f), sorted(position.get(i, i) for i in f)))

    @property
    def complete(self) -> bool:
        """Whether every failure set was run (false after an interruption: see ``not_run``)."""
        return not self.not_run

    def _not_run_of_size(self, size: int) -> int:
        return sum(len(failed) == size for failed in self.not_run)

    @property
    def status(self) -> str:
        """``"answered"`` when every case is, else ``"not_answered"`` (see :attr:`unanswered`)."""
        return "not_answered" if self.unanswered or self.not_run else "answered"

    @property
    def checked_up_to(self) -> int:
        """The largest failure set size audited (run or, after an interruption, due to run)."""
        return max((len(f) for f in (*(c.failed for c in self.cases), *self.not_run)), default=-1)

    @property
    def unanswered(self) -> tuple[AuditCase, ...]:
        """The cases whose row is not a complete answer (status not feasible/infeasible)."""
        return tuple(c for c in self.cases if not c.complete)

    def unanswered_sets(self) -> list[tuple[tuple[int, ...], AuditCase]]:
        """``(failure set, its case)`` of every set whose case is unanswered, in audit order."""
        of = {f: c for c in self.unanswered for f in c.answers_for}
        return [(f, of[f]) for f in self.in_audit_order(of)]

    @property
    def robustness(self) -> str | None:
        """Michieletto's class over single failures (``None`` if they were not audited;
        ``"undetermined"`` if unanswered single failures could change it), counting a case
        only when it also meets the flight requirements (:attr:`AuditCase.flies`)."""
        return self._robustness(graded=True)

    @property
    def static_robustness(self) -> str | None:
        """:attr:`robustness` by static hover alone (the requirements left out)."""
        return self._robustness(graded=False)

    def _robustness(self, *, graded: bool) -> str | None:
        singles = [c for c in self.cases if len(c.failed) == 1]
        total = sum(len(c.answers_for) for c in singles) + self._not_run_of_size(1)
        if not total:
            return None
        ok, known = _predicates(graded)
        hover = sum(len(c.answers_for) for c in singles if ok(c))
        unknown = sum(len(c.answers_for) for c in singles if not known(c))
        unknown += self._not_run_of_size(1)

        def cls(k: int) -> str:
            if k == total:
                return "fully robust"
            return "partially robust" if k else "fully vulnerable"

        low, high = cls(hover), cls(hover + unknown)
        return low if low == high else "undetermined"

    def _tolerance(self, *, graded: bool = True) -> tuple[int, bool]:
        ok, known = _predicates(graded)
        k = -1
        for size in range(0, self.checked_up_to + 1):
            cases = [c for c in self.cases if len(c.failed) == size]
            if not cases and not self._not_run_of_size(size):
                break
            if all(ok(c) and known(c) for c in cases) and not self._not_run_of_size(size):
                k = size
                continue
            # some set of this size does not provably hover: exact if one provably does not
            return k, any(known(c) and not ok(c) for c in cases)
        return k, bool(self.rotors) and k >= self.rotors - 1

    @property
    def tolerates_failures(self) -> int:
        """Largest ``k`` such that every failure set of size ``<= k`` hovers statically (and
        meets the flight requirements when there are some), as far as the audit tells (a lower
        bound unless :attr:`tolerates_failures_exact`)."""
        return self._tolerance()[0]

    @property
    def tolerates_failures_exact(self) -> bool:
        """Whether :attr:`tolerates_failures` is exact (a set of the next size provably does not
        hover, or misses the requirements) rather than a lower bound."""
        return self._tolerance()[1]

    @property
    def static_tolerates_failures(self) -> int:
        """:attr:`tolerates_failures` by static hover alone (the requirements left out)."""
        return self._tolerance(graded=False)[0]

    @property
    def static_tolerates_failures_exact(self) -> bool:
        """Whether :attr:`static_tolerates_failures` is exact."""
        return self._tolerance(graded=False)[1]

    @property
    def requirement_worst_case(self) -> AuditCase | None:
        """The hovering, graded failure case with the least relative margin to its binding
        requirement (the first in audit order of equals; ``None`` without requirements or
        without such a case)."""
        worst = None
        for case in self._failure_cases():
            g = case.grade
            if not case.hovers or g is None or g.binding_relative_margin is None:
                continue
            if worst is None or (
                g.binding_relative_margin < worst.grade.binding_relative_margin
                and not equal_to_round_off(
                    g.binding_relative_margin, worst.grade.binding_relative_margin, WORST_TIE_RTOL
                )
            ):
                worst = case
        return worst

    def missing_requirements(self) -> list[tuple[tuple[int, ...], AuditCase]]:
        """``(failure set, its case)`` of every set that hovers statically but misses the
        flight requirements, in audit order."""
        of = {
            f: c
            for c in self.cases
            if c.hovers and c.grade is not None and c.graded and not c.flies
            for f in c.answers_for
        }
        return [(f, of[f]) for f in self.in_audit_order(of)]

    @staticmethod
    def _worst_key(case: AuditCase):
        """No static hover first (no hover of any kind before a relaxed one), then the least
        moment authority, then the least bound margin (the ODL through A')."""
        a = case.moment_authority_nm
        m = case.static.bound_margin_n
        if case.tiltable is not None:  # no bound margin through A': the ODL breaks ties
            m = case.force_sets.odl_n if case.force_sets is not None else None
        return (
            case.hovers,
            case.verdict == "relaxed",
            -math.inf if a is None else a,
            -math.inf if m is None else m,
        )

    @classmethod
    def _worst_of(cls, cases: list[AuditCase]) -> AuditCase | None:
        """The first of ``cases`` (audit order) that no later one is worse than by
        :meth:`_worst_key`, the numbers compared to the solvers' accuracy
        (``equal_to_round_off`` at :data:`~hoverkit.numerics.tolerances.WORST_TIE_RTOL`): a tie
        keeps the earlier case, so the sets of a symmetry orbit give its first."""

        def worse(a: tuple, b: tuple) -> bool:
            for x, y in zip(a, b, strict=True):
                if isinstance(x, bool) or math.isinf(x) or math.isinf(y):
                    if x != y:
                        return x < y
                elif not equal_to_round_off(x, y, WORST_TIE_RTOL):
                    return x < y
            return False

        worst = None
        for case in cases:
            if worst is None or worse(cls._worst_key(case), cls._worst_key(worst)):
                worst = case
        return worst

    def _failure_cases(self) -> list[AuditCase]:
        """The cases with a failed rotor (the healthy vehicle when no failure was audited)."""
        return [c for c in self.cases if c.failed] or list(self.cases)

    @property
    def worst_case(self) -> AuditCase | None:
        """The worst answered failure case (see the class docstring: no hover before any hover,
        then the least moment authority); the healthy vehicle only when no failure was audited;
        ``None`` when no case was answered."""
        return self._worst_of([c for c in self._failure_cases() if c.answered])

    @property
    def least_authority_case(self) -> AuditCase | None:
        """The hovering failure case with the least moment authority (``None``: none hovers)."""
        return self._worst_of([c for c in self._failure_cases() if c.hovers])

    @property
    def marginal_cases(self) -> tuple[AuditCase, ...]:
        """The hovering cases whose moment authority is below ``marginal_below_pct`` % of the
        intact vehicle's (by symmetry, each stands for its :attr:`AuditCase.answers_for`)."""
        return tuple(c for c in self.cases if c.marginal)

    @property
    def worst_case_exact(self) -> bool:
        """Whether no unanswered case could be worse than :attr:`worst_case` (a case that does
        not hover is as bad as it gets)."""
        worst = self.worst_case
        failures = [c for c in self.cases if c.failed] or list(self.cases)
        if worst is None:
            return False
        return not worst.hovers or (all(c.answered for c in failures) and not self.not_run)

    def counts(self) -> dict[str, int]:
        """How many failure sets hover statically, only relaxed, not at all, or could not be
        told (``solver_error``, ``undetermined``): one verdict each.  ``incomplete`` counts
        the sets among the answered ones whose other analyses (force sets, authority) did not
        all answer; ``solver_error + undetermined + incomplete`` is the number of
        ``unanswered_cases``."""
        out = dict.fromkeys(VERDICTS, 0)
        out["incomplete"] = 0
        for case in self.cases:
            out[case.verdict] += len(case.answers_for)
            if case.verdict not in UNANSWERED_VERDICTS and not case.complete:
                out["incomplete"] += len(case.answers_for)
        return out

    def to_dict(self) -> dict[str, Any]:
        """The base's object, then ``worst_case`` (its failure set, whether it hovers, margin
        and reason; ``null`` when no case was answered), ``worst_case_exact``, ``counts`` and
        ``unanswered_cases`` (failure set, status and message of each)."""
        record = super().to_dict()
        if self.requirements is not None:
            record["requirements"] = self.requirements.to_dict()
        worst = self.requirement_worst_case
        summary = {
            "requirement_worst_case": None
            if worst is None
            else {"failed": worst.failed, **_grade_summary(worst.grade)},
            "missing_requirements_cases": [f for f, _ in self.missing_requirements()],
            "worst_case": _case_summary(self.worst_case),
            "worst_case_exact": self.worst_case_exact,
            "least_authority_case": _case_summary(self.least_authority_case),
            "marginal_below_pct": self.marginal_below_pct,
            "marginal_cases": self.in_audit_order(
                f for c in self.marginal_cases for f in c.answers_for
            ),
            "counts": self.counts(),
            "unanswered_cases": [
                {"failed": f, "status": c.status, "message": c.message}
                for f, c in self.unanswered_sets()
            ],
        }
        record |= jsonable(summary)
        return record


def _predicates(graded: bool) -> tuple[Callable[[AuditCase], bool], Callable[[AuditCase], bool]]:
    """``(counts, known)`` of a case for the class and the tolerance: hovers (and meets the
    requirements when ``graded``), and whether that is an answer."""
    if graded:
        return (lambda c: c.flies), (lambda c: c.graded)
    return (lambda c: c.hovers), (lambda c: c.answered)


def _grade_summary(g: RequirementGrade) -> dict[str, Any]:
    """The binding requirement of a grade: its name, value, required value and margins."""
    check = g.binding_check
    return {
        "meets_requirements": g.meets_requirements,
        "binding": g.binding,
        "value": None if check is None else check.value,
        "required": None if check is None else check.required,
        "unit": None if check is None else check.unit,
        "margin": None if check is None else check.margin,
        "relative_margin": None if check is None else check.relative_margin,
    }


def _case_summary(case: AuditCase | None) -> dict[str, Any] | None:
    """The summary object of a named case (worst, least authority) in the audit's JSON."""
    if case is None:
        return None
    a = case.authority
    return {
        "failed": case.failed,
        "feasible": case.hovers,
        "verdict": case.verdict,
        "moment_authority_nm": case.moment_authority_nm,
        "moment_authority_pct": None if a is None else a.moment_authority_pct,
        "weakest_axis": None if a is None else a.weakest_axis,
        "marginal": case.marginal,
        "bound_margin_n": case.static.bound_margin_n,
        "reason": case.static.reason,
    }


_PR_SET_PDEATHSIG = 1  # prctl(2) option: the signal a process gets when its parent ends
WORKER_STOP_TIMEOUT_S = 5.0  # how long an interrupted audit waits for its workers to end [s]
#: The start methods an audit's worker processes may use (``start_method`` of :func:`audit`).
START_METHODS = ("fork", "spawn")
#: The fewest cases (besides the healthy vehicle) worth a pool, by start method: with the
#: relaxed hover, without it (cheaper cases).  A forked pool costs ~0.1 s to start; a
#: spawned one some 6-8 s on two cores (each worker imports hoverkit and loads its compiled
#: kernels), which a long audit only repays.
POOL_MIN_CASES: dict[str, tuple[int, int]] = {"fork": (8, 32), "spawn": (256, 1024)}


def worker_context(start_method: str | None = None) -> BaseContext:
    """The multiprocessing context of an audit's worker processes.

    By default ``"fork"`` on Linux when this process runs no other Python thread: the workers
    inherit the imported modules and the loaded kernels, so a pool costs little.  Measured on
    ``hoverkit audit tilted-hexarotor --max-failures 2 --jobs 2`` (21 cases in the pool, two
    shared cores, in a process that had already run an audit): fork 0.5-0.7 s, forkserver
    (hoverkit preloaded in the server) about 4 s, spawn 6.5-8.5 s, one process 0.3-0.6 s --
    a forkserver or spawned worker loads the compiled kernels again.  Otherwise ``"spawn"``:
    with other Python threads running (forking them is unsafe: a lock one of them holds stays
    held in the child) and on macOS and Windows (fork is unsafe or missing); see
    :data:`POOL_MIN_CASES` for when such a pool is worth its start.  Not ``"forkserver"``: its
    workers hold the server's lifeline open, so the server and they outlive a killed parent.
    Every method gets the same answers: the workers receive the vehicle and the options as
    arguments, never through inherited state.
    """
    if start_method is None:
        if sys.platform.startswith("linux"):
            start_method = "fork" if threading.active_count() == 1 else "spawn"
        else:
            start_method = "spawn"
    if start_method not in START_METHODS:
        raise OptionError(
            f"start_method {start_method!r} must be one of {', '.join(START_METHODS)} (or None)"
        )
    if start_method not in multiprocessing.get_all_start_methods():
        raise OptionError(
            f"start_method {start_method!r} is not available on {sys.platform}; use 'spawn'"
        )
    return multiprocessing.get_context(start_method)


def _init_worker(parent: int | None = None) -> None:
    """A worker's set-up: its signals.

    A forked worker inherits the parent's handlers; it gets the defaults back for SIGTERM (so
    that terminating it ends it) and ignores SIGINT (Ctrl-C reaches the whole process group:
    the parent ends the workers itself, see :func:`_stop_workers`).  On Linux it also asks the
    kernel for SIGTERM when its parent process ends, however it ends (SIGKILL included), and
    ends at once if ``parent`` (the audit's process) is already gone.
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the parent's teardown still applies
            pass
    if parent is not None and os.getppid() != parent:  # the parent ended before the prctl
        os._exit(1)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End the pool's worker processes now (SIGTERM, then SIGKILL after
    :data:`WORKER_STOP_TIMEOUT_S`), dropping the chunks not started: the audit was interrupted
    (KeyboardInterrupt, a SIGTERM handler's exception, ...) and its partial results are not
    kept."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    deadline = time.monotonic() + WORKER_STOP_TIMEOUT_S
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(1.0)


@contextlib.contextmanager
def _sigint_held() -> Iterator[None]:
    """SIGINT blocked in this thread while the pool starts its workers: they start with it
    blocked (a signal mask is inherited through fork and exec), so a Ctrl-C to the process
    group while a spawned worker spends seconds on its imports, before :func:`_init_worker`,
    does not print its traceback; this process gets the signal when the block ends.  Windows
    has no signal masks (and no process-group Ctrl-C of this kind): nothing to do there."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _check_chunk(
    vehicle: Vehicle, options: dict[str, Any], sets: list[tuple[int, ...]]
) -> list[AuditCase]:
    """The cases of ``sets`` (a worker's task: everything it needs comes as arguments)."""
    out = []
    for failed in sets:
        try:
            out.append(check_case(vehicle.without(failed), **options))
        except Exception as exc:  # noqa: BLE001 - even bad input is one row here, not a dead pool
            out.append(error_case(vehicle, failed, "analysis", _describe(exc)))
    return out


def audit(
    vehicle: Vehicle,
    *,
    max_failures: int = 1,
    jobs: int | None = None,
    solver: str = "highs",
    relaxed: bool = True,
    force_sets: bool = True,
    progress: Callable[[int, int], None] | None = None,
    start_method: str | None = None,
    marginal_below_pct: float = DEFAULT_MARGINAL_BELOW_PCT,
    authority: bool = True,
    by_symmetry: bool = False,
    requirements: FlightRequirements | None = None,
    best: bool = True,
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
        :func:`hoverkit.feasibility.relaxed.hover.relaxed_hover`), so each case's verdict is
        ``static``, ``relaxed`` or ``none``.
    force_sets : bool
        Add each case's ODL, hover class, moment margin, CSH and LHI (and, for tiltable units,
        the static hover through A').
    progress : callable, optional
        ``progress(done, total)`` after each case (the CLI draws its bar with it).
    start_method : str, optional
        How worker processes start: ``"fork"`` or ``"spawn"`` (default: see
        :func:`worker_context`).  The answers do not depend on it.
    marginal_below_pct : float
        A hovering case whose moment authority is below this share [%] of the intact
        vehicle's is marginal (:attr:`AuditCase.marginal`).
    authority : bool
        Compute each hovering case's control authority (see :func:`check_case`).
    by_symmetry : bool
        Analyse one failure set per orbit of the vehicle's rotor symmetries
        (:func:`~hoverkit.model.symmetry.rotor_symmetries`) and let it answer for the others
        (:attr:`AuditCase.symmetric_images`) where its answers are certainly theirs (see
        :func:`answers_its_orbit`; the other orbits are analysed set by set): the same
        verdicts, bound margins and moment authorities; the per-axis authority and the witness
        of an image are not computed.  Only without ``relaxed`` and ``force_sets`` (a spinning
        hover and the force-set summary read more than the allocation matrices and bounds);
        with either, every set is analysed.  For summaries (a sweep row, min-thrust): a per-case
        report or comparison wants every set.  With ``requirements`` that are not
        rotation-invariant (per-axis accelerations, the hover tilt:
        :attr:`~hoverkit.model.requirements.FlightRequirements.rotation_invariant`) every set
        is analysed too: ``Q`` mixes the body axes, so an image's grade is computed, never
        copied.
    requirements : FlightRequirements, optional
        Grade every case against these (:attr:`AuditCase.grade`); the robustness class and
        the tolerance then count only the cases that meet them (:class:`AuditResult`).
    best : bool
        With requirements, also find each case's hover that best meets them
        (:attr:`AuditCase.best_hover`).

    Returns
    -------
    AuditResult
        One case per failure set (per orbit ``by_symmetry``), in :func:`failure_sets` order;
        a case whose analysis raised is a ``solver_error`` row with its message, never an
        exception (bad options still raise :class:`~hoverkit.alloc.OptionError`).
    """
    _check_counts(max_failures, jobs)
    marginal_below_pct = check_marginal_below(marginal_below_pct)
    requirements = check_requirements(requirements)
    authority = authority or requirements is not None
    context = worker_context(start_method)  # a bad start method raises before any work
    sets = list(failure_sets(vehicle, max_failures))
    order = {f: k for k, f in enumerate(sets)}  # the failure_sets order
    images: dict[tuple[int, ...], tuple[tuple[int, ...], ...]] = {}
    invariant = requirements is None or requirements.rotation_invariant
    if by_symmetry and not relaxed and not force_sets and invariant:
        images = dict(failure_orbits(sets, rotor_symmetries(vehicle)))
        sets = list(images)
    options: dict[str, Any] = {
        "solver": solver,
        "relaxed": relaxed,
        "force_sets": force_sets,
        "marginal_below_pct": marginal_below_pct,
        "authority": authority,
        "requirements": requirements,
        "best": best,
    }
    jobs = jobs or os.cpu_count() or 1
    total = len(sets)
    # the healthy vehicle first, in this process: it also loads the compiled kernels that
    # forked workers then inherit (bad options raise here, before any pool starts); its
    # control authority is the reference of every other case's
    finished: dict[int, AuditCase] = {}  # index in ``sets`` -> its case, as they finish

    def result() -> AuditResult:
        not_run = [f for k, f in enumerate(sets) if k not in finished]
        if images:  # a set not run leaves its images not run
            not_run = sorted((g for f in not_run for g in (f, *images[f])), key=order.get)

        def case(k: int) -> AuditCase:
            shared = images.get(sets[k])
            if not shared:
                return finished[k]
            return replace(finished[k], symmetric_images=tuple(tuple(sorted(f)) for f in shared))

        return AuditResult(
            vehicle=vehicle.name,
            max_failures=max_failures,
            cases=tuple(case(k) for k in sorted(finished, key=lambda k: order[sets[k]])),
            rotors=vehicle.n,
            marginal_below_pct=marginal_below_pct,
            not_run=tuple(not_run),
            rotor_ids=vehicle.ids,
            requirements=requirements,
        )

    try:
        finished[0] = check_case(vehicle.without(sets[0]), **options)
        options["intact"] = finished[0].authority
        if progress:
            progress(1, total)
        _other_cases(vehicle, options, sets, finished, context, jobs, progress)
        if images:  # the orbits whose first set cannot answer for them: every set on its own
            for k in sorted(finished):
                first = sets[k]
                if images[first] and not answers_its_orbit(
                    vehicle.without(first), finished[k], authority
                ):
                    sets.extend(images[first])
                    images[first] = ()
            images.update((f, ()) for f in sets if f not in images)
            _other_cases(vehicle, options, sets, finished, context, jobs, progress)
    except KeyboardInterrupt:
        raise AuditInterrupted(result()) from None
    return result()


class AuditInterrupted(KeyboardInterrupt):
    """SIGINT (Ctrl-C) during :func:`audit`: the workers are ended and ``partial`` holds the
    cases that finished (:attr:`AuditResult.complete` false, the rest in ``not_run``).  A
    ``KeyboardInterrupt``, so that a caller that does not look for it still stops."""

    def __init__(self, partial: AuditResult) -> None:
        super().__init__(f"audit interrupted after {len(partial.cases)} cases")
        self.partial = partial


def _other_cases(vehicle, options, sets, finished, context, jobs, progress) -> None:
    """The cases of the ``sets`` not yet in ``finished`` into it: in this process when one job
    is asked for or too few cases are left to pay a pool's start-up (:data:`POOL_MIN_CASES`),
    else in a pool."""
    todo = [k for k in range(len(sets)) if k not in finished]
    if jobs == 1 or len(todo) < POOL_MIN_CASES[context.get_start_method()][not options["relaxed"]]:
        for k in todo:
            finished[k] = check_case(vehicle.without(sets[k]), **options)
            if progress:
                progress(len(finished), len(sets))
        return
    _audit_in_pool(vehicle, options, sets, finished, context=context, jobs=jobs, progress=progress)


def answers_its_orbit(vehicle: Vehicle, case: AuditCase, authority: bool) -> bool:
    """Whether ``case`` (of ``vehicle``, already without its failed rotors) answers for the
    other sets of its orbit (docs/design.md §4 step 8): when it is complete and does not hover
    (its verdict and margins are optimal values, every image's), or hovers and either no
    control authority is asked for or its witness is the only one of its kind -- no other
    constant set ties its margin, and the witness is pinned
    (:func:`~hoverkit.feasibility.static.verdict.witness_is_pinned`: its margin below the
    box's last one, its held rotors unable to slide).  The authority is taken at the witness,
    so a witness that is one choice of several (the lowest ids, the first vertex the walk
    reaches, a point of a segment) would carry its choice to sets whose own analysis makes
    another.  An unanswered case, or such a hover, leaves every set of its orbit to its own
    analysis."""
    if not case.complete:
        return False
    if not case.hovers or not authority:
        return True
    if "tied_constant_sets" in case.static.evidence:
        return False
    return witness_is_pinned(vehicle, case.static)


def _check_counts(max_failures: int, jobs: int | None) -> None:
    """:class:`~hoverkit.alloc.OptionError` unless ``max_failures >= 0`` and ``jobs`` (if
    given) ``>= 1`` are integers."""
    count("max_failures", max_failures, low=0)
    if jobs is not None:
        count("jobs", jobs, low=1)


def _audit_in_pool(
    vehicle: Vehicle,
    options: dict[str, Any],
    sets: list[tuple[int, ...]],
    finished: dict[int, AuditCase],
    *,
    context: BaseContext,
    jobs: int,
    progress: Callable[[int, int], None] | None,
) -> None:
    """The cases of the ``sets`` not yet in ``finished`` (index -> case), computed in ``jobs``
    worker processes of ``context`` and put into ``finished`` chunk by chunk as they complete.
    A chunk whose worker fails (the process ended, a result that does not pickle) becomes
    ``solver_error`` rows; an interruption (SIGINT, a SIGTERM handler's exception) ends the
    workers and propagates, ``finished`` holding what completed."""
    todo = [k for k in range(len(sets)) if k not in finished]
    size = max(1, len(todo) // (jobs * 4))
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    with ProcessPoolExecutor(
        max_workers=jobs, mp_context=context, initializer=_init_worker, initargs=(os.getpid(),)
    ) as pool:
        try:
            with _sigint_held():  # the workers start during the first submits
                futures = {
                    pool.submit(_check_chunk, vehicle, options, [sets[i] for i in chunk]): chunk
                    for chunk in chunks
                }
            for future in as_completed(futures):
                chunk = futures[future]
                try:
                    cases = future.result()
                except Exception as exc:  # noqa: BLE001 - a broken worker: rows, not a crash
                    message = f"the worker process failed ({_describe(exc)})"
                    cases = [error_case(vehicle, sets[i], "analysis", message) for i in chunk]
                finished.update(zip(chunk, cases, strict=True))
                if progress:
                    progress(len(finished), len(sets))
        except BaseException:  # interrupted (SIGINT, SIGTERM handler, ...): end the workers
            _stop_workers(pool)
            raise
