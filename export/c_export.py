"""The embedded allocator: C99 source of :class:`~hoverkit.alloc.realtime.RealtimeAllocator`.

:func:`export_c` writes ``DIR/<prefix>_alloc.h``, ``DIR/<prefix>_alloc.c``, a ``README`` and an
example ``main.c`` for one fixed-rotor vehicle: the ``wls`` QP
``min ||W (A u - w)||^2 + eps ||u - u_pref||^2``, ``lower <= u <= upper`` with the weights,
regularization, preferred input, tolerance and iteration cap of a ``RealtimeAllocator`` built
with the same options, solved by the same primal active-set method (Nocedal & Wright, Algorithm
16.3, on bounds; :mod:`hoverkit.alloc._rt_kernel`) with the same status rules.

Every call first tries the unconstrained optimum on the movable rotors, ``x = K w + k0``
(``K``, ``k0`` from the SVD of ``W A_F`` in ``hk_set_failed``: exact however ill-conditioned
``H`` is); inside the box it is the answer, else the active-set method starts from it clipped to
the box (a feasible point, the clipped rotors held), usually on the optimum's face.  The optimum
is unique, so the path changes nothing but the iteration count.  Two strategies solve
``H_FF x = r`` on the free set ``F``:

* ``tables`` -- the inverse of every free set's ``H_FF`` (``2^n`` of them), with the projector
  onto the range of ``W A_F``, its pseudo-inverse and that one's norm, precomputed here (the
  tables of :func:`~hoverkit.alloc.realtime.free_set_inverses` and
  :func:`~hoverkit.alloc.realtime.free_set_ranges`, the real-time allocator's own);
* ``online`` -- a Cholesky factor of ``H_FF`` kept across calls and changed by one row and
  column per active-set step (append a row; remove one by a rank-one update of the trailing
  block -- the factor updates of DAQP, Arnstrom, Bemporad & Axehill, IEEE TAC 2022), with the
  projector and pseudo-inverse of ``W A_F`` from a one-sided Jacobi SVD when a wrench is not
  met (a Gram-Schmidt basis first; the SVD where a pivot is near the rank rule's threshold).
  No table: up to :data:`MAX_C_ROTORS` rotors.  The Cholesky solve is backward stable, so it
  takes no refinement step (the tables' explicit inverses take one on an ill-conditioned ``H``,
  as the Python kernel does).

``tables="auto"`` takes the tables when they fit :data:`TABLE_BUDGET_BYTES`.  The failure set's
data (the null space of the healthy rotors' ``A``, the projector onto the range of ``W A``, the
all-free shortcut, the wrench tolerance and limits) are computed by ``hk_set_failed`` in C
(double precision), as :meth:`RealtimeAllocator.set_failed` computes them in Python.

The vehicle's name and the version enter the files through
:mod:`~hoverkit.formats.text_escaping` (:func:`~hoverkit.formats.text_escaping.c_comment` in the C,
:func:`~hoverkit.formats.text_escaping.plain_line` in the ``README``), and the templates are
filled in one pass, so no name ends a comment or is read as a ``@PLACEHOLDER@``.

``float32=True`` writes ``float`` arithmetic (``hk_set_failed`` and the status's projections
stay in double). On a vehicle whose ``H`` is ill-conditioned (``cond(H)`` above
:data:`~hoverkit.numerics.tolerances.FLOAT32_MAX_CONDITION`: a planar octorotor's is 8e6, ``A``
having a null space) float round-off times the condition would pass 1e-3 N along the near-null
space of ``A``, where ``eps`` alone decides the inputs (a float Cholesky solve put the
octorotor's thrusts 4 N from the optimum, its wrench within 2e-4 N); there each active-set step
solves its free set through the SVD of ``W A_F`` instead (``HK_SVD_SOLVE``: the shortcut's
formula, no ``H`` to invert, the SVD in double; online strategy), at a Jacobi SVD per step: the
octorotor's wrench then stays within 2.3e-5 N of the double optimum (1000 saturating wrenches,
intact and each single failure). Its thrusts still do not (3 N apart on saturated calls whose
objectives differ by 5e-4 of their value, below float's resolution of the residual), so ``export
--c --float32`` refuses such a vehicle; the PX4 class (:mod:`~hoverkit.export.px4_allocator`),
judged by its wrench, takes the SVD solve.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import ClassVar

import numpy as np

from hoverkit.alloc.allocation import MIN_MOMENT_ARM, WRENCH_LIMIT_FACTOR, check_preferred_in_bounds
from hoverkit.alloc.allocation_data import (
    check_regularization,
    preferred_input,
    wrench_vector,
    wrench_weights,
)
from hoverkit.alloc.realtime import MAX_ROTORS, free_set_inverses, free_set_ranges
from hoverkit.arguments import count, positive_finite
from hoverkit.errors import OptionError
from hoverkit.formats.text_escaping import c_comment, c_identifier_prefix, plain_line
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import (
    ALLOCATION_ROUND_OFF,
    C_JACOBI_RTOL,
    C_JACOBI_RTOL_FLOAT,
    DUAL_RTOL,
    FLOAT32_DUAL_RTOL,
    FLOAT32_MAX_CONDITION,
    FLOAT32_ROUND_OFF,
    RANK_RTOL,
    REFINE_CONDITION,
    ROUND_OFF_RTOL,
    SOLVED_RTOL,
    WLS_REGULARIZATION,
    WRENCH_TOLERANCE,
)
from hoverkit.results import Result
from hoverkit.vocabulary import STRATEGIES

#: The flash budget of ``tables="auto"`` [bytes]: most autopilots spare 64 KB for one module.
TABLE_BUDGET_BYTES = 64 * 1024
#: The most rotors of a generated allocator (the working set is a 32-bit mask per kind).
MAX_C_ROTORS = 32
#: Jacobi sweeps of the rare-path SVD (6 x n; it converges quadratically, in 5 to 8).
SVD_SWEEPS = 30
#: The online status's Gram-Schmidt basis of range(W A_F) (module ``hk_face_basis``) takes a
#: pivot above ``GS_ACCEPT x RANK_RTOL x sqrt(|F|)`` times the first one as rank and stops
#: below ``GS_STOP x RANK_RTOL`` times it; in between the SVD applies the rank rule itself
#: (a pivoted Gram-Schmidt pivot is within a small factor of its singular value).
GS_ACCEPT = 100.0
GS_STOP = 0.001
_TEMPLATES = ("hk_alloc.h", "hk_alloc.c")


@dataclasses.dataclass(frozen=True, kw_only=True)
class CExport(Result):
    """What :func:`export_c` wrote.

    ``table_bytes`` is the constant data in bytes (``free_set_bytes`` of it the free-set
    tables), ``worst_case_flops`` the stated bound per ``hk_allocate`` call at
    ``max_iterations`` iterations.
    """

    vehicle: str
    directory: str
    files: tuple[str, ...]
    prefix: str
    rotors: int
    ids: tuple[int, ...]
    real: str
    strategy: str
    table_bytes: int
    free_set_bytes: int
    max_iterations: int
    worst_case_flops: int
    refine: bool
    svd_solve: bool

    _dict_fields: ClassVar[tuple[str, ...]] = (
        "vehicle",
        "directory",
        "files",
        "prefix",
        "rotors",
        "ids",
        "real",
        "strategy",
        "table_bytes",
        "free_set_bytes",
        "max_iterations",
        "worst_case_flops",
        "refine",
        "svd_solve",
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class _QP:
    """The numbers of the generated allocator (double precision, column order of ``ids``)."""

    A: np.ndarray  # 6 x n
    H: np.ndarray  # n x n
    W: np.ndarray
    eps: float
    u_pref: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    hover: np.ndarray
    tolerance: float
    refine: bool
    hscale: float


def free_set_table_bytes(n: int, real_bytes: int, dense: bool = False) -> int:
    """Bytes of the free-set tables of an ``n``-rotor allocator: ``inv(H_FF)`` (``n (n+1)
    2^(n-2)`` numbers), the projectors (36 per set), pseudo-inverses (``6 n`` per set) and their
    norms (1 per set) in ``real_bytes`` each, and the inverses' offsets (4 bytes per set).
    ``dense``: each inverse zero-padded to ``n x n`` at its rotors' indices (``n^2 2^n``
    numbers, no offsets), which a call multiplies without gathering the free set."""
    count = 1 << n
    if dense:
        return real_bytes * (n * n * count + count * (36 + 6 * n + 1))
    inverses = n * (n + 1) * (1 << max(n - 2, 0)) if n >= 2 else 1
    return real_bytes * (inverses + count * (36 + 6 * n + 1)) + 4 * count


def dense_inverses(n: int, real_bytes: int) -> bool:
    """Whether the tables store the inverses zero-padded (:func:`free_set_table_bytes`): when
    those fit :data:`TABLE_BUDGET_BYTES`."""
    return free_set_table_bytes(n, real_bytes, dense=True) <= TABLE_BUDGET_BYTES


def _qp(vehicle, weights, regularization, preferred, tolerance, hover_wrench) -> _QP:
    if not isinstance(vehicle, Vehicle):
        raise OptionError(f"vehicle {vehicle!r} is not a Vehicle; load one with load_vehicle")
    if vehicle.tiltable:
        raise OptionError(
            f"{vehicle.name} has tiltable units; the C allocator is for fixed rotors only"
        )
    if vehicle.n > MAX_C_ROTORS:
        raise OptionError(
            f"{vehicle.name} has {vehicle.n} rotors; the C allocator takes at most {MAX_C_ROTORS}"
        )
    W = wrench_weights(weights)
    eps = check_regularization(regularization)
    u_pref = preferred_input(vehicle, preferred)
    check_preferred_in_bounds(vehicle, u_pref)
    tol = positive_finite("tolerance", tolerance, unit="N, N m")
    hover = (
        np.array([0.0, 0.0, vehicle.weight, 0.0, 0.0, 0.0])
        if hover_wrench is None
        else wrench_vector(hover_wrench, "hover_wrench")
    )
    A = np.asarray(vehicle.wrench_matrix, dtype=float)
    H = A.T @ ((W**2)[:, None] * A) + eps * np.eye(vehicle.n)
    lower, upper = np.asarray(vehicle.lower, float), np.asarray(vehicle.upper, float)
    bound = max(np.abs(lower).max(), np.abs(upper).max())
    return _QP(
        A=A,
        H=H,
        W=W,
        eps=eps,
        u_pref=u_pref,
        lower=lower,
        upper=upper,
        hover=hover,
        tolerance=tol,
        refine=bool(np.linalg.cond(H) > REFINE_CONDITION),
        hscale=float(np.max(np.abs(H).sum(axis=1)) * bound),
    )


def choose_strategy(n: int, tables: str, real_bytes: int) -> str:
    """``"tables"`` or ``"online"`` for ``--tables auto|all|none`` (module docstring)."""
    if tables not in STRATEGIES:
        raise OptionError(f"--tables {tables!r}: give one of {', '.join(STRATEGIES)}")
    if tables == "none":
        return "online"
    if tables == "all":
        if n > MAX_ROTORS:
            raise OptionError(
                f"--tables all: {n} rotors need {free_set_table_bytes(n, real_bytes)} bytes of "
                f"tables; tables go up to {MAX_ROTORS} rotors -- give --tables none or auto"
            )
        return "tables"
    fits = n <= MAX_ROTORS and free_set_table_bytes(n, real_bytes) <= TABLE_BUDGET_BYTES
    return "tables" if fits else "online"


def worst_case_flops(
    n: int, strategy: str, refine: bool, max_iterations: int, svd_solve: bool = False
) -> int:
    """A bound on the floating-point operations of one ``hk_allocate`` call.

    Per active-set step: the right-hand side (``2 n^2``), the solve (tables ``2 n^2``; online
    ``4 n^2`` for the two triangular solves and ``6 n^2`` for a factor update), a refinement
    (tables on an ill-conditioned ``H``: ``2 n^2`` more plus a second solve), the ratio test and
    step (``6 n``) and the multipliers (``2 n^2``); before the loop the linear term and the
    shortcut (``24 n``), after it ``A u`` and the status: the projections (``600``) and,
    online, the Jacobi SVD of ``W A_F`` (``SVD_SWEEPS x 15 x (10 n + 24)``, its worst case).
    With ``svd_solve`` each step's solve is that SVD and ``12 n + 72`` more.
    """
    solve = 2 * n * n if strategy == "tables" else 4 * n * n + 6 * n * n
    if svd_solve:
        solve = SVD_SWEEPS * 15 * (10 * n + 24) + 12 * n + 72
    step = 2 * n * n + solve + 6 * n + 2 * n * n
    if refine:
        step += 2 * n * n + (2 * n * n if strategy == "tables" else 4 * n * n)
    status = 600 + (SVD_SWEEPS * 15 * (10 * n + 24) if strategy == "online" else 0)
    return int(max_iterations * step + 36 * n + status)


def _c_number(x: float, real: str) -> str:
    if real == "float":
        return f"{float(np.float32(x))!r}f" if float(x) != 0 else "0.0f"
    return repr(float(x))


def _c_array(name: str, values, ctype: str, real: str, per_line: int = 4) -> str:
    values = np.asarray(values).ravel()
    if ctype == "uint32_t":
        items = [f"{int(v)}u" for v in values]
        per_line = 10
    elif ctype == "hk_dbl":
        items = [repr(float(v)) for v in values]
    else:
        items = [_c_number(v, real) for v in values]
    if not items:
        items = ["0"]
    lines = [", ".join(items[i : i + per_line]) for i in range(0, len(items), per_line)]
    body = ",\n    ".join(lines)
    return f"static const {ctype} {name}[{len(items)}] = {{\n    {body}\n}};\n"


#: A real number's ``repr`` (not the integer flags such as ``HK_REFINE`` that ``#if`` reads).
_REAL_LITERAL = re.compile(r"[-+]?(\d+\.\d*|\d*\.\d+|\d+(?=e))(e[-+]?\d+)?")


def _data_section(
    qp: _QP, strategy: str, real: str, refine: bool, svd_solve: bool = False
) -> tuple[str, int]:
    """The C constant data and its size in bytes (the free-set tables included)."""
    n = qp.A.shape[1]
    A = qp.A
    rb = 4 if real == "float" else 8
    float32 = real == "float"
    arm = np.linalg.norm(A[3:], axis=0)
    macros = {
        "HK_EPS": repr(qp.eps),
        "HK_JACOBI_RTOL": repr(C_JACOBI_RTOL),
        "HK_DTOL": repr(FLOAT32_DUAL_RTOL if float32 else DUAL_RTOL),
        "HK_HSCALE": repr(qp.hscale),
        "HK_WMIN": repr(float(np.min(qp.W))),
        "HK_TOLERANCE": repr(qp.tolerance),
        "HK_ROUND_OFF": repr(FLOAT32_ROUND_OFF if float32 else ALLOCATION_ROUND_OFF),
        "HK_RANK_RTOL": repr(RANK_RTOL),
        "HK_SOLVED_RTOL": repr(SOLVED_RTOL),
        "HK_LIMIT_FACTOR": repr(WRENCH_LIMIT_FACTOR),
        "HK_MIN_ARM": repr(MIN_MOMENT_ARM),
        "HK_PIVOT_RTOL": repr(ROUND_OFF_RTOL),
        "HK_REAL_MAX": "FLT_MAX" if float32 else "DBL_MAX",
        "HK_REFINE": "1" if refine else "0",
        "HK_SVD_SOLVE": "1" if svd_solve else "0",
        "HK_GS_ACCEPT": repr(GS_ACCEPT),
        "HK_GS_STOP": repr(GS_STOP),
    }
    out = ["#include <float.h>\n"]
    # constants of hk_dbl's type, so that no float is promoted to double in a float build
    out += [
        f"#define {k} ((hk_dbl){v})" if _REAL_LITERAL.fullmatch(v) else f"#define {k} {v}"
        for k, v in macros.items()
    ]
    out += [
        "#if HK_SINGLE_FPU",
        f"#define HK_JACOBI_RTOL_RUN ((hk_dbl){C_JACOBI_RTOL_FLOAT!r})",
        "#define HK_TINY FLT_MIN",
        "#else",
        "#define HK_JACOBI_RTOL_RUN HK_JACOBI_RTOL",
        "#define HK_TINY DBL_MIN",
        "#endif",
    ]
    out.append(
        "\nstatic int hk_popcount(uint32_t m)\n{\n    int c = 0, i;\n"
        "    for (i = 0; i < 32; i++) c += (int)((m >> i) & 1u);\n    return c;\n}\n"
    )
    G = (A * (qp.W**2)[:, None]).T  # n x 6: A^T W^2, rotor-major
    blocks = [
        ("hk_H", qp.H, "hk_real"),
        ("hk_G", G, "hk_real"),
        ("hk_A", A.T, "hk_real"),
        ("hk_W", qp.W, "hk_dbl"),
        ("hk_C0", -qp.eps * qp.u_pref, "hk_real"),
        ("hk_LO", qp.lower, "hk_real"),
        ("hk_HI", qp.upper, "hk_real"),
        ("hk_UPREF", qp.u_pref, "hk_real"),
        ("hk_HOVER", qp.hover, "hk_real"),
        ("hk_THRUST_MAG", np.maximum(np.abs(qp.lower), np.abs(qp.upper)), "hk_dbl"),
        ("hk_ARM", arm, "hk_dbl"),
    ]
    size = 0
    for name, values, ctype in blocks:
        out.append(_c_array(name, values, ctype, real))
        size += np.asarray(values).size * (8 if ctype == "hk_dbl" else rb)
    table_size = 0
    dense = strategy == "tables" and dense_inverses(n, rb)
    out.append(f"#define HK_DENSE_INV {int(dense)}")
    if strategy == "tables":
        offsets, table = free_set_inverses(qp.H)
        projectors, pseudo_inverses, norms = free_set_ranges(qp.W[:, None] * A)
        inverses = [("hk_INV_OFFSET", offsets, "uint32_t"), ("hk_INV", table, "hk_real")]
        if dense:  # row mask of hk_INV: inv(H_FF) at F's rows and columns, zeros elsewhere
            padded = np.zeros((1 << n, n, n))
            for mask in range(1, 1 << n):
                idx = [i for i in range(n) if mask >> i & 1]
                k = len(idx)
                block = table[offsets[mask] : offsets[mask] + k * k].reshape(k, k)
                padded[mask][np.ix_(idx, idx)] = block
            inverses = [("hk_INV", padded, "hk_real")]
        for name, values, ctype in (
            *inverses,
            ("hk_PF", projectors, "hk_real"),
            ("hk_PI", pseudo_inverses, "hk_real"),
            ("hk_PN", norms, "hk_real"),
        ):
            out.append(_c_array(name, values, ctype, real))
            table_size += np.asarray(values).size * (4 if ctype == "uint32_t" else rb)
    assert strategy != "tables" or table_size == free_set_table_bytes(n, rb, dense)
    return "\n".join(out), size + table_size


def _solve_cases(n: int) -> str:
    """The ``switch (k)`` cases of the tables' solve: one body per free-set size ``k = 1..n``,
    each ``hk_solve_k`` inlined with a constant ``k`` (fully unrolled by the compiler)."""
    body = "    case {k}:\n        hk_solve_k(inv, {k}, r, x);\n        break;"
    return "\n".join(body.format(k=k) for k in range(1, n + 1))


_PLACEHOLDER = re.compile(r"@([A-Z_]+)@")


def _renamed(code: str, prefix: str) -> str:
    """Generated code with its ``hk_`` / ``HK_`` names under ``prefix``."""
    if prefix == "hk":
        return code
    code = re.sub(r"\bhk_", f"{prefix}_", code)
    return re.sub(r"\bHK_", f"{prefix.upper()}_", code)


def fill_template(template: str, values: dict[str, str], prefix: str) -> str:
    """``template`` (its names under ``prefix``) with every ``@KEY@`` replaced by
    ``values[KEY]`` in one pass: a value is never read again, so a name holding ``@DATA@`` is
    text.  A placeholder with no value is a bug of the templates (an assertion)."""

    def value(match: re.Match) -> str:
        key = match.group(1)
        assert key in values, f"template placeholder @{key}@ has no value"
        return values[key]

    return _PLACEHOLDER.sub(value, _renamed(template, prefix))


_STRATEGY_TEXT = {
    "tables": "tables -- inv(H_FF), the projector onto range(W A_F) and pinv(W A_F) for all "
    "2^{n} free sets are constant data",
    "online": "online -- a Cholesky factor of H_FF, updated by one row per active-set step; "
    "the rare path (a wrench not met) takes a Gram-Schmidt basis or a Jacobi SVD of W A_F",
}


def _check_names(prefix, max_iterations) -> None:
    """Raise :class:`OptionError` for a prefix that is no C identifier start or a bad cap."""
    c_identifier_prefix(prefix)
    count("max_iterations", max_iterations, low=1)


def c_file_names(prefix: str = "hk") -> tuple[str, ...]:
    """The files :func:`export_c` writes for ``prefix`` (refused unless a C identifier prefix),
    so that a caller can check every target before any work."""
    c_identifier_prefix(prefix)
    return tuple(t.replace("hk_", f"{prefix}_", 1) for t in _TEMPLATES) + ("main.c", "README")


def generate_c(
    vehicle: Vehicle,
    *,
    weights: Sequence[float] | None = None,
    regularization: float = WLS_REGULARIZATION,
    preferred=None,
    max_iterations: int = 100,
    tolerance: float = WRENCH_TOLERANCE,
    hover_wrench: Sequence[float] | None = None,
    float32: bool = False,
    tables: str = "auto",
    prefix: str = "hk",
    ill_conditioned: str = "refuse",
    runtime_matrix: bool = False,
) -> tuple[dict[str, str], CExport]:
    """``({file name: text}, summary)`` of the C allocator (:func:`export_c` writes them).

    ``ill_conditioned="svd"`` accepts ``float32`` on an ill-conditioned ``H`` with the SVD solve
    (module docstring): the wrench stays within float round-off of the optimum, the thrusts
    along directions the wrench hardly sees do not (default ``"refuse"``: an OptionError).
    ``runtime_matrix=True`` writes ``hk_set_matrix`` (another effectiveness at run time, the
    online strategy: tables would be the embedded matrix's; ``tables="all"`` is refused)."""
    _check_names(prefix, max_iterations)
    qp = _qp(vehicle, weights, regularization, preferred, tolerance, hover_wrench)
    real = "float" if float32 else "double"
    condition = float(np.linalg.cond(qp.H))
    svd_solve = float32 and condition > FLOAT32_MAX_CONDITION
    if svd_solve and ill_conditioned != "svd":
        raise OptionError(
            f"--float32: {vehicle.name}'s H = A^T W^2 A + eps I has cond {condition:.3g} > "
            f"{FLOAT32_MAX_CONDITION:g}; float round-off times it would pass 1e-3 N -- export "
            "it in double (leave out --float32)"
        )
    n = vehicle.n
    if svd_solve and tables == "all":
        raise OptionError(
            f"--tables all: {vehicle.name} in float solves each free set through an SVD (cond(H) "
            f"{condition:.3g}), without tables -- give --tables auto or none"
        )
    if runtime_matrix and tables == "all":
        raise OptionError(
            "--tables all: an allocator whose matrix changes at run time factorises online "
            "(the tables would be the exported matrix's) -- give --tables auto or none"
        )
    strategy = "online" if svd_solve else choose_strategy(n, tables, 4 if float32 else 8)
    if runtime_matrix:
        strategy = "online"
    # the explicit inverses of the tables are refined on an ill-conditioned H, as the Python
    # kernel does; the online Cholesky solve is backward stable and needs no refinement
    refine = qp.refine and strategy == "tables"
    refine = refine and not svd_solve
    data, size = _data_section(qp, strategy, real, refine, svd_solve)
    rb = 4 if float32 else 8
    free_bytes = free_set_table_bytes(n, rb, dense_inverses(n, rb)) if strategy == "tables" else 0
    flops = worst_case_flops(n, strategy, refine, max_iterations, svd_solve)
    # user text enters the files escaped by the rule of each format (formats/text_escaping.py)
    values = {
        "VEHICLE": c_comment(vehicle.name),
        "VERSION": c_comment(package_version()),
        "EPS": repr(qp.eps),
        "STRATEGY_TEXT": _STRATEGY_TEXT[strategy].format(n=n),
        "TABLE_BYTES": str(size),
        "FREE_SET_BYTES": str(free_bytes),
        "FLOPS_TEXT": f"{max_iterations} iterations of O(n^2) on n = {n}, plus the status",
        "N": str(n),
        "IDS": ",".join(map(str, vehicle.ids)),
        "TABLES": "1" if strategy == "tables" else "0",
        "MAX_ITERATIONS": str(max_iterations),
        "SVD_SWEEPS": str(SVD_SWEEPS),
        "WORST_CASE_FLOPS": str(flops),
        "REAL": real,
        "REAL_IS_FLOAT": "1" if float32 else "0",
        "DATA": _renamed(data, prefix),
        "SOLVE_CASES": _renamed(_solve_cases(n), prefix),
        "RUNTIME_MATRIX": "1" if runtime_matrix else "0",
    }
    files = {}
    for template in _TEMPLATES:
        text = resources.files("hoverkit.export").joinpath("c_templates", template).read_text()
        files[template.replace("hk_", f"{prefix}_", 1)] = fill_template(text, values, prefix)
    files["main.c"] = fill_template(_EXAMPLE, values, prefix)
    text_values = {"VEHICLE": plain_line(vehicle.name), "VERSION": plain_line(package_version())}
    files["README"] = fill_template(_README, values | text_values | {"STRATEGY": strategy}, prefix)
    assert tuple(files) == c_file_names(prefix)
    summary = CExport(
        vehicle=vehicle.name,
        directory="",
        files=tuple(files),
        prefix=prefix,
        rotors=n,
        ids=tuple(vehicle.ids),
        real=real,
        strategy=strategy,
        table_bytes=size,
        free_set_bytes=free_bytes,
        max_iterations=max_iterations,
        worst_case_flops=flops,
        refine=refine,
        svd_solve=svd_solve,
    )
    return files, summary


def export_c(vehicle: Vehicle, directory: str | Path, **options) -> CExport:
    """Write the C allocator of ``vehicle`` into ``directory`` (created); the options are those
    of :func:`generate_c`.  Returns what was written.

    The files go where the caller says, as they are; ``hoverkit export --c`` instead writes
    :func:`generate_c`'s files by the command line's output rules (every target checked
    first, no link followed, all files or none: ``cli/render.write_files_atomically``)."""
    files, summary = generate_c(vehicle, **options)
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (out / name).write_text(text)
    return dataclasses.replace(summary, directory=str(out))


def package_version() -> str:
    """The installed hoverkit version (``0+unknown`` outside an installed package)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hoverkit")
    except PackageNotFoundError:
        return "0+unknown"


_EXAMPLE = """/* main.c -- drive the generated allocator of "@VEHICLE@":
 *   cc -std=c99 -O2 main.c hk_alloc.c -lm && ./a.out */
#include <stdio.h>

#include "hk_alloc.h"

int main(void)
{
    static const char *names[] = {"ok", "saturated", "solver_error", "invalid_input",
                                  "unreachable"};
    hk_allocator a; /* caller-owned state: no heap, no globals */
    hk_real wrench[6] = {0, 0, 0, 0, 0, 0}, u[HK_N];
    int status, i;
    hk_init(&a);
    wrench[2] = a.achieved[2]; /* hover */
    wrench[3] = (hk_real)0.2;  /* and a roll moment [N m] */
    status = hk_allocate(&a, wrench, u);
    printf("intact: %s after %d iterations\\n", names[status], a.iterations);
    for (i = 0; i < HK_N; i++) printf("  u[%d] = %.6f N\\n", i, (double)u[i]);
    if (hk_set_failed(&a, 1u) == 0) { /* rotor index 0 lost */
        status = hk_allocate(&a, wrench, u);
        printf("index 0 failed: %s, unallocated mx %.3g N m\\n", names[status],
               (double)a.unallocated[3]);
    }
    return 0;
}
"""

_README = """The wls wrench allocator of "@VEHICLE@" in C99, generated by hoverkit @VERSION@.

Files: hk_alloc.h (the interface, the state struct), hk_alloc.c (the solver and its constant
data: @TABLE_BYTES@ bytes), main.c (an example). Strategy: @STRATEGY@ (HK_TABLES @TABLES@).
Rotor index i is the i-th rotor of the vehicle file (ids @IDS@).

    hk_allocator a;                       /* caller-owned, about sizeof(hk_allocator) bytes */
    hk_init(&a);                          /* intact; the command is the hover allocation  */
    hk_set_failed(&a, mask);              /* bit i = rotor index i held at 0              */
    status = hk_allocate(&a, wrench, u);  /* wrench fx fy fz [N] mx my mz [N m] -> u [N]   */

Status codes: HK_OK (the wrench is produced within the tolerance), HK_SATURATED (the rotor
bounds keep it out of reach; u is the optimum within them, a.unallocated the part lost: feed it
to the anti-windup), HK_UNREACHABLE (a component no thrusts of the healthy rotors produce),
HK_ITERATION_LIMIT (no answer: the best feasible iterate after HK_MAX_ITERATIONS steps),
HK_INVALID_INPUT (NaN, inf or an entry beyond 1000x what the vehicle makes: the previous command
is kept). u is always finite and within the thrust bounds.

No heap, no recursion, no global mutable state, no libm beyond sqrt and fabs; every loop has a
compile-time bound. One allocator per thread. hk_set_failed costs a 6 x HK_N Jacobi SVD and a
Cholesky solve (double precision; microseconds), hk_allocate at most HK_WORST_CASE_FLOPS flops.

PX4: copy both files into a module (e.g. src/modules/hk_alloc/), list hk_alloc.c in its
CMakeLists.txt px4_add_module(SRCS ...), call hk_init in the module's init and hk_allocate in
its Run() with the controller's wrench (body FRD in PX4: convert from hoverkit's FLU, y and z
negated), then publish u as actuator_motors normalised by the thrust bounds.
ArduPilot: add the files to a library (libraries/AP_HKAlloc/), list it in the vehicle's
wscript, and call hk_allocate from the motors backend's output() in place of its mixer.

Choose the strategy with `hoverkit export VEHICLE --c DIR --tables auto|all|none`: tables (the
fastest, constant time per step) while they fit the flash (auto: 64 KB), online factorisation
(no tables, any number of rotors up to 32) otherwise. --float32 writes float arithmetic for
FPUs without double (refused for vehicles whose H is ill-conditioned).
"""
