"""Rotor symmetries: relabellings of a vehicle's rotors that a change of body axes undoes.

A permutation ``pi`` of the rotors is a *symmetry* of a fixed-rotor vehicle when one orthogonal
``Q`` (a rotation, or a reflection: ``det Q = -1``) carries every rotor onto its image:

    F1[:, pi(i)] = Q F1[:, i],    F2[:, pi(i)] = det(Q) Q F2[:, i],
    U_pi(i) = U_i,                 H_pi(i) = H_i

(a moment is a pseudo-vector: a reflection reverses it as well; Michieletto et al. eq. 3-4 give
the columns).  Then ``u -> P u`` (``u'_pi(i) = u_i``) maps the inputs of the vehicle without the
rotors ``C`` one to one onto those of the vehicle without ``pi(C)``, with ``F2 u' = det(Q) Q F2
u`` and ``|F1 u'| = |F1 u|``.  So the two failure sets have the same static-hover verdict, the
same bound margins and thrust-to-weight, and, at witnesses that are each other's images, moment
sets that ``det(Q) Q`` maps onto each other: the same inscribed radius (the moment authority)
and thrust headroom.  Per-axis quantities (``axis_nm``, the weakest axis) do not carry over:
``Q`` mixes the body axes.  An audit uses this to analyse one failure set per orbit where the
witnesses are certainly images (docs/design.md §4 step 8).

The tilted hexarotor of Michieletto et al. (alternating tilt and spin) has six symmetries: the
rotations by 120 and 240 deg about body z and three mirror planes between neighbouring arms; its
six single failures form one orbit, its fifteen double failures four.

The test is the round-off one (:data:`~hoverkit.numerics.tolerances.ROUND_OFF_RTOL` of the largest
entry of ``[F1; F2]`` and of the bounds), so a symmetry holds to about 1e4 ulps: a vehicle whose
rotors differ by more is not symmetric and every failure set is analysed on its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import numeric_rank
from hoverkit.numerics.tolerances import ROUND_OFF_RTOL


@dataclass(frozen=True, kw_only=True)
class RotorSymmetry:
    """One symmetry: ``image[id]`` is the rotor that rotor ``id`` is carried onto, ``axes`` the
    orthogonal ``Q`` (3 x 3, body frame) that carries it."""

    image: dict[int, int]
    axes: np.ndarray

    def __post_init__(self) -> None:
        # the answers of rotor_symmetries are shared by every caller: Q is read-only
        axes = np.array(self.axes, dtype=float)
        axes.setflags(write=False)
        object.__setattr__(self, "axes", axes)

    @property
    def proper(self) -> bool:
        """Whether ``Q`` is a rotation (``det Q = +1``) rather than a reflection."""
        return bool(np.linalg.det(self.axes) > 0)


def _anchor(force: np.ndarray, moment: np.ndarray) -> int | None:
    """A column ``k`` such that rotor 0's and rotor ``k``'s columns span the body frame
    (``rank [F1_0, F1_k, F2_0, F2_k] = 3``): then ``Q`` is fixed by where the two go."""
    for k in range(1, force.shape[1]):
        pair = np.column_stack([force[:, 0], force[:, k], moment[:, 0], moment[:, k]])
        if numeric_rank(pair) == 3:
            return k
    return None


#: the last vehicle :func:`rotor_symmetries` was asked about, and its answer: an audit and the
#: grading of its orbits' images ask about one vehicle in turn (a vehicle is immutable, as the
#: cached matrices of :class:`~hoverkit.model.vehicle.Vehicle` already take it to be)
_LAST: tuple[Vehicle | None, tuple] = (None, ())

#: entries of the candidates' distance arrays compared at once (:func:`_symmetries`)
_PAIRWISE_BUDGET = 1 << 20


def rotor_symmetries(vehicle: Vehicle) -> tuple[RotorSymmetry, ...]:
    """Every symmetry of ``vehicle`` (the identity first); asked again about the same vehicle
    object, the same answer without a second search.

    Each symmetry maps rotor 0 and an anchor rotor ``k`` (whose columns with rotor 0's span
    the body frame) to some pair ``(j0, j1)``; for each pair and each sign ``s = det Q`` the
    least-squares solution of ``Q [F1_0, F1_k, s F2_0, s F2_k] = [F1_j0, F1_j1, F2_j0, F2_j1]``
    (the only one: the left block has rank 3) is the only candidate, kept when it solves it, is
    orthogonal with ``det Q = s``, maps every column onto a column (a permutation) and keeps
    every rotor's ``U`` and ``H``.  A vehicle with tiltable units (whose
    analyses read more than these columns) or whose columns span less than the body frame gets
    the identity only.
    """
    global _LAST
    last, found = _LAST
    if last is vehicle:
        return found
    found = _symmetries(vehicle)
    _LAST = (vehicle, found)
    return found


def _symmetries(vehicle: Vehicle) -> tuple[RotorSymmetry, ...]:
    ids = vehicle.ids
    identity = RotorSymmetry(image={i: i for i in ids}, axes=np.eye(3))
    n = vehicle.n
    if vehicle.tiltable or n < 2:
        return (identity,)
    force, moment = np.asarray(vehicle.force_matrix), np.asarray(vehicle.moment_matrix)
    anchor = _anchor(force, moment)
    if anchor is None:
        return (identity,)
    wrench = np.vstack([force, moment])
    tol = ROUND_OFF_RTOL * max(1.0, float(np.max(np.abs(wrench))))
    bounds = np.vstack([vehicle.lower, vehicle.upper, vehicle.hover_lower, vehicle.hover_upper])
    bounds_tol = ROUND_OFF_RTOL * max(1.0, float(np.max(np.abs(bounds))))
    same_bounds = np.all(np.abs(bounds[:, :, None] - bounds[:, None, :]) <= bounds_tol, axis=0)
    j0, j1 = np.nonzero(same_bounds[0][:, None] & same_bounds[anchor][None, :])
    keep = j0 != j1
    j0, j1 = j0[keep], j1[keep]
    # targets, (pairs, 3, 4): [F1_j0, F1_j1, F2_j0, F2_j1]
    target = np.stack([force[:, j0], force[:, j1], moment[:, j0], moment[:, j1]], axis=-1)
    target = np.moveaxis(target, 0, 1)
    found: dict[tuple[int, ...], RotorSymmetry] = {tuple(range(n)): identity}
    for sign in (1.0, -1.0):
        source = np.column_stack(
            [force[:, 0], force[:, anchor], sign * moment[:, 0], sign * moment[:, anchor]]
        )
        # source has rank 3: Q source = target has at most one solution, the least-squares one
        q = target @ np.linalg.solve(source @ source.T, source).T  # target source^+
        fits = np.max(np.abs(q @ source - target), axis=(1, 2)) <= tol
        fits &= np.max(np.abs(np.transpose(q, (0, 2, 1)) @ q - np.eye(3)), axis=(1, 2)) <= tol
        chosen = q[fits & (np.sign(np.linalg.det(q)) == sign)]
        # every mapped column against every column, a batch of candidates at a time (c x n x
        # n: a ring of hundreds of rotors stays within megabytes)
        batch = max(1, _PAIRWISE_BUDGET // (6 * n * n))
        for start in range(0, len(chosen), batch):
            axes_batch = chosen[start : start + batch]
            mapped = np.concatenate([axes_batch @ force, sign * (axes_batch @ moment)], axis=1)
            distance = np.max(np.abs(mapped[:, :, :, None] - wrench[None, :, None, :]), axis=1)
            perms = np.argmin(distance, axis=2)  # (c, n)
            close = np.take_along_axis(distance, perms[:, :, None], axis=2)[:, :, 0] <= tol
            kept = close.all(axis=1) & same_bounds[np.arange(n)[None, :], perms].all(axis=1)
            for axes, perm in zip(axes_batch[kept], perms[kept], strict=True):
                key = tuple(perm.tolist())
                if len(set(key)) == n:
                    found.setdefault(
                        key,
                        RotorSymmetry(image={ids[a]: ids[b] for a, b in enumerate(key)}, axes=axes),
                    )
    return tuple(found.values())


def failure_orbits(
    sets: Sequence[tuple[int, ...]], symmetries: Sequence[RotorSymmetry]
) -> list[tuple[tuple[int, ...], tuple[tuple[int, ...], ...]]]:
    """The orbits of the failure ``sets`` (id tuples, closed under the symmetries) in ``sets``
    order: each orbit's first set and the other sets of its orbit, each as ``sets`` lists it,
    in ``sets`` order."""
    order = {s: k for k, s in enumerate(sets)}
    listed = {frozenset(s): s for s in sets}
    placed: set[tuple[int, ...]] = set()
    out = []
    for first in sets:
        if first in placed:
            continue
        images = {frozenset(sym.image[i] for i in first) for sym in symmetries}
        missing = [sorted(f) for f in images if f not in listed]
        if missing:  # not closed: the caller's sets are not every set of their sizes
            raise ValueError(f"failure sets {sorted(missing)} are images of {first} not listed")
        others = {listed[f] for f in images} - {first}
        placed |= others | {first}
        out.append((first, tuple(sorted(others, key=order.__getitem__))))
    return out
