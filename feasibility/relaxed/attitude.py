"""Reduced attitude control about a relaxed hover (Mueller & D'Andrea, Sec. 4 and 5.3).

Only the two attitude degrees of freedom that steer the average thrust are controlled: the unit
vector ``n`` (parallel to the hover angular velocity, positive along the thrust axis ``z_B``).
In the control frame ``C`` (fixed to the body, ``n^C = e3``, eq. 21; here the smallest rotation
that takes ``n^B`` to ``e3``) the state is eq. (24),

    xi = (eta_1, eta_2, alpha_1, alpha_2, alpha_3 - n . omega_bar),

with ``n_des^C = (eta_1, eta_2, eta_3)`` and ``omega^C = (alpha_1, alpha_2, alpha_3)``.  The
linearisation is eq. (27): the first two rows follow from ``d/dt n_des^C = -omega^C x n_des^C``
(eq. 23 with a constant desired acceleration), the last three from the angular dynamics (3).

Inputs are eq. (25)-(26): thrust perturbations ``u_i`` of every rotor but the last, the last
rotor takes ``-sum u_i`` so that the total thrust stays constant (one rotor left: its own thrust
is the single input, Sec. 5.3).  Conventions this module needs (derived from eq. 3-5, since the
paper leaves them implicit):

* A propeller's axial angular momentum is ``I_P (omega_PE . z) = -s_i I_P w_i`` with ``w_i`` the
  speed relative to the air in the propeller's intended sense, so at a commanded *thrust* it does
  not depend on the body rate; the reaction of a propeller's own acceleration ``I_P dw/dt`` is
  neglected (Sec. 4, "if I_P is sufficiently small, this term may be neglected").  This gives
  exactly eq. (62)-(66) for the quadrocopter with two opposing propellers failed.
* Body drag torque ``-|omega| K_d omega`` (eq. 8), and with a rotor drag ``K_r``
  (``Vehicle.rotor_drag``) its moment ``sum_i |w_i| B_i omega``
  (:func:`~hoverkit.feasibility.relaxed.model.rotor_drag_moments`).

The linearised body-rate dynamics are

    J d(omega) = [-K_d (|w| I + w w^T/|w|) - [w]x J + [J w + H]x] d(omega)
                 + sum_i (m_i - w x dH/df_i) d(f_i),

with ``w = omega_bar``, ``H = sum_i -s_i I_P,i w_i z_i`` and ``m_i`` the moment column
``p_i x z_i + s_i c_i z_i`` (docs/design.md §2).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hoverkit.arguments import non_negative_finite, positive_finite
from hoverkit.errors import OptionError, SolverError
from hoverkit.feasibility.relaxed.model import (
    body_drag_matrix,
    readonly,
    rotor_drag_moments,
    skew,
)
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import RANK_RTOL, ROUND_OFF_RTOL, SOLVED_RTOL
from hoverkit.results import Result

STATE_NAMES = ("eta1", "eta2", "alpha1", "alpha2", "alpha3")
STATE_MEANINGS = {
    "eta1": "desired thrust direction n_des, x component in C",
    "eta2": "desired thrust direction n_des, y component in C",
    "alpha1": "body rate about x_C (perpendicular to n)",
    "alpha2": "body rate about y_C (perpendicular to n)",
    "alpha3": "body rate about n (the spin axis)",
}
#: Sec. 5.3: cost 20 on the normal deviation, 0 on the rates, identity on the inputs [N^-2].
DEFAULT_Q_NORMAL = 20.0
DEFAULT_Q_RATE = 0.0
DEFAULT_R_INPUT = 1.0


@dataclass(frozen=True, kw_only=True, eq=False)
class AttitudeModel(Result):
    """The linear time-invariant system (27), ``d xi/dt = A xi + B u``.

    Attributes
    ----------
    a : (5, 5) ndarray
        ``A`` [1/s] in the state order :data:`STATE_NAMES`.
    b : (5, m) ndarray
        ``B`` [rad/s^2 per N] for the inputs of eq. (25)-(26).
    omega_n : float
        ``n . omega_bar`` [rad/s], the spin rate about ``n`` at the hover.
    n : (3,) tuple of float
        The unit vector ``n`` in the body frame.
    control_frame : (3, 3) tuple
        ``C^CB`` (rows: the axes of C in body coordinates).
    input_ids : tuple of int
        Rotor ids whose thrust perturbation is an input ``u_i`` (eq. 25).
    balancing_id : int or None
        The rotor whose thrust is ``f_bar - sum u_i`` (eq. 26); ``None`` with one rotor.
    """

    a: np.ndarray
    b: np.ndarray
    omega_n: float
    n: tuple[float, float, float]
    control_frame: tuple[tuple[float, ...], ...]
    input_ids: tuple[int, ...]
    balancing_id: int | None


@dataclass(frozen=True, kw_only=True)
class UncontrollableMode(Result):
    """One mode of (27) that no input reaches.

    ``vector`` is its left (modal) vector over the state, scaled so that its largest entry is 1:
    the combination ``vector . xi`` evolves as ``exp(eigenvalue t)`` whatever the input (for a
    complex pair, its real and imaginary parts span the two real modes).  ``states`` names the
    states that dominate it (weight above 10 % of the largest).  ``to_dict()`` gives the
    eigenvalue as ``[re, im]`` (``eigenvalue_re_im``).
    """

    _dict_fields: ClassVar[tuple[str, ...]] = ("eigenvalue_re_im", "states", "stable")

    eigenvalue: complex
    states: tuple[str, ...]
    vector: tuple[complex, ...]
    stable: bool

    @property
    def eigenvalue_re_im(self) -> list[float]:
        """``[Re, Im]`` of the eigenvalue [1/s]."""
        return [self.eigenvalue.real, self.eigenvalue.imag]

    def describe(self) -> str:
        """E.g. ``"alpha3 (body rate about n (the spin axis)), eigenvalue -1.32: stable"``."""
        names = " + ".join(
            f"{s} ({STATE_MEANINGS[s]})" if s in STATE_MEANINGS else s for s in self.states
        )
        lam = _fmt_complex(self.eigenvalue)
        return f"{names}, eigenvalue {lam}: {'stable' if self.stable else 'NOT stable'}"


@dataclass(frozen=True, kw_only=True, eq=False)
class AttitudeAnalysis(Result):
    """Controllability of (27) and an LQR design.

    Part of a feasible relaxed hover (whose status is the answer); :attr:`verdict` classifies
    the linear system, so it is not a status of the results vocabulary.

    Attributes
    ----------
    model : AttitudeModel
    open_loop_eigenvalues : tuple of complex
        Eigenvalues of ``A`` [1/s].
    controllable, stabilizable : bool
    controllable_rank : int
        Dimension of the reachable subspace (5 when controllable).
    uncontrollable_modes : tuple of UncontrollableMode
    lqr_gain : (m, 5) ndarray or None
        ``K`` of ``u = -K xi`` [N per state unit].
    closed_loop_eigenvalues : tuple of complex or None
        Eigenvalues of ``A - B K``.
    closed_loop_stable : bool or None
        Whether every closed-loop eigenvalue has a negative real part.  Sec. 5.3's weights put
        no cost on the rates, so a mode that the cost does not see and that is not damped (the
        yaw rate of a static hover) keeps its eigenvalue 0: the reason then says so.
    q, r : ndarray
        The LQR weights used.
    reason : str
        Why there is no gain, or ``""``.
    """

    #: The values of :attr:`verdict`.
    VERDICTS: ClassVar[tuple[str, ...]] = (
        "controllable",
        "stabilizable",
        "not_stabilizable",
        "lqr_failed",
    )
    _dict_fields: ClassVar[tuple[str, ...]] = (
        "verdict",
        "controllable",
        "stabilizable",
        "controllable_rank",
        "uncontrollable_modes",
        "lqr_gain",
        "closed_loop_stable",
        "reason",
    )

    model: AttitudeModel
    open_loop_eigenvalues: tuple[complex, ...]
    controllable: bool
    stabilizable: bool
    controllable_rank: int
    uncontrollable_modes: tuple[UncontrollableMode, ...]
    lqr_gain: np.ndarray | None
    closed_loop_eigenvalues: tuple[complex, ...] | None
    closed_loop_stable: bool | None
    q: np.ndarray
    r: np.ndarray
    reason: str = ""

    @property
    def verdict(self) -> str:
        """``"controllable"``, ``"stabilizable"`` (some modes unreachable but stable),
        ``"not_stabilizable"``, or ``"lqr_failed"`` (stabilisable but the Riccati equation had
        no stabilising solution for these weights, e.g. an undamped unobserved mode)."""
        if not self.stabilizable:
            return "not_stabilizable"
        if self.lqr_gain is None:
            return "lqr_failed"
        return "controllable" if self.controllable else "stabilizable"


def control_frame(n: Iterable[float]) -> np.ndarray:
    """``C^CB``: the smallest rotation taking the unit vector ``n^B`` to ``e3`` (eq. 21)."""
    n = np.asarray(n, dtype=float)
    n = n / np.linalg.norm(n)
    e3 = np.array([0.0, 0.0, 1.0])
    v = np.cross(n, e3)
    s, c = np.linalg.norm(v), float(n @ e3)
    if s < ROUND_OFF_RTOL:  # |n x e3| of unit vectors: n is +-e3
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = skew(v / s)
    angle = math.atan2(s, c)
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def build_attitude_model(
    vehicle: Vehicle,
    omega_body: Iterable[float],
    thrusts: Mapping[int, float] | Iterable[float],
    *,
    axis: Iterable[float] | None = None,
    balancing_id: int | None = None,
) -> AttitudeModel:
    """The reduced attitude linearisation (27) about a hover ``(omega_body, thrusts)``.

    Parameters
    ----------
    vehicle : Vehicle
        Rotors need ``k_f`` (thrust to speed); a missing ``rotor_inertia`` counts as 0.
    omega_body : (3,) floats
        ``omega_bar^B`` [rad/s].
    thrusts : {id: N} or floats in column order
        ``f_bar_i`` [N].
    axis : (3,) floats, optional
        The common thrust axis ``z_B`` (default: rotor 1's axis).
    balancing_id : int, optional
        The rotor of eq. (26) (default: the last rotor).

    Returns
    -------
    AttitudeModel
    """
    f = _thrust_vector(vehicle, thrusts)
    omega = np.asarray(omega_body, dtype=float).reshape(3)
    z = np.asarray(axis if axis is not None else vehicle.rotors[0].axis, dtype=float)
    z = z / np.linalg.norm(z)
    rate = float(np.linalg.norm(omega))
    n = omega / rate if rate > SOLVED_RTOL else z  # rad/s: at rest n is the thrust axis
    if n @ z < 0:
        n = -n
    omega_n = float(n @ omega)
    c_cb = control_frame(n)
    jac_omega, jac_f = _rate_jacobians(vehicle, omega, f)
    mix, input_ids, last = _input_mix(vehicle, balancing_id)
    j_inv = np.linalg.inv(vehicle.inertia_matrix)
    a = np.zeros((5, 5))
    a[0, 1], a[0, 3] = omega_n, -1.0
    a[1, 0], a[1, 2] = -omega_n, 1.0
    a[2:, 2:] = c_cb @ j_inv @ jac_omega @ c_cb.T
    b = np.zeros((5, mix.shape[1]))
    b[2:, :] = c_cb @ j_inv @ jac_f @ mix
    return AttitudeModel(
        a=readonly(a),
        b=readonly(b),
        omega_n=omega_n,
        n=tuple(float(v) for v in n),
        control_frame=tuple(tuple(float(v) for v in row) for row in c_cb),
        input_ids=tuple(input_ids),
        balancing_id=last,
    )


def _rate_jacobians(
    vehicle: Vehicle, omega: np.ndarray, f: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The linearised body-rate dynamics (3) at ``(omega, f)``: ``J d(omega)/dt = jac_omega
    d(omega) + jac_f d(f)`` (module docstring; body drag eq. 8, propeller momentum eq. 29).

    ``omega`` [rad/s] in the body frame, ``f`` the thrusts [N] in column order.  Returns
    ``jac_omega`` (3 x 3) [N m s/rad] and ``jac_f`` (3 x n) [N m / N = m].
    """
    rate = float(np.linalg.norm(omega))
    inertia = vehicle.inertia_matrix
    drag = body_drag_matrix(vehicle)
    axes = vehicle.force_matrix
    spins = np.array([r.spin for r in vehicle.rotors], dtype=float)
    i_p = np.array([r.rotor_inertia or 0.0 for r in vehicle.rotors])
    k_f = np.array([_k_f(r) for r in vehicle.rotors])
    w = np.sign(f) * np.sqrt(np.abs(f) / k_f)  # f = k_f w |w|
    h = axes @ (-spins * i_p * w)  # sum of propeller angular momenta [kg m^2/s]

    # d(drag)/d(omega) of -|w| K w, and the gyroscopic/Euler term of -(w x (J w + H)).
    ddrag = drag * rate
    if rate > ROUND_OFF_RTOL:  # rad/s: d|omega|/d omega is undefined at rest
        ddrag = ddrag + drag @ np.outer(omega, omega) / rate
    jac_omega = -ddrag - skew(omega) @ inertia + skew(inertia @ omega + h)
    # dH/df_i = -s_i I_P w'(f_i) z_i with w' = 1 / (2 k_f |w|); a stopped rotor contributes 0
    # (|w| at or below SOLVED_RTOL rad/s counts as stopped).
    dw_df = np.divide(1.0, 2 * k_f * np.abs(w), out=np.zeros_like(w), where=np.abs(w) > SOLVED_RTOL)
    dh_df = axes * (-spins * i_p * dw_df)
    jac_f = vehicle.moment_matrix - skew(omega) @ dh_df
    b = rotor_drag_moments(vehicle)
    if b is not None:  # the rotor drag's moment sum_i |w_i| B_i omega
        jac_omega = jac_omega + np.einsum("i,ijk->jk", np.abs(w), b)
        jac_f = jac_f + (b @ omega).T * (np.sign(w) * dw_df)
    return jac_omega, jac_f


def _input_mix(vehicle: Vehicle, balancing_id: int | None):
    """Eq. (25)-(26): the n x m map from the inputs ``u`` to the thrust perturbations, the
    input rotor ids and the balancing rotor (``None`` with one rotor, whose thrust is the
    input)."""
    ids = vehicle.ids
    if vehicle.n == 1:
        return np.ones((1, 1)), ids, None
    last = ids[-1] if balancing_id is None else balancing_id
    k_last = vehicle.index(last)
    input_ids = tuple(i for i in ids if i != last)
    mix = np.zeros((vehicle.n, vehicle.n - 1))
    for col, rid in enumerate(input_ids):
        mix[vehicle.index(rid), col] = 1.0
    mix[k_last, :] = -1.0
    return mix, input_ids, last


def controllability(a: np.ndarray, b: np.ndarray) -> tuple[int, tuple[UncontrollableMode, ...]]:
    """Reachable-subspace dimension and the uncontrollable modes of ``(A, B)``.

    The reachable subspace ``span[B, AB, ...]`` is built one orthonormal block at a time
    (each block's new directions counted by the rank rule of :mod:`hoverkit.numerics.linalg`,
    relative to the largest singular value of the block before projection); with ``U2`` an
    orthonormal basis of its complement the uncontrollable dynamics are ``U2^T A U2`` (Kalman
    decomposition), whose eigenvalues are the uncontrollable modes and whose left eigenvectors,
    mapped back by ``U2``, name the states (:data:`STATE_NAMES` for the 5 states of (27),
    ``x1, x2, ...`` otherwise).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    size = a.shape[0]
    scale = max(1.0, float(np.linalg.norm(a, 2)))
    basis = _orth(b, b)
    block = basis
    while block.shape[1] and basis.shape[1] < size:
        image = a @ block
        block = _orth(image - basis @ (basis.T @ image), image)
        basis = np.hstack([basis, block])
    rank = basis.shape[1]
    if rank == size:
        return rank, ()
    # orthonormal complement of the reachable subspace (its dimension is known: no tolerance)
    u2 = np.linalg.svd(basis.T)[2][rank:].T if rank else np.eye(size)
    a_u = u2.T @ a @ u2
    import scipy.linalg  # scipy loads in ~0.3 s: imported where it is used

    eigvals, left = scipy.linalg.eig(a_u, left=True, right=False)
    modes = []
    stab_tol = SOLVED_RTOL * scale  # relative to |A|: eigenvalues through a factorisation
    names = STATE_NAMES if size == len(STATE_NAMES) else tuple(f"x{k + 1}" for k in range(size))
    for lam, y in zip(eigvals, left.T, strict=True):
        v = u2 @ np.conj(y)  # left vector over the full state: v^H A = lam v^H on the quotient
        v = v / v[np.argmax(np.abs(v))]
        weights = np.abs(v)
        states = tuple(s for s, wt in zip(names, weights, strict=True) if wt > 0.1)
        vec = tuple(complex(x) for x in v)
        modes.append(
            UncontrollableMode(
                eigenvalue=complex(lam),
                states=states,
                vector=vec,
                stable=bool(lam.real < -stab_tol),
            )
        )
    modes.sort(key=lambda m: (m.eigenvalue.real, m.eigenvalue.imag))
    return rank, tuple(modes)


def solve_lqr(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    """LQR gain ``K = R^-1 B^T P`` with ``P`` from ``A^T P + P A - P B R^-1 B^T P + Q = 0``.

    scipy.linalg.solve_continuous_are; its failures are re-raised as :class:`SolverError`.
    """
    import scipy.linalg

    try:
        p = scipy.linalg.solve_continuous_are(a, b, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"Riccati equation has no stabilising solution: {exc}") from exc
    if not np.all(np.isfinite(p)):
        raise SolverError("Riccati equation returned a non-finite solution")
    return np.linalg.solve(r, b.T @ p)


def lqr_weights(
    inputs: int,
    *,
    q_normal: float = DEFAULT_Q_NORMAL,
    q_rate: float = DEFAULT_Q_RATE,
    r_input: float = DEFAULT_R_INPUT,
) -> tuple[np.ndarray, np.ndarray]:
    """``Q = diag(q_normal, q_normal, q_rate, q_rate, q_rate)``, ``R = r_input I`` (Sec. 5.3)."""
    q_normal = non_negative_finite("q_normal", q_normal, fix="give a finite weight >= 0")
    q_rate = non_negative_finite("q_rate", q_rate, fix="give a finite weight >= 0")
    r_input = positive_finite("r_input", r_input, unit="N^-2", fix="give a finite weight > 0")
    q = np.diag([q_normal, q_normal, q_rate, q_rate, q_rate])
    return q, r_input * np.eye(inputs)


def analyze_attitude(
    vehicle: Vehicle,
    omega_body: Iterable[float],
    thrusts: Mapping[int, float] | Iterable[float],
    *,
    axis: Iterable[float] | None = None,
    q_normal: float = DEFAULT_Q_NORMAL,
    q_rate: float = DEFAULT_Q_RATE,
    r_input: float = DEFAULT_R_INPUT,
    balancing_id: int | None = None,
) -> AttitudeAnalysis:
    """Linearise (27), test stabilisability/controllability, design the LQR of Sec. 5.3.

    Parameters are those of :func:`build_attitude_model` and :func:`lqr_weights`; the
    reachable subspace follows the rank rule of :mod:`hoverkit.numerics.linalg`.
    """
    model = build_attitude_model(vehicle, omega_body, thrusts, axis=axis, balancing_id=balancing_id)
    q, r = lqr_weights(model.b.shape[1], q_normal=q_normal, q_rate=q_rate, r_input=r_input)
    open_loop = tuple(complex(x) for x in _sorted(np.linalg.eigvals(model.a)))
    rank, modes = controllability(model.a, model.b)
    controllable = rank == 5
    stabilizable = all(m.stable for m in modes)
    gain, closed, reason = None, None, ""
    if not stabilizable:
        bad = [m.describe() for m in modes if not m.stable]
        reason = "uncontrollable and not stable: " + "; ".join(bad)
    else:
        try:
            gain = readonly(solve_lqr(model.a, model.b, q, r))
            closed = tuple(complex(x) for x in _sorted(np.linalg.eigvals(model.a - model.b @ gain)))
        except SolverError as exc:
            reason = str(exc)
    stable = None
    if closed is not None:
        stab_tol = SOLVED_RTOL * max(1.0, float(np.linalg.norm(model.a, 2)))
        stable = all(z.real < -stab_tol for z in closed)
        if not stable:
            marginal = [_fmt_complex(z) for z in closed if z.real >= -stab_tol]
            reason = (
                f"closed loop not asymptotically stable (eigenvalues {', '.join(marginal)}): "
                "the weights leave an undamped mode unpenalised; give q_rate > 0"
            )
    return AttitudeAnalysis(
        model=model,
        open_loop_eigenvalues=open_loop,
        controllable=controllable,
        stabilizable=stabilizable,
        controllable_rank=rank,
        uncontrollable_modes=modes,
        lqr_gain=gain,
        closed_loop_eigenvalues=closed,
        closed_loop_stable=stable,
        q=readonly(q),
        r=readonly(r),
        reason=reason,
    )


# --- helpers --------------------------------------------------------------------------------
def _orth(m: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Orthonormal columns spanning the directions of ``m`` whose singular values exceed
    ``RANK_RTOL`` times the largest singular value of ``reference`` (``m`` itself, or the
    matrix ``m`` is the projected remainder of)."""
    if m.size == 0:
        return np.zeros((m.shape[0], 0))
    u, s, _ = np.linalg.svd(m, full_matrices=False)
    ref = float(np.linalg.norm(reference, 2)) if reference.size else 0.0
    return u[:, s > RANK_RTOL * ref]


def _sorted(values: np.ndarray) -> np.ndarray:
    return np.array(sorted(values, key=lambda z: (-z.real, z.imag)))


def _thrust_vector(vehicle: Vehicle, thrusts) -> np.ndarray:
    if isinstance(thrusts, Mapping):
        missing = [i for i in vehicle.ids if i not in thrusts]
        if missing:
            raise OptionError(f"thrusts gives no value for rotor ids {missing}")
        return np.array([float(thrusts[i]) for i in vehicle.ids])
    f = np.asarray(list(thrusts), dtype=float)
    if f.shape != (vehicle.n,):
        raise OptionError(f"thrusts has {f.size} values; give one per rotor ({vehicle.n})")
    return f


def _k_f(rotor) -> float:
    if rotor.k_f is None:
        raise OptionError(
            f"rotor {rotor.id} has no k_f; the attitude model needs it (u = k_f w|w|): add "
            "k_f to the vehicle file"
        )
    return rotor.k_f


def _fmt_complex(z: complex) -> str:
    """``z`` with 4 digits; an imaginary part below ``SOLVED_RTOL`` relative is left out."""
    if abs(z.imag) < SOLVED_RTOL * max(1.0, abs(z)):
        return f"{z.real:.4g}"
    return f"{z.real:.4g}{z.imag:+.4g}j"
