"""The model of the relaxed (spinning) hover (Mueller & D'Andrea, Sec. 2-3): data and equations.

:class:`RelaxedProblem` holds a vehicle's data in column order (``ids``) and its bounds;
:func:`build_relaxed_problem` builds it (or says why the model does not apply).  The functions
below evaluate the model -- the conventions (speeds, signs, bounds) are those stated in
:mod:`hoverkit.feasibility.relaxed.hover`:

* eq. (4)-(5): thrust ``f = k_f w |w|`` [N] from the air-relative speed ``w`` [rad/s], the
  propeller's angular momentum ``-s I_P w`` [kg m^2/s];
* eq. (15), (17) with the body drag (8): :func:`hover_residual` [N, N m], and the scaled
  equalities of the search with their Jacobian;
* eq. (16): the body rate ``omega = rate n`` [rad/s] along ``n = (a e1 + b e2 + z_B) / rho``
  (``omega`` parallel to gravity, so ``n`` fixes the attitude; then ``|omega| / |z_B . omega|``
  of eq. 15 is ``rho``);
* eq. (7): the mechanical power [W] and its gradient;
* the bounded quantity (thrust [N] or body-relative speed [rad/s]) and its Jacobian.

A point of the search is ``x = (w / w_ref, a, b, rate / rate_ref)``; the equalities are scaled
by ``m g`` and ``moment_ref``, the power by ``power_ref``, the bounded values by ``m g`` (thrust)
or ``w_ref`` (speed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hoverkit.alloc.errors import OptionError
from hoverkit.alloc.tolerances import PARALLEL_TOL
from hoverkit.alloc.vehicle import Vehicle

BOUNDS_ON = ("thrust", "speed")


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


def _ro(arr: np.ndarray, dtype=float) -> np.ndarray:
    arr = np.array(arr, dtype=dtype)
    arr.setflags(write=False)
    return arr
