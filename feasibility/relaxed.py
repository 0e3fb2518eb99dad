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
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize, root

from hoverkit.alloc import OptionError, SolverError, Vehicle

from .attitude_control import (
    DEFAULT_Q_NORMAL,
    DEFAULT_Q_RATE,
    DEFAULT_R_INPUT,
    AttitudeAnalysis,
    analyze_attitude,
)

STATUSES = ("feasible", "infeasible", "not_applicable")
BOUNDS_ON = ("thrust", "speed")
PARALLEL_TOL = 1e-6  # 1 - z_i . z_B below which two rotor axes count as parallel
RESIDUAL_TOL = 1e-7  # accepted scaled residual of (15) and (17)
BOUND_TOL = 1e-7  # accepted bound violation, relative to the bound scale
STATIC_RATE = 1e-6  # rad/s: a body rate below this is a static hover


@dataclass(frozen=True, eq=False)
class RelaxedProblem:
    """The data of the relaxed-hover problem, built by :func:`build_relaxed_problem`.

    Arrays are in column order (``ids``).  Bounds are ``lower``/``upper`` on the thrust [N]
    (``bounds_on == "thrust"``) or on the body-relative speed [rad/s] (``"speed"``), with
    ``+-inf`` where lifted.  ``applicable`` is False (with ``reason``) when the model of the
    paper does not apply to the vehicle.
    """

    vehicle: str
    failed: frozenset[int]
    ids: tuple[int, ...]
    applicable: bool
    reason: str
    axis: np.ndarray | None = None
    frame: np.ndarray | None = None  # rows e1, e2, z_B
    moment: np.ndarray | None = None  # F2, 3 x n [m]
    spin: np.ndarray | None = None
    c: np.ndarray | None = None  # drag-to-thrust [m]
    k_f: np.ndarray | None = None  # [N s^2/rad^2]
    i_p: np.ndarray | None = None  # [kg m^2]
    inertia: np.ndarray | None = None  # J [kg m^2]
    drag: np.ndarray | None = None  # K_d [N m s^2/rad^2]
    weight: float = 0.0  # m g [N]
    gravity: float = 9.81  # |g| [m/s^2]
    bounds_on: str = "thrust"
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    reversible: np.ndarray | None = None
    w_ref: float = 1.0  # rad/s, equal-thrust static hover speed
    rate_ref: float = 10.0  # rad/s
    power_ref: float = 1.0  # W
    moment_ref: float = 1.0  # N m

    @property
    def n(self) -> int:
        """Number of rotors."""
        return len(self.ids)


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


# --- building the problem -------------------------------------------------------------------
def build_relaxed_problem(
    vehicle: Vehicle,
    *,
    thrust_bounds: bool | None | tuple[float, float] | Mapping[int, tuple[float, float]] = None,
    bounds_on: str = "thrust",
) -> RelaxedProblem:
    """The data of eq. (15)-(17) and (7) for ``vehicle``.

    Parameters
    ----------
    vehicle : Vehicle
        Failed rotors already removed (``vehicle.without(ids)``).
    thrust_bounds : None, False, (lo, hi) or {id: (lo, hi)}
        ``None``: the rotors' ``U_i``.  ``False``: lifted (``[0, inf)``, or unbounded for a
        reversible rotor).  A pair or a map by id overrides ``U_i`` [N].
    bounds_on : {"thrust", "speed"}
        Bound the produced thrust, or the body-relative motor speed through ``k_f``.
    """
    if bounds_on not in BOUNDS_ON:
        raise OptionError(f"bounds_on={bounds_on!r} is unknown; use one of {BOUNDS_ON}")
    ids = vehicle.ids
    base = {"vehicle": vehicle.name, "failed": vehicle.failed, "ids": ids}
    no_kf = [r.id for r in vehicle.rotors if r.k_f is None]
    if no_kf:
        return RelaxedProblem(
            **base,
            applicable=False,
            reason=f"rotors {no_kf} have no k_f; the relaxed hover needs speeds (eq. 4-7): add "
            "k_f [N s^2/rad^2] to the vehicle file",
        )
    axes = vehicle.force_matrix
    z = axes[:, 0] / np.linalg.norm(axes[:, 0])
    worst = float(np.max(1.0 - z @ axes))
    if worst > PARALLEL_TOL:
        angle = math.degrees(math.acos(max(-1.0, 1.0 - worst)))
        return RelaxedProblem(
            **base,
            applicable=False,
            reason=f"rotor axes are not parallel (up to {angle:.3g} deg apart); the relaxed hover "
            "of Mueller & D'Andrea applies only to parallel rotor axes",
        )
    drag = np.array(vehicle.body_drag) if vehicle.body_drag is not None else np.zeros((3, 3))
    if float(z @ drag @ z) <= 0.0:
        return RelaxedProblem(
            **base,
            applicable=False,
            reason="no body drag about the thrust axis (body_drag missing or K_d,zz = 0): "
            "without the drag torque (8) the reaction torques must cancel, so a spinning hover's "
            "rate is undetermined and its power (7) does not depend on it; add body_drag "
            "[N m s^2/rad^2] to the vehicle file (Mueller & D'Andrea eq. 30 for a 0.5 kg "
            "quadrotor: [0.7e-4, 0.7e-4, 1.4e-4])",
        )
    lower, upper = _bounds(vehicle, thrust_bounds)
    k_f = np.array([r.k_f for r in vehicle.rotors])
    if bounds_on == "speed":
        lower = np.sign(lower) * np.sqrt(np.abs(lower) / k_f)
        upper = np.sign(upper) * np.sqrt(np.abs(upper) / k_f)
    e1 = np.cross([0.0, 1.0, 0.0], z)
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.cross(z, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(z, e1)
    spin = np.array([r.spin for r in vehicle.rotors], dtype=float)
    c = np.array([r.drag_to_thrust for r in vehicle.rotors])
    weight = vehicle.weight
    w_ref = math.sqrt(weight / (vehicle.n * float(np.mean(k_f))))
    arm = max([np.linalg.norm(r.position) for r in vehicle.rotors] + [float(np.max(c)), 1e-3])
    return RelaxedProblem(
        **base,
        applicable=True,
        reason="",
        axis=_ro(z),
        frame=_ro(np.array([e1, e2, z])),
        moment=_ro(vehicle.moment_matrix),
        spin=_ro(spin),
        c=_ro(c),
        k_f=_ro(k_f),
        i_p=_ro(np.array([r.rotor_inertia or 0.0 for r in vehicle.rotors])),
        inertia=_ro(vehicle.inertia_matrix),
        drag=_ro(drag),
        weight=weight,
        gravity=vehicle.gravity,
        bounds_on=bounds_on,
        lower=_ro(lower),
        upper=_ro(upper),
        reversible=_ro(np.array([r.reversible for r in vehicle.rotors]), dtype=bool),
        w_ref=w_ref,
        rate_ref=10.0,
        power_ref=float(np.mean(c)) * weight * w_ref,
        moment_ref=weight * arm,
    )


def _bounds(vehicle: Vehicle, option) -> tuple[np.ndarray, np.ndarray]:
    if option is None:
        return np.array(vehicle.lower, dtype=float), np.array(vehicle.upper, dtype=float)
    if option is False:
        rev = np.array([r.reversible for r in vehicle.rotors])
        return np.where(rev, -np.inf, 0.0), np.full(vehicle.n, np.inf)
    if option is True:
        return _bounds(vehicle, None)
    if isinstance(option, Mapping):
        unknown = sorted(set(option) - set(vehicle.ids))
        if unknown:
            raise OptionError(f"thrust_bounds names rotor ids {unknown} that {vehicle.name} lacks")
        pairs = [option.get(r.id, r.thrust) for r in vehicle.rotors]
    else:
        pairs = [option] * vehicle.n
    lo, hi = [], []
    for rotor, pair in zip(vehicle.rotors, pairs, strict=True):
        try:
            a, b = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise OptionError(
                f"thrust_bounds {pair!r} for rotor {rotor.id} is not (lower, upper) in N"
            ) from None
        if math.isnan(a) or math.isnan(b) or a > b or (a < 0 and not rotor.reversible):
            raise OptionError(
                f"thrust_bounds ({a}, {b}) N for rotor {rotor.id} must have lower <= upper and "
                "lower >= 0 for a uni-directional rotor"
            )
        lo.append(a)
        hi.append(b)
    return np.array(lo), np.array(hi)


# --- the model ------------------------------------------------------------------------------
def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` for two 3-vectors (``np.cross`` costs ~50 us per call in its axis handling)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _omega(pb: RelaxedProblem, a: float, b: float, rate: float):
    """``omega = rate (a e1 + b e2 + z) / rho`` and its Jacobian w.r.t. ``(a, b, rate)``."""
    rho = math.sqrt(1.0 + a * a + b * b)
    e1, e2, z = pb.frame
    nvec = (a * e1 + b * e2 + z) / rho
    dn_da = (e1 - nvec * (a / rho)) / rho
    dn_db = (e2 - nvec * (b / rho)) / rho
    jac = np.column_stack([rate * dn_da, rate * dn_db, nvec])
    return rate * nvec, nvec, rho, jac


def hover_residual(pb: RelaxedProblem, speeds: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Residuals of (15) [N] and (17) [N m] at body-relative speeds ``Omega_bar`` and ``omega``.

    ``(15)`` is written ``sum f |z . omega| - m g |omega|`` divided by ``|omega|`` (``sum f - m g``
    when static), so it is in newtons.  Zero residuals mean a relaxed hover.
    """
    speeds = np.asarray(speeds, dtype=float)
    omega = np.asarray(omega, dtype=float)
    sigma = float(pb.axis @ omega)
    w = speeds - pb.spin * sigma
    f = pb.k_f * w * np.abs(w)
    rate = float(np.linalg.norm(omega))
    ratio = rate / abs(sigma) if rate > 0 else 1.0
    r15 = f.sum() - pb.weight * ratio
    h = float(np.sum(-pb.spin * pb.i_p * w))
    lhs = _cross(omega, pb.inertia @ omega + h * pb.axis)
    r17 = lhs - pb.moment @ f + rate * (pb.drag @ omega)
    return np.concatenate([[r15], r17])


def _unpack(pb: RelaxedProblem, x: np.ndarray):
    n = pb.n
    w = x[:n] * pb.w_ref
    a, b, rate = x[n], x[n + 1], x[n + 2] * pb.rate_ref
    return w, a, b, rate


def _equalities(pb: RelaxedProblem, x: np.ndarray) -> np.ndarray:
    w, a, b, rate = _unpack(pb, x)
    omega, _, rho, _ = _omega(pb, a, b, rate)
    f = pb.k_f * w * np.abs(w)
    h = float(np.sum(-pb.spin * pb.i_p * w))
    r15 = (f.sum() - pb.weight * rho) / pb.weight
    norm = float(np.linalg.norm(omega))
    r17 = _cross(omega, pb.inertia @ omega + h * pb.axis) - pb.moment @ f
    r17 = r17 + norm * (pb.drag @ omega)
    return np.concatenate([[r15], r17 / pb.moment_ref])


def _equalities_jac(pb: RelaxedProblem, x: np.ndarray) -> np.ndarray:
    n = pb.n
    w, a, b, rate = _unpack(pb, x)
    omega, _, rho, dom = _omega(pb, a, b, rate)
    df = 2.0 * pb.k_f * np.abs(w)
    h = float(np.sum(-pb.spin * pb.i_p * w))
    jac = np.zeros((4, n + 3))
    jac[0, :n] = df * pb.w_ref / pb.weight
    jac[0, n] = -a / rho
    jac[0, n + 1] = -b / rho
    norm = float(np.linalg.norm(omega))
    ddrag = pb.drag * norm + (pb.drag @ np.outer(omega, omega) / norm if norm > 1e-12 else 0.0)
    d_omega = _skew(omega) @ pb.inertia - _skew(pb.inertia @ omega + h * pb.axis) + ddrag
    d_w = np.outer(_cross(omega, pb.axis), -pb.spin * pb.i_p) - pb.moment * df
    jac[1:, :n] = d_w * pb.w_ref / pb.moment_ref
    jac[1:, n:] = (d_omega @ dom) * np.array([1.0, 1.0, pb.rate_ref]) / pb.moment_ref
    return jac


def _power_terms(pb: RelaxedProblem, x: np.ndarray):
    n = pb.n
    w, a, b, rate = _unpack(pb, x)
    rho = math.sqrt(1.0 + a * a + b * b)
    sigma = rate / rho  # omega . z_B
    speeds = w + pb.spin * sigma
    f = pb.k_f * w * np.abs(w)
    dsigma = np.array([-rate * a / rho**3, -rate * b / rho**3, pb.rate_ref / rho])
    return n, w, f, speeds, dsigma


def _power(pb: RelaxedProblem, x: np.ndarray) -> float:
    _, _, f, speeds, _ = _power_terms(pb, x)
    return float(np.sum(pb.c * f * speeds)) / pb.power_ref


def _power_grad(pb: RelaxedProblem, x: np.ndarray) -> np.ndarray:
    n, w, f, speeds, dsigma = _power_terms(pb, x)
    grad = np.zeros(n + 3)
    grad[:n] = pb.c * (2.0 * pb.k_f * np.abs(w) * speeds + f) * pb.w_ref
    grad[n:] = float(np.sum(pb.c * f * pb.spin)) * dsigma
    return grad / pb.power_ref


def _bounded_values(pb: RelaxedProblem, x: np.ndarray) -> np.ndarray:
    """The bounded quantity, scaled: thrust / m g or body speed / w_ref."""
    n, w, f, speeds, _ = _power_terms(pb, x)
    return f / pb.weight if pb.bounds_on == "thrust" else speeds / pb.w_ref


def _bounded_jac(pb: RelaxedProblem, x: np.ndarray) -> np.ndarray:
    n, w, f, speeds, dsigma = _power_terms(pb, x)
    jac = np.zeros((n, n + 3))
    if pb.bounds_on == "thrust":
        jac[:, :n] = np.diag(2.0 * pb.k_f * np.abs(w) * pb.w_ref / pb.weight)
    else:
        jac[:, :n] = np.eye(n)
        jac[:, n:] = np.outer(pb.spin, dsigma) / pb.w_ref
    return jac


def _scaled_bounds(pb: RelaxedProblem) -> tuple[np.ndarray, np.ndarray]:
    scale = pb.weight if pb.bounds_on == "thrust" else pb.w_ref
    return pb.lower / scale, pb.upper / scale


# --- the solver backend ---------------------------------------------------------------------
class _Budget(Exception):
    """Raised inside the objective when a run has used up its evaluations."""


def _slsqp(fun, jac, x0, bounds, constraints, maxiter: int = 60, max_evals: int = 150):
    """One SLSQP run (scipy); backend exceptions re-raised as :class:`SolverError`.

    A run that has not converged after ``max_evals`` objective evaluations (converging runs
    here take 20-60; non-converging ones 300+) is stopped and returns ``None``.
    """
    calls = [0]

    def counted(x):
        calls[0] += 1
        if calls[0] > max_evals:
            raise _Budget
        return fun(x)

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return minimize(
                counted,
                x0,
                jac=jac,
                method="SLSQP",
                bounds=bounds,
                constraints=constraints,
                options={"maxiter": maxiter, "ftol": 1e-12},
            )
    except _Budget:
        return None
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"SLSQP failed: {exc}") from exc


def _variable_bounds(pb: RelaxedProblem, bounded: bool):
    lo_w = np.where(pb.reversible, -np.inf, 0.0)
    hi_w = np.full(pb.n, np.inf)
    if bounded and pb.bounds_on == "thrust":
        lo_w = np.maximum(lo_w, np.sign(pb.lower) * np.sqrt(np.abs(pb.lower) / pb.k_f))
        hi_w = np.sign(pb.upper) * np.sqrt(np.abs(pb.upper) / pb.k_f)
    lo_w, hi_w = lo_w / pb.w_ref, hi_w / pb.w_ref
    pairs = [(_none(lo), _none(hi)) for lo, hi in zip(lo_w, hi_w, strict=True)]
    # n . z_B >= 1/sqrt(1 + 2 * 20^2): thrust at most ~28 m g; |omega| <= 100 rate_ref.
    return pairs + [(-20.0, 20.0), (-20.0, 20.0), (-100.0, 100.0)], lo_w, hi_w


def _none(v: float) -> float | None:
    return None if not math.isfinite(v) else float(v)


def _spin_guess(pb: RelaxedProblem) -> float:
    """Body rate [rad/s] at which the drag torque balances the rotors' net reaction torque."""
    drag_z = float(pb.axis @ pb.drag @ pb.axis)
    yaw = abs(float(np.sum(pb.spin * pb.c))) * pb.weight / pb.n
    return math.sqrt(yaw / drag_z) if drag_z > 0 and yaw > 0 else 2.0 * pb.rate_ref


def grid_starts(pb: RelaxedProblem, count: int) -> list[np.ndarray]:
    """The ``count`` most promising starts of a grid over the body rate (deterministic).

    For each body rate on a grid of ``(a, b, rate)`` the thrusts solving the linear part of
    (15), (17) -- ``[1^T; F2] f = [m g rho; omega x J omega + |omega| K_d omega]`` -- are
    found by least squares (one pseudo-inverse for the whole grid), clipped to ``f >= 0`` for
    uni-directional rotors, and scored by the full residual (gyroscopic term included) plus a
    little power; the best grid points, at least two grid steps apart, are returned.
    """
    n = pb.n
    spin = _spin_guess(pb)
    tilt = np.linspace(-2.4, 2.4, 9)
    rates = spin * np.array([-2.0, -1.4, -1.0, -0.7, -0.4, 0.4, 0.7, 1.0, 1.4, 2.0])
    a, b, rate = (g.ravel() for g in np.meshgrid(tilt, tilt, rates, indexing="ij"))
    a, b, rate = np.append(a, 0.0), np.append(b, 0.0), np.append(rate, 0.0)
    e1, e2, z = pb.frame
    rho = np.sqrt(1.0 + a * a + b * b)
    omega = (np.outer(a, e1) + np.outer(b, e2) + z) * (rate / rho)[:, None]
    norm = np.linalg.norm(omega, axis=1)
    rhs = np.column_stack(
        [
            pb.weight * rho,
            np.cross(omega, omega @ pb.inertia.T) + norm[:, None] * (omega @ pb.drag.T),
        ]
    )
    lhs = np.vstack([np.ones(n), pb.moment])
    f = rhs @ np.linalg.pinv(lhs).T
    f = np.where(pb.reversible, f, np.maximum(f, 0.0))
    w = np.sign(f) * np.sqrt(np.abs(f) / pb.k_f)
    h = w @ (-pb.spin * pb.i_p)
    res = f @ lhs.T - rhs
    res[:, 1:] += np.cross(omega, np.outer(h, z))
    scale = np.array([pb.weight] + [pb.moment_ref] * 3)
    sigma = rate / rho
    power = np.sum(pb.c * f * (w + np.outer(sigma, pb.spin)), axis=1) / pb.power_ref
    score = np.linalg.norm(res / scale, axis=1) + 1e-3 * power
    out: list[np.ndarray] = []
    taken: list[np.ndarray] = []
    step = np.array([tilt[1] - tilt[0], tilt[1] - tilt[0], 0.3 * spin])
    for k in np.argsort(score, kind="stable"):
        key = np.array([a[k], b[k], rate[k]])
        if any(np.all(np.abs(key - t) < 2.01 * step) for t in taken):
            continue
        taken.append(key)
        out.append(np.concatenate([w[k] / pb.w_ref, [a[k], b[k], rate[k] / pb.rate_ref]]))
        if len(out) >= count:
            break
    return out


def _starts(pb: RelaxedProblem, count: int, seed: int) -> list[np.ndarray]:
    """The static start, the best grid starts, then (for ``count`` > 8) seeded random ones."""
    n = pb.n
    rng = np.random.default_rng(seed)
    spin = _spin_guess(pb)
    out = [np.concatenate([np.ones(n), [0.0, 0.0, 0.0]])]
    out += grid_starts(pb, max(0, min(count, 8) - 1))
    while len(out) < count:
        w = rng.uniform(0.2, 2.0, n)
        ab = rng.normal(0.0, 0.8, 2)
        rate = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 2.0) * spin / pb.rate_ref
        out.append(np.concatenate([w, ab, [rate]]))
    return out[:count]


def _root(pb: RelaxedProblem, x0: np.ndarray):
    """One rotor: (15), (17) are 4 equations in 4 unknowns, so Newton (scipy ``hybr``)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = root(
                lambda x: (_equalities(pb, x), _equalities_jac(pb, x)),
                x0,
                jac=True,
                method="hybr",
                options={"xtol": 1e-13, "maxfev": 200},
            )
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise SolverError(f"hybr failed: {exc}") from exc
    return np.asarray(res.x, dtype=float)


def _run(pb: RelaxedProblem, x0: np.ndarray, *, bounded: bool, minmax: bool = False):
    """One local solve; returns the optimum ``x`` (or None when it did not converge)."""
    var_bounds, lo_w, hi_w = _variable_bounds(pb, bounded)
    x0 = np.array(x0, dtype=float)
    x0[: pb.n] = np.clip(
        x0[: pb.n], np.nan_to_num(lo_w, neginf=-1e9), np.nan_to_num(hi_w, posinf=1e9)
    )
    if pb.n == 1:  # no freedom left: the hover is a root; minmax and bounds only judge it
        x = _root(pb, x0[:4])
        if not np.all(np.isfinite(x)) or np.max(np.abs(_equalities(pb, x))) > RESIDUAL_TOL:
            return None
        if not pb.reversible[0] and x[0] < 0:
            return None
        if minmax:
            v = _bounded_values(pb, x)
            lo_s, hi_s = _scaled_bounds(pb)
            return np.concatenate([x, [float(np.max([v - hi_s, lo_s - v]))]])
        return x
    cons = [
        {
            "type": "eq",
            "fun": lambda x: _equalities(pb, x[: pb.n + 3]),
            "jac": lambda x: _pad(_equalities_jac(pb, x[: pb.n + 3]), x.size),
        },
    ]
    lo_s, hi_s = _scaled_bounds(pb)
    if minmax:
        fin_lo, fin_hi = np.isfinite(lo_s), np.isfinite(hi_s)

        def viol(x):
            v = _bounded_values(pb, x[:-1])
            return np.concatenate([x[-1] - (v - hi_s)[fin_hi], x[-1] - (lo_s - v)[fin_lo]])

        def viol_jac(x):
            jv = _bounded_jac(pb, x[:-1])
            rows = np.vstack([-jv[fin_hi], jv[fin_lo]])
            return np.hstack([rows, np.ones((rows.shape[0], 1))])

        cons.append({"type": "ineq", "fun": viol, "jac": viol_jac})
        v0 = _bounded_values(pb, x0)
        t0 = float(np.max(np.concatenate([(v0 - hi_s)[fin_hi], (lo_s - v0)[fin_lo], [0.0]])))
        x0 = np.concatenate([x0, [t0]])
        var_bounds = var_bounds + [(None, None)]

        def fun(x):
            return float(x[-1])

        def jac(x):
            g = np.zeros(x.size)
            g[-1] = 1.0
            return g
    else:
        if bounded and pb.bounds_on == "speed":
            fin_lo, fin_hi = np.isfinite(lo_s), np.isfinite(hi_s)
            cons.append(
                {
                    "type": "ineq",
                    "fun": lambda x: np.concatenate(
                        [
                            (hi_s - _bounded_values(pb, x))[fin_hi],
                            (_bounded_values(pb, x) - lo_s)[fin_lo],
                        ]
                    ),
                    "jac": lambda x: np.vstack(
                        [-_bounded_jac(pb, x)[fin_hi], _bounded_jac(pb, x)[fin_lo]]
                    ),
                }
            )

        def fun(x):
            return _power(pb, x)

        def jac(x):
            return _power_grad(pb, x)

    res = _slsqp(fun, jac, x0, var_bounds, cons)
    if res is None:
        return None
    x = np.asarray(res.x, dtype=float)
    xs = x[: pb.n + 3]
    if not np.all(np.isfinite(x)) or np.max(np.abs(_equalities(pb, xs))) > RESIDUAL_TOL:
        return None
    if abs(xs[-1]) > 99.0 or max(abs(xs[-3]), abs(xs[-2])) > 19.9:  # stuck on the search box
        return None
    return x


def _pad(jac: np.ndarray, size: int) -> np.ndarray:
    if jac.shape[1] == size:
        return jac
    return np.hstack([jac, np.zeros((jac.shape[0], size - jac.shape[1]))])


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
        within_bounds=violation <= BOUND_TOL,
        residual=residual,
        bound_violation=violation,
    )


def _distinct(pb: RelaxedProblem, xs: list[np.ndarray]) -> list[np.ndarray]:
    """Drop repeats (same speeds within 1e-4 w_ref and body rate within 1e-4 rate_ref)."""
    out: list[np.ndarray] = []
    keys: list[np.ndarray] = []
    for x in xs:
        w, a, b, rate = _unpack(pb, x)
        omega = _omega(pb, a, b, rate)[0]
        key = np.concatenate([w / pb.w_ref, omega / pb.rate_ref])
        if all(np.max(np.abs(key - k)) > 1e-4 for k in keys):
            keys.append(key)
            out.append(x)
    return out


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


def solve_relaxed(
    pb: RelaxedProblem, *, bounded: bool = True, starts: int = 8, seed: int = 0
) -> list[RelaxedSolution]:
    """All distinct local minima of power (7) subject to (15), (17) found from ``starts``.

    ``bounded=False`` lifts the bounds (thrust >= 0 kept for uni-directional rotors).
    Returns solutions by increasing power (empty when no start converged).
    """
    if not pb.applicable:
        raise OptionError(f"the relaxed hover does not apply to {pb.vehicle}: {pb.reason}")
    xs = [x for x0 in _starts(pb, starts, seed) if (x := _run(pb, x0, bounded=bounded)) is not None]
    sols = [_solution(pb, x) for x in _distinct(pb, xs)]
    if bounded:
        sols = [s for s in sols if s.within_bounds]
    return _order(sols)


def least_violation(pb: RelaxedProblem, starts: list[RelaxedSolution]) -> RelaxedSolution | None:
    """The hover that exceeds its bounds least (min over hovers of the worst scaled excess)."""
    best = None
    for sol in starts:
        x0 = _x_of(pb, sol)
        x = _run(pb, x0, bounded=False, minmax=True)
        if x is None:
            continue
        cand = _solution(pb, x[: pb.n + 3])
        if best is None or cand.bound_violation < best.bound_violation - 1e-9:
            best = cand
    return best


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
        LQR weights (:func:`~hoverkit.feasibility.attitude_control.lqr_weights`); the defaults
        are Sec. 5.3's (20 on the normal, 0 on the rates, identity on the inputs [N^-2]).

    Returns
    -------
    RelaxedHoverResult
        ``infeasible`` results carry the least-power unbounded hover and the thrusts that would
        be needed; ``not_applicable`` ones say why.
    """
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise OptionError(f"starts={starts!r} must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise OptionError(f"seed={seed!r} must be an integer")
    pb = build_relaxed_problem(vehicle, thrust_bounds=thrust_bounds, bounds_on=bounds_on)
    bounds = {}
    if pb.applicable:
        bounds = {
            i: (float(lo), float(hi)) for i, lo, hi in zip(pb.ids, pb.lower, pb.upper, strict=True)
        }
    common = {
        "vehicle": vehicle.name,
        "failed": vehicle.failed,
        "ids": vehicle.ids,
        "bounds": bounds,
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
    sols = [s for s in free if s.within_bounds]
    if not free[0].within_bounds:
        # The least-power hover breaks a bound.  The hover that breaks the bounds least decides
        # whether any hover fits; if one does, least power is sought from it and from the
        # out-of-bounds minima (clipped into the bounds).
        outside = [s for s in free if not s.within_bounds][:3]
        least = least_violation(pb, outside) or free[0]
        if not least.within_bounds and not sols:
            reason = _infeasible_reason(pb, least, free[0])
            return RelaxedHoverResult(
                status="infeasible",
                reason=reason,
                unbounded=free[0],
                needed_thrust_n=least.thrust_n,
                **common,
            )
        seeds = [least] + outside if least.within_bounds else outside
        xs = [x for sol in seeds if (x := _run(pb, _x_of(pb, sol), bounded=True)) is not None]
        found = [_solution(pb, x) for x in xs]
        sols = _order(_unique(sols + [s for s in found if s.within_bounds]))
    best = sols[0]
    analysis = None
    if attitude:
        analysis = analyze_attitude(
            vehicle,
            best.omega_body,
            best.thrust_n,
            axis=pb.axis,
            q_normal=q_normal,
            q_rate=q_rate,
            r_input=r_input,
        )
    return RelaxedHoverResult(
        status="feasible", solution=best, local_minima=tuple(sols[1:]), attitude=analysis, **common
    )


def _infeasible_reason(pb: RelaxedProblem, least: RelaxedSolution, free: RelaxedSolution) -> str:
    unit, values = (
        ("N", least.thrust_n) if pb.bounds_on == "thrust" else ("rad/s", least.speeds_rad_s)
    )
    parts = []
    for rid, lo, hi in zip(pb.ids, pb.lower, pb.upper, strict=True):
        v = values[rid]
        if v > hi * (1 + 1e-9) + 1e-12:
            parts.append(f"rotor {rid} needs {v:.3g} {unit} > upper bound {hi:.3g} {unit}")
        elif v < lo * (1 - 1e-9) - 1e-12:
            parts.append(f"rotor {rid} needs {v:.3g} {unit} < lower bound {lo:.3g} {unit}")
    return (
        "no relaxed hover within the bounds: at least "
        + "; ".join(parts)
        + f" (least-power hover without bounds: {free.power_w:.3g} W, max thrust "
        f"{max(free.thrust_n.values()):.3g} N)"
    )


def _ro(arr: np.ndarray, dtype=float) -> np.ndarray:
    arr = np.array(arr, dtype=dtype)
    arr.setflags(write=False)
    return arr
