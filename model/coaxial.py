"""Coaxial pairs: two rotors on one axis, the lower one working in the upper one's slipstream.

A vehicle file names them with ``[[coaxial]]`` tables (``upper = ID``, ``lower = ID`` and,
optionally, ``lower_thrust_factor``) or, for a ring, ``coaxial = true`` in ``[ring]``: a lower
rotor under each ring rotor (``[ring] coaxial_spacing`` [m] below it along its axis, default 0,
spinning the other way, ids ``count + 1 .. 2 count``; ``lower_thrust_factor`` there too).  The two
rotors of a pair must share their thrust axis: parallel axes, and the lower one's position on the
upper one's axis line, not above it (both to :data:`~hoverkit.numerics.tolerances.COAXIAL_ATOL`).

What it does: the lower rotor gives ``eta`` times the thrust the vehicle file states for it (the
isolated propeller's), ``0 < eta <= 1`` -- its thrust bounds' far end, its hover bounds, ``k_f``
and thrust rate scale by ``eta`` exactly as a degraded rotor's (:mod:`hoverkit.model.degraded`); its
position, axis, spin and drag-to-thrust ratio stay (its yaw moment per newton of its own thrust).
Every analysis then sees the pair as it flies: ``check``, ``audit``, ``allocate``, ``simulate`` and
the exports (a PX4 ``CA_ROTORn_CT`` is the lower rotor's reduced thrust).

The default ``eta`` (:data:`DEFAULT_LOWER_THRUST_FACTOR` = 0.7): Tyto Robotics' coaxial testing
guide ("How to start coaxial tests?", the thrust-stand maker's notes on coaxial distance) states
that with the same motor and propeller on both sides "there can be a 25% to 35% thrust loss in
the downstream propeller"; 0.7 is the middle of that range (:data:`CITED_LOSS_RANGE`).  The
loss depends on the spacing and the propellers (Leishman and Ananthan, "Aerodynamic optimization
of a coaxial proprotor", AHS Forum 62, 2006, derive it from momentum theory: the lower rotor works
in the upper one's contracted wake), so a pair's measured value belongs in
``lower_thrust_factor``; a pair without one uses the default and says so as an assumption
(``coaxial_factor``), which ``--strict`` refuses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hoverkit.model.assumptions import Assumption
from hoverkit.model.degraded import rotors_scaled
from hoverkit.model.vehicle import Rotor
from hoverkit.numerics.tolerances import COAXIAL_ATOL

#: the lower rotor's share of its isolated thrust when the file gives none (module docstring)
DEFAULT_LOWER_THRUST_FACTOR = 0.7
#: the downstream propeller's thrust loss the default is the middle of (Tyto Robotics' guide)
CITED_LOSS_RANGE = (0.25, 0.35)
#: ``[[coaxial]]`` keys
COAXIAL_KEYS = {"upper", "lower", "lower_thrust_factor"}


@dataclass(frozen=True, kw_only=True)
class CoaxialPair:
    """One pair: ``upper`` and ``lower`` rotor ids, the lower one's thrust factor and whether
    the file gave it (``False``: :data:`DEFAULT_LOWER_THRUST_FACTOR`)."""

    upper: int
    lower: int
    factor: float
    given: bool


def pair_problem(upper: Rotor, lower: Rotor) -> str | None:
    """Why ``upper`` and ``lower`` are not a coaxial pair (module docstring), or ``None``."""
    a_u, a_l = np.array(upper.axis), np.array(lower.axis)
    if np.max(np.abs(a_u - a_l)) > COAXIAL_ATOL:
        return (
            f"rotors {upper.id} and {lower.id} have different axes {list(upper.axis)} and "
            f"{list(lower.axis)}; a coaxial pair shares one axis"
        )
    d = np.array(upper.position) - np.array(lower.position)
    along = float(d @ a_u)
    off = float(np.linalg.norm(d - along * a_u))
    if off > COAXIAL_ATOL:
        return (
            f"rotor {lower.id} is {off:.4g} m off rotor {upper.id}'s axis; a coaxial pair's "
            "rotors lie on one axis line (give them the same x, y for an upright axis)"
        )
    if along < -COAXIAL_ATOL:
        return (
            f"rotor {lower.id} is {-along:.4g} m above rotor {upper.id} along their axis; swap "
            "upper and lower"
        )
    return None


def stacked_pairs(rotors: list[Rotor]) -> list[tuple[int, int]]:
    """``(upper id, lower id)`` of the rotors that sit on one another's axis at different
    heights (:func:`pair_problem` holds, the upper one further along the axis), each rotor in
    one pair at most; rotors at one point are not ordered and not listed.  What a PX4 file's
    coaxial frame (11001, 12001, 24001: ``PZ`` +-0.05 m) holds without saying it."""
    found: list[tuple[int, int]] = []
    used: set[int] = set()
    for i, a in enumerate(rotors):
        for b in rotors[i + 1 :]:
            if a.id in used or b.id in used:
                continue
            height = float((np.array(a.position) - np.array(b.position)) @ np.array(a.axis))
            if abs(height) <= COAXIAL_ATOL:
                continue
            upper, lower = (a, b) if height > 0 else (b, a)
            if pair_problem(upper, lower) is None:
                found.append((upper.id, lower.id))
                used |= {a.id, b.id}
    return found


def stacked_assumption(pairs: list[tuple[int, int]]) -> Assumption:
    """The ``coaxial_thrust`` assumption of an import whose rotors stand in coaxial pairs: the
    lower rotors' thrust taken as the file gives it (PX4 models no slipstream loss)."""
    lo, hi = (round(100 * x) for x in CITED_LOSS_RANGE)
    listed = ", ".join(f"{u} over {low}" for u, low in pairs)
    return Assumption(
        kind="coaxial_thrust",
        text=f"coaxial pairs (rotor ids {listed}): the lower rotors' CT taken as their thrust, "
        f"as PX4 does; a CT measured on an isolated propeller overstates it ({lo}-{hi} % "
        "downstream loss, Tyto Robotics' coaxial testing guide)",
        value=1.0,
        ids=tuple(low for _, low in pairs),
    )


def with_lower_thrust(rotors: list[Rotor], pairs: list[CoaxialPair]) -> tuple[list[Rotor], str]:
    """``(rotors, "")``: the rotors with each pair's lower rotor at its factor
    (:func:`~hoverkit.model.degraded.thrust_scaled`); ``([], why)`` when a factor would put a
    one-way lower rotor's far end below its thrust floor."""
    out, refused = rotors_scaled(rotors, {p.lower: p.factor for p in pairs})
    if refused is not None:
        return [], f"lower rotor {refused[0]} {refused[1]}"
    return out, ""


def coaxial_note(pairs: list[CoaxialPair]) -> str:
    """The description's sentence: the pairs and the lower rotors' factors."""
    listed = ", ".join(f"{p.upper} over {p.lower}" for p in pairs)
    factors = sorted({p.factor for p in pairs})
    shown = " / ".join(f"{f:g}" for f in factors)
    return f"coaxial pairs {listed}; lower rotors at {shown} of their stated thrust"


def coaxial_assumption(pairs: list[CoaxialPair]) -> Assumption | None:
    """The ``coaxial_factor`` assumption for the pairs that use the default, or ``None``."""
    defaulted = [p.lower for p in pairs if not p.given]
    if not defaulted:
        return None
    lo, hi = (round(100 * x) for x in CITED_LOSS_RANGE)
    return Assumption(
        kind="coaxial_factor",
        text=f"lower rotor thrust factor {DEFAULT_LOWER_THRUST_FACTOR:g} for rotor(s) "
        f"{', '.join(map(str, defaulted))} (the middle of the {lo}-{hi} % downstream thrust "
        "loss of Tyto Robotics' coaxial testing guide)",
        value=DEFAULT_LOWER_THRUST_FACTOR,
        ids=tuple(defaulted),
    )
