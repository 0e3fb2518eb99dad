"""One design's audit as one row of the sweep's table (docs/design.md §4, the audit).

The columns after the design number and the axis keys, in order, are :data:`COLUMNS` with the
pyarrow type of each; a row is a plain dict so that it pickles cheaply between processes and
writes straight into Parquet and CSV.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

from hoverkit.errors import VehicleFileError
from hoverkit.feasibility.audit import (
    AuditCase,
    AuditResult,
    audit,
    check_requirements,
    failed_label,
    failure_sets,
    graded_at_best_hovers,
)
from hoverkit.feasibility.authority.grading import grade, with_required_accelerations
from hoverkit.feasibility.authority.moment_set import (
    control_authority,
    held_moment_set,
    mapped_authority,
)
from hoverkit.feasibility.vocabulary import VERDICTS
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.symmetry import rotor_symmetries
from hoverkit.model.vehicle import Vehicle
from hoverkit.study.vocabulary import ROW_STATUSES

#: column -> (pyarrow type name, meaning with unit); after ``design`` and the axis columns
COLUMNS: dict[str, tuple[str, str]] = {
    "status": ("string", "one of " + ", ".join(ROW_STATUSES)),
    "error": ("string", "why the design has no answer (empty when answered)"),
    "robustness": (
        "string",
        "Michieletto's class over single failures, a case counted when it hovers statically "
        "and meets the flight requirements (at its best hover where searched; a case whose "
        "witness misses them and that cannot change worst_requirement_margin is not searched "
        "and counts as missing them: a lower bound)",
    ),
    "tolerates_failures": (
        "int64",
        "largest k: every set of <= k failed rotors hovers and meets the requirements "
        "(graded as robustness is)",
    ),
    "tolerates_failures_exact": (
        "bool_",
        "false: tolerates_failures is a lower bound (sets not audited, or a set of <= k + 1 "
        "rotors not searched for its best hover)",
    ),
    "meets_requirements": (
        "bool_",
        "every audited case (intact and each failure set) hovers statically and meets the "
        "flight requirements at its best hover (empty: static hover alone, or a case not "
        "graded)",
    ),
    "worst_requirement_margin": (
        "float64",
        "least relative margin to the binding requirement over the failure cases, each at its "
        "best hover (the largest over its static hovers), (value - required) / required "
        "(required - value for the tilt limit) [-]; < 0: missed (empty: no requirements, or "
        "some failure case does not hover statically)",
    ),
    "binding_requirement": ("string", "the requirement of that margin, e.g. 'pitch+_accel'"),
    "binding_requirement_case": ("string", "failed rotor ids of the case it binds in"),
    "binding_requirement_value": (
        "float64",
        "its value there, in the requirement's unit (rad/s^2, fraction of the weight, deg, N m)",
    ),
    "static_robustness": ("string", "robustness by static hover alone (requirements left out)"),
    "static_tolerates_failures": ("int64", "tolerates_failures by static hover alone"),
    "worst_case": ("string", "failed rotor ids of the worst case, e.g. '3' or '1,4'"),
    "worst_case_verdict": ("string", "static, relaxed, none, solver_error or undetermined"),
    "worst_bound_margin_n": ("float64", "least bound margin over the failure cases [N]"),
    "worst_moment_authority_nm": ("float64", "least moment authority of a hovering case [N m]"),
    "worst_moment_authority_pct": ("float64", "the same, % of the intact vehicle's"),
    "worst_authority_weakest_axis": (
        "string",
        "that case's weakest signed axis (least margin to its required acceleration, else the "
        "least acceleration), e.g. 'pitch+'",
    ),
    "worst_authority_weakest_axis_rad_s2": ("float64", "its angular acceleration [rad/s^2]"),
    "intact_moment_authority_nm": ("float64", "the intact vehicle's moment authority [N m]"),
    "odl_n": ("float64", "the intact vehicle's omnidirectional lift [N] (force sets only)"),
    "thrust_to_weight": ("float64", "the intact vehicle's largest thrust within H / m g [-]"),
    "rated_thrust_to_weight": ("float64", "sum of the rotors' maximum thrusts / m g [-]"),
    **{f"cases_{v}": ("int64", f"cases whose verdict is {v}") for v in VERDICTS},
    "marginal_cases": ("int64", "hovering cases below the marginal share of the authority"),
    "max_thrust_n": ("float64", "the largest rotor upper thrust bound [N]"),
    "hover_power_w": (
        "float64",
        "mechanical power of the intact vehicle at its reported hover, sum c_i u_i w_i with "
        "w_i = sqrt(u_i / k_f) [W] (Mueller & D'Andrea eq. 7; empty without k_f)",
    ),
}


def rated_thrust_to_weight(vehicle: Vehicle) -> float:
    """Sum of the rotors' maximum thrusts over the weight ``m g`` [-]."""
    return float(sum(r.thrust[1] for r in vehicle.rotors) / vehicle.weight)


def hover_power_w(vehicle: Vehicle, thrusts: dict[int, float] | None) -> float | None:
    """Mechanical power [W] of the rotors at ``thrusts`` [N] (by rotor id): ``sum_i c_i u_i
    w_i``, the drag moment ``c_i u_i`` [N m] times the rotor speed ``w_i = sqrt(u_i / k_f,i)``
    [rad/s] (Mueller & D'Andrea eq. 7); ``None`` when a rotor has no ``k_f`` or a thrust is
    negative (a reversible rotor pushing down: not this model's)."""
    if thrusts is None:
        return None
    total = 0.0
    for rotor in vehicle.rotors:
        u = thrusts.get(rotor.id, 0.0)
        if rotor.k_f is None or u < 0:
            return None
        total += abs(rotor.drag_to_thrust) * u * math.sqrt(u / rotor.k_f)
    return float(total)


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def audit_row(result: AuditResult, vehicle: Vehicle) -> dict[str, Any]:
    """The summary columns (:data:`COLUMNS`) of ``result``, the audit of ``vehicle``."""
    failures = [c for c in result.cases if c.failed] or list(result.cases)
    intact = next((c for c in result.cases if not c.failed), None)
    margins = [c.static.bound_margin_n for c in failures if c.static.bound_margin_n is not None]
    worst, least = result.worst_case, result.least_authority_case
    authority = None if least is None else least.authority
    counts = result.counts()
    return {
        **_requirement_columns(result),
        "status": result.status,
        "error": "; ".join(f"{failed_label(f)}: {c.message}" for f, c in result.unanswered_sets()),
        "robustness": result.robustness,
        "tolerates_failures": result.tolerates_failures,
        "tolerates_failures_exact": _tolerance_exact(result),
        "worst_case": None if worst is None else failed_label(worst.failed),
        "worst_case_verdict": None if worst is None else worst.verdict,
        "worst_bound_margin_n": _finite(min(margins)) if margins else None,
        "worst_moment_authority_nm": None if authority is None else authority.moment_authority_nm,
        "worst_moment_authority_pct": None if authority is None else authority.moment_authority_pct,
        "worst_authority_weakest_axis": None if authority is None else authority.weakest_axis,
        "worst_authority_weakest_axis_rad_s2": None
        if authority is None
        else authority.weakest_axis_rad_s2,
        "intact_moment_authority_nm": None if intact is None else intact.moment_authority_nm,
        "odl_n": None if intact is None or intact.force_sets is None else intact.force_sets.odl_n,
        "thrust_to_weight": None if intact is None else _finite(intact.thrust_to_weight),
        "rated_thrust_to_weight": rated_thrust_to_weight(vehicle),
        **{f"cases_{v}": counts[v] for v in VERDICTS},
        "marginal_cases": sum(len(c.answers_for) for c in result.marginal_cases),
        "max_thrust_n": float(max((r.thrust[1] for r in vehicle.rotors), default=0.0)),
        "hover_power_w": None
        if intact is None or not intact.hovers or intact.tiltable is not None
        else hover_power_w(vehicle, intact.static.u),
    }


def _unsearched(c: AuditCase) -> bool:
    """Whether a hovering case misses the requirements at its witness and was not searched
    for its best hover (a sweep's rule: its grade is then a lower bound)."""
    return (
        c.hovers
        and c.grade is not None
        and c.grade.status == "ok"
        and not c.grade.meets_requirements
        and c.best is None
        and not c.through_tilt
    )


def _tolerance_exact(result: AuditResult) -> bool:
    """The audit's ``tolerates_failures_exact``, unless every set of ``k + 1`` rotors that
    stops the count at ``k`` misses the requirements at a witness that was not searched (its
    best hover might meet them: ``k`` is then a lower bound)."""
    if not result.tolerates_failures_exact:
        return False
    k = result.tolerates_failures
    stops = [c for c in result.cases if len(c.failed) == k + 1 and c.graded and not c.flies]
    return not stops or any(not _unsearched(c) for c in stops)


def _requirement_columns(result: AuditResult) -> dict[str, Any]:
    """``meets_requirements``, the worst requirement margin, the binding requirement, its case
    and value, and the static-only class and tolerance (see :data:`COLUMNS`)."""
    out: dict[str, Any] = {
        "static_robustness": result.static_robustness,
        "static_tolerates_failures": result.static_tolerates_failures,
        "meets_requirements": None,
        "worst_requirement_margin": None,
        "binding_requirement": None,
        "binding_requirement_case": None,
        "binding_requirement_value": None,
    }
    if result.requirements is None:
        return out
    cases = list(result.cases)
    if all(c.graded for c in cases) and not result.not_run:
        out["meets_requirements"] = all(c.flies for c in cases)
    failures = [c for c in cases if c.failed] or cases
    worst = result.requirement_worst_case
    if worst is None or not all(c.hovers for c in failures):
        return out
    check = worst.grade.binding_check
    out.update(
        worst_requirement_margin=_finite(check.relative_margin),
        binding_requirement=check.name,
        binding_requirement_case=failed_label(worst.failed),
        binding_requirement_value=_finite(check.value),
    )
    return out


def graded_by_symmetry(
    vehicle: Vehicle, result: AuditResult, requirements: FlightRequirements
) -> AuditResult:
    """``result`` (an audit by symmetry, ungraded) with every failure set graded against
    ``requirements`` that are not rotation-invariant, each set on its own.

    An orbit's first set answers for its images (:func:`~hoverkit.feasibility.audit
    .answers_its_orbit`: its witness is pinned, so an image's own analysis finds the image of
    the witness), so an image ``pi(C)`` has the first's verdict and bound margin, and its hover
    is the image of the first's: direction ``Q d``, the held rotors ``pi(j)`` at the same
    thrusts (:mod:`hoverkit.model.symmetry`), its moment set ``det(Q) Q M``.  Its per-axis
    moments and accelerations, which ``Q`` mixes, are that set's own reaches along the body
    axes and ``I e_k`` (:func:`~hoverkit.feasibility.authority.moment_set.mapped_authority`:
    the reaches of the first's ``M`` along the mapped directions, one polytope per orbit),
    never copied; the radius and the headroom are the first's.  Then every case is graded as
    :func:`~hoverkit.feasibility.audit.check_case` grades."""
    symmetries = rotor_symmetries(vehicle)
    intact = next((c.authority for c in result.cases if not c.failed), None)
    cases = []
    for case in result.cases:
        cases.append(_graded(case, requirements, symmetric_images=()))
        cases.extend(
            graded_images(
                vehicle,
                case,
                symmetries,
                requirements,
                intact=intact,
                marginal_below_pct=result.marginal_below_pct,
            )
        )
    order = {f: k for k, f in enumerate(failure_sets(vehicle, result.max_failures))}
    cases.sort(key=lambda c: order[c.failed])
    return replace(result, cases=tuple(cases), requirements=requirements)


def graded_images(
    vehicle: Vehicle,
    case: AuditCase,
    symmetries,
    requirements: FlightRequirements,
    *,
    intact=None,
    marginal_below_pct: float | None = None,
) -> Iterator[AuditCase]:
    """Each image ``pi(C)`` in ``case.symmetric_images`` (``case`` an orbit's first set, which
    answers for its orbit, of ``vehicle`` with every rotor) as a case of its own, graded
    against ``requirements`` (see :func:`graded_by_symmetry`): the first's verdict and bound
    margin, the control authority ``(pi, Q)`` carries the first's onto (its per-axis moments
    and accelerations the reaches of the first's moment set along the mapped directions, one
    polytope for the orbit).  ``symmetries``: the vehicle's
    (:func:`~hoverkit.model.symmetry.rotor_symmetries`); ``intact`` and
    ``marginal_below_pct`` as for :func:`~hoverkit.feasibility.audit.check_case` (used only
    where the first's moment set is not at hand)."""
    a = case.authority
    moments = first = None
    if case.symmetric_images and a is not None and a.status == "ok":
        first = vehicle.without(case.failed)
        moments = held_moment_set(first, a.direction, a.constant_set)
    extra = {} if marginal_below_pct is None else {"marginal_below_pct": marginal_below_pct}
    for image in case.symmetric_images:  # each image a case of its own
        own: dict = {"failed": image, "symmetric_images": ()}
        if a is not None:
            sym = next(
                s for s in symmetries if tuple(sorted(s.image[i] for i in case.failed)) == image
            )
            if moments is not None:  # the first's moment set, carried by (pi, Q); the inertia
                # of the accelerations is every set's of the orbit (a failure leaves it)
                own["authority"] = mapped_authority(a, moments, sym.image, sym.axes, first)
            else:
                own["authority"] = control_authority(
                    vehicle.without(image),
                    sym.axes @ a.direction,
                    constant_set={sym.image[i]: t for i, t in a.constant_set.items()},
                    intact=intact,
                    **extra,
                )
        yield _graded(case, requirements, **own)


def _graded(case: AuditCase, requirements: FlightRequirements, **changes) -> AuditCase:
    """``case`` with ``changes`` (fields of :class:`AuditCase`) graded against
    ``requirements`` (as :func:`~hoverkit.feasibility.audit.check_case` grades: the required
    accelerations decide the weakest axis)."""
    authority = changes.pop("authority", case.authority)
    if authority is not None:
        authority = with_required_accelerations(authority, requirements)
    return replace(
        case,
        **changes,
        authority=authority,
        grade=grade(authority, requirements, hovers=case.hovers),
    )


def empty_row(status: str, error: str) -> dict[str, Any]:
    """The row of a design with no audit: every summary column empty."""
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(status=status, error=error)
    return row


def design_row(
    build: Any,
    *,
    max_failures: int,
    force_sets: bool,
    relaxed: bool,
    authority: bool = True,
    by_symmetry: bool = True,
    requirements: FlightRequirements | None = None,
) -> dict[str, Any]:
    """The summary columns of one design: ``build()`` makes its vehicle (a
    :class:`VehicleFileError` there makes the row ``invalid_input``), then the audit in this
    process (``jobs=1``; without ``authority`` the authority columns stay empty), one failure
    set per orbit of the design's rotor symmetries where that set answers for its orbit,
    unless ``by_symmetry`` is false: every column is a count, a class or a least value over the
    failure sets (docs/design.md §4 step 8, §10).  With ``requirements`` every case is graded
    against them (the class and the tolerance count a case that meets them)."""
    try:
        vehicle = build()
    except VehicleFileError as exc:
        return empty_row("invalid_input", str(exc))
    try:
        requirements = check_requirements(requirements)
        per_image = (
            by_symmetry
            and authority
            and requirements is not None
            and not requirements.rotation_invariant
            and not relaxed
            and not force_sets
        )
        result = audit(
            vehicle,
            max_failures=max_failures,
            jobs=1,
            relaxed=relaxed,
            force_sets=force_sets,
            authority=authority,
            by_symmetry=by_symmetry,
            requirements=None if per_image else requirements,
            best=False,  # searched below, where it can change a column
        )
        if per_image:
            result = graded_by_symmetry(vehicle, result, requirements)
        result = graded_at_best_hovers(vehicle, result)
        return audit_row(result, vehicle)
    except Exception as exc:  # noqa: BLE001 - one design's failure is its row, not the sweep's
        return empty_row("solver_error", f"{exc.__class__.__name__}: {exc}")
