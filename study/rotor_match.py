"""Which rotor of one design is which rotor of another: a match by geometry, not by id.

Two designs are compared failure set by failure set only when their rotors correspond: the
same id need not mean the same rotor (on an X8 coaxial "1+5" is one arm, top and bottom; on an
octorotor-x rotors 1 and 5 are opposite).  :func:`match_rotors` looks for a bijection ``pi``
of the rotors and an orthogonal map ``Q`` of the body axes (identity first; then the
signed permutations of the axes, i.e. the 48 rotations and mirrors of a cube, and the
rotations about body z by multiples of ``360° / m`` for ``m`` = ``n`` and ``2n``, each with and
without the mirror ``y -> -y``) such that every rotor ``i`` of the first design sits where
``Q`` puts rotor ``pi(i)`` of the second:

    ``|p'_pi(i) - Q p_i| <= ROTOR_MATCH_RTOL * r``,  ``r`` the largest rotor distance of both.

The assignment for one ``Q`` is the least-cost one (Hungarian method, SciPy's
``linear_sum_assignment``) of the cost ``|p' - Q p| / r`` plus a small share of the axis
difference ``|z' - Q z|`` and of a spin mismatch, so that rotors at one place (a coaxial pair
written at one point) pair by axis, then spin.  The first ``Q`` that places every rotor wins
(a design compared with itself matches by identity, id to id) among those that place the
axes and the spins too; else the first that places the axes; else the one whose largest axis
difference is least (by more than the tolerance; else the earlier).  The match says whether the
axes agree too (``axes_match``: ``|z' - Q z| <= ROTOR_MATCH_RTOL`` for every pair) or only
the positions (designs that tilt their rotors differently: the comparison is then one of
tilts at the same places).  Designs with different rotor counts, or whose positions no ``Q``
maps onto each other, do not match: ``reason`` says why, and the comparison lists each
design's failure sets by its own ids.

"Up to the vehicles' symmetries": a symmetric design matches another in several ways (every
rotor symmetry composed with a match is one); they give the same numbers set for set, since a
symmetry carries every failure set to one of equal verdict and margins, so the first found is
kept.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hoverkit.model.vehicle import Vehicle, rot_z
from hoverkit.numerics.tolerances import ROTOR_MATCH_RTOL
from hoverkit.results import Result

#: weights of the axis difference (a chord, at most 2) and of a spin mismatch in the
#: assignment's cost: they break ties among rotors at one place and never outweigh a position
#: difference beyond the tolerance (``2 AXIS_COST + SPIN_COST`` is 2 % of it)
AXIS_COST = ROTOR_MATCH_RTOL / 100
SPIN_COST = AXIS_COST / 100


@dataclass(frozen=True, kw_only=True)
class RotorMatch(Result):
    """How the rotors of ``other`` correspond to those of ``reference``.

    Attributes
    ----------
    status : str
        ``matched`` or ``unmatched``.
    rotors : dict
        ``{reference id: other id}`` (empty when unmatched).
    transform : (3, 3) array or None
        ``Q``: the other's rotor ``pi(i)`` sits at ``Q p_i``.
    transform_name : str
        ``identity``, ``rotation about z by 60°``, ``mirror y -> -y``, ``axes (x, -y, z)``...
    axes_match : bool
        Whether the axes agree too (``|z' - Q z| <= ROTOR_MATCH_RTOL``), not the positions only.
    largest_axis_angle_deg : float or None
        The largest angle between matched axes [deg].
    reason : str
        Why not matched (empty when matched).
    """

    STATUSES: ClassVar[tuple[str, ...]] = ("matched", "unmatched")

    reference: str
    other: str
    status: str
    rotors: dict[int, int]
    transform: np.ndarray | None
    transform_name: str
    axes_match: bool
    largest_axis_angle_deg: float | None
    reason: str = ""

    @property
    def by_id(self) -> bool:
        """Whether every rotor matches the rotor of the same id."""
        return self.status == "matched" and all(a == b for a, b in self.rotors.items())

    def image(self, failed: tuple[int, ...]) -> tuple[int, ...]:
        """The other design's failure set that corresponds to ``failed``."""
        return tuple(sorted(self.rotors[i] for i in failed))

    def describe(self) -> str:
        """The match in words, for a report."""
        if self.status != "matched":
            return f"{self.other}: not matched to {self.reference}: {self.reason}"
        how = "id for id" if self.by_id else "by position"
        where = "" if self.transform_name == "identity" else f" after {self.transform_name}"
        axes = (
            "positions and axes agree"
            if self.axes_match
            else f"positions agree, axes differ by up to {self.largest_axis_angle_deg:.3g}°"
        )
        pairs = "" if self.by_id else ": " + ", ".join(f"{a}→{b}" for a, b in self.rotors.items())
        return f"{self.other}: rotors matched to {self.reference}'s {how}{where} ({axes}){pairs}"


def _candidates(n: int):
    """``(name, Q)`` in the order tried (see the module docstring)."""
    yield "identity", np.eye(3)
    mirror = np.diag([1.0, -1.0, 1.0])
    for m in sorted({n, 2 * n}):
        for k in range(1, m):
            angle = 2 * math.pi * k / m
            degrees = f"{360 * k / m:.4g}°"
            yield f"rotation about z by {degrees}", rot_z(angle)
    for m in sorted({n, 2 * n}):
        for k in range(m):
            degrees = f"{360 * k / m:.4g}°"
            name = "mirror y -> -y" if k == 0 else f"mirror y -> -y, rotation about z by {degrees}"
            yield name, rot_z(2 * math.pi * k / m) @ mirror
    names = "xyz"
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            q = np.zeros((3, 3))
            for row, (col, sign) in enumerate(zip(perm, signs, strict=True)):
                q[row, col] = sign
            if np.array_equal(q, np.eye(3)):
                continue
            label = ", ".join(
                ("-" if sign < 0 else "") + names[col]
                for col, sign in zip(perm, signs, strict=True)
            )
            yield f"axes ({label})", q


def match_rotors(reference: Vehicle, other: Vehicle) -> RotorMatch:
    """Match ``other``'s rotors to ``reference``'s by geometry (see the module docstring)."""
    from scipy.optimize import linear_sum_assignment

    base = {"reference": reference.name, "other": other.name}
    if reference.n != other.n:
        return _unmatched(
            base, f"{reference.name} has {reference.n} rotors, {other.name} {other.n}"
        )
    p = np.array([r.position for r in reference.rotors], dtype=float)
    z = np.array([r.axis for r in reference.rotors], dtype=float)
    s = np.array([r.spin for r in reference.rotors])
    p2 = np.array([r.position for r in other.rotors], dtype=float)
    z2 = np.array([r.axis for r in other.rotors], dtype=float)
    s2 = np.array([r.spin for r in other.rotors])
    scale = max(float(np.linalg.norm(p, axis=1).max()), float(np.linalg.norm(p2, axis=1).max()))
    scale = scale if scale > 0 else 1.0
    tol = ROTOR_MATCH_RTOL
    closest = math.inf
    best = None  # ((tier, largest axis difference), name, q, rows, cols, axis differences)
    for name, q in _candidates(reference.n):
        qp, qz = p @ q.T, z @ q.T
        dpos = np.linalg.norm(qp[:, None, :] - p2[None, :, :], axis=2) / scale
        daxis = np.linalg.norm(qz[:, None, :] - z2[None, :, :], axis=2)
        # a mirror turns every spin: compare the spins it carries
        spin = s * round(np.linalg.det(q))
        cost = dpos + AXIS_COST * daxis + SPIN_COST * (spin[:, None] != s2[None, :])
        rows, cols = linear_sum_assignment(cost)
        worst = float(dpos[rows, cols].max())
        closest = min(closest, worst)
        if worst > tol:
            continue
        axis_err = float(daxis[rows, cols].max())
        spins = bool(np.all(spin[rows] == s2[cols]))
        tier = 0 if axis_err <= tol and spins else 1 if axis_err <= tol else 2
        # a lower tier wins; within tier 2 a largest axis difference less by more than the
        # tolerance (not round-off), else the earlier transform
        better = best is None or tier < best[0][0]
        if not better and tier == 2 == best[0][0]:
            better = axis_err < best[0][1] - tol
        if better:
            best = ((tier, axis_err), name, q, rows, cols, daxis[rows, cols])
        if tier == 0:
            break  # positions, axes and spins: the first such transform in the order wins
    if best is not None:
        (tier, _), name, q, rows, cols, axis_err = best
        angles = [math.degrees(2 * math.asin(min(1.0, e / 2))) for e in axis_err]  # chord
        return RotorMatch(
            **base,
            status="matched",
            rotors={reference.ids[i]: other.ids[j] for i, j in zip(rows, cols, strict=True)},
            transform=q,
            transform_name=name,
            axes_match=tier < 2,
            largest_axis_angle_deg=max(angles),
        )
    return _unmatched(
        base,
        f"no rotation or mirror of the body axes tried puts {other.name}'s rotor positions "
        f"on {reference.name}'s (closest: a rotor {100 * closest:.3g} % of the largest "
        f"rotor distance away, more than {100 * tol:g} %)",
    )


def _unmatched(base: dict[str, str], reason: str) -> RotorMatch:
    """The match of two vehicles whose rotors do not match, and why (``base``: their names)."""
    return RotorMatch(
        **base,
        status="unmatched",
        rotors={},
        transform=None,
        transform_name="",
        axes_match=False,
        largest_axis_angle_deg=None,
        reason=reason,
    )
