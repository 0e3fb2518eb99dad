"""Designs side by side: every failure set's verdict, bound margin and control authority for
each design, and each design's summary (robustness, tolerated failures, worst case, ODL,
thrust-to-weight), from one audit per design (:func:`hoverkit.feasibility.audit.audit`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from hoverkit.alloc.errors import OptionError
from hoverkit.alloc.results import Result
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.feasibility.audit import AuditCase, AuditResult, audit

from .row import audit_row

#: the per-case quantities of a comparison, in column order
CASE_FIELDS = ("verdict", "bound_margin_n", "moment_authority_nm", "moment_authority_pct")
#: the summary quantities of each design (columns of :func:`hoverkit.study.row.audit_row`)
SUMMARY_FIELDS = (
    "robustness",
    "tolerates_failures",
    "worst_case",
    "worst_bound_margin_n",
    "worst_moment_authority_nm",
    "worst_moment_authority_pct",
    "intact_moment_authority_nm",
    "odl_n",
    "thrust_to_weight",
    "rated_thrust_to_weight",
)


def case_values(case: AuditCase | None) -> dict[str, Any]:
    """One case's :data:`CASE_FIELDS` (every value ``None`` for a set the design lacks)."""
    if case is None:
        return dict.fromkeys(CASE_FIELDS)
    a = case.authority
    return {
        "verdict": case.verdict,
        "bound_margin_n": case.static.bound_margin_n,
        "moment_authority_nm": case.moment_authority_nm,
        "moment_authority_pct": None if a is None else a.moment_authority_pct,
    }


@dataclass(frozen=True, kw_only=True)
class ComparisonResult(Result):
    """Audits of several designs, labelled as given (``labels[k]`` names ``audits[k]``).

    ``status``: ``answered`` when every design's audit is, else ``not_answered``.
    ``to_dict()``: ``designs`` (labels), ``max_failures``, ``status``, ``cases`` (per failure
    set, in the audit's order, the :data:`CASE_FIELDS` of each design under its label) and
    ``summary`` (per label, :data:`SUMMARY_FIELDS`).
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("answered", "not_answered")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "designs",
        "max_failures",
        "status",
        "cases",
        "summary",
    )

    labels: tuple[str, ...]
    audits: tuple[AuditResult, ...]
    vehicles: tuple[Vehicle, ...]
    max_failures: int

    @property
    def designs(self) -> tuple[str, ...]:
        return self.labels

    @property
    def status(self) -> str:
        return "answered" if all(a.status == "answered" for a in self.audits) else "not_answered"

    @property
    def failure_sets(self) -> list[tuple[int, ...]]:
        """Every failure set of any design, in audit order (size, then ids)."""
        seen: dict[tuple[int, ...], None] = {}
        for result in self.audits:
            for case in result.cases:
                seen.setdefault(case.failed, None)
        return sorted(seen, key=lambda f: (len(f), f))

    @property
    def cases(self) -> list[dict[str, Any]]:
        """Per failure set: ``failed`` and ``by_design``: each design's :data:`CASE_FIELDS`
        under its label."""
        by_set = [{c.failed: c for c in result.cases} for result in self.audits]
        return [
            {
                "failed": f,
                "by_design": {
                    label: case_values(cases.get(f))
                    for label, cases in zip(self.labels, by_set, strict=True)
                },
            }
            for f in self.failure_sets
        ]

    @property
    def summary(self) -> dict[str, dict[str, Any]]:
        """Per label, the design's :data:`SUMMARY_FIELDS`."""
        out = {}
        for label, result, vehicle in zip(self.labels, self.audits, self.vehicles, strict=True):
            row = audit_row(result, vehicle)
            out[label] = {k: row[k] for k in SUMMARY_FIELDS}
        return out


def compare_designs(
    designs: list[tuple[str, Vehicle]],
    *,
    max_failures: int = 1,
    force_sets: bool = False,
    relaxed: bool = True,
    jobs: int | None = 1,
) -> ComparisonResult:
    """Audit each ``(label, vehicle)`` with the same options and line them up."""
    if len(designs) < 1:
        raise OptionError("compare needs at least one design")
    audits = tuple(
        audit(v, max_failures=max_failures, jobs=jobs, relaxed=relaxed, force_sets=force_sets)
        for _, v in designs
    )
    return ComparisonResult(
        labels=tuple(label for label, _ in designs),
        audits=audits,
        vehicles=tuple(v for _, v in designs),
        max_failures=max_failures,
    )
