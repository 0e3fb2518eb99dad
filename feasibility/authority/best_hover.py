"""The hover that best meets the flight requirements (docs/design.md §3, "the best hover").

A case's reported hover is its static-hover witness: the direction and constant set with the
largest bound margin.  The requirements are graded there
(:mod:`hoverkit.feasibility.authority.grading`), but another hover of the same failure case
can leave the controller more.  The **best hover** maximises the binding requirement margin

    φ(h) = min_checks (value - required) / required      (required - value for the tilt)

over the static hovers ``h`` of the case (§3: ``F2 u = 0``, ``F1 u = m g d`` with ``d`` on the
unit sphere, every controlled rotor strictly inside ``H`` by more than the strict margin, the
rotors of the constant set ``C`` held anywhere in ``U``, ``|C| <= n - 4``, the rank
conditions of the controlled columns).  The values are those of the grade at that hover: the
pure angular accelerations ``α_k± = max {t >= 0 : ±t I e_k ∈ M}`` / ``|I e_k|`` of
``M = {F2 u : d . F1 u = m g, u ∈ U, u_C held}``, the headroom
``(max {d . F1 u : F2 u = 0, u ∈ U, u_C held} - m g) / m g``, the tilt ``acos d_z`` and the
inscribed radius of ``M``.

**The search space.**  Let ``N`` span ``ker F2`` and ``G = F1 N``.

- When ``G`` is one-to-one (``n - 3 <= 3`` rotors beyond the moment rank, e.g. every hexarotor
  after a failure), a direction fixes the hover input: ``u(d) = L d`` with
  ``L = m g N G⁺``, for the directions ``d`` of ``range G`` (the sphere, a great circle or two
  points).  Holding a rotor only removes inputs from ``M`` and from the thrust range, so the
  best constant set at ``d`` is the least one: the rotors of ``u(d)`` that are not strictly
  inside ``H`` (each within ``U``).  The search is over ``d`` alone and covers **every
  constant set and every held thrust**.
- Otherwise (more rotors) a direction has many hover inputs and the search is over ``d`` with
  ``C`` empty (the strict hovers of ``P_H``), the witness (its own constant set at its own
  thrusts) standing for the hovers with a constant set.

**The certificate** (branch and bound over cells of the domain: cube-sphere quads, arcs of a
great circle).  Every direction ``d`` of a cell lies within chord ``δ`` of its centre ``c``
(``δ`` the largest chord to a corner: a quad is the radial image of a square, so its farthest
point from ``c`` is a corner), i.e. in the cap of angular radius ``ρ = 2 asin(δ / 2)``.  With
``e = d - c``, ``c . e = -|e|² / 2``, so for any force ``f``
``d . f = (c . f)(1 - |e|² / 2) + e . f_⊥`` (``f_⊥`` the part of ``f`` across ``c``).  Over the
cell:

- a hover's moment set has ``d . F1 u = m g``, so ``c . F1 u`` lies in the band
  ``(m g ± δ S) / (1 - δ² / 2 .. 1)`` with ``S`` the largest ``|f_⊥|`` over the vertices of
  the set (first order across ``c``, second order along it), and
  ``α(d) <= max {t : (c . F1 u, t) ∈ conv Q, c . F1 u in the band} / |I e_k|`` for the
  vertices ``Q`` of ``{(F1 u, w . F2 u) : F2 u ∥ w, u ∈ U'}``, ``w = I e_k / |I e_k|`` (the
  hull's upper boundary is concave: the largest value over the band is at an end or a vertex,
  :mod:`.band_kernel`);
- the headroom ``<= max_j |g_j| cos(max(ψ_j - ρ, 0)) - m g`` over the zero-moment force
  vertices ``g_j`` (``ψ_j`` the angle of ``g_j`` from ``c``: the exact largest ``d . g_j``
  over the cap);
- the tilt ``>= acos c_z - ρ``;
- the inscribed radius ``<=`` the least reach along ``±e_k``,

where ``U'`` holds a rotor only when it is held at every hover of the cell (then within the
interval ``L_k c ± |L_k| δ``), the others anywhere in ``U`` — more inputs, so larger sets.
``min`` of the bounds bounds ``φ`` over the cell; a cell whose hover inputs ``L c ± |L| δ``
leave ``U``, or whose forces cannot reach the strict-``H`` force polytope (its facets moved by
``m g δ |a|``), has none.  The value at a cell's centre (``δ = 0``) is exact, a hover's margin
(the same sets: a linear function's maximum over a slice of ``Q`` lies on an edge of ``Q``).
Live cells are cut in eight arcs (two by two quads) until none can beat the best centre by
more than :data:`~hoverkit.numerics.tolerances.BEST_HOVER_REFINE_GAP`, or
:data:`BEST_HOVER_MAX_CELLS` cells were evaluated; the largest bound of a discarded or
unfinished cell minus the best is the **gap**, in units of :func:`gap_scale`
``max(1, 1 + φ)`` (the binding value over its required value when above 1: a gap of 1 % is 1 %
of the binding value, else of the required value), **certified** when at most
:data:`~hoverkit.numerics.tolerances.BEST_HOVER_GAP`.  The reported margin is the grade at the
chosen hover (:func:`grade_at`, the same code as every case's grade).  The inscribed radius at
a centre is bounded below by the octahedron of the six axis reaches (exact at the chosen
hover), so with a disturbance moment the gap can stay open and is stated.  The vertex sets are
enumerated as basic solutions (:class:`BasicSolutions`: ``Q`` is a slice of a 4-row image,
which the three-row vertex walk does not cover); over :data:`BEST_HOVER_MAX_CANDIDATES`
candidates the search is not run and the witness stands.

Ties (a symmetric vehicle's equal optima): the larger margin beyond ``WORST_TIE_RTOL``, else the
canonical direction order of §4 step 5; the witness wins unless beaten by more than
:data:`~hoverkit.numerics.tolerances.BEST_HOVER_COINCIDE_RTOL` (the two then **coincide**).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np

from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import null_space, numeric_rank
from hoverkit.numerics.tolerances import (
    BEST_HOVER_COINCIDE_RTOL,
    BEST_HOVER_GAP,
    BEST_HOVER_REFINE_GAP,
    BOUNDS_INCLUDED_RTOL,
    DIRECTION_TIE_ATOL,
    HULL_DEDUPE_RTOL,
    RANK_RTOL,
    STRICT_RTOL,
    WALK_FEASIBILITY_RTOL,
    WORST_TIE_RTOL,
)
from hoverkit.results import Result

from .band_kernel import cell_reaches
from .grading import RequirementGrade

#: Above this many basic solutions per vertex set the search is not run (the witness stands).
BEST_HOVER_MAX_CANDIDATES = 20000
#: The branch and bound stops after this many cells (the gap is then what it reached).
BEST_HOVER_MAX_CELLS = 6000
#: Initial cells: per cube face (squared), or arcs of a great circle.
_FACE_SPLITS = 4
_ARCS = 32
#: A live cell is cut in this many arcs, or this many squared quads.
_ARC_SPLIT = 8
_QUAD_SPLIT = 2


def gap_scale(margin: float) -> float:
    """The unit of the best hover's gap at binding margin ``φ``: ``max(1, 1 + φ)``, the
    binding value over its required value when that exceeds 1 (a gap of 1 % is then 1 % of the
    binding value), else the required value itself."""
    return max(1.0, 1.0 + float(margin))


@dataclass(frozen=True, kw_only=True)
class BestHover(Result):
    """The static hover of a failure case that best meets the flight requirements.

    Attributes
    ----------
    status : str
        ``"ok"`` (searched), ``"not_applicable"`` (no static hover to search, tiltable units,
        no requirement, or a vehicle too large to enumerate: ``reason`` says which; the
        witness, if any, stands).
    direction : (3,) array or None
        The body direction of the hover force (unit); ``tilt_deg`` its angle from body z.
    u : dict or None
        The hover thrusts [N] per rotor id (``F2 u = 0``, ``F1 u = m g d``).
    constant_set : dict
        ``{id: N}``: the rotors held at that hover.
    margin : float or None
        The binding requirement's relative margin there (``φ``, a fraction of the required
        value; ``>= 0``: every requirement met); ``binding`` its name, ``grade`` every check.
    witness_margin : float or None
        ``φ`` at the largest-bound-margin hover (the case's witness).
    upper_bound : float or None
        A proved upper bound of ``φ`` over the search space; ``gap = upper_bound - margin``
        (a relative margin, like ``margin``).
    certified : bool
        Whether ``gap <= BEST_HOVER_GAP * gap_scale(margin)``.
    coincides : bool
        Whether the best hover is the witness (no hover beats it by more than
        ``BEST_HOVER_COINCIDE_RTOL``).
    every_constant_set : bool
        Whether the search covered every constant set and held thrust (one hover input per
        direction), else ``C`` empty and the witness.
    cells : int
        Cells of the branch and bound evaluated.
    """

    status: str
    reason: str | None = None
    direction: np.ndarray | None = None
    u: dict[int, float] | None = None
    constant_set: dict[int, float] = field(default_factory=dict)
    margin: float | None = None
    binding: str | None = None
    grade: RequirementGrade | None = None
    witness_margin: float | None = None
    upper_bound: float | None = None
    gap: float | None = None
    certified: bool = False
    coincides: bool = True
    every_constant_set: bool = False
    cells: int = 0

    STATUSES: ClassVar[tuple[str, ...]] = ("ok", "not_applicable")
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "status",
        "reason",
        "coincides",
        "margin",
        "binding",
        "witness_margin",
        "improvement",
        "meets_requirements",
        "direction",
        "tilt_deg",
        "u",
        "constant_set",
        "upper_bound",
        "gap",
        "certified",
        "every_constant_set",
        "cells",
        "checks",
    )

    @property
    def tilt_deg(self) -> float | None:
        """The angle of :attr:`direction` from body z [deg]."""
        if self.direction is None:
            return None
        return math.degrees(math.acos(max(-1.0, min(1.0, float(self.direction[2])))))

    @property
    def improvement(self) -> float | None:
        """``margin - witness_margin`` (0 when they coincide)."""
        if self.margin is None or self.witness_margin is None:
            return None
        return self.margin - self.witness_margin

    @property
    def meets_requirements(self) -> bool | None:
        """Whether the best hover meets every requirement (``None``: not searched)."""
        return None if self.grade is None else self.grade.meets_requirements

    @property
    def checks(self) -> dict[str, Any] | None:
        """The grade's checks at the best hover, as ``{name: check}``."""
        return None if self.grade is None else self.grade.to_dict()["checks"]


def _not_applicable(reason: str, witness_margin: float | None = None) -> BestHover:
    return BestHover(status="not_applicable", reason=reason, witness_margin=witness_margin)


# --- vertex sets by basic solutions --------------------------------------------------------------


@lru_cache(maxsize=64)
def _patterns(n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every basis (``m`` of ``n`` columns), its other columns, and the 0/1 bound patterns
    (``1``: at the upper bound) of the others."""
    basic = np.array(list(itertools.combinations(range(n), m)), dtype=np.intp).reshape(-1, m)
    rest = np.array(
        [[j for j in range(n) if j not in b] for b in basic.tolist()], dtype=np.intp
    ).reshape(len(basic), n - m)
    bits = np.array(list(itertools.product((0, 1), repeat=n - m)), dtype=bool).reshape(-1, n - m)
    return basic, rest, bits


def candidate_count(n: int, m: int) -> int:
    """Basic solutions enumerated for ``m`` equations over ``n`` bounded inputs."""
    return math.comb(n, m) * 2 ** (n - m) if n >= m else 0


class BasicSolutions:
    """Every basic solution of ``{x : A_r x = 0, lower <= x <= upper}`` for several ``A_r`` of
    one shape at once, batched over bounds, and what the caller reads of each: ``Y_r x``.

    ``A`` is (R, m, n), ``Y`` (R, q, n).  For each basis (``m`` columns whose singular values
    stay above ``RANK_RTOL`` of the largest: a degenerate basis's vertices have other bases)
    and each bound pattern of the other inputs, the basic inputs solve ``A_r x = 0``: with
    ``x0`` the pattern's bounds (zero at the basis), ``x = x0 W`` for the basis's
    ``W = I - A_r^T A_B^-T E_B`` (``E_B`` puts the basic values in place).  The vertices of
    each slice are among the solutions within their bounds.  ``x`` is linear in
    ``(lower, upper)``, and so is ``Y_r x``: both are one matrix product per batch, with the
    maps precomputed once (``x`` itself only for the bounds check).
    """

    def __init__(self, A: np.ndarray, Y: np.ndarray) -> None:
        A = np.asarray(A, dtype=float).reshape(-1, *np.shape(A)[-2:])
        R, m, n = A.shape
        Y = np.broadcast_to(np.asarray(Y, dtype=float), (R, np.shape(Y)[-2], n))
        basic, rest, bits = _patterns(n, m)
        nb = len(basic)
        AB = A[:, :, basic].transpose(0, 2, 1, 3)  # (R, nb, m, m)
        s = np.linalg.svd(AB, compute_uv=False)
        keep = s[..., -1] > RANK_RTOL * np.maximum(s[..., 0], np.finfo(float).tiny)  # (R, nb)
        AB = np.where(keep[..., None, None], AB, np.eye(m))
        # A_B^-T E_B: the columns of A_B^-T put at the basis's inputs, (R, nb, m, n)
        placed = np.zeros((R, nb, m, n))
        placed[:, np.arange(nb)[:, None], :, basic] = np.linalg.inv(AB).transpose(1, 2, 0, 3)
        W = np.eye(n) - A.transpose(0, 2, 1)[:, None] @ placed  # (R, nb, n, n)
        upper_at = np.zeros((nb, len(bits), n), dtype=bool)
        for k in range(nb):
            upper_at[k][:, rest[k]] = bits
        free = np.ones((nb, n), dtype=bool)
        free[np.arange(nb)[:, None], basic] = False
        # x = x0 W with x0 the pattern's bounds at the free inputs: linear in (lower, upper),
        # x = lower X_lo + upper X_hi, each input j of every solution a block of columns
        at_hi = (upper_at & free[:, None, :]).astype(float)  # (nb, P, n)
        at_lo = (~upper_at & free[:, None, :]).astype(float)
        P = len(bits)
        K = nb * P
        rows = W.transpose(2, 3, 0, 1)[..., None]  # (n inputs k, n components j, R, nb, 1)
        x_lo = at_lo.transpose(2, 0, 1)[:, None, None] * rows  # (n, n, R, nb, P)
        x_hi = at_hi.transpose(2, 0, 1)[:, None, None] * rows
        self.X_lo, self.X_hi = x_lo.reshape(n, n * R * K), x_hi.reshape(n, n * R * K)
        q = Y.shape[1]

        # the readings component-major (each component's (R, K) plane contiguous): per slice
        # r, Y_r (q, n) times the components (n, K) of each input's block
        def read(x):
            blocks = x.reshape(n, n, R, K).transpose(0, 2, 1, 3)  # (k, R, j, K)
            return (Y[None] @ blocks).transpose(0, 2, 1, 3).reshape(n, q * R * K)

        self.Y_lo, self.Y_hi = read(x_lo), read(x_hi)
        self.shape = (R, K)
        self.q = q
        self.keep_flat = np.repeat(keep, P, axis=1).reshape(R * K)  # (R K,): has a basis

    def flat(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The solutions ``x`` (B, n R K) and their readings ``Y x`` (B, q R K) for bounds
        (B, n), component-major (component ``j`` of solution ``k`` of slice ``r`` at
        ``j R K + r K + k``): two matrix products each.  The compiled pass
        (:func:`~.band_kernel.cell_reaches`) reads them, each solution within its cell's
        bounds to ``WALK_FEASIBILITY_RTOL`` of the cell's largest bound (and with a basis)."""
        x = lower @ self.X_lo + upper @ self.X_hi
        return x, lower @ self.Y_lo + upper @ self.Y_hi


# --- the problem of one case ---------------------------------------------------------------------


class _Problem:
    """The value functions of one failure case (fixed rotors), batched over cells."""

    def __init__(self, vehicle: Vehicle, requirements: FlightRequirements) -> None:
        self.vehicle = vehicle
        self.req = requirements
        self.F1 = np.asarray(vehicle.force_matrix, dtype=float)
        self.F2 = np.asarray(vehicle.moment_matrix, dtype=float)
        self.lo = np.asarray(vehicle.lower, dtype=float)
        self.hi = np.asarray(vehicle.upper, dtype=float)
        self.hlo = np.asarray(vehicle.hover_lower, dtype=float)
        self.hhi = np.asarray(vehicle.hover_upper, dtype=float)
        self.n = vehicle.n
        self.mg = float(vehicle.weight)
        self.strict = STRICT_RTOL * float(np.max(self.hhi - self.hlo, initial=0.0))
        widest = float(np.max(self.hi - self.lo, initial=0.0))
        self.in_u = BOUNDS_INCLUDED_RTOL * widest
        # the rays: each required signed-axis acceleration, and the body axes for the radius
        self.rays: list[np.ndarray] = []
        self.accel: list[tuple[str, int, float, float]] = []  # (name, ray, sign, scale)
        need = requirements.accel_rad_s2
        if any(v is not None for v in need.values()):
            inertia = np.asarray(vehicle.inertia_matrix, dtype=float)
            for k, axis in enumerate(("roll", "pitch", "yaw")):
                if need[axis] is None:
                    continue
                column = inertia[:, k]
                scale = float(np.linalg.norm(column))
                ray = self._ray(column / scale)
                self.accel += [(f"{axis}+", ray, 1.0, scale), (f"{axis}-", ray, -1.0, scale)]
        self.radius_rays: list[tuple[int, float]] = []
        if requirements.disturbance_moment_nm is not None:
            for e in np.eye(3):
                ray = self._ray(e)
                self.radius_rays += [(ray, 1.0), (ray, -1.0)]
        self.slices = None
        if self.rays:  # read along each ray: the force F1 x and the moment w . F2 x
            gain = np.array([self.F2.T @ w for w in self.rays])  # (R, n)
            self.slices = BasicSolutions(
                np.array([null_space(w[None, :]).T @ self.F2 for w in self.rays]),
                np.concatenate(
                    [np.broadcast_to(self.F1, (len(gain), 3, self.n)), gain[:, None]], axis=1
                ),
            )
        self.zero_moment = BasicSolutions(self.F2[None], self.F1[None])

    def _ray(self, w: np.ndarray) -> int:
        for k, v in enumerate(self.rays):
            if np.max(np.abs(v - w)) <= DIRECTION_TIE_ATOL:  # np.allclose(rtol=0), cheaper
                return k
        self.rays.append(w)
        return len(self.rays) - 1

    def values(
        self, lower: np.ndarray, upper: np.ndarray, c: np.ndarray, delta: np.ndarray
    ) -> np.ndarray:
        """``φ`` at directions ``c`` (B, 3) (``delta`` 0), or its upper bound over the cells of
        chord ``delta`` around them, the inputs within ``lower``, ``upper`` (B, n); ``-inf``
        where no hover can be.  The rays' reaches and the zero-moment forces' cap support in
        one compiled pass (:func:`~.band_kernel.cell_reaches`)."""
        margins = []
        reach = []
        headroom = self.req.thrust_headroom is not None
        if self.rays or headroom:
            x, readings = self.slices.flat(lower, upper) if self.rays else (None, None)
            keep = self.slices.keep_flat if self.rays else None
            zero = None
            if headroom:
                zero = (*self.zero_moment.flat(lower, upper), self.zero_moment.keep_flat)
            pos, neg, most = cell_reaches(
                lower, upper, x, readings, keep, len(self.rays), c, delta, self.mg, zero
            )
            reach = [{1.0: pos[:, k], -1.0: neg[:, k]} for k in range(len(self.rays))]
        empty = np.zeros(len(c), dtype=bool)
        for r in reach:
            empty |= ~np.isfinite(r[1.0])
        for name, ray, sign, scale in self.accel:
            need = self.req.accel_rad_s2[name[:-1]]
            value = np.maximum(reach[ray][sign], 0.0) / scale
            margins.append((value - need) / need)
        if headroom:
            empty |= ~np.isfinite(most)
            need = self.req.thrust_headroom
            margins.append(((most - self.mg) / self.mg - need) / need)
        if self.req.max_tilt_deg is not None:
            tilt = np.degrees(np.arccos(np.clip(c[:, 2], -1.0, 1.0)))
            tilt = np.maximum(tilt - np.degrees(2 * np.arcsin(np.minimum(delta / 2, 1.0))), 0.0)
            need = self.req.max_tilt_deg
            margins.append((need - tilt) / need)
        if self.radius_rays:
            ends = np.array([np.maximum(reach[ray][sign], 0.0) for ray, sign in self.radius_rays])
            # over a cell the least reach; at a point the octahedron of the six reaches, in M
            radius = np.where(delta > 0, ends.min(axis=0), _octahedron_radius(ends))
            need = self.req.disturbance_moment_nm
            margins.append((radius - need) / need)
        phi = np.min(np.array(margins), axis=0) if margins else np.full(len(c), np.inf)
        return np.where(empty, -np.inf, phi)


def _octahedron_radius(ends: np.ndarray) -> np.ndarray:
    """Inscribed radius of ``conv{a_k+ e_k, -a_k- e_k}`` (rows +x, -x, +y, -y, +z, -z)."""
    with np.errstate(divide="ignore"):
        inv = 1.0 / np.maximum(ends, 0.0) ** 2
    worst = np.maximum(inv[0::2], inv[1::2]).sum(axis=0)
    return np.where(np.isfinite(worst), 1.0 / np.sqrt(worst), 0.0)


# --- domains and cells ---------------------------------------------------------------------------

_FACES = np.array(
    [
        [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
        [[0, 0, 1], [0, 1, 0], [-1, 0, 0]],
        [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
        [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
        [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
        [[0, 1, 0], [1, 0, 0], [0, 0, -1]],
    ],
    dtype=float,
)  # per face: s axis, t axis, normal


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class _Cells:
    """Cells of the domain: cube-sphere quads (``r = 3``) or arcs of a great circle (``r = 2``),
    as arrays; ``centre`` (B, 3) and ``delta`` (B,): the largest chord from the centre."""

    def __init__(self, basis: np.ndarray, lo: np.ndarray, hi: np.ndarray, face=None) -> None:
        self.basis, self.lo, self.hi, self.face = basis, lo, hi, face
        if face is None:  # arcs: lo, hi angles (B,)
            mid = 0.5 * (lo + hi)
            self.centre = np.cos(mid)[:, None] * basis[:, 0] + np.sin(mid)[:, None] * basis[:, 1]
            self.delta = 2 * np.sin(0.25 * (hi - lo))
        else:  # quads: lo, hi (B, 2) square coordinates on a cube face
            axes = _FACES[face]  # (B, 3, 3)

            def point(st):
                return _unit(st[:, :1] * axes[:, 0] + st[:, 1:] * axes[:, 1] + axes[:, 2])

            self.centre = point(0.5 * (lo + hi))
            corners = [np.column_stack([x[:, 0], y[:, 1]]) for x in (lo, hi) for y in (lo, hi)]
            self.delta = np.max(
                [np.linalg.norm(point(k) - self.centre, axis=1) for k in corners], axis=0
            )

    @classmethod
    def initial(cls, basis: np.ndarray) -> _Cells:
        if basis.shape[1] == 2:
            edges = np.linspace(-np.pi, np.pi, _ARCS + 1)
            return cls(basis, edges[:-1], edges[1:])
        g = np.linspace(-1.0, 1.0, _FACE_SPLITS + 1)
        lo = np.array([[g[i], g[j]] for i in range(_FACE_SPLITS) for j in range(_FACE_SPLITS)])
        hi = lo + 2.0 / _FACE_SPLITS
        k = len(lo)
        face = np.repeat(np.arange(6), k)
        return cls(basis, np.tile(lo, (6, 1)), np.tile(hi, (6, 1)), face)

    def __len__(self) -> int:
        return len(self.delta)

    def split(self, keep: np.ndarray, k: int) -> _Cells:
        """The cells ``keep`` each cut in ``k`` arcs (``k x k`` quads)."""
        lo, hi = self.lo[keep], self.hi[keep]
        cuts = np.linspace(0.0, 1.0, k + 1)
        if self.face is None:
            edges = lo[:, None] + (hi - lo)[:, None] * cuts[None, :]
            return _Cells(self.basis, edges[:, :-1].reshape(-1), edges[:, 1:].reshape(-1))
        span = hi - lo
        parts_lo, parts_hi = [], []
        for i in range(k):
            for j in range(k):
                a = lo + span * np.array([cuts[i], cuts[j]])
                b = lo + span * np.array([cuts[i + 1], cuts[j + 1]])
                parts_lo.append(a)
                parts_hi.append(b)
        face = np.tile(self.face[keep], k * k)
        return _Cells(self.basis, np.concatenate(parts_lo), np.concatenate(parts_hi), face)


# --- the search ----------------------------------------------------------------------------------


def _canonical(d: np.ndarray) -> tuple:
    """The canonical order of tied directions (docs/design.md §4 step 5): nearest body z, then
    the larger x, then the larger y (to ``DIRECTION_TIE_ATOL``)."""
    q = np.round(-np.asarray(d)[[2, 0, 1]] / DIRECTION_TIE_ATOL)
    return tuple(q.tolist())


class _Search:
    """Branch and bound of ``φ`` over the domain (the module docstring)."""

    def __init__(self, problem: _Problem, witness: dict) -> None:
        self.p = problem
        self._ranks: dict[int, bool] = {}  # by held set, as a bit mask
        p = problem
        rank = numeric_rank(p.F2)
        self.ok = rank == 3 and p.n >= 4
        if not self.ok:
            return
        N = null_space(p.F2)
        G = p.F1 @ N
        U, s, _ = np.linalg.svd(G, full_matrices=False)
        r = numeric_rank(G, reference=float(np.linalg.norm(p.F1, 2)))
        self.r = r
        self.basis = U[:, :r]
        self.injective = r == N.shape[1]
        if self.injective:
            self.L = p.mg * N @ np.linalg.pinv(G)  # u(d) = L d on range G
            self.row = np.linalg.norm(self.L, axis=1)
        else:
            self._prepare_fixed()
        self.witness = witness

    # C empty when a direction has many hover inputs: the sets at U (the bounds of every
    # cell), and the strict-H forces
    def _prepare_fixed(self) -> None:
        p = self.p
        from hoverkit.feasibility.static.hover_polytope import polytope_vertex_candidates

        lo, hi = p.hlo + p.strict, p.hhi - p.strict
        cand = None
        if np.all(lo < hi):
            cand = polytope_vertex_candidates(p.F1, p.F2, lo, hi)
        self.facets = None
        if cand is None or len(cand) == 0:
            return
        y = (cand @ p.F1.T) @ self.basis  # in the domain's coordinates
        self.facets = _facets(y)

    def _ranks_ok(self, held: int) -> bool:
        """The rank conditions of the controlled columns (§3), per held set (a bit mask:
        bit ``k`` for column ``k``)."""
        if held not in self._ranks:
            from hoverkit.feasibility.static.verdict import ranks

            ctrl = [k for k in range(self.p.n) if not held >> k & 1]
            r2, rw = ranks(self.p.F1[:, ctrl], self.p.F2[:, ctrl])
            self._ranks[held] = r2 == 3 and rw >= 4
        return self._ranks[held]

    def _rows(self, c: np.ndarray, delta: np.ndarray):
        """The bounds of each cell's sets (B, n) and whether a hover can be in it: at a centre
        (``delta`` 0) the held rotors at ``u(c)``; over a cell those held at every hover of it,
        within ``L_k c ± |L_k| δ``, the others anywhere in ``U``."""
        p = self.p
        B = len(c)
        if not self.injective:
            lower, upper = np.broadcast_to(p.lo, (B, p.n)), np.broadcast_to(p.hi, (B, p.n))
            return lower, upper, self._inside(c, delta)
        mid = c @ self.L.T
        spread = delta[:, None] * self.row[None, :]
        low, high = mid - spread, mid + spread
        possible = np.all((high >= p.lo - p.in_u) & (low <= p.hi + p.in_u), axis=1)
        held = (high <= p.hlo + p.strict) | (low >= p.hhi - p.strict)
        possible &= held.sum(axis=1) <= p.n - 4
        point = np.flatnonzero(delta == 0)
        if len(point):  # the rank conditions once per distinct held set
            codes = held[point] @ (1 << np.arange(p.n, dtype=np.int64))  # each held set a bit mask
            patterns, which = np.unique(codes, return_inverse=True)
            ok = np.array([self._ranks_ok(int(code)) for code in patterns])
            possible[point] &= ok[which]
        lower = np.where(held, np.clip(low, p.lo, p.hi), p.lo)
        upper = np.where(held, np.clip(high, p.lo, p.hi), p.hi)
        return lower, upper, possible

    def evaluate(self, centres: np.ndarray, cells_c: np.ndarray, cells_delta: np.ndarray):
        """``(φ at the centres, upper bounds over the cells)``, ``-inf`` where no static hover
        can be: one batched evaluation of both."""
        c = np.concatenate([centres, cells_c])
        delta = np.concatenate([np.zeros(len(centres)), cells_delta])
        lower, upper, possible = self._rows(c, delta)
        phi = self.p.values(lower, upper, c, delta)
        phi = np.where(possible, phi, -np.inf)
        return phi[: len(centres)], phi[len(centres) :]

    def centre_input(self, d: np.ndarray):
        """``(u, held mask)`` of the hover along ``d`` (injective case)."""
        p = self.p
        u = self.L @ d
        held = ~((u > p.hlo + p.strict) & (u < p.hhi - p.strict))
        return np.clip(u, p.lo, p.hi), held

    def _inside(self, c, delta):
        """Whether the cells (centre, chord) may hold a strict-``H`` force ``m g d`` (C empty):
        no facet of that polytope separates them."""
        if self.facets is None:
            return np.zeros(len(c), dtype=bool)
        A, b = self.facets
        y = (self.p.mg * c) @ self.basis
        slack = self.p.mg * delta[:, None] * np.linalg.norm(A, axis=1)[None, :]
        tol = WALK_FEASIBILITY_RTOL * max(1.0, self.p.mg)
        return np.all(y @ A.T - slack <= b[None, :] + tol, axis=1)

    def points(self) -> np.ndarray | None:
        """The two directions of a one-dimensional domain."""
        if self.r != 1:
            return None
        b = self.basis[:, 0]
        return np.array([b, -b])

    def run(self):
        """``(best, upper bound, cells)``: ``best`` the witness (its own φ) unless beaten."""
        best = {"phi": self.witness["phi"], "d": self.witness["d"], "witness": True}
        pts = self.points()
        if pts is not None:
            phi, _ = self.evaluate(pts, np.zeros((0, 3)), np.zeros(0))
            for k in range(len(pts)):
                self._offer(best, phi[k], pts[k])
            return best, best["phi"], len(pts)
        cells = _Cells.initial(self.basis if self.r == 2 else np.eye(3))
        k = _ARC_SPLIT if self.r == 2 else _QUAD_SPLIT
        pieces = k if self.r == 2 else k * k
        discarded, done = -np.inf, 0
        if self.r == 3:  # the body axes first: a level hover is a centre of no cell
            axes = np.vstack([np.eye(3)[::-1], -np.eye(3)[::-1]])  # +z, +y, +x, -z, -y, -x
            phi, _ = self.evaluate(axes, np.zeros((0, 3)), np.zeros(0))
            for j in range(len(axes)):
                self._offer(best, phi[j], axes[j])
            done += len(axes)
        while len(cells):
            done += len(cells)
            phi, ub = self.evaluate(cells.centre, cells.centre, cells.delta)
            for j in np.argsort(-phi, kind="stable")[:8]:
                self._offer(best, phi[j], cells.centre[j])
            live = ub > best["phi"] + BEST_HOVER_REFINE_GAP * gap_scale(best["phi"])
            if np.any(~live):
                discarded = max(discarded, float(ub[~live].max(initial=-np.inf)))
            if not live.any():
                break
            if done + pieces * int(live.sum()) > BEST_HOVER_MAX_CELLS:
                discarded = max(discarded, float(ub[live].max()))
                break
            cells = cells.split(live, k)
        return best, max(best["phi"], discarded), done

    def _offer(self, best: dict, phi: float, d: np.ndarray) -> None:
        if not np.isfinite(phi):
            return
        tie = WORST_TIE_RTOL * max(1.0, abs(best["phi"]))
        if best["witness"]:
            better = phi > best["phi"] + BEST_HOVER_COINCIDE_RTOL * gap_scale(best["phi"])
        else:
            better = phi > best["phi"] + tie or (
                abs(phi - best["phi"]) <= tie and _canonical(d) < _canonical(best["d"])
            )
        if better:
            best.update(phi=float(phi), d=np.array(d, dtype=float), witness=False)


def _facets(y: np.ndarray):
    """``(A, b)`` with ``A y <= b`` the hull of points ``y`` (k, r), ``r`` 1..3; ``None`` when
    the hull is lower-dimensional (no interior in the domain)."""
    from hoverkit.numerics.hull import hull

    r = y.shape[1]
    scale = max(1.0, float(np.abs(y).max(initial=0.0)))
    y = np.unique(np.round(y / (HULL_DEDUPE_RTOL * scale)), axis=0) * (HULL_DEDUPE_RTOL * scale)
    if r == 1:
        return np.array([[1.0], [-1.0]]), np.array([y.max(), -y.min()])
    if len(y) <= r:
        return None
    h = hull(y)
    return (h.normals, h.offsets) if h.solid else None


def best_hover(
    vehicle: Vehicle,
    requirements: FlightRequirements,
    *,
    witness_direction,
    witness_constant_set: dict[int, float],
    witness_u: dict[int, float] | None,
    witness_grade: RequirementGrade,
) -> BestHover:
    """The static hover of ``vehicle`` (a failure case: failed rotors removed) that maximises
    the binding requirement margin (the module docstring: the definition and the certificate).

    Parameters
    ----------
    vehicle : Vehicle
        The case's vehicle (fixed rotors).
    requirements : FlightRequirements
        What is graded.
    witness_direction, witness_constant_set, witness_u, witness_grade
        The case's largest-bound-margin hover (its direction, constant set ``{id: N}``,
        thrusts ``{id: N}``) and its grade: the first candidate, kept unless beaten.
    """
    w_phi = witness_grade.binding_relative_margin
    if vehicle.tiltable:
        return _not_applicable("tiltable units: the hover through A' is graded as it is", w_phi)
    if requirements.empty or witness_grade.status != "ok" or w_phi is None:
        return _not_applicable("no graded static hover to improve on", w_phi)
    if (
        max(candidate_count(vehicle.n, 2), candidate_count(vehicle.n, 3))
        > BEST_HOVER_MAX_CANDIDATES
    ):
        return _not_applicable(
            f"{vehicle.n} rotors: over {BEST_HOVER_MAX_CANDIDATES} vertex candidates per set; "
            "the largest-bound-margin hover stands",
            w_phi,
        )
    problem = _Problem(vehicle, requirements)
    witness = {"phi": float(w_phi), "d": np.asarray(witness_direction, dtype=float)}
    search = _Search(problem, witness)
    if not search.ok:
        return _not_applicable("the moment matrix has rank below 3", w_phi)
    best, upper, cells = search.run()
    gap = max(0.0, upper - best["phi"])
    common = {
        "witness_margin": float(w_phi),
        "upper_bound": float(upper),
        "gap": gap,
        "certified": bool(gap <= BEST_HOVER_GAP * gap_scale(best["phi"])),
        "every_constant_set": bool(search.injective),
        "cells": cells,
    }

    def at_witness() -> BestHover:
        """The largest-bound-margin hover itself: no other hover does better."""
        return BestHover(
            status="ok",
            direction=witness["d"],
            u=dict(witness_u) if witness_u is not None else None,
            constant_set=dict(witness_constant_set),
            margin=float(w_phi),
            binding=witness_grade.binding,
            grade=witness_grade,
            coincides=True,
            **common,
        )

    if best["witness"]:
        return at_witness()
    d = best["d"]
    ids = vehicle.ids
    if search.injective:
        u, mask = search.centre_input(d)
        held = {ids[k]: float(u[k]) for k in np.flatnonzero(mask)}
    else:
        u = _central_hover_input(vehicle, d)
        held = {}
        if u is None:  # the LP found no strict hover there after all: keep the witness
            return at_witness()
    grade = grade_at(vehicle, requirements, d, held)
    margin = grade.binding_relative_margin
    if margin is None or margin <= w_phi + BEST_HOVER_COINCIDE_RTOL * gap_scale(w_phi):
        return at_witness()
    common["gap"] = max(0.0, upper - margin)
    common["certified"] = bool(common["gap"] <= BEST_HOVER_GAP * gap_scale(margin))
    return BestHover(
        status="ok",
        direction=d,
        u={rid: float(x) for rid, x in zip(ids, u, strict=True)},
        constant_set=held,
        margin=float(margin),
        binding=grade.binding,
        grade=grade,
        coincides=False,
        **common,
    )


def grade_at(
    vehicle: Vehicle, requirements: FlightRequirements, direction, constant_set: dict[int, float]
) -> RequirementGrade:
    """The grade of the hover along body ``direction`` with ``constant_set`` held: the control
    authority there (:func:`~.moment_set.control_authority`) graded as every hover is."""
    from .grading import grade
    from .moment_set import control_authority

    authority = control_authority(vehicle, direction, constant_set=constant_set)
    return grade(authority, requirements, hovers=True, hover="best_hover")


def _central_hover_input(vehicle: Vehicle, d: np.ndarray) -> np.ndarray | None:
    """A strict static hover input with force ``m g d`` and ``C`` empty: the largest margin
    (an LP), then the one nearest the middle of the bounds (``central_witness``); ``None``
    when its margin does not exceed the strict margin."""
    from hoverkit.feasibility.static.hover_polytope import build_hover_problem, central_witness
    from hoverkit.feasibility.static.verdict import strict_margin
    from hoverkit.numerics.solvers.problems import LPProblem
    from hoverkit.numerics.solvers.solve import solve_lp

    problem = build_hover_problem(vehicle, ())
    n = vehicle.n
    A, b = problem.box_rows()
    c = np.zeros(n + 1)
    c[-1] = -1.0
    E = np.hstack([np.vstack([vehicle.moment_matrix, vehicle.force_matrix]), np.zeros((6, 1))])
    e = np.concatenate([np.zeros(3), vehicle.weight * d])
    lower = np.append(np.full(n, -np.inf), -np.inf)
    upper = np.append(np.full(n, np.inf), problem.t_max)
    sol = solve_lp(LPProblem(c=c, lower=lower, upper=upper, E=E, e=e, A_ub=A, b_ub=b))
    if not sol.optimal:
        return None
    t = float(sol.x[-1])
    if t <= strict_margin(vehicle):
        return None
    lo, hi = problem.bounds_at(t)
    return np.clip(central_witness(problem, np.clip(sol.x[:n], lo, hi), t), lo, hi)
