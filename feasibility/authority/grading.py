"""A hover graded against flight requirements: each requirement's value, margin and the one
that binds.

The requirements (:class:`~hoverkit.model.requirements.FlightRequirements`) are read off the
control authority at one hover of the case (:class:`~.moment_set.ControlAuthority`: its
direction and constant set), the largest-bound-margin witness of the static hover or the best
hover (:mod:`.best_hover`; :attr:`RequirementGrade.hover` says which).  A case's verdict is
graded at its best hover when that was searched (docs/design.md §3, "the best hover"):

- ``roll±``, ``pitch±``, ``yaw±`` acceleration: :attr:`ControlAuthority.axis_rad_s2`,
  ``max {t >= 0 : ±t I e_k ∈ M}`` [rad/s²] (``I α = M`` at ``ω = 0``), at least the required;
- thrust headroom: ``thrust_above_n / m g`` (collective thrust above the weight along the hover
  direction at zero moment, a fraction of the weight), at least the required;
- hover tilt: the angle of the hover direction from body z [deg], at most the required;
- disturbance moment: the moment authority (inscribed-ball radius) [N m], at least the required.

Each check's margin is ``value - required`` (``required - value`` for the tilt: positive means
met) and its relative margin that over the required value; the **binding** requirement is the
one with the least relative margin (the first on ties).  A case that does not hover meets no
requirement.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, ClassVar

from hoverkit.model.requirements import FlightRequirements
from hoverkit.numerics.linalg import equal_to_round_off
from hoverkit.numerics.tolerances import WORST_TIE_RTOL
from hoverkit.results import Result, jsonable

from .moment_set import SIGNED_AXES, ControlAuthority

#: The unit and the phrase of each check, by its name.
CHECK_UNITS = {
    **{f"{axis}_accel": "rad/s^2" for axis in SIGNED_AXES},
    "thrust_headroom": "fraction of the weight",
    "hover_tilt": "deg",
    "disturbance_moment": "N m",
}


@dataclass(frozen=True, kw_only=True)
class RequirementCheck(Result):
    """One requirement at one hover.

    Attributes
    ----------
    name : str
        ``"roll+_accel"`` ... ``"yaw-_accel"``, ``"thrust_headroom"``, ``"hover_tilt"`` or
        ``"disturbance_moment"``.
    value, required : float
        What the hover has and what is required (units: :attr:`unit`).
    at_most : bool
        True when the value must not exceed the required (the tilt), else it must reach it.
    unit : str
        The unit of both.
    hover : str
        Where it was read: ``"witness"`` (the largest-bound-margin hover) or ``"best_hover"``.
    """

    name: str
    value: float
    required: float
    at_most: bool
    unit: str
    hover: str = "witness"

    _dict_fields: ClassVar[tuple[str, ...]] = (
        "value",
        "required",
        "unit",
        "margin",
        "relative_margin",
        "met",
    )

    @property
    def margin(self) -> float:
        """``value - required`` (``required - value`` for an upper limit): >= 0 when met."""
        return self.required - self.value if self.at_most else self.value - self.required

    @property
    def relative_margin(self) -> float:
        """:attr:`margin` over the required value (the required values are > 0)."""
        return self.margin / self.required

    @property
    def met(self) -> bool:
        """Whether the requirement holds (a value equal to the required one to round-off
        does)."""
        return self.margin >= 0 or equal_to_round_off(self.value, self.required)

    def phrase(self) -> str:
        """``roll- acceleration 1.72 rad/s² < 4 rad/s² required``."""
        label = {
            "thrust_headroom": "thrust headroom",
            "hover_tilt": "hover tilt",
            "disturbance_moment": "moment authority",
        }.get(self.name, self.name.replace("_accel", " acceleration"))
        if self.name == "thrust_headroom":
            value, required, unit = 100 * self.value, 100 * self.required, " % of the weight"
        else:
            value, required = self.value, self.required
            unit = {"rad/s^2": " rad/s²", "deg": "°", "N m": " N m"}[self.unit]
        if self.at_most:
            relation = "≤" if self.met else ">"
            where = (
                " at the largest-margin hover (see the best hover)"
                if not self.met and self.hover == "witness"
                else ""
            )
            return f"{label} {value:.3g}{unit} {relation} {required:g}{unit} allowed{where}"
        relation = "≥" if self.met else "<"
        return f"{label} {value:.3g}{unit} {relation} {required:g}{unit} required"


@dataclass(frozen=True, kw_only=True)
class RequirementGrade(Result):
    """A case graded against its flight requirements.

    Attributes
    ----------
    status : str
        ``"ok"`` (graded), ``"not_applicable"`` (the case does not hover statically: nothing
        to grade, and it meets no requirement) or ``"undetermined"`` (it hovers but its control
        authority is unknown: an analysis raised).
    requirements : FlightRequirements
        What was required.
    checks : tuple of RequirementCheck
        One per requirement and sign, in :data:`CHECK_UNITS` order.
    hover : str
        The hover graded: ``"witness"`` (the static hover's largest-bound-margin witness) or
        ``"best_hover"`` (the hover that best meets the requirements, where it beats the
        witness: :mod:`.best_hover`).
    """

    status: str
    requirements: FlightRequirements
    checks: tuple[RequirementCheck, ...] = ()
    hover: str = "witness"

    STATUSES: ClassVar[tuple[str, ...]] = ("ok", "not_applicable", "undetermined")
    HOVERS: ClassVar[tuple[str, ...]] = ("witness", "best_hover")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "status",
        "hover",
        "meets_requirements",
        "binding",
        "binding_relative_margin",
        "checks",
        "source",
    )

    @property
    def meets_requirements(self) -> bool:
        """Whether the case hovers and meets every requirement."""
        return self.status == "ok" and all(c.met for c in self.checks)

    @cached_property
    def binding_check(self) -> RequirementCheck | None:
        """The check with the least relative margin (the first of those equal to it to the
        solvers' accuracy, ``WORST_TIE_RTOL``: the two signs of a symmetric axis); taken once
        (a grade is immutable)."""
        return least_margin(self.checks)

    @property
    def binding(self) -> str | None:
        """The name of :attr:`binding_check` (``None`` without checks)."""
        check = self.binding_check
        return None if check is None else check.name

    @property
    def binding_relative_margin(self) -> float | None:
        """The relative margin of the binding requirement (``None`` without checks)."""
        check = self.binding_check
        return None if check is None else check.relative_margin

    @property
    def missed(self) -> tuple[RequirementCheck, ...]:
        """The checks not met, least relative margin first (the binding one first)."""
        missed = [c for c in self.checks if not c.met]
        first = least_margin(missed)
        rest = sorted((c for c in missed if c is not first), key=_relative)
        return tuple([first, *rest] if first is not None else rest)

    @property
    def source(self) -> str:
        """Where the requirements come from."""
        return self.requirements.source

    def to_dict(self) -> dict[str, Any]:
        """The base's object with the checks as ``{name: check}``."""
        record = super().to_dict()
        record["checks"] = {c.name: jsonable(c.to_dict()) for c in self.checks}
        return record


def _relative(check: RequirementCheck) -> float:
    return check.relative_margin


def least_margin(checks) -> RequirementCheck | None:
    """The first of ``checks`` whose relative margin is the least, to the solvers' accuracy
    (``equal_to_round_off`` at ``WORST_TIE_RTOL``)."""
    checks = list(checks)
    if not checks:
        return None
    least = min(c.relative_margin for c in checks)
    return next(c for c in checks if equal_to_round_off(c.relative_margin, least, WORST_TIE_RTOL))


def grade(
    authority: ControlAuthority | None,
    requirements: FlightRequirements,
    *,
    hovers: bool,
    hover: str = "witness",
) -> RequirementGrade:
    """Grade the hover whose control authority is ``authority`` against ``requirements``
    (``hovers``: whether the case hovers statically; without a hover nothing is graded;
    ``hover``: which hover that is, ``"witness"`` or ``"best_hover"``)."""
    if not hovers:
        return RequirementGrade(status="not_applicable", requirements=requirements)
    if authority is None:
        return RequirementGrade(status="undetermined", requirements=requirements)
    checks: list[RequirementCheck] = []
    accel = authority.axis_rad_s2
    required = requirements.accel_rad_s2
    for axis in SIGNED_AXES:
        need = required[axis[:-1]]
        if need is None:
            continue
        if accel is None:  # no inertia: the acceleration is unknown
            return RequirementGrade(status="undetermined", requirements=requirements)
        value = accel.get(axis, 0.0) if authority.status == "ok" else 0.0
        checks.append(_check(f"{axis}_accel", value, need, hover))
    weight = authority.weight_n
    if requirements.thrust_headroom is not None:
        above = authority.thrust_above_n if authority.status == "ok" else None
        value = 0.0 if above is None else above / weight
        checks.append(_check("thrust_headroom", value, requirements.thrust_headroom, hover))
    if requirements.max_tilt_deg is not None:
        dz = max(-1.0, min(1.0, float(authority.direction[2])))
        tilt = math.degrees(math.acos(dz))
        checks.append(_check("hover_tilt", tilt, requirements.max_tilt_deg, hover, at_most=True))
    if requirements.disturbance_moment_nm is not None:
        value = authority.moment_authority_nm if authority.status == "ok" else 0.0
        checks.append(
            _check("disturbance_moment", value, requirements.disturbance_moment_nm, hover)
        )
    return RequirementGrade(
        status="ok", requirements=requirements, checks=tuple(checks), hover=hover
    )


def _check(name: str, value: float, required: float, hover: str, *, at_most: bool = False):
    return RequirementCheck(
        name=name,
        value=float(value),
        required=required,
        at_most=at_most,
        unit=CHECK_UNITS[name],
        hover=hover,
    )


def with_required_accelerations(
    authority: ControlAuthority, requirements: FlightRequirements
) -> ControlAuthority:
    """``authority`` carrying the required accelerations of its signed axes, which decide its
    :attr:`~.moment_set.ControlAuthority.weakest_axis` (the least margin to its requirement)."""
    need = requirements.accel_rad_s2
    required = {a: need[a[:-1]] for a in SIGNED_AXES if need[a[:-1]] is not None}
    return replace(authority, required_axis_rad_s2=required or None)
