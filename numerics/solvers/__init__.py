"""hoverkit.numerics.solvers -- hoverkit's LPs, QPs and SOCPs: one data type each, one layer over
the backends, one rule for what counts as an answer.

Problems
    :class:`QPProblem` ``min 1/2 x^T P x + q^T x  s.t.  E x = e,  lower <= x <= upper``;
    :class:`LPProblem` ``min c^T x  s.t.  E x = e,  A_ub x <= b_ub,  lower <= x <= upper``;
    :class:`ConicProblem` ``min 1/2 x^T P x + q^T x  s.t.  A x + s = b,  s in K`` with ``K`` a
    product of zero, nonnegative and second-order cones -- hoverkit's one conic problem type
    (the tiltable allocation QPs, :mod:`hoverkit.alloc.tilt_allocation`, and the tiltable
    force-set and hover SOCPs, :mod:`hoverkit.feasibility.tiltable.conic`, are built as one).
    :class:`Canonical` is the layer's internal form of all three (with row bookkeeping).
Solvers
    :func:`solve_qp` (``"clarabel"``, ``"osqp"``, ``"active-set"``), :func:`solve_lp`
    (``"highs"``, ``"clarabel"``), :func:`solve_conic` (``"clarabel"``, ``"cvxpy"``) and
    :class:`ConicSolver`, which keeps one backend instance for a conic problem whose cost
    changes from solve to solve, and :class:`LPSolver`, one HiGHS instance for an LP whose cost
    or equality right-hand side changes.

The rule
    Every problem is also written in the conic form above (bounds and inequality rows as
    nonnegative rows, equalities as zero rows).  A backend's answer ``x`` counts only when

    1. the backend says solved (``Solved``, ``solved``, ``Optimal``; its own status string is
       :attr:`Solution.backend_status`), and
    2. the residuals that this layer computes itself from ``x`` and the backend's duals ``z``
       (multipliers fitted to ``x`` when the backend gives none) against the problem data pass:
       ``primal_residual = |dist(b - A x, K)|_inf <= a (1 + max(|b|_inf, |A x|_inf))``,
       ``dual_residual = max(|P x + q + A^T z|_inf, |dist(z, K*)|_inf)
       <= a (1 + max(|q|_inf, |P x|_inf, |A^T z|_inf))`` and the complementarity
       ``gap = sum_k |s_k . z_k| <= a (1 + max(|x^T P x|, |q^T x|, |b^T z|))``, with
       ``a = accept_tolerance(tolerance) = max(100 tolerance, ACCEPT_FLOOR)``.

    Then :attr:`Solution.status` is ``"optimal"``.  It is ``"infeasible"`` only when the backend
    reports primal infeasibility (Clarabel ``PrimalInfeasible``, HiGHS ``Infeasible``, OSQP
    ``primal infeasible``, cvxpy ``infeasible``) *and* its certificate checks: ``z in K*``,
    ``b^T z < 0``, ``|A^T z|_inf <= a |b^T z|`` for ``z`` scaled to ``|z|_inf = 1`` (Clarabel's
    ``z``, OSQP's ``prim_inf_cert``, HiGHS's dual ray; cvxpy gives none and is trusted).
    Everything else -- ``AlmostSolved``, ``solved inaccurate``, an iteration or time limit,
    ``NumericalError``, a solved status whose residuals fail, an unchecked certificate -- is
    ``"solver_error"``: ``x`` is ``None`` and :attr:`Solution.message` names the backend's status
    and the residuals.  A solver error is never a verdict: callers raise
    :class:`~hoverkit.errors.SolverError` or report the status ``solver_error``.

A backend that raises, or is not installed, is re-raised as
:class:`~hoverkit.errors.SolverError` with the original chained.

Status words
    ``"optimal"``, ``"infeasible"`` and ``"solver_error"`` (:data:`STATUSES`) are this layer's
    own: they say what a backend's answer to one problem is worth, and :class:`Solution` is not
    a :class:`~hoverkit.results.Result`.  They are not result statuses: a caller turns
    them into its answer (``Solution.answer`` gives ``x``, ``None`` for a certified infeasible
    problem, or raises for a solver error) and its result carries a status of the shared
    vocabulary (:data:`hoverkit.vocabulary.STATUS_MEANINGS`; ``solver_error`` is there
    too, meaning the same).  The problems and :class:`Solution` are keyword-only frozen
    dataclasses.

Iterations
    ``max_iterations`` is the caller's: it reaches the backend unchanged (``None``: the
    backend's own default -- Clarabel 200, OSQP 4000, the active set ``10 n + 10``, HiGHS no
    simplex limit).

Fault injection (tests only)
    ``with inject_fault(max_iterations=1):`` / ``inject_fault(status="AlmostSolved")`` /
    ``inject_fault(perturb=1e-3)`` makes every solve inside the block hit an iteration cap,
    report that backend status, or have its ``x`` (and its infeasibility certificates) moved
    before the residual check (:func:`inject_fault`).  It lives in a context variable: one
    lookup per solve when unused.

Modules
    :mod:`.problems` (the problem types, checked at construction), :mod:`.answers` (the
    :class:`~.answers.Solution`, the residuals, the certificates and the rule),
    :mod:`.solve` (:func:`~.solve.solve_qp`, :func:`~.solve.solve_lp`,
    :func:`~.solve.solve_conic` and the registry of backends), :mod:`.warm` (the solvers that
    keep one backend instance), :mod:`.faults` (fault injection), and one module per backend,
    each with its own status words: :mod:`.clarabel`, :mod:`.highs`, :mod:`.osqp`,
    :mod:`.active_set`, :mod:`.cvxpy`.  Project code imports each name from its module; this
    package's face is empty.
"""
