"""Relaxed (spinning) hover at minimum mechanical power (Mueller & D'Andrea, Sec. 2-3, 5).

A relaxed hover is constant in the body frame: rotor speeds ``Omega_bar_i`` and body rate
``omega_bar`` are constant, the vehicle stays on a small horizontal circle.  For rotors whose
axes are all parallel to one thrust axis ``z_B`` the conditions are

* eq. (15): ``sum_i f_i = m g |omega| / |z_B . omega|``, the total thrust;
* eq. (16): ``omega`` parallel to gravity (fixes the attitude, no constraint on the rest);
* eq. (17): ``omega x (J omega + sum_i I_P,i omega_PiE) = sum_i f_i m_i - |omega| K_d omega``,
  no angular acceleration, with ``m_i = p_i x z_i + s_i c_i z_i`` the moment column;

and among the ``N_p - 1``-dimensional family of solutions the one of least mechanical power
``P = sum_i -tau_i Omega_i`` (eq. 7) is chosen, inside the rotors' bounds.

Conventions (stated because the paper leaves them to the reader; tested in tests/test_relaxed.py)
-------------------------------------------------------------------------------------------------
* **Speeds.**  ``speeds_rad_s`` are the paper's ``Omega_bar``: each propeller's speed *relative
  to the body*, signed so that it is positive in the propeller's intended sense.  A hoverkit
  rotor with spin ``s = +1`` turns clockwise seen from the tip of its axis, i.e. its angular
  velocity relative to the body is ``-s Omega_bar z_B``.
* **Thrust sees the air.**  Eq. (4)-(5) use ``omega_PE . z_B`` (inertial, the air being at rest),
  so the thrust is ``f = k_f w |w|`` and the drag torque ``s c f z_B`` with the air-relative speed
  ``w = Omega_bar - s (omega . z_B)``; ``air_speeds_rad_s`` reports ``w``.  A propeller turning
  against the body's spin therefore needs ``Omega_bar = w + omega . z_B``: for two opposing
  failed rotors this is why the paper's 643 rad/s is the closed form (61) plus ``r_bar``.
* **Power** (eq. 7) uses the speed relative to the body: ``P_i = c_i f_i Omega_bar_i``.
* **Propeller inertia** ``I_P = rotor_inertia`` about the axis only (eq. 29); ``None`` counts as
  0.  Its angular momentum is ``I_P (omega_PE . z_B) = -s I_P w``.
* **Failed rotors** are removed (``vehicle.without(ids)``): a stopped propeller has no thrust,
  torque or angular momentum.
* **Bounds** apply by default to the thrust the propeller actually produces (hoverkit's input,
  ``U_i``); ``bounds_on="speed"`` applies ``speed_bounds`` (``U_i`` through ``k_f``, what a
  static test bench measures) to the motor speed relative to the body instead.

Numbering: hoverkit ids run counter-clockwise seen from above, starting on ``+x``; for the
bundled ``hummingbird`` (Sec. 5.1) this is the paper's numbering (propeller 1 on ``x_B``,
propeller 4 "pointing to the right" on ``-y``, propeller 3 at the rear), and the paper's
handedness ``kappa_f,i = (-1)^i kappa_f`` (eq. 53: propeller 1 turns negatively about ``z_B``)
is hoverkit spin ``+1`` for odd ids.  The spinners (Sec. 7, ``Omega_bar = -Omega_P``) have spin
``+1`` on every rotor.

Rotors whose axes are not all parallel are outside the paper's scope: the result's status is
``"not_applicable"`` and its reason says why; so is a vehicle without ``k_f`` or without body
drag about the thrust axis (then the power of a spinning hover does not depend on its rate, which
is left undetermined).  Tiltable units are taken at their nominal axes.

This module holds :func:`relaxed_hover`; the model (eq. 4-8, 15-17) is in
:mod:`~hoverkit.feasibility.relaxed.model`, the results in
:mod:`~hoverkit.feasibility.relaxed.results` and the multistart search in
:mod:`~hoverkit.feasibility.relaxed.search`.
"""

from __future__ import annotations

from collections.abc import Mapping

from hoverkit.arguments import count
from hoverkit.feasibility.relaxed.attitude import (
    DEFAULT_Q_NORMAL,
    DEFAULT_Q_RATE,
    DEFAULT_R_INPUT,
    analyze_attitude,
    lqr_weights,
)
from hoverkit.feasibility.relaxed.model import RelaxedProblem, build_relaxed_problem
from hoverkit.feasibility.relaxed.results import RelaxedHoverResult, RelaxedSolution
from hoverkit.feasibility.relaxed.search import least_violation, refine_in_bounds, solve_relaxed
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import ROUND_OFF_RTOL, SOLVED_RTOL

__all__ = [
    "relaxed_hover",
]


def relaxed_hover(
    vehicle: Vehicle,
    *,
    thrust_bounds: bool | None | tuple[float, float] | Mapping[int, tuple[float, float]] = None,
    bounds_on: str = "thrust",
    starts: int = 8,
    seed: int = 0,
    attitude: bool = True,
    q_normal: float = DEFAULT_Q_NORMAL,
    q_rate: float = DEFAULT_Q_RATE,
    r_input: float = DEFAULT_R_INPUT,
) -> RelaxedHoverResult:
    """The minimum-power relaxed hover of ``vehicle`` within its bounds (eq. 7, 15-17).

    Parameters
    ----------
    vehicle : Vehicle
        With failed rotors removed (``vehicle.without(ids)``).
    thrust_bounds : None, False, (lo, hi) or {id: (lo, hi)}
        See :func:`build_relaxed_problem`; ``False`` lifts them (Sec. 5.2's numbers).
    bounds_on : {"thrust", "speed"}
        What the bounds limit (see the module docstring).
    starts : int
        Multistart size (>= 1): the static start and up to 7 grid starts (:func:`grid_starts`),
        then random ones from ``seed``.
    seed : int
        Seed of ``numpy.random.default_rng`` for the random starts.
    attitude : bool
        Also analyse controllability and design the LQR (Sec. 4, 5.3) about the solution.
    q_normal, q_rate, r_input : float
        LQR weights (:func:`~hoverkit.feasibility.relaxed.attitude.lqr_weights`); the defaults
        are Sec. 5.3's (20 on the normal, 0 on the rates, identity on the inputs [N^-2]).

    Returns
    -------
    RelaxedHoverResult
        ``infeasible`` results carry the least-power unbounded hover and the thrusts that would
        be needed; ``not_applicable`` ones say why.
    """
    _check_multistart(starts, seed)
    lqr_weights(1, q_normal=q_normal, q_rate=q_rate, r_input=r_input)  # refused before a solve
    pb = build_relaxed_problem(vehicle, thrust_bounds=thrust_bounds, bounds_on=bounds_on)
    common = {
        "vehicle": vehicle.name,
        "failed": vehicle.failed,
        "ids": vehicle.ids,
        "bounds": _bounds_by_id(pb),
        "bounds_on": bounds_on,
        "starts": starts,
        "seed": seed,
    }
    if not pb.applicable:
        return RelaxedHoverResult(status="not_applicable", reason=pb.reason, **common)
    free = solve_relaxed(pb, bounded=False, starts=starts, seed=seed)
    if not free:
        return RelaxedHoverResult(
            status="infeasible",
            reason=f"no relaxed hover found from {starts} starts, even with the bounds lifted",
            **common,
        )
    sols, least = _within_bounds(pb, free)
    if sols is None:
        return RelaxedHoverResult(
            status="infeasible",
            reason=_infeasible_reason(pb, least, free[0]),
            unbounded=free[0],
            needed_thrust_n=least.thrust_n,
            **common,
        )
    best = sols[0]
    weights = {"q_normal": q_normal, "q_rate": q_rate, "r_input": r_input}
    analysis = (
        analyze_attitude(vehicle, best.omega_body, best.thrust_n, axis=pb.axis, **weights)
        if attitude
        else None
    )
    return RelaxedHoverResult(
        status="feasible", solution=best, local_minima=tuple(sols[1:]), attitude=analysis, **common
    )


def _check_multistart(starts: int, seed: int) -> None:
    count("starts", starts, low=1, fix="give a whole number of starts >= 1, e.g. starts=20")
    count("seed", seed, low=0, fix="give a seed >= 0 for numpy.random.default_rng")


def _within_bounds(
    pb: RelaxedProblem, free: list[RelaxedSolution]
) -> tuple[list[RelaxedSolution] | None, RelaxedSolution | None]:
    """The hovers within the bounds by increasing power (``None`` when there is none), and the
    hover that breaks the bounds least (``None`` when the least-power hover ``free[0]`` of the
    unbounded search keeps them).

    When ``free[0]`` breaks a bound, the hover that breaks the bounds least decides whether any
    hover fits; if one does, least power is sought from it and from the out-of-bounds minima
    (clipped into the bounds).
    """
    sols = [s for s in free if s.within_bounds]
    if free[0].within_bounds:
        return sols, None
    outside = [s for s in free if not s.within_bounds][:3]
    least = least_violation(pb, outside) or free[0]
    if not least.within_bounds and not sols:
        return None, least
    if least.within_bounds:  # a hover within the bounds is an answer even if no refinement
        return refine_in_bounds(pb, [least] + outside, sols + [least]), least  # converges
    return refine_in_bounds(pb, outside, sols), least


def _bounds_by_id(pb: RelaxedProblem) -> dict[int, tuple[float, float]]:
    """``{id: (lower, upper)}`` of an applicable problem (N or rad/s), ``{}`` otherwise."""
    if not pb.applicable:
        return {}
    return {i: (float(lo), float(hi)) for i, lo, hi in zip(pb.ids, pb.lower, pb.upper, strict=True)}


def _infeasible_reason(pb: RelaxedProblem, least: RelaxedSolution, free: RelaxedSolution) -> str:
    """Which rotors the least-excess hover drives past which bound, and what the unbounded
    least-power hover takes (a bound counts as passed beyond ``SOLVED_RTOL`` relative)."""
    unit, values = (
        ("N", least.thrust_n) if pb.bounds_on == "thrust" else ("rad/s", least.speeds_rad_s)
    )
    parts = []
    for rid, lo, hi in zip(pb.ids, pb.lower, pb.upper, strict=True):
        v = values[rid]
        if v > hi * (1 + SOLVED_RTOL) + ROUND_OFF_RTOL:
            parts.append(f"rotor {rid} needs {v:.3g} {unit} > upper bound {hi:.3g} {unit}")
        elif v < lo * (1 - SOLVED_RTOL) - ROUND_OFF_RTOL:
            parts.append(f"rotor {rid} needs {v:.3g} {unit} < lower bound {lo:.3g} {unit}")
    return (
        "no relaxed hover within the bounds: at least "
        + "; ".join(parts)
        + f" (least-power hover without bounds: {free.power_w:.3g} W, max thrust "
        f"{max(free.thrust_n.values()):.3g} N)"
    )
