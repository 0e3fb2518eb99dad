"""What an import's defaults (``Vehicle.assumptions``, :mod:`hoverkit.model.assumptions`) do to
the answer, where that can be computed.

* ``hover_bounds`` (``H = U``): the static hover of the case again with hover bounds
  :data:`HOVER_MARGIN_ALTERNATIVE` of the thrust range inside each thrust bound (the bundled
  vehicles' choice, ``hover_margin = 0.05``), so the bound margin [N] is given as assumed and
  with that alternative (the margin the default costs or gives);
* ``inertia`` (estimated): the angular accelerations a requirement grades are moment authority
  over inertia, so an inertia ``k`` times the estimate divides them by ``k``; the effect is the
  factor ``k* = min_axis a / a_required`` over the acceleration checks: the verdict on them
  holds for a true inertia up to ``k*`` times the estimate (``k* >= 1`` when it meets them),
  or would need one below ``k*`` times it;
* ``coaxial_factor`` (a coaxial pair's lower rotor at the default factor) and
  ``coaxial_thrust`` (a PX4 file's lower rotors at their full CT, factor 1): the case's bound
  margin [N] as assumed and with those lower rotors at each end of the cited loss range
  (:data:`~hoverkit.model.coaxial.CITED_LOSS_RANGE`: 35 % and 25 % loss), so the margin the
  default's uncertainty spans is said;
* the others: not computed (``effect`` null), said as assumed.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from hoverkit.feasibility.audit import failed_label
from hoverkit.feasibility.static.verdict import static_hover
from hoverkit.model.coaxial import CITED_LOSS_RANGE
from hoverkit.model.degraded import rotors_scaled
from hoverkit.model.vehicle import Vehicle

#: the alternative hover bounds of the ``hover_bounds`` effect: this fraction of the thrust range
#: inside each thrust bound
HOVER_MARGIN_ALTERNATIVE = 0.05


def with_hover_margin(vehicle: Vehicle, fraction: float = HOVER_MARGIN_ALTERNATIVE) -> Vehicle:
    """``vehicle`` with each rotor whose hover bounds are its thrust bounds given hover bounds
    ``fraction`` of the thrust range inside them: ``H = [lo + f w, hi - f w]``, ``w = hi - lo``."""
    rotors = []
    for r in vehicle.rotors:
        if r.hover == r.thrust:
            lo, hi = r.thrust
            w = hi - lo
            r = replace(r, hover=(lo + fraction * w, hi - fraction * w))
        rotors.append(r)
    return replace(vehicle, rotors=tuple(rotors))


def _label(failed) -> str:
    return "intact" if not failed else "failed " + failed_label(failed)


def _margin_text(value) -> str:
    return "no static hover" if value is None else f"bound margin {value:.4g} N"


def hover_bounds_effect(vehicle: Vehicle, failed=(), *, solver: str = "highs") -> dict[str, Any]:
    """The bound margin [N] of ``vehicle.without(failed)`` as assumed (``H = U``) and with
    :func:`with_hover_margin`'s bounds, and a sentence saying both."""
    failed = tuple(sorted(failed))
    base = static_hover(vehicle.without(failed), solver=solver)
    alt = static_hover(with_hover_margin(vehicle).without(failed), solver=solver)
    failed = tuple(sorted(set(vehicle.failed) | set(failed)))  # a vehicle already without some
    pct = round(100 * HOVER_MARGIN_ALTERNATIVE)
    a, b = base.bound_margin_n, alt.bound_margin_n
    return {
        "failed": list(failed),
        "bound_margin_n": a,
        "alternative": f"hover bounds {pct} % of the thrust range inside each thrust bound",
        "alternative_bound_margin_n": b,
        "text": f"{_label(failed)}: {_margin_text(a)} as assumed, {_margin_text(b)} with hover "
        f"bounds {pct} % inside the thrust bounds",
    }


def with_lower_factor(vehicle: Vehicle, ids, assumed: float, factor: float) -> Vehicle | None:
    """``vehicle`` with the rotors ``ids`` (at ``assumed`` of their stated thrust) at
    ``factor`` of it instead, or ``None`` when a floor forbids it."""
    ratio = factor / assumed
    rotors, refused = rotors_scaled(vehicle.rotors, dict.fromkeys(ids, ratio))
    return None if refused is not None else replace(vehicle, rotors=tuple(rotors))


def coaxial_effect(
    vehicle: Vehicle, ids, assumed: float, failed=(), *, solver: str = "highs"
) -> dict[str, Any]:
    """The bound margin [N] of ``vehicle.without(failed)`` with the lower rotors ``ids`` at the
    default factor ``assumed`` and at each end of :data:`CITED_LOSS_RANGE`."""
    failed = tuple(sorted(failed))
    base = static_hover(vehicle.without(failed), solver=solver).bound_margin_n
    ends = {}
    for loss in sorted(CITED_LOSS_RANGE, reverse=True):  # the larger loss first
        alt = with_lower_factor(vehicle, set(ids), assumed, 1.0 - loss)
        ends[1.0 - loss] = (
            None if alt is None else static_hover(alt.without(failed), solver=solver).bound_margin_n
        )
    failed = tuple(sorted(set(vehicle.failed) | set(failed)))
    parts = ", ".join(f"{_margin_text(m)} at {f:g}" for f, m in ends.items())
    return {
        "failed": list(failed),
        "bound_margin_n": base,
        "alternative": "the lower rotors at each end of the cited loss range",
        "alternative_bound_margin_n": {f"{f:g}": m for f, m in ends.items()},
        "text": f"{_label(failed)}: {_margin_text(base)} at {assumed:g} as assumed; {parts}",
    }


def inertia_effect(grade, failed=()) -> dict[str, Any] | None:
    """The inertia factor ``k*`` of the module docstring from a case's requirement grade
    (``None`` when it has no acceleration check)."""
    if grade is None:
        return None
    accel = [c for c in grade.checks if c.unit == "rad/s^2"]
    if not accel:
        return None
    k = min(c.value / c.required for c in accel)
    failed = tuple(sorted(failed))
    if k >= 1:
        text = (
            f"{_label(failed)}: the acceleration requirements hold for a true inertia up to "
            f"{k:.3g} x the estimate"
        )
    else:
        text = (
            f"{_label(failed)}: the acceleration requirements would hold only with a true "
            f"inertia below {k:.3g} x the estimate"
        )
    return {"failed": list(failed), "inertia_factor": k, "text": text}


def assumption_effects(
    vehicle: Vehicle, *, failed=(), grade=None, solver: str = "highs"
) -> list[dict[str, Any]]:
    """Each of ``vehicle.assumptions`` as ``{kind, text, remedy, effect}`` (``effect`` null
    where it is not computed) for the case ``failed`` (ids; ``vehicle`` intact) graded as
    ``grade``."""
    out = []
    for a in vehicle.assumptions:
        effect = None
        if a.kind == "hover_bounds":
            effect = hover_bounds_effect(vehicle, failed, solver=solver)
        elif a.kind == "inertia":
            effect = inertia_effect(grade, tuple(set(vehicle.failed) | set(failed)))
        elif a.kind in ("coaxial_factor", "coaxial_thrust") and a.ids and a.value:
            effect = coaxial_effect(vehicle, a.ids, a.value, failed, solver=solver)
        out.append({**a.to_dict(), "effect": effect})
    return out


def assumption_lines(effects: list[dict[str, Any]]) -> list[str]:
    """The text lines of :func:`assumption_effects`: a heading, then one line per default."""
    if not effects:
        return []
    lines = [f"assumptions (the import's defaults, {len(effects)}):"]
    for e in effects:
        effect = e["effect"]
        tail = f" -- {effect['text']}" if effect else ""
        lines.append(f"  {e['text']}{tail} (instead: {e['remedy']})")
    return lines
