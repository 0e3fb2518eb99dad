"""What the air and the model's errors do to a run: wind, Dryden turbulence, 1-cosine gusts, body
drag, and the plant that differs from the controller's model.

Each effect is a switch with a stated default (:class:`Disturbances`: all off, the run of
Michieletto et al. Sec. VI):

* **Steady wind** ``wind_m_s`` [m/s] (world, ENU; the velocity of the air, where it blows to).
* **Turbulence**, the Dryden model of MIL-F-8785C (3.7.2.3 low altitude; MIL-HDBK-1797 gives the
  same forms with ``2L`` for the vertical and lateral scales) at the reference hover's height
  ``h`` above the ground, clamped to the model's 10-1000 ft:
  ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` [ft];
  ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``, with
  ``W20`` the wind speed at 20 ft: 15 kt light, 30 kt moderate, 45 kt severe.  The one-sided
  spectra in time frequency ``omega`` [rad/s] (each integrates to ``sigma^2``):

      Phi_u(omega) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u omega / V)^2),
      Phi_v(omega) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v omega / V)^2) / (1 + (L_v omega / V)^2)^2,

  ``Phi_w`` as ``Phi_v`` with ``L_w``, ``sigma_w``.  The field is frozen and carried past the
  vehicle by the mean wind (Taylor's hypothesis): ``V`` is the mean wind speed, at least
  :data:`MIN_TURBULENCE_SPEED_M_S` (a hovering vehicle has no airspeed of its own).  ``u`` lies
  along the mean wind's horizontal direction (+x without wind), ``w`` vertical.  The series is
  the exact discretisation of the shaping filters ``1 / (1 + T s)`` and
  ``(1 + sqrt(3) T s) / (1 + T s)^2`` (``T = L / V``), started in their stationary distribution
  and scaled to ``sigma``: deterministic given the seed.
* **Gusts**, 1-cosine (:class:`Gust`): ``v(t) = (A / 2) (1 - cos(2 pi (t - t_0) / T))`` over
  ``[t_0, t_0 + T]``, along a stated direction.
* **Body drag** in the air-relative velocity ``v_a = v - w_air``: ``F = -1/2 rho C_D A |v_a| v_a``
  (world), ``rho`` 1.225 kg/m^3, ``C_D A`` given or :func:`default_drag_area` (the drag moment
  ``K_d`` of the vehicle file is the plant's already).
* **Model mismatch** (:class:`ModelMismatch`): the plant's mass, inertia, centre of mass and
  per-rotor thrust and drag coefficients differ from the controller's model by errors drawn
  uniformly within stated half-widths (:class:`PlantErrors`); the controller and the ESC keep
  the nominal model.

Random draws use their own streams of the run's seed (``[seed, 1]`` the turbulence, ``[seed, 2]``
the mismatch), so switching one on leaves the sensor and thrust noise of the same seed unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import ClassVar

import numpy as np

from hoverkit.arguments import in_range, non_negative_finite, positive_finite
from hoverkit.errors import OptionError
from hoverkit.model.vehicle import Vehicle
from hoverkit.results import Result

from .vocabulary import FOOT_M, TURBULENCE_W20_M_S, TYPICAL_MISMATCH

#: The low-altitude model's range of heights [m] (10 to 1000 ft).
DRYDEN_ALTITUDE_RANGE_M = (10.0 * FOOT_M, 1000.0 * FOOT_M)
#: The speed [m/s] that carries the turbulence past a vehicle in calm mean air.
MIN_TURBULENCE_SPEED_M_S = 1.0
AIR_DENSITY_KG_M3 = 1.225
#: Default ``C_D A`` per squared rotor radius of the frame (:func:`default_drag_area`).
DRAG_AREA_PER_RADIUS_SQ = 0.2


def default_drag_area(vehicle: Vehicle) -> float:
    """``C_D A`` [m^2] when none is given: ``0.2 r^2`` with ``r`` the largest distance of a
    rotor from the centre of mass (a frame's frontal area about ``0.2 r^2`` at ``C_D`` near 1:
    0.032 m^2 for the bundled 0.4 m hexarotors, 0.0058 m^2 for the hummingbird)."""
    r = max(float(np.linalg.norm(rotor.position)) for rotor in vehicle.rotors)
    return DRAG_AREA_PER_RADIUS_SQ * r * r


def dryden_scales(altitude_m: float, w20_m_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(sigma_u, sigma_v, sigma_w)`` [m/s] and ``(L_u, L_v, L_w)`` [m] of MIL-F-8785C's
    low-altitude model at height ``altitude_m`` (clamped to 10-1000 ft) for the wind speed at
    20 ft ``w20_m_s`` (module docstring)."""
    lo, hi = DRYDEN_ALTITUDE_RANGE_M
    h_ft = min(max(float(altitude_m), lo), hi) / FOOT_M
    base = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20_m_s
    sigma_uv = sigma_w / base**0.4
    length_uv = h_ft / base**1.2 * FOOT_M
    return (
        np.array([sigma_uv, sigma_uv, sigma_w]),
        np.array([length_uv, length_uv, h_ft * FOOT_M]),
    )


def dryden_psd(omega: np.ndarray, sigma: float, length_m: float, speed_m_s: float, axis: str):
    """The one-sided Dryden spectrum [(m/s)^2 per rad/s] of axis ``"u"`` or ``"v"``/``"w"`` at
    time frequencies ``omega`` [rad/s] (module docstring; integrates to ``sigma^2``)."""
    x = length_m * np.asarray(omega, dtype=float) / speed_m_s
    if axis == "u":
        return sigma**2 * (2 * length_m / (math.pi * speed_m_s)) / (1 + x * x)
    return sigma**2 * (length_m / (math.pi * speed_m_s)) * (1 + 3 * x * x) / (1 + x * x) ** 2


def _shaping_filter(T: float, axis: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of the Dryden shaping filter of ``axis`` (time constant ``T`` [s])."""
    if axis == "u":  # 1 / (1 + T s)
        return np.array([[-1.0 / T]]), np.array([[1.0 / T]]), np.array([[1.0]])
    # (1 + sqrt(3) T s) / (1 + T s)^2, controllable canonical form
    A = np.array([[0.0, 1.0], [-1.0 / T**2, -2.0 / T]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0 / T**2, math.sqrt(3.0) / T]])
    return A, B, C


def dryden_series(
    steps: int,
    dt: float,
    sigma: np.ndarray,
    length_m: np.ndarray,
    speed_m_s: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """``steps`` x 3 samples [m/s] (``u, v, w``) of the Dryden turbulence every ``dt`` [s]: the
    exact discretisation of each shaping filter driven by white noise (``x_{k+1} = A_d x_k +
    w_k`` with ``A_d = exp(A dt)`` and ``cov(w_k) = P - A_d P A_d^T``, ``P`` the stationary
    covariance), started from ``N(0, P)`` and scaled so that its variance is ``sigma^2``.  Each
    axis draws from its own child stream of ``rng``, in time order: the first ``k`` samples do
    not depend on ``steps``."""
    from scipy.linalg import expm, solve_continuous_lyapunov

    out = np.zeros((steps, 3))
    streams = rng.spawn(3)  # one per axis: a longer run starts with the same air
    for j, axis in enumerate("uvw"):
        if sigma[j] <= 0:
            continue
        axis_rng = streams[j]
        A, B, C = _shaping_filter(length_m[j] / speed_m_s, "u" if axis == "u" else "v")
        P = solve_continuous_lyapunov(A, -B @ B.T)
        Ad = expm(A * dt)
        Q = P - Ad @ P @ Ad.T
        vals, vecs = np.linalg.eigh(0.5 * (Q + Q.T))
        noise_root = vecs * np.sqrt(np.clip(vals, 0.0, None))
        p_vals, p_vecs = np.linalg.eigh(P)
        x = (p_vecs * np.sqrt(np.clip(p_vals, 0.0, None))) @ axis_rng.standard_normal(len(A))
        drive = axis_rng.standard_normal((steps, len(A))) @ noise_root.T
        scale = sigma[j] / math.sqrt(float((C @ P @ C.T)[0, 0]))
        c = C[0] * scale
        column = out[:, j]
        for k in range(steps):
            column[k] = c @ x
            x = Ad @ x + drive[k]
    return out


@dataclass(frozen=True, kw_only=True)
class Gust(Result):
    """A 1-cosine gust: the air speeds up by ``speed_m_s`` [m/s] at its peak along
    ``direction`` (world unit vector; default: the mean wind's, +x in calm air), over
    ``duration_s`` [s] from ``start_s`` [s] (module docstring)."""

    speed_m_s: float
    start_s: float
    duration_s: float = 1.0
    direction: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("speed_m_s", "start_s", "duration_s"):
            value = getattr(self, name)
            check = positive_finite if name == "duration_s" else non_negative_finite
            object.__setattr__(self, name, check(f"gust {name}", value))
        if self.direction is not None:
            d = np.asarray(self.direction, dtype=float)
            if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
                raise OptionError(f"gust direction {self.direction!r} must be 3 numbers, not 0")
            object.__setattr__(self, "direction", tuple(float(x) for x in d / np.linalg.norm(d)))

    def profile(self, t: np.ndarray) -> np.ndarray:
        """The gust's speed [m/s] at times ``t`` [s]."""
        s = (np.asarray(t, dtype=float) - self.start_s) / self.duration_s
        inside = (s >= 0) & (s <= 1)
        return np.where(inside, 0.5 * self.speed_m_s * (1 - np.cos(2 * math.pi * s)), 0.0)


@dataclass(frozen=True, kw_only=True)
class PlantErrors(Result):
    """The plant's deviations from the controller's model, as drawn for one run.

    ``mass_scale`` and ``inertia_scale`` (per body axis) multiply the mass and the principal
    moments (``J_ij sqrt(s_i s_j)``); ``com_offset_m`` is where the true centre of mass lies in the
    body frame [m] (moments about it; the parallel-axis term added to ``J``); ``thrust_scale`` and
    ``drag_scale`` multiply each rotor's ``k_f`` and drag-to-thrust ratio (column order)."""

    mass_scale: float = 1.0
    inertia_scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    com_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust_scale: tuple[float, ...] = ()
    drag_scale: tuple[float, ...] = ()

    @property
    def is_exact(self) -> bool:
        """Whether the plant is the model."""
        return (
            self.mass_scale == 1.0
            and all(s == 1.0 for s in self.inertia_scale)
            and not any(self.com_offset_m)
            and all(s == 1.0 for s in self.thrust_scale + self.drag_scale)
        )

    def plant_arrays(self, vehicle: Vehicle) -> dict[str, np.ndarray | float]:
        """The plant's ``mass`` [kg], ``inertia`` (3x3 [kg m^2] about the true centre of mass),
        ``force_matrix`` ``F1`` and ``moment_matrix`` ``F2`` (per N of thrust, about the true
        centre of mass) and the ``thrust_scale`` per rotor."""
        n = vehicle.n
        mass = vehicle.mass * self.mass_scale
        s = np.sqrt(np.asarray(self.inertia_scale, dtype=float))
        J = np.asarray(vehicle.inertia_matrix, dtype=float) * np.outer(s, s)
        c = np.asarray(self.com_offset_m, dtype=float)
        J = J + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
        F1 = np.array(vehicle.force_matrix, dtype=float)
        F2 = np.array(vehicle.moment_matrix, dtype=float)
        drag = np.asarray(self.drag_scale, dtype=float) if self.drag_scale else np.ones(n)
        for i, rotor in enumerate(vehicle.rotors):
            F2[:, i] += (drag[i] - 1.0) * rotor.spin * rotor.drag_to_thrust * F1[:, i]
        F2 -= np.cross(c, F1.T).T  # r x f about c: (p - c) x f
        thrust = np.asarray(self.thrust_scale, dtype=float) if self.thrust_scale else np.ones(n)
        return {"mass": mass, "inertia": J, "force_matrix": F1, "moment_matrix": F2,
                "thrust_scale": thrust}  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class ModelMismatch(Result):
    """How far the plant may differ from the controller's model: the half-widths of uniform
    draws (its JSON: every field).  All zero (the default): the plant is the model.

    Parameters
    ----------
    mass : float
        Relative mass error (0.1: the plant's mass within +-10 %).
    inertia : float
        Relative error of each principal moment, drawn per axis.
    com_offset_m : float
        Centre-of-mass offset [m]: uniform in a ball of this radius.
    thrust : float
        Relative error of each rotor's thrust coefficient ``k_f``, drawn per rotor.
    drag : float
        Relative error of each rotor's drag-to-thrust ratio, drawn per rotor.
    """

    mass: float = 0.0
    inertia: float = 0.0
    com_offset_m: float = 0.0
    thrust: float = 0.0
    drag: float = 0.0

    #: the set of ``--mismatch`` without a value: 10 % mass, 20 % inertia, 1 cm centre of mass,
    #: 5 % thrust and 20 % drag coefficients
    TYPICAL: ClassVar[dict[str, float]] = TYPICAL_MISMATCH

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise OptionError(f"mismatch {f.name} {value!r} is not a number")
            top = 1.0 if f.name == "com_offset_m" else 0.9
            if not math.isfinite(value) or not 0 <= value <= top:
                raise OptionError(
                    f"mismatch {f.name} {value!r} must be in [0, {top:g}]"
                    + (" m" if f.name == "com_offset_m" else " (a fraction)")
                )
            object.__setattr__(self, f.name, float(value))

    @classmethod
    def typical(cls) -> ModelMismatch:
        """:data:`TYPICAL`."""
        return cls(**cls.TYPICAL)

    @property
    def is_zero(self) -> bool:
        return not any(getattr(self, f.name) for f in fields(self))

    def draw(self, n: int, rng: np.random.Generator) -> PlantErrors:
        """One plant of ``n`` rotors: every error uniform within its half-width."""
        if self.is_zero:
            return PlantErrors(thrust_scale=(1.0,) * n, drag_scale=(1.0,) * n)

        def scale(width: float, size: int) -> tuple[float, ...]:
            return tuple(float(x) for x in 1.0 + width * rng.uniform(-1.0, 1.0, size))

        direction = rng.standard_normal(3)
        direction /= np.linalg.norm(direction)
        radius = self.com_offset_m * rng.uniform() ** (1.0 / 3.0)
        return PlantErrors(
            mass_scale=scale(self.mass, 1)[0],
            inertia_scale=scale(self.inertia, 3),
            com_offset_m=tuple(float(x) for x in radius * direction),
            thrust_scale=scale(self.thrust, n),
            drag_scale=scale(self.drag, n),
        )


@dataclass(frozen=True, kw_only=True)
class Disturbances(Result):
    """The air and the model's errors of a run (module docstring; its JSON: every field).
    The default is calm air and an exact model.

    Parameters
    ----------
    wind_m_s : 3 floats
        Mean wind [m/s] (world, the air's velocity).
    turbulence : str
        ``"none"``, ``"light"``, ``"moderate"`` or ``"severe"`` (MIL-F-8785C ``W20``).
    drag_area_m2 : float or None
        ``C_D A`` [m^2] of the body drag; ``None``: :func:`default_drag_area` when the air moves,
        none in still air (the paper's runs); 0: no drag.
    gusts : tuple of Gust
        1-cosine gusts.
    mismatch : ModelMismatch
        The model error's half-widths.
    """

    wind_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    turbulence: str = "none"
    drag_area_m2: float | None = None
    gusts: tuple[Gust, ...] = ()
    mismatch: ModelMismatch = field(default_factory=ModelMismatch)

    def __post_init__(self) -> None:
        super().__post_init__()
        w = np.asarray(self.wind_m_s, dtype=float) if _numbers(self.wind_m_s) else None
        if w is None or w.shape != (3,) or not np.all(np.isfinite(w)) or np.linalg.norm(w) > 50:
            raise OptionError(
                f"wind_m_s {self.wind_m_s!r} must be 3 finite numbers of m/s, at most 50 m/s"
            )
        object.__setattr__(self, "wind_m_s", tuple(float(x) for x in w))
        if self.turbulence not in TURBULENCE_W20_M_S:
            raise OptionError(
                f"turbulence {self.turbulence!r} is unknown; one of {', '.join(TURBULENCE_W20_M_S)}"
            )
        if self.drag_area_m2 is not None:
            a = in_range("drag_area_m2", self.drag_area_m2, 0.0, 10.0, unit="m^2", hint="or None")
            object.__setattr__(self, "drag_area_m2", float(a))
        gusts = tuple(self.gusts)
        if not all(isinstance(g, Gust) for g in gusts):
            raise OptionError(f"gusts {self.gusts!r} must be Gust objects")
        object.__setattr__(self, "gusts", gusts)
        if not isinstance(self.mismatch, ModelMismatch):
            raise OptionError(f"mismatch {self.mismatch!r} is not a ModelMismatch")

    @property
    def windy(self) -> bool:
        """Whether the air moves at all (wind, turbulence or a gust)."""
        return any(self.wind_m_s) or self.turbulence != "none" or bool(self.gusts)

    @property
    def is_calm(self) -> bool:
        """Still air and an exact model: nothing of this module acts."""
        return not self.windy and self.mismatch.is_zero

    def turbulence_speed_m_s(self) -> float:
        """``V`` of Taylor's hypothesis [m/s]: the mean wind speed, at least
        :data:`MIN_TURBULENCE_SPEED_M_S`."""
        return max(MIN_TURBULENCE_SPEED_M_S, float(np.linalg.norm(self.wind_m_s)))

    def wind_axes(self) -> np.ndarray:
        """Columns: the turbulence's ``u`` (the mean wind's horizontal direction, +x in calm
        air), ``v`` (horizontal, left of ``u``) and ``w`` (up) in the world frame."""
        h = np.array([self.wind_m_s[0], self.wind_m_s[1], 0.0])
        u = h / np.linalg.norm(h) if np.linalg.norm(h) > 0 else np.array([1.0, 0.0, 0.0])
        return np.column_stack([u, np.cross([0.0, 0.0, 1.0], u), [0.0, 0.0, 1.0]])

    def air_velocity(self, steps: int, dt: float, altitude_m: float, seed: int) -> np.ndarray:
        """``steps`` x 3 air velocities [m/s] (world) at ``t = k dt``: the mean wind, the
        turbulence at ``altitude_m`` drawn from stream ``[seed, 1]``, and the gusts."""
        air = np.tile(np.asarray(self.wind_m_s, dtype=float), (steps, 1))
        axes = self.wind_axes()
        if self.turbulence != "none":
            sigma, length = dryden_scales(altitude_m, TURBULENCE_W20_M_S[self.turbulence])
            rng = np.random.default_rng([seed, 1])
            uvw = dryden_series(steps, dt, sigma, length, self.turbulence_speed_m_s(), rng)
            air += uvw @ axes.T
        t = np.arange(steps) * dt
        for g in self.gusts:
            d = axes[:, 0] if g.direction is None else np.asarray(g.direction)
            air += g.profile(t)[:, None] * d[None, :]
        return air


def _numbers(value) -> bool:
    try:
        items = list(value)
    except TypeError:
        return False
    return all(isinstance(x, int | float) and not isinstance(x, bool) for x in items)


__all__ = [
    "AIR_DENSITY_KG_M3",
    "Disturbances",
    "Gust",
    "ModelMismatch",
    "PlantErrors",
    "TURBULENCE_W20_M_S",
    "default_drag_area",
    "dryden_psd",
    "dryden_scales",
    "dryden_series",
]
