"""A real-time wrench allocator: the ``wls`` QP solved exactly in about a microsecond.

:class:`RealtimeAllocator` solves, at every call,
``min ||W (A u - w)||^2 + eps ||u - u_pref||^2`` subject to ``lower <= u <= upper`` -- the QP of
``allocate(vehicle, w, method="wls")`` -- by a primal active-set method over the box, warm-started
from the previous call's active set (:mod:`hoverkit.alloc._rt_kernel`, compiled by numba and
cached on disk).  With the QP's Hessian ``H = A^T W^2 A + eps I`` positive definite, the method
ends after finitely many steps at the exact optimum; each step solves ``H_FF u_F = r_F`` for the
current free set ``F`` with a precomputed inverse.

Failure sets cost nothing extra: the QP of ``vehicle.without(ids)`` is the QP of ``vehicle`` with
those inputs held at 0, and its Hessian is a principal submatrix of ``H``.  So the inverses of
``H_FF`` for every subset ``F`` of the rotors (``2^n`` of them, at most 12 rotors) are computed once
at construction and serve every failure set; :meth:`RealtimeAllocator.set_failed` marks the
failed inputs as held at 0 and recomputes the all-free shortcut and the left null space of the
healthy rotors' ``A`` (one 6 x n SVD).

The status of a call uses the words, the meaning and the tolerance
(:data:`~hoverkit.numerics.tolerances.WRENCH_TOLERANCE`, raised to the round-off floor
``ALLOCATION_ROUND_OFF`` x the largest thrust bound x the rotor count, as ``allocate`` does) of
:func:`~hoverkit.alloc.allocation.allocate`: ``"ok"`` (the wanted wrench is produced, rotors at a
bound or not), ``"saturated"`` (the rotor bounds keep it out of reach: the command is the wls
optimum within the bounds, ``unallocated`` the part lost) or ``"unreachable"`` (it has a
component that no thrusts produce, in :attr:`RealtimeAllocator.unreachable`); ``"solver_error"``
(the iteration cap was reached: the best feasible iterate) and ``"invalid_input"`` (a wrench
not finite or beyond :func:`~hoverkit.alloc.allocation.wrench_limits`) are no answers.  The
kernel decides it from the residual ``w - A u`` it computes anyway; which rotors sit at a bound
is :attr:`RealtimeAllocator.saturated`.

The regularization only selects among inputs; it never costs wrench beyond the tolerance.  Its
bias, ``w - A u`` of order ``eps`` x the thrust range (hundreds of N for rotors of 1e9 N), is
removed when it exceeds the tolerance: the command becomes the ``eps -> 0`` limit on the same
face, ``u_F += pinv(W A_F) W r``, with ``pinv(W A_F)`` precomputed for every free set ``F`` (as
:func:`~hoverkit.alloc.allocation.allocate` does; it also solves the limit exactly when it has
another active set, where this allocator keeps the eps-optimum and reports ``"saturated"``).

When the previous call left every input free, the call first tries the unconstrained optimum
``x = K w + k0`` (precomputed ``K = inv(H) A^T W^2``); inside the box it is the answer.  For an
ill-conditioned ``H`` (a rank-deficient ``A``, e.g. a flat vehicle: ``cond(H) ~ |A|^2 / eps``)
every free-set solve gets one step of iterative refinement, which keeps the KKT residual at
round-off level.

Per call no Python object is created and nothing is retained: the state is one preallocated
float64 buffer passed by address, results are views into it, and the Python wrapper makes one
compiled call.  (numba's unboxing of the wrench array itself allocates a 48-byte record and
frees it before the call returns.)
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from itertools import combinations

import numpy as np

from hoverkit.alloc.allocation import (
    check_preferred_in_bounds,
    wrench_limits_of,
)
from hoverkit.alloc.allocation_data import (
    check_regularization,
    preferred_input,
    thrust_unit,
    tolerance_at_scale,
    wrench_null_space,
    wrench_vector,
    wrench_weights,
)
from hoverkit.arguments import count, positive_finite, real_vector, require_instance, vehicle_fix
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.linalg import RankDecision
from hoverkit.numerics.tolerances import (
    ALLOCATION_ROUND_OFF,
    DUAL_RTOL,
    RANK_RTOL,
    REFINE_CONDITION,
    WLS_REGULARIZATION,
    WRENCH_TOLERANCE,
)

MAX_ROTORS = 12
OK, SATURATED, ITERATION_LIMIT, INVALID_INPUT, UNREACHABLE = 0, 1, 2, 3, 4
#: The name of each status code, from the one vocabulary (:data:`hoverkit.results.
#: STATUS_MEANINGS`): ``ITERATION_LIMIT`` is a ``"solver_error"`` (its reason:
#: :data:`STATUS_REASONS`).
STATUS_NAMES = ("ok", "saturated", "solver_error", "invalid_input", "unreachable")
#: Why a call gave no answer, per status code ("" for the answers).
STATUS_REASONS = (
    "",
    "",
    "the active-set iteration cap (max_iterations) was reached: the command is the best "
    "feasible iterate",
    "the wrench was not finite or beyond the stated limits: the previous command is kept",
    "",
)

_KERNEL = None
_FLOAT64 = np.dtype(np.float64)


def _kernel():
    """The compiled entry points ``(solve, solve_out)``, loaded on first use."""
    global _KERNEL
    if _KERNEL is None:
        from hoverkit.alloc import _rt_kernel

        _KERNEL = _rt_kernel
    return _KERNEL


def free_set_inverses(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(offsets, table)``: ``inv(H[F, F])`` for every subset ``F`` of ``range(n)``, row-major.

    Subset ``F`` is the bit mask ``sum(1 << i for i in F)``; its inverse occupies
    ``table[offsets[mask] : offsets[mask] + |F|^2]`` with rows and columns in increasing index
    order.  Each inverse is refined by one Newton step ``X <- X (2 I - H_FF X)``.
    """
    n = H.shape[0]
    count = 1 << n
    sizes = np.array([bin(m).count("1") for m in range(count)])
    offsets = np.zeros(count, dtype=np.int64)
    offsets[1:] = np.cumsum(sizes[:-1] ** 2)
    table = np.zeros(int(np.sum(sizes**2)))
    for k in range(1, n + 1):
        masks = [sum(1 << i for i in c) for c in combinations(range(n), k)]
        idx = np.array([[i for i in range(n) if m >> i & 1] for m in masks])
        sub = H[idx[:, :, None], idx[:, None, :]]
        inv = np.linalg.inv(sub)
        inv = inv @ (2 * np.eye(k) - sub @ inv)
        for m, x in zip(masks, inv, strict=True):
            table[offsets[m] : offsets[m] + k * k] = x.ravel()
    return offsets, table


def free_set_ranges(M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(projectors, pseudo_inverses, norms)`` of ``M[:, F]`` (``M`` is 6 x n) for every
    subset ``F`` of its columns, by bit mask.

    Row ``mask`` of ``projectors`` (``2^n x 36``) is the orthogonal projector (6 x 6, row-major)
    onto the range of ``M[:, F]``; row ``mask`` of ``pseudo_inverses`` (``2^n x 6 n``) holds
    ``pinv(M[:, F])`` (``|F| x 6``, rows in increasing column order, row-major, zero-padded).
    Both use the one rank rule (:func:`hoverkit.numerics.linalg.row_space`): the singular values
    above ``RANK_RTOL`` times the largest.  ``norms[mask]`` is ``|pinv(M[:, F])|_2`` (1 over
    the smallest kept singular value; 0 for rank 0).
    """
    m, n = M.shape
    projectors = np.zeros((1 << n, m * m))
    inverses = np.zeros((1 << n, m * n))
    norms = np.zeros(1 << n)
    for k in range(1, n + 1):
        masks = [sum(1 << i for i in c) for c in combinations(range(n), k)]
        idx = np.array([[i for i in range(n) if mk >> i & 1] for mk in masks])
        U, sv, Vt = np.linalg.svd(M[:, idx].transpose(1, 0, 2), full_matrices=False)
        keep = sv > RANK_RTOL * sv[:, :1]  # (count, min(m, k)); rank 0 where sv[0] == 0
        Uk = U * keep[:, None, :]
        projectors[masks] = (Uk @ Uk.transpose(0, 2, 1)).reshape(len(masks), m * m)
        inv_sv = np.where(keep, 1.0 / np.where(keep, sv, 1.0), 0.0)
        pinv = Vt.transpose(0, 2, 1) @ (inv_sv[:, :, None] * U.transpose(0, 2, 1))  # k x m
        inverses[masks, : k * m] = pinv.reshape(len(masks), k * m)
        norms[masks] = np.max(inv_sv, axis=1, initial=0.0)
    return projectors, inverses, norms


def rotor_ids(ids) -> frozenset[int]:
    """``ids`` (an iterable of integer rotor ids; numpy integers too) as a frozenset; raises
    :class:`RotorIdError` for a str, a number instead of a collection, or an item that is not
    an integer (a float, a bool, a str)."""
    if isinstance(ids, str | bytes) or not isinstance(ids, Iterable):
        raise RotorIdError(
            f"failed rotor ids {ids!r} must be a collection of integer ids, e.g. {{3}} or [3, 6]"
        )
    items = list(np.asarray(ids).ravel()) if isinstance(ids, np.ndarray) else list(ids)
    for rid in items:
        if isinstance(rid, bool | np.bool_) or not isinstance(rid, int | np.integer):
            raise RotorIdError(f"rotor id {rid!r} is not an integer; give integer ids, e.g. 3")
    return frozenset(int(i) for i in items)


def _checked_options(vehicle: Vehicle, max_iterations: int, tolerance: float) -> float:
    """Raise :class:`OptionError` for a vehicle or option the allocator cannot take; returns
    ``tolerance`` [N, N m] as a float."""
    require_instance(
        vehicle, Vehicle, function="RealtimeAllocator", argument="vehicle", fix=vehicle_fix(vehicle)
    )
    if vehicle.tiltable:
        raise OptionError(
            f"{vehicle.name} has tiltable units; the real-time allocator is for fixed rotors "
            "only -- use allocate(vehicle, wrench) (the vector allocation A') instead"
        )
    if vehicle.n > MAX_ROTORS:
        raise OptionError(
            f"{vehicle.name} has {vehicle.n} rotors; the real-time allocator takes at most "
            f"{MAX_ROTORS} (it tabulates all 2^n free sets) -- use allocate() instead"
        )
    count("max_iterations", max_iterations, low=1)
    return positive_finite("tolerance", tolerance, unit="N, N m")


class RealtimeAllocator:
    """Exact ``wls`` allocation at kHz rates, with O(1) switching between failure sets.

    Parameters
    ----------
    vehicle : Vehicle
        A fixed-rotor vehicle with at most :data:`MAX_ROTORS` rotors.
    weights : 6 numbers, optional
        Wrench weights ``W`` (default 1).
    regularization : float
        ``eps`` (default 1e-6), as in :func:`hoverkit.alloc.allocation.allocate`.
    preferred : array or {id: N}, optional
        ``u_pref`` [N] (default mid-range).
    max_iterations : int
        Active-set iterations per call before giving up with :data:`ITERATION_LIMIT` (named
        ``"solver_error"``).
    tolerance : float
        Largest ``|w - A u|`` entry [N or N m] still counted as produced, and largest component
        of ``w`` outside the range of ``A`` still counted as reachable (default
        :data:`~hoverkit.numerics.tolerances.WRENCH_TOLERANCE`; at least
        ``ALLOCATION_ROUND_OFF`` x the largest healthy thrust bound x the healthy rotor count,
        as ``allocate``).
    hover_wrench : 6 numbers, optional
        The wrench whose allocation is the initial command (default ``(0, 0, m g, 0, 0, 0)``);
        it is what an invalid first wrench falls back to.

    Notes
    -----
    ``allocate(w)`` returns the command ``u`` [N] (one entry per rotor of ``vehicle``, column
    order ``ids``; failed rotors get 0).  The returned array is the allocator's own buffer,
    overwritten by the next call -- copy it, or pass ``out=``.  After each call ``status`` is one
    of :data:`OK` (the wrench is produced: every ``|w - A u|`` entry within ``tolerance``, rotors
    at a bound or not), :data:`SATURATED` (the bounds keep the wrench out of reach: ``u`` is
    the optimum within them and ``unallocated`` tells how much of the wrench was lost),
    :data:`UNREACHABLE` (the wrench has a component above ``tolerance`` that no thrusts produce,
    along :attr:`unreachable`), :data:`ITERATION_LIMIT` (``"solver_error"``: the best feasible
    iterate) or :data:`INVALID_INPUT` (NaN/inf in the wrench, or an entry beyond
    :func:`~hoverkit.alloc.allocation.wrench_limits` of the healthy rotors: the previous command
    is kept, and ``unallocated`` is zero) -- the words and meaning of
    ``allocate(..., method="wls")`` (:attr:`status_name`, :attr:`status_reason`).  When the
    regularization's bias exceeds ``tolerance`` the command is the ``eps -> 0`` limit on its
    face, as ``allocate`` gives (module docstring).
    Which rotors sit at a bound is :attr:`saturated` / :attr:`saturation`.  The output is
    always within the bounds and finite.

    Threads: an allocator is not thread-safe -- every call writes its one state buffer (the
    warm start, the results, the returned array).  Use one allocator per thread (they are
    independent; construction takes milliseconds), or at least give each thread its own
    ``out=`` array and never share the allocator between threads that call it at the same time.
    ``out`` must stay writable: an array made read-only is refused (:class:`OptionError`).
    """

    __slots__ = (
        "vehicle",
        "ids",
        "n",
        "status",
        "_data",
        "_u",
        "_achieved",
        "_unallocated",
        "_ws",
        "_layout",
        "_lower",
        "_upper",
        "_base_lo",
        "_base_hi",
        "_rate",
        "_failed",
        "_eps",
        "_preferred",
        "_hover_wrench",
        "_entry",
        "_entry_into",
        "_address",
        "_out",
        "_out_address",
        "_H",
        "_G",
        "_tolerance",
        "_A",
        "_rank",
        "_null",
        "__weakref__",
    )

    def __init__(
        self,
        vehicle: Vehicle,
        *,
        weights: Sequence[float] | None = None,
        regularization: float = WLS_REGULARIZATION,
        preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None = None,
        max_iterations: int = 100,
        tolerance: float = WRENCH_TOLERANCE,
        hover_wrench: Sequence[float] | None = None,
    ) -> None:
        self._tolerance = _checked_options(vehicle, max_iterations, tolerance)
        W = wrench_weights(weights)
        eps = check_regularization(regularization)
        u_pref = preferred_input(vehicle, preferred)
        check_preferred_in_bounds(vehicle, u_pref)
        hover = (
            np.array([0.0, 0.0, vehicle.weight, 0.0, 0.0, 0.0])
            if hover_wrench is None
            else wrench_vector(hover_wrench, "hover_wrench")
        )
        n = vehicle.n
        A = np.asarray(vehicle.wrench_matrix, dtype=float)
        H = A.T @ ((W**2)[:, None] * A) + eps * np.eye(n)
        self._H, self._G, self._A = H, A.T * (W**2)[None, :], A  # G = A^T W^2 (n x 6)
        self.vehicle, self.ids, self.n = vehicle, vehicle.ids, n
        self._lower = np.asarray(vehicle.lower, dtype=float)
        self._upper = np.asarray(vehicle.upper, dtype=float)
        self._eps, self._preferred = eps, u_pref
        self._base_lo, self._base_hi = self._lower.copy(), self._upper.copy()
        self._rate: np.ndarray | None = None
        self._failed: frozenset[int] = frozenset()
        self._fill_state(W, max_iterations)
        self._bind_entry_points()
        self.status = OK
        self._hover_wrench = hover
        self._start_from(np.clip(u_pref, self._lower, self._upper))
        self._refresh_shortcut()
        self._refresh_null_space()
        self.allocate(hover)

    # --- buffer helpers ---------------------------------------------------------------------
    def _fill_state(self, W: np.ndarray, max_iterations: int) -> None:
        """Lay out the state buffer (header, blocks, free-set tables) and fill what does not
        depend on the failure set."""
        k, n, H, A = _kernel(), self.n, self._H, self._A
        offsets, table = free_set_inverses(H)
        projectors, pseudo_inverses, norms = free_set_ranges(W[:, None] * A)
        sizes = {"G": 6 * n, "C0": n, "HM": n * n, "LO": n, "HI": n, "AM": 6 * n}
        sizes |= {"INV": len(offsets), "WS": n, "U": n, "X": n, "R": n, "F": n, "ACH": 6}
        sizes |= {"UN": 6, "IDX": n, "KF": 6 * n, "K0": n, "NL": 36, "PA": 36, "WV": 6}
        sizes |= {"PN": norms.size, "PF": projectors.size}
        layout, pos = {}, k.HEADER
        for name, size in sizes.items():
            layout[name], pos = pos, pos + size
        # the blocks of the rare limit step after the inverses (the hot data stays together)
        layout["RS"] = pos + len(table)
        layout["PI"] = layout["RS"] + 6
        data = np.zeros(layout["PI"] + pseudo_inverses.size)
        data[k.N], data[k.SIZE] = n, len(data)
        for name, start in layout.items():
            data[getattr(k, name)] = start
        data[k.MAXIT], data[k.DTOL] = max_iterations, DUAL_RTOL
        data[k.EPS], data[k.WMIN] = self._eps, float(np.min(W))
        # an ill-conditioned H (rank-deficient A: flat vehicles, cond ~ |A|^2 / eps) needs one
        # refinement step per solve for a KKT residual at round-off level
        data[k.REFINE] = 1.0 if np.linalg.cond(H) > REFINE_CONDITION else 0.0
        bound = max(np.abs(self._lower).max(), np.abs(self._upper).max())
        data[k.HSCALE] = float(np.max(np.abs(H).sum(axis=1)) * bound)
        self._layout, self._data = layout, data
        for name, values in (
            ("G", self._G.ravel()),
            ("C0", -self._eps * self._preferred),
            ("HM", H.ravel()),
            ("LO", self._lower),
            ("HI", self._upper),
            ("AM", A.T.ravel()),  # rotor-major: A[r, i] at 6 i + r
            ("INV", offsets + pos),
            ("WV", W),
            ("PF", projectors.ravel()),
            ("PI", pseudo_inverses.ravel()),
            ("PN", norms),
        ):
            self._put(name, values)
        data[pos : pos + len(table)] = table
        self._u, self._achieved = self._view("U", n), self._view("ACH", 6)
        self._unallocated, self._ws = self._view("UN", 6), self._view("WS", n)

    def _bind_entry_points(self) -> None:
        """The compiled functions without numba's type dispatch (about 0.15 us less per call);
        the state goes by address (no per-call record for it).  :meth:`allocate` checks the
        wrench's rank and dtype first, the kernel its length and stride."""
        k = _kernel()
        overload = getattr(k.solve_at, "overloads", {}).get(k.solve_at.signatures[0])
        self._entry = getattr(overload, "entry_point", None) or k.solve_at
        overload = getattr(k.solve_into, "overloads", {}).get(k.solve_into.signatures[0])
        self._entry_into = getattr(overload, "entry_point", None) or k.solve_into
        self._out = None
        self._out_address = 0
        self._address = int(self._data.ctypes.data)

    def _put(self, name: str, values: np.ndarray) -> None:
        start = self._layout[name]
        self._data[start : start + len(values)] = values

    def _view(self, name: str, size: int) -> np.ndarray:
        start = self._layout[name]
        return self._data[start : start + size]

    def _start_from(self, u: np.ndarray) -> None:
        """Set the current iterate to ``u`` (inside the bounds) and its working set."""
        lo, hi = self._view("LO", self.n), self._view("HI", self.n)
        u = np.clip(u, lo, hi)
        ws = np.where(lo == hi, 2.0, np.where(u <= lo, -1.0, np.where(u >= hi, 1.0, 0.0)))
        self._u[:] = u
        self._ws[:] = ws
        k = _kernel()
        for slot, code in ((k.FREEM, 0.0), (k.LOWM, -1.0), (k.UPM, 1.0)):
            self._data[slot] = float(sum(1 << i for i in range(self.n) if ws[i] == code))

    def _refresh_shortcut(self) -> None:
        """The all-free solution ``x_F = K w + k0`` for the current bounds and ``u_pref``.

        ``F`` are the movable inputs (lower < upper); ``K = inv(H_FF) G_F`` and
        ``k0 = -inv(H_FF) (c0_F + H_FX u_X)`` with ``X`` the inputs held at a fixed value.
        """
        k = _kernel()
        lo, hi = self._view("LO", self.n), self._view("HI", self.n)
        movable = lo < hi
        fixed = ~movable
        c0 = self._view("C0", self.n)
        H = self._H
        F = np.flatnonzero(movable)
        H_FF = H[np.ix_(F, F)]
        K = np.linalg.solve(H_FF, self._G[F]) if len(F) else np.zeros((0, 6))
        rhs = c0[F] + H[np.ix_(F, np.flatnonzero(fixed))] @ lo[fixed]
        k0 = -np.linalg.solve(H_FF, rhs) if len(F) else np.zeros(0)
        self._put("KF", K.ravel())
        self._put("K0", k0)
        self._data[k.FASTM] = float(sum(1 << int(i) for i in F))
        self._data[k.FIXNZ] = float(sum(1 << i for i in range(self.n) if fixed[i] and lo[i] != 0.0))

    def _refresh_null_space(self) -> None:
        """The rank and left null space of the healthy rotors' ``A`` (the one rank rule), the
        wrench tolerance and the wrench limits, written for the kernel's status."""
        k = _kernel()
        healthy = [i for i, rid in enumerate(self.ids) if rid not in self._failed]
        A = self._A[:, healthy]
        lo, hi = self._lower[healthy], self._upper[healthy]
        # the tolerance and the wrench limits of allocate(vehicle.without(failed), ...)
        unit = thrust_unit(lo, hi)
        self._data[k.WTOL] = tolerance_at_scale(
            self._tolerance, unit, len(healthy), ALLOCATION_ROUND_OFF
        )
        self._data[k.FLIM], self._data[k.MLIM] = wrench_limits_of(lo, hi, A[3:])
        decision, null = wrench_null_space(A)
        self._rank, self._null = decision, null
        null.setflags(write=False)
        self._put("NL", null.ravel())
        self._data[k.NK] = float(len(null))
        W = self._view("WV", 6)
        # orthonormal rows spanning W times the range of A (the complement of the null space,
        # whose dimension is known: no second rank decision)
        produced = np.linalg.svd(null, full_matrices=True)[2][len(null) :] if len(null) else None
        produced = np.eye(6) if produced is None else produced
        Q = np.linalg.qr((produced * W[None, :]).T)[0].T if len(produced) else produced
        self._put("PA", (Q.T @ Q).ravel())
        # the all-free set spans the range of A: an optimum with it free needs no status test
        fast = int(self._data[k.FASTM])
        start = self._layout["PF"] + 36 * fast
        spans = round(float(np.trace(self._data[start : start + 36].reshape(6, 6)))) == len(Q)
        self._data[k.FULLM] = float(fast) if spans else -1.0

    # --- the hot path -----------------------------------------------------------------------
    def allocate(self, wrench: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The command ``u`` [N] for ``wrench`` = ``(fx, fy, fz, mx, my, mz)`` [N, N m].

        ``wrench`` is best a contiguous float64 array of 6 (anything else is converted, slowly).
        Returns the internal buffer (overwritten by the next call) or ``out`` when given
        (float64, length ``n``).  Sets :attr:`status`.
        """
        # numba's bare entry point checks only the item size, so check the rank and dtype here
        # (the kernel checks length and stride); anything else is converted first
        try:
            fast = wrench.ndim == 1 and wrench.dtype is _FLOAT64
        except AttributeError:
            fast = False
        if self._rate is not None:
            return self._allocate_rate_limited(wrench, out)
        if out is None:
            status = self._entry(wrench, self._address) if fast else -1
            if status < 0:
                status = self._entry(self._coerce(wrench), self._address)
                if status < 0:
                    self._bad_shape(wrench)
            self.status = status
            return self._u
        if out is not self._out or not out.flags.writeable:  # made read-only since: refused
            self._adopt(out)
        status = self._entry_into(wrench, self._address, self._out_address) if fast else -1
        if status < 0:
            status = self._entry_into(self._coerce(wrench), self._address, self._out_address)
            if status < 0:
                self._bad_shape(wrench)
        self.status = status
        return out

    def _allocate_rate_limited(self, wrench, out) -> np.ndarray:
        """:meth:`allocate` on this call's box (:meth:`set_rate_limit`), the bounds of the
        failure set restored after it."""
        rate, u = self._rate, self._u
        lo = np.maximum(self._base_lo, u - rate)
        hi = np.minimum(self._base_hi, u + rate)
        self._put("LO", lo)
        self._put("HI", hi)
        # the warm start's working set on this box: a rotor at a bound of it is held there (one
        # whose box is a point too, with its value: it is never freed), the others free; the
        # failure set's fixed rotors stay out of every set
        fixed = self._base_lo == self._base_hi
        low = ~fixed & (u <= lo)
        up = ~fixed & ~low & (u >= hi)
        free = ~fixed & ~low & ~up
        k = _kernel()
        for slot, mask in ((k.FREEM, free), (k.LOWM, low), (k.UPM, up)):
            self._data[slot] = float(sum(1 << i for i in np.flatnonzero(mask)))
        saved, self._rate = self._rate, None
        try:
            return self.allocate(wrench, out)
        finally:
            self._rate = saved
            self._put("LO", self._base_lo)
            self._put("HI", self._base_hi)

    def _adopt(self, out) -> None:
        """Check ``out`` and remember its address (the next calls with it pass the address)."""
        if not (
            isinstance(out, np.ndarray)
            and out.dtype == np.float64
            and out.ndim == 1
            and len(out) == self.n
            and out.flags.c_contiguous
            and out.flags.writeable
        ):
            shape = getattr(out, "shape", None)
            raise OptionError(
                f"out must be a writable contiguous float64 array of length {self.n}; got "
                f"{type(out).__name__} of shape {shape}"
            )
        self._out = out  # keeps it alive, so its address stays valid
        self._out_address = int(out.ctypes.data)

    def _coerce(self, wrench) -> np.ndarray:
        """``wrench`` as a contiguous float64 array of 6, by the public rule (``real_vector``:
        6 real numbers, no strings or booleans, never flattened); not-finite entries pass, the
        kernel answers them ``invalid_input``."""
        return real_vector(wrench, name="wrench", finite=False)

    def _bad_shape(self, wrench) -> None:
        raise OptionError(
            f"wrench has {np.size(wrench)} entries; give 6 (fx, fy, fz [N], mx, my, mz [N m])"
        )

    # --- results of the last call -----------------------------------------------------------
    @property
    def u(self) -> np.ndarray:
        """The last command [N] (a read-through view; one entry per rotor id in ``ids``)."""
        return self._u

    @property
    def achieved(self) -> np.ndarray:
        """``A u`` of the last command (view)."""
        return self._achieved

    @property
    def unallocated(self) -> np.ndarray:
        """``w - A u`` of the last call (view; zeros after an invalid input) -- for anti-windup."""
        return self._unallocated

    @property
    def saturation(self) -> np.ndarray:
        """Per rotor (view): -1 at its lower bound, +1 at its upper, 0 inside, 2 failed/fixed."""
        return self._ws

    @property
    def saturated(self) -> tuple[int, ...]:
        """Ids of the rotors at a bound after the last call (not failed ones)."""
        return tuple(rid for rid, s in zip(self.ids, self._ws, strict=True) if s in (-1.0, 1.0))

    @property
    def status_name(self) -> str:
        """``"ok"``, ``"saturated"``, ``"unreachable"`` (as ``allocate``), ``"solver_error"``
        (the iteration cap) or ``"invalid_input"``: :data:`STATUS_NAMES`."""
        return STATUS_NAMES[self.status]

    @property
    def status_reason(self) -> str:
        """Why the last call gave no answer (``""`` after an answer): :data:`STATUS_REASONS`."""
        return STATUS_REASONS[self.status]

    @property
    def rank(self) -> int:
        """Rank of the healthy rotors' ``A`` (the rule of :mod:`hoverkit.numerics.linalg`)."""
        return self._rank.rank

    @property
    def rank_decision(self) -> RankDecision:
        """That rank with its singular values (relative: each block's to its own reference,
        :func:`~hoverkit.alloc.allocation_data.wrench_null_space`); ``deciding_value`` is the
        one behind the decision."""
        return self._rank

    @property
    def unreachable(self) -> np.ndarray:
        """Orthonormal rows (k x 6) spanning the wrenches no thrusts of the healthy rotors
        produce (read-only; as ``AllocationResult.unreachable``)."""
        return self._null

    @property
    def iterations(self) -> int:
        """Active-set iterations of the last call."""
        return int(self._data[_kernel().ITER])

    @property
    def failed(self) -> frozenset[int]:
        """The ids currently failed (held at 0)."""
        return self._failed

    @property
    def preferred(self) -> np.ndarray:
        """``u_pref`` [N] in column order (failed rotors included)."""
        return self._preferred.copy()

    # --- failure sets -----------------------------------------------------------------------
    def set_failed(
        self,
        ids: Iterable[int],
        *,
        preferred: Sequence[float] | Mapping[int, float] | np.ndarray | None = None,
    ) -> None:
        """Switch to the failure set ``ids`` (rotor ids of ``vehicle``; ``()`` for none).

        No free-set inverse is computed (they are all precomputed): the failed inputs are held
        at 0, the others keep their last command and active set (the warm start); the all-free
        shortcut and the left null space of the healthy rotors' ``A`` (:attr:`unreachable`)
        are recomputed (a few microseconds).  ``preferred`` optionally replaces ``u_pref`` for
        the healthy rotors (an array over them, or ``{id: N}``); by default they keep theirs,
        which equals a fresh allocator on ``vehicle.without(ids)``.
        """
        ids = rotor_ids(ids)
        for rid in sorted(ids):
            if rid not in self.ids:
                raise RotorIdError(
                    f"rotor id {rid!r} is not a rotor of this allocator's {self.vehicle.name} "
                    f"(ids: {','.join(map(str, self.ids))})"
                )
        if len(ids) >= self.n:
            raise RotorIdError(f"failing rotors {sorted(ids)} leaves no rotor; fail fewer rotors")
        if preferred is not None:
            healthy = self.vehicle.without(ids) if ids else self.vehicle
            u_h = preferred_input(healthy, preferred)
            check_preferred_in_bounds(healthy, u_h)
            for rid, value in zip(healthy.ids, u_h, strict=True):
                self._preferred[self.vehicle.index(rid)] = value
            self._put("C0", -self._eps * self._preferred)
        failed_mask = np.array([rid in ids for rid in self.ids])
        self._base_lo = np.where(failed_mask, 0.0, self._lower)
        self._base_hi = np.where(failed_mask, 0.0, self._upper)
        self._put("LO", self._base_lo)
        self._put("HI", self._base_hi)
        self._start_from(np.where(failed_mask, 0.0, self._u))
        self._refresh_shortcut()
        self._failed = ids
        self._refresh_null_space()

    def set_rate_limit(self, du_max: Sequence[float] | float | None) -> None:
        """Limit each rotor's change per call [N]: every later command stays within
        ``[max(lo, u_prev - du_max), min(hi, u_prev + du_max)]``, ``u_prev`` the last command
        (a motor's slew rate times the call period; hk_set_rate_limit in the C export).

        ``du_max`` is one number for every rotor or one per rotor in ``ids`` order, each >= 0
        or ``inf`` (no limit); ``None`` removes the limits.  The optimum is that of the ``wls``
        QP on this box; a rotor whose box is a point this call is held there.
        """
        if du_max is None:
            if self._rate is not None:  # the working set back on the failure set's bounds
                self._rate = None
                self._start_from(self._u.copy())
            return
        if isinstance(du_max, (int, float, np.integer, np.floating)) and not isinstance(
            du_max, (bool, np.bool_)
        ):
            rate = np.full(self.n, float(du_max))
        else:
            labels = tuple(f"rotor {rid}" for rid in self.ids)
            rate = real_vector(
                du_max, name="du_max", size=self.n, labels=labels, units="N", finite=False
            )
        if np.any(np.isnan(rate)) or np.any(rate < 0):
            raise OptionError(
                f"du_max {list(rate)}: give limits >= 0 N per call (inf for none), one number or "
                f"{self.n} (one per rotor in ids order)"
            )
        self._rate = None if np.all(np.isinf(rate)) else rate.astype(float).copy()

    def __repr__(self) -> str:
        failed = f", failed={sorted(self._failed)}" if self._failed else ""
        return f"RealtimeAllocator({self.vehicle.name}, n={self.n}{failed})"
