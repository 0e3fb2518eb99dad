"""Evidence for a verdict, checked after solving.

A hover witness is re-checked against the bounds, ``F2 u = 0`` and ``|F1 u| = m g``; an empty
zero-moment input polytope carries a Farkas certificate ``y`` that is checked here:

    no u with F2 u = 0, lo <= u <= hi   <=>   exists y:  sum_i min(c_i lo_i, c_i hi_i) > 0,
                                                         c = F2^T y

(``y^T F2 u`` would be positive for every ``u`` in the box, so it cannot be 0).  ``y`` is not
solved for on its own: it is the part of the solver layer's checked infeasibility certificate of
the emptiness LP :func:`zero_moment_box_lp` that multiplies ``F2 u = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hoverkit.numerics.solvers.problems import LPProblem
from hoverkit.numerics.solvers.solve import solve_lp
from hoverkit.numerics.tolerances import (
    SOLVED_RTOL,
    WITNESS_FORCE_ATOL,
    WITNESS_MOMENT_ATOL,
    WITNESS_THRUST_ATOL,
)
from hoverkit.results import Result


@dataclass(frozen=True, kw_only=True)
class WitnessCheck(Result):
    """Residuals of a hover witness; ``passed`` when all are within the stated tolerances."""

    bound_violation_n: float
    moment_residual_nm: float
    force_error_n: float
    passed: bool

    _dict_fields: ClassVar[tuple[str, ...]] = (
        "bound_violation_n",
        "moment_residual_nm",
        "force_error_n",
        "passed",
        "tolerance",
    )

    @property
    def tolerance(self) -> dict[str, float]:
        """The tolerances the residuals are checked against: bound [N], moment [N m], force [N]."""
        return {
            "bound_n": WITNESS_THRUST_ATOL,
            "moment_nm": WITNESS_MOMENT_ATOL,
            "force_n": WITNESS_FORCE_ATOL,
        }


def check_witness(
    u: np.ndarray,
    force: np.ndarray,
    moment: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    weight: float,
) -> WitnessCheck:
    """Check ``lower <= u <= upper``, ``|F2 u| ~ 0`` and ``|F1 u| ~ weight``."""
    violation = float(max(np.max(lower - u, initial=0.0), np.max(u - upper, initial=0.0), 0.0))
    residual = float(np.linalg.norm(moment @ u))
    error = float(abs(np.linalg.norm(force @ u) - weight))
    passed = (
        violation <= WITNESS_THRUST_ATOL
        and residual <= WITNESS_MOMENT_ATOL
        and error <= WITNESS_FORCE_ATOL
    )
    return WitnessCheck(
        bound_violation_n=violation,
        moment_residual_nm=residual,
        force_error_n=error,
        passed=passed,
    )


def zero_moment_box_lp(moment: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> LPProblem:
    """The emptiness test of ``{u : F2 u = 0, lower <= u <= upper}`` as one LP: ``min 0`` over
    it, infeasible exactly when the set is empty.  Its checked infeasibility certificate
    (:attr:`~hoverkit.numerics.solvers.answers.Solution.certificate`) holds the Farkas ``y``
    (:func:`farkas_from_certificate`)."""
    n = moment.shape[1]
    return LPProblem(
        c=np.zeros(n),
        lower=np.asarray(lower, dtype=float),
        upper=np.asarray(upper, dtype=float),
        E=np.asarray(moment, dtype=float),
        e=np.zeros(moment.shape[0]),
    )


def farkas_from_certificate(certificate: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """The Farkas ``y`` in the certificate ``z`` of :func:`zero_moment_box_lp`: the multipliers
    of its rows ``F2 u = 0`` (the first rows of the layer's conic form), scaled to
    ``|y|_inf = 1``.

    The conic rows are ``F2 u = 0`` (multipliers ``y``, free), ``u <= hi`` and ``-u <= -lo``
    (``w_hi, w_lo >= 0``); a certificate has ``F2^T y + w_hi - w_lo = 0`` and
    ``hi . w_hi - lo . w_lo < 0``.  So ``c = F2^T y = w_lo - w_hi`` and, for every ``u`` of the
    box, ``c . u >= lo . w_lo - hi . w_hi > 0``: :func:`farkas_value` is at least that.
    """
    y = np.asarray(certificate, dtype=float)[: moment.shape[0]]
    norm = float(np.max(np.abs(y), initial=0.0))
    return y / norm if norm > 0 else y


def farkas_value(y: np.ndarray, moment: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """``sum_i min(c_i lo_i, c_i hi_i)`` with ``c = F2^T y``: > 0 proves infeasibility."""
    c = moment.T @ y
    return float(np.sum(np.minimum(c * lower, c * upper)))


def farkas_scale(lower: np.ndarray, upper: np.ndarray) -> float:
    """What a Farkas value is compared with: ``SOLVED_RTOL`` times ``max(1, |lo|, |hi|)`` [N]."""
    return SOLVED_RTOL * max(1.0, float(np.max(np.abs(lower))), float(np.max(np.abs(upper))))


def farkas_certificate(
    moment: np.ndarray, lower: np.ndarray, upper: np.ndarray, *, solver: str = "highs"
) -> np.ndarray | None:
    """A checked Farkas certificate ``y`` for ``{F2 u = 0, lower <= u <= upper} = {}``, from the
    solver layer's checked infeasibility certificate of :func:`zero_moment_box_lp` (one LP),
    checked again by ``farkas_value(y) > SOLVED_RTOL * max(1, |lo|, |hi|)``; ``None`` when the
    set is not empty (the LP is feasible, or its certificate proves no more than round-off).

    Raises
    ------
    SolverError
        The LP was not answered (the layer's ``solver_error``), or was called infeasible
        without a checked certificate: "could not tell" is never "no certificate".
    """
    sol = solve_lp(zero_moment_box_lp(moment, lower, upper), solver=solver)
    if sol.optimal:
        return None
    if sol.status != "infeasible":
        raise sol.error("the Farkas certificate LP was not solved")
    if sol.certificate is None:
        raise sol.error("the Farkas certificate LP was called infeasible without a certificate")
    y = farkas_from_certificate(sol.certificate, moment)
    return y if farkas_value(y, moment, lower, upper) > farkas_scale(lower, upper) else None
