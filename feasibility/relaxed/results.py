"""Results of the relaxed (spinning) hover (Mueller & D'Andrea, Sec. 2-3, 5).

:class:`RelaxedSolution` is one constant body-frame hover (eq. 15-17): speeds [rad/s], thrusts
[N], body rate [rad/s], power (7) [W] and radius (19) [m].  :class:`RelaxedHoverResult` is the
verdict for one vehicle and failure set, with the attitude analysis (Sec. 4, 5.3).  Also here:
the tolerances a solution is judged by, the conversion between a point of the search
(:mod:`hoverkit.feasibility.relaxed.model`) and a solution, and the order of solutions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hoverkit.alloc.tolerances import RELAXED_BOUND_RTOL
from hoverkit.feasibility.relaxed.attitude import AttitudeAnalysis
from hoverkit.feasibility.relaxed.model import (
    RelaxedProblem,
    _bounded_values,
    _equalities,
    _omega,
    _scaled_bounds,
    _unpack,
)

STATUSES = ("feasible", "infeasible", "not_applicable")
STATIC_RATE = 1e-6  # rad/s: a body rate below this is a static hover


@dataclass(frozen=True)
class RelaxedSolution:
    """One constant body-frame hover (eq. 15-17).

    Attributes
    ----------
    speeds_rad_s : {id: float}
        ``Omega_bar`` relative to the body, positive in the intended sense [rad/s].
    air_speeds_rad_s : {id: float}
        ``w = Omega_bar - s (omega . z_B)``, the speed the thrust sees [rad/s].
    thrust_n : {id: float}
        ``f = k_f w |w|`` [N].
    omega_body : (3,) tuple
        ``omega_bar^B`` [rad/s].
    axis_n : (3,) tuple
        ``n``: unit vector along ``omega_bar`` with ``n . z_B > 0`` (``z_B`` when static).
    power_w : float
        Mechanical power (7) summed over the rotors [W].
    radius_m : float
        Hover radius (19) [m].
    total_thrust_n : float
        ``sum f`` [N].
    within_bounds : bool
    residual : float
        Largest scaled residual of (15), (17) (thrust / m g, moment / reference moment).
    bound_violation : float
        Largest bound violation (thrust / m g or speed / w_ref; <= 0 inside).
    """

    speeds_rad_s: dict[int, float]
    air_speeds_rad_s: dict[int, float]
    thrust_n: dict[int, float]
    omega_body: tuple[float, float, float]
    axis_n: tuple[float, float, float]
    power_w: float
    radius_m: float
    total_thrust_n: float
    within_bounds: bool
    residual: float
    bound_violation: float

    @property
    def rotation_rate_rad_s(self) -> float:
        """``|omega_bar|`` [rad/s]."""
        return float(np.linalg.norm(self.omega_body))

    @property
    def static(self) -> bool:
        """Whether this is the conventional (non-rotating) hover."""
        return self.rotation_rate_rad_s < STATIC_RATE


@dataclass(frozen=True, eq=False)
class RelaxedHoverResult:
    """Minimum-power relaxed hover of one vehicle (one failure set).

    Attributes
    ----------
    status : str
        ``"feasible"``, ``"infeasible"`` or ``"not_applicable"``.
    vehicle : str
    failed : frozenset of int
    ids : tuple of int
    reason : str
        Why it is infeasible (with the thrust that would be needed) or not applicable.
    solution : RelaxedSolution or None
        The least-power hover within the bounds.
    local_minima : tuple of RelaxedSolution
        The other local minima found within the bounds, by increasing power.
    unbounded : RelaxedSolution or None
        When infeasible: the least-power hover with the bounds lifted (what it would take).
    needed_thrust_n : {id: float} or None
        When infeasible: the thrusts of the hover that violates the bounds least (the
        smallest worst-case excess found) -- the thrust that would be needed.
    bounds : {id: (lo, hi)}
        The bounds used (N, or rad/s when ``bounds_on == "speed"``; ``inf`` where lifted).
    bounds_on : str
    attitude : AttitudeAnalysis or None
        Controllability and LQR about ``solution`` (Sec. 4, 5.3).
    starts, seed : int
        The multistart used.
    """

    status: str
    vehicle: str
    failed: frozenset[int]
    ids: tuple[int, ...]
    reason: str = ""
    solution: RelaxedSolution | None = None
    local_minima: tuple[RelaxedSolution, ...] = ()
    unbounded: RelaxedSolution | None = None
    needed_thrust_n: dict[int, float] | None = None
    bounds: dict[int, tuple[float, float]] = field(default_factory=dict)
    bounds_on: str = "thrust"
    attitude: AttitudeAnalysis | None = None
    starts: int = 0
    seed: int = 0

    @property
    def feasible(self) -> bool:
        """Whether a relaxed hover exists within the bounds."""
        return self.status == "feasible"

    def _get(self, name: str):
        return getattr(self.solution, name) if self.solution is not None else None

    @property
    def speeds_rad_s(self) -> dict[int, float] | None:
        """``Omega_bar`` of the solution [rad/s] (relative to the body)."""
        return self._get("speeds_rad_s")

    @property
    def thrust_n(self) -> dict[int, float] | None:
        """Rotor thrusts of the solution [N]."""
        return self._get("thrust_n")

    @property
    def omega_body(self) -> tuple[float, float, float] | None:
        """Body angular velocity of the solution [rad/s]."""
        return self._get("omega_body")

    @property
    def axis_n(self) -> tuple[float, float, float] | None:
        """Thrust axis ``n`` of the solution."""
        return self._get("axis_n")

    @property
    def power_w(self) -> float | None:
        """Mechanical power (7) [W]."""
        return self._get("power_w")

    @property
    def radius_m(self) -> float | None:
        """Hover radius (19) [m]."""
        return self._get("radius_m")

    @property
    def rotation_rate_rad_s(self) -> float | None:
        """``|omega_bar|`` [rad/s]."""
        return self._get("rotation_rate_rad_s")

    @property
    def stabilizable(self) -> bool | None:
        """Whether the attitude (27) is stabilisable about the solution."""
        return None if self.attitude is None else self.attitude.stabilizable

    @property
    def controllable(self) -> bool | None:
        """Whether the attitude (27) is controllable about the solution."""
        return None if self.attitude is None else self.attitude.controllable

    def summary(self) -> dict:
        """Compact verdict for an audit row."""
        return {
            "status": self.status,
            "feasible": self.feasible,
            "power_w": self.power_w,
            "rotation_rate_rad_s": self.rotation_rate_rad_s,
            "radius_m": self.radius_m,
            "stabilizable": self.stabilizable,
            "reason": self.reason,
        }


def _solution(pb: RelaxedProblem, x: np.ndarray) -> RelaxedSolution:
    w, a, b, rate = _unpack(pb, x)
    omega, nvec, rho, _ = _omega(pb, a, b, rate)
    sigma = float(pb.axis @ omega)
    speeds = w + pb.spin * sigma
    f = pb.k_f * w * np.abs(w)
    norm = float(np.linalg.norm(omega))
    if norm < STATIC_RATE:
        omega, nvec, norm = np.zeros(3), np.array(pb.axis), 0.0
    # eq. (19): g/|w|^2 sqrt((|w| / (z . w))^2 - 1) = g/|w|^2 sqrt(rho^2 - 1)
    radius = 0.0 if norm == 0.0 else pb.gravity * math.sqrt(max(rho * rho - 1.0, 0.0)) / norm**2
    v = _bounded_values(pb, x)
    lo_s, hi_s = _scaled_bounds(pb)
    violation = float(np.max(np.concatenate([v - hi_s, lo_s - v])))
    residual = float(np.max(np.abs(_equalities(pb, x))))
    ids = pb.ids
    return RelaxedSolution(
        speeds_rad_s=dict(zip(ids, map(float, speeds), strict=True)),
        air_speeds_rad_s=dict(zip(ids, map(float, w), strict=True)),
        thrust_n=dict(zip(ids, map(float, f), strict=True)),
        omega_body=tuple(float(v) for v in omega),
        axis_n=tuple(float(v) for v in nvec),
        power_w=float(np.sum(pb.c * f * speeds)),
        radius_m=float(radius),
        total_thrust_n=float(f.sum()),
        within_bounds=violation <= RELAXED_BOUND_RTOL,
        residual=residual,
        bound_violation=violation,
    )


def _unique(sols: list[RelaxedSolution]) -> list[RelaxedSolution]:
    """Drop repeated solutions (speeds within 1e-3 rad/s and body rates within 1e-5 rad/s)."""
    out: list[RelaxedSolution] = []
    for sol in sols:
        key = np.array(list(sol.speeds_rad_s.values()) + [v * 100 for v in sol.omega_body])
        if all(
            np.max(
                np.abs(
                    key - np.array(list(o.speeds_rad_s.values()) + [v * 100 for v in o.omega_body])
                )
            )
            > 1e-3
            for o in out
        ):
            out.append(sol)
    return out


def _order(sols: list[RelaxedSolution]) -> list[RelaxedSolution]:
    """By power; ties (1e-9 relative) broken so lower ids turn faster, then by body rate."""

    def key(s: RelaxedSolution):
        p = round(s.power_w, 6)
        return (
            p,
            tuple(-round(v, 3) for v in s.speeds_rad_s.values()),
            tuple(-round(v, 3) for v in s.omega_body),
        )

    return sorted(sols, key=key)


def _x_of(pb: RelaxedProblem, sol: RelaxedSolution) -> np.ndarray:
    w = np.array([sol.air_speeds_rad_s[i] for i in pb.ids]) / pb.w_ref
    omega = np.array(sol.omega_body)
    e1, e2, z = pb.frame
    sigma = float(z @ omega)
    if abs(sigma) < 1e-12:
        return np.concatenate([w, [0.0, 0.0, 0.0]])
    a, b = float(e1 @ omega) / sigma, float(e2 @ omega) / sigma
    rate = math.copysign(float(np.linalg.norm(omega)), sigma) / pb.rate_ref
    return np.concatenate([w, [a, b, rate]])
