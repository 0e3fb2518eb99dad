"""The vehicle model: rotors (fixed or tiltable) on a rigid body, and failure sets.

Conventions (docs/design.md §2): body frame FLU, SI units, a rotor's input ``u_i`` is its
thrust [N].
Rotor ``i`` at ``p_i`` with unit axis ``z_i``, spin ``s_i`` and drag-to-thrust ratio ``c_i`` [m]
exerts the force ``u_i z_i`` and the moment ``u_i (p_i x z_i + s_i c_i z_i)`` (Michieletto et al.
eq. 2-4; Hamandi et al. eq. 2).  Tilt angles follow both papers:
``z_i = Rz(gamma_i) Ry(beta_i) Rx(alpha_i) e3`` with ``gamma_i`` the arm's azimuth, ``alpha_i`` the
rotation about the arm (radial) and ``beta_i`` about the tangential axis.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from functools import cached_property

import numpy as np

from hoverkit.errors import RotorIdError, VehicleFileError
from hoverkit.model.limits import LIMITS
from hoverkit.numerics.tolerances import (
    AXIS_ANGLE_ATOL,
    ON_AXIS_ATOL,
    ROUND_OFF_RTOL,
    TRIANGLE_RTOL,
    ZERO_LENGTH_ATOL,
)

TILT_AXES = ("radial", "tangential")
UNLIMITED_TILT = (-math.pi, math.pi)
MAX_ROTORS = 1000  # a file asking for more is a typo (count = 1e9), not a vehicle


def out_of_range(key: str, value: float) -> str | None:
    """``None`` when ``value`` lies in ``LIMITS[key]``, else the message saying so and the fix."""
    low, high, unit = LIMITS[key]
    if low <= value <= high:
        return None
    unit = f" {unit}" if unit else ""
    return (
        f"{value!r}{unit} is outside the plausible range [{low:g}, {high:g}]{unit} for {key}; "
        "give a value in that range (check the units)"
    )


def principal_moments_problem(inertia) -> str | None:
    """``None`` for an inertia [kg m^2] whose principal moments lie in ``LIMITS["inertia"]``
    and satisfy the triangle inequality ``J1 + J2 >= J3`` of a rigid body, else why not."""
    arr = np.asarray(inertia, dtype=float)
    if arr.shape == (3,):
        arr = np.diag(arr)
    moments = np.sort(np.linalg.eigvalsh(0.5 * (arr + arr.T)))
    low, high, unit = LIMITS["inertia"]
    if moments[0] < low or moments[-1] > high:
        bad = moments[0] if moments[0] < low else moments[-1]
        return (
            f"principal moment {float(bad):.6g} {unit} is outside the plausible range "
            f"[{low:g}, {high:g}] {unit}; give the inertia in kg m^2"
        )
    j1, j2, j3 = (float(m) for m in moments)
    if j1 + j2 < j3 * (1 - TRIANGLE_RTOL):
        return (
            f"principal moments {j1:.6g}, {j2:.6g}, {j3:.6g} {unit} violate the triangle "
            f"inequality J1 + J2 >= J3 that every rigid body satisfies; the largest may be at "
            f"most {j1 + j2:.6g} {unit}"
        )
    return None


def rot_x(angle: float) -> np.ndarray:
    """Rotation matrix about x by ``angle`` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about y by ``angle`` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z by ``angle`` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def tilted_axis(azimuth: float, alpha: float, beta: float) -> np.ndarray:
    """Unit rotor axis ``Rz(gamma) Ry(beta) Rx(alpha) e3`` (Hamandi et al. eq. 1) [rad in]."""
    return rot_z(azimuth) @ rot_y(beta) @ rot_x(alpha) @ np.array([0.0, 0.0, 1.0])


def tilt_angles(azimuth: float, axis: Iterable[float]) -> tuple[float, float]:
    """Inverse of :func:`tilted_axis`: ``(alpha, beta)`` [rad] of a unit ``axis`` at ``azimuth``.

    ``Rz(-gamma) z = (sin b cos a, -sin a, cos b cos a)``, so ``a = asin(-z'_y)`` and
    ``b = atan2(z'_x, z'_z)``.
    """
    local = rot_z(-azimuth) @ np.asarray(axis, dtype=float)
    alpha = math.asin(max(-1.0, min(1.0, -local[1])))
    along_y = math.hypot(local[0], local[2]) <= AXIS_ANGLE_ATOL
    beta = 0.0 if along_y else math.atan2(local[0], local[2])
    return alpha, beta


def _finite(values: Iterable[float]) -> bool:
    return all(math.isfinite(v) for v in values)


@dataclass(frozen=True, kw_only=True)
class Rotor:
    """One rotor (or tiltable actuation unit).

    Parameters
    ----------
    id : int
        The rotor's id; failure sets, reports and results speak ids, never positions.
    position : (3,) tuple of float
        ``p_i`` in the body frame (FLU) [m].
    axis : (3,) tuple of float
        Nominal unit thrust axis ``z_i`` in the body frame; normalised on construction.
    spin : int
        ``+1`` clockwise seen from the tip of the axis (drag moment along ``+z_i``), ``-1`` else.
    drag_to_thrust : float
        ``c_i = c_tau / c_f`` [m].
    thrust : (2,) tuple of float
        Input bounds ``U_i = [lower, upper]`` [N].
    hover : (2,) tuple of float
        Conservative hover bounds ``H_i`` inside ``U_i`` [N] (Michieletto et al. Sec. III).
    k_f : float or None
        Thrust coefficient [N s^2/rad^2], ``u = k_f w |w|``.
    rotor_inertia : float or None
        Propeller and motor inertia about its axis [kg m^2].
    reversible : bool
        Whether the rotor can push both ways (then ``U_i`` may be negative).
    tilt_axes : tuple of str
        Servo axes of a tiltable unit, a subset of ``("radial", "tangential")``.
    tilt_range : tuple of (float, float)
        Per tilt axis, the angle range [rad] about the nominal angle's zero (absolute angles).
    tilt_rate : tuple of float or None
        Per tilt axis, the servo rate limit [rad/s] (``None``: unlimited).
    thrust_rate : float or None
        Thrust rate limit [N/s] (used by the Local Hoverability Index).
    """

    id: int
    position: tuple[float, float, float]
    axis: tuple[float, float, float]
    spin: int
    drag_to_thrust: float
    thrust: tuple[float, float]
    hover: tuple[float, float]
    k_f: float | None = None
    rotor_inertia: float | None = None
    reversible: bool = False
    tilt_axes: tuple[str, ...] = ()
    tilt_range: tuple[tuple[float, float], ...] = ()
    tilt_rate: tuple[float | None, ...] = ()
    thrust_rate: float | None = None

    def __post_init__(self) -> None:
        where = f"rotor {self.id}"

        def bad(name: str, message: str) -> VehicleFileError:
            return VehicleFileError(message, field=f"{where}.{name}")

        if isinstance(self.id, bool) or not isinstance(self.id, int):
            raise bad("id", f"id {self.id!r} is not an integer; give an integer id such as 1")
        for name in ("position", "axis"):
            vec = tuple(float(v) for v in getattr(self, name))
            if len(vec) != 3 or not _finite(vec):
                raise bad(name, f"{name} {vec!r} is not 3 finite numbers; give [x, y, z]")
            object.__setattr__(self, name, vec)
        norm = math.hypot(*self.axis)  # no overflow for huge components
        if norm < ZERO_LENGTH_ATOL:
            raise bad("axis", f"axis {self.axis!r} has zero length; give a nonzero direction")
        object.__setattr__(self, "axis", tuple(v / norm for v in self.axis))
        if self.spin not in (1, -1):
            raise bad("spin", f"spin {self.spin!r} is not +1 or -1; use 1/'cw' or -1/'ccw'")
        object.__setattr__(self, "spin", int(self.spin))
        c = float(self.drag_to_thrust)
        if not math.isfinite(c) or c < 0:
            raise bad("drag_to_thrust", f"drag_to_thrust {c!r} m must be finite and >= 0")
        object.__setattr__(self, "drag_to_thrust", c)
        with np.errstate(over="ignore", invalid="ignore"):
            column_finite = bool(np.all(np.isfinite(self.moment_column)))
        if not column_finite:
            raise bad(
                "position",
                f"position {list(self.position)} m and drag_to_thrust {c} m overflow the "
                "moment column p x z + s c z; give realistic sizes",
            )
        for name in ("thrust", "hover"):
            lo_hi = tuple(float(v) for v in getattr(self, name))
            if len(lo_hi) != 2 or not _finite(lo_hi):
                raise bad(name, f"{name} {lo_hi!r} is not [lower, upper] in N")
            if lo_hi[0] > lo_hi[1]:
                raise bad(name, f"{name} lower bound {lo_hi[0]} N is above upper {lo_hi[1]} N")
            object.__setattr__(self, name, lo_hi)
        lo, hi = self.thrust
        if hi <= 0:
            raise bad("thrust", f"thrust upper bound {hi} N must be > 0")
        if lo < 0 and not self.reversible:
            raise bad(
                "thrust",
                f"thrust lower bound {lo} N is negative for a uni-directional rotor; "
                "set it >= 0 or declare reversible = true",
            )
        room = ROUND_OFF_RTOL * max(1.0, abs(lo), abs(hi))  # round-off of the hover margin
        if not (lo - room <= self.hover[0] and self.hover[1] <= hi + room):
            raise bad(
                "hover",
                f"hover bounds {list(self.hover)} N lie outside thrust bounds "
                f"{list(self.thrust)} N; shrink them (or use hover_margin)",
            )
        for name in ("k_f", "rotor_inertia", "thrust_rate"):
            value = getattr(self, name)
            if value is not None:
                value = float(value)
                if not math.isfinite(value) or value <= 0:
                    raise bad(name, f"{name} {value!r} must be finite and > 0 (or left out)")
                object.__setattr__(self, name, value)
        self._check_tilt(bad)

    def _check_tilt(self, bad) -> None:
        axes = tuple(self.tilt_axes)
        for name in axes:
            if name not in TILT_AXES:
                raise bad("tilt_axes", f"tilt axis {name!r} is unknown; use 'radial'/'tangential'")
        if len(set(axes)) != len(axes):
            raise bad("tilt_axes", f"tilt_axes {list(axes)} repeats an axis")
        axes = tuple(a for a in TILT_AXES if a in axes)  # canonical order
        ranges = tuple(tuple(float(v) for v in r) for r in self.tilt_range) or tuple(
            UNLIMITED_TILT for _ in axes
        )
        rates = tuple(self.tilt_rate) or tuple(None for _ in axes)
        if len(ranges) != len(axes) or len(rates) != len(axes):
            raise bad("tilt_range", "give one tilt range and one tilt rate per tilt axis")
        for lo, hi in ranges:
            if not _finite((lo, hi)) or lo > hi or hi - lo > 2 * math.pi * (1 + ROUND_OFF_RTOL):
                raise bad(
                    "tilt_range", f"tilt range [{lo}, {hi}] rad is not a range within 360 deg"
                )
        for rate in rates:
            if rate is not None and (not math.isfinite(rate) or rate <= 0):
                raise bad("tilt_rate", f"tilt rate {rate!r} must be finite and > 0")
        object.__setattr__(self, "tilt_axes", axes)
        object.__setattr__(self, "tilt_range", ranges)
        object.__setattr__(self, "tilt_rate", tuple(None if r is None else float(r) for r in rates))

    # --- derived geometry -------------------------------------------------------------------
    @property
    def azimuth(self) -> float:
        """Arm azimuth ``gamma_i = atan2(p_y, p_x)`` [rad] (0 for a rotor on the z axis)."""
        x, y, _ = self.position
        return math.atan2(y, x) if math.hypot(x, y) > ON_AXIS_ATOL else 0.0

    @property
    def alpha(self) -> float:
        """Nominal radial tilt ``alpha_i`` [rad] (rotation about the arm)."""
        return tilt_angles(self.azimuth, self.axis)[0]

    @property
    def beta(self) -> float:
        """Nominal tangential tilt ``beta_i`` [rad]."""
        return tilt_angles(self.azimuth, self.axis)[1]

    @property
    def tiltable(self) -> bool:
        """Whether the unit has at least one servo axis."""
        return bool(self.tilt_axes)

    @property
    def force_column(self) -> np.ndarray:
        """Column of F1: ``z_i``."""
        return np.array(self.axis)

    @property
    def moment_column(self) -> np.ndarray:
        """Column of F2: ``p_i x z_i + s_i c_i z_i`` [m]."""
        (px, py, pz), (zx, zy, zz) = self.position, self.axis
        cross = np.array([py * zz - pz * zy, pz * zx - px * zz, px * zy - py * zx])  # p x z
        return cross + self.spin * self.drag_to_thrust * np.array(self.axis)

    @property
    def speed_bounds(self) -> tuple[float, float] | None:
        """``U_i`` as signed speeds [rad/s] through ``u = k_f w |w|``; ``None`` without k_f."""
        if self.k_f is None:
            return None
        return tuple(math.copysign(math.sqrt(abs(u) / self.k_f), u) for u in self.thrust)


def check_limits(vehicle: Vehicle) -> None:
    """Raise :class:`VehicleFileError` (field in hoverkit's terms: ``mass``, ``inertia``,
    ``rotor 3.position``, ...) for the first value of ``vehicle`` outside :data:`LIMITS`.

    Vehicle files are held to these ranges when they are read; this covers what a reader
    derives (thrust from speed bounds, ring positions) and what is overridden on load.
    """
    for key, value in (("mass", vehicle.mass), ("gravity", vehicle.gravity)):
        problem = out_of_range(key, value)
        if problem:
            raise VehicleFileError(problem, field=key)
    problem = principal_moments_problem(vehicle.inertia)
    if problem:
        raise VehicleFileError(problem, field="inertia")
    if vehicle.body_drag is not None:
        for value in np.ravel(vehicle.body_drag):
            problem = out_of_range("body_drag", abs(float(value)))
            if problem:
                raise VehicleFileError(problem, field="body_drag")
    for rotor in vehicle.rotors:
        where = f"rotor {rotor.id}"
        for value in rotor.position:
            problem = out_of_range("position", value)
            if problem:
                raise VehicleFileError(problem, field=f"{where}.position")
        for value in (*rotor.thrust, *rotor.hover):
            problem = out_of_range("thrust", value)
            if problem:
                raise VehicleFileError(problem, field=f"{where}.thrust")
        if not rotor.thrust[0] < rotor.thrust[1]:
            raise VehicleFileError(
                f"thrust bounds {list(rotor.thrust)} N leave no range; give lower < upper",
                field=f"{where}.thrust",
            )
        checks = [("drag_to_thrust", rotor.drag_to_thrust)]
        checks += [(k, getattr(rotor, k)) for k in ("k_f", "rotor_inertia", "thrust_rate")]
        for key, value in checks:
            problem = None if value is None else out_of_range(key, value)
            if problem:
                raise VehicleFileError(problem, field=f"{where}.{key}")
        for rate in rotor.tilt_rate:
            problem = None if rate is None else out_of_range("tilt_rate", math.degrees(rate))
            if problem:
                raise VehicleFileError(problem, field=f"{where}.tilt_rate")


def _matrix3(value, name: str, *, symmetric_positive: bool) -> tuple[tuple[float, ...], ...]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (3,):
        arr = np.diag(arr)
    if arr.shape != (3, 3) or not np.all(np.isfinite(arr)):
        raise VehicleFileError(
            f"{name} {np.asarray(value).tolist()!r} is not 3 finite numbers (diagonal) or a 3x3 "
            "list",
            field=name,
        )
    if symmetric_positive:
        if not np.allclose(arr, arr.T, atol=ROUND_OFF_RTOL * max(1.0, float(np.abs(arr).max()))):
            raise VehicleFileError(f"{name} is not symmetric; give a symmetric matrix", field=name)
        if np.linalg.eigvalsh(arr).min() <= 0:
            raise VehicleFileError(
                f"{name} {arr.tolist()} is not positive definite; every eigenvalue must be > 0",
                field=name,
            )
    elif np.any(np.diag(arr) < 0):
        raise VehicleFileError(
            f"{name} has a negative diagonal entry; give values >= 0", field=name
        )
    return tuple(tuple(float(v) for v in row) for row in arr)


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """A multirotor vehicle, possibly with failed rotors removed.

    Parameters
    ----------
    name : str
        A short name (``"tilted-hexarotor"``).
    mass : float
        Total mass ``m`` [kg], > 0.
    inertia : 3x3
        Inertia ``J`` about the centre of mass in the body frame [kg m^2].
    rotors : tuple of Rotor
        The healthy rotors, in column order.
    gravity : float
        ``g`` [m/s^2].
    body_drag : 3x3 or None
        Body drag-torque matrix ``K_d`` [N m s^2/rad^2] (Mueller & D'Andrea eq. 8).
    rotor_drag : 3x3 or None
        Rotor drag ("H force") matrix ``K_r`` [N s/(m rad)]: a propeller turning at ``w``
        [rad/s] whose hub moves at ``v_i`` [m/s] through still air feels ``-|w| K_r v_i`` at its
        hub (body frame; RotorPy's ``diag(k_d, k_d, k_z)``, Folk et al.).  No vehicle file
        gives it: the simulator sets it on the controller's model of the RotorPy plant
        (:mod:`hoverkit.sim.rotorpy_plant`); hoverkit's own plant does not simulate it.
    failed : frozenset of int
        Ids removed by :meth:`without` (kept for reports).
    description : str
        Where the numbers come from.
    source : str
        The file the vehicle was read from (``"<vehicle>"`` when built in Python).
    load_warnings : tuple of str
        What the reader assumed or left out (a PX4 file's defaulted or ignored parameters);
        the command line prints them on stderr, or under ``"warnings"`` with ``--json``.  Not
        part of the vehicle's identity (equality ignores it).
    assumptions : tuple of Assumption
        The defaults the import filled in (:mod:`.assumptions`: hover bounds, an estimated
        inertia, PX4's parameter defaults ...), which every output of the vehicle repeats.
        Not part of the vehicle's identity.
    """

    name: str
    mass: float
    inertia: tuple[tuple[float, ...], ...]
    rotors: tuple[Rotor, ...]
    gravity: float = 9.81
    body_drag: tuple[tuple[float, ...], ...] | None = None
    rotor_drag: tuple[tuple[float, ...], ...] | None = None
    failed: frozenset[int] = field(default_factory=frozenset)
    description: str = ""
    source: str = "<vehicle>"
    load_warnings: tuple[str, ...] = field(default=(), compare=False)
    assumptions: tuple = field(default=(), compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "load_warnings", tuple(str(w) for w in self.load_warnings))
        object.__setattr__(self, "assumptions", tuple(self.assumptions))
        mass = self.mass
        if (
            isinstance(mass, bool | np.bool_)
            or not isinstance(mass, int | float | np.integer | np.floating)
            or not math.isfinite(mass)
            or mass <= 0
        ):
            raise VehicleFileError(
                f"mass {mass!r} must be a finite number of kg > 0; e.g. mass = 2.0", field="mass"
            )
        object.__setattr__(self, "mass", float(mass))
        g = self.gravity
        if (
            isinstance(g, bool | np.bool_)
            or not isinstance(g, int | float | np.integer | np.floating)
            or not math.isfinite(g)
            or g <= 0
        ):
            raise VehicleFileError(
                f"gravity {g!r} must be a finite number of m/s^2 > 0", field="gravity"
            )
        object.__setattr__(self, "gravity", float(g))
        object.__setattr__(
            self, "inertia", _matrix3(self.inertia, "inertia", symmetric_positive=True)
        )
        if self.body_drag is not None:
            object.__setattr__(
                self, "body_drag", _matrix3(self.body_drag, "body_drag", symmetric_positive=False)
            )
        if self.rotor_drag is not None:
            object.__setattr__(
                self,
                "rotor_drag",
                _matrix3(self.rotor_drag, "rotor_drag", symmetric_positive=False),
            )
        rotors = tuple(self.rotors)
        if not rotors and not self.failed:
            raise VehicleFileError(
                "the vehicle has no rotors; add a [ring] or [[rotor]] entries", field="rotor"
            )
        seen: set[int] = set()
        for rotor in rotors:
            if not isinstance(rotor, Rotor):
                raise VehicleFileError(f"{rotor!r} is not a Rotor", field="rotors")
            if rotor.id in seen:
                raise VehicleFileError(
                    f"rotor id {rotor.id} appears twice; give each rotor its own id",
                    field=f"rotor {rotor.id}.id",
                )
            seen.add(rotor.id)
        object.__setattr__(self, "rotors", rotors)
        object.__setattr__(self, "failed", frozenset(int(i) for i in self.failed))

    # --- ids and failures -------------------------------------------------------------------
    @cached_property
    def ids(self) -> tuple[int, ...]:
        """Rotor ids in column order."""
        return tuple(r.id for r in self.rotors)

    @cached_property
    def _columns(self) -> dict[int, int]:
        """``{rotor id: column index}``."""
        return {r.id: k for k, r in enumerate(self.rotors)}

    @property
    def n(self) -> int:
        """Number of (healthy) rotors."""
        return len(self.rotors)

    def rotor(self, rotor_id: int) -> Rotor:
        """The rotor with id ``rotor_id``."""
        return self.rotors[self.index(rotor_id)]

    def index(self, rotor_id: int) -> int:
        """Column index of rotor ``rotor_id``; raises :class:`RotorIdError` for an unknown id."""
        try:
            return self._columns[rotor_id]
        except (KeyError, TypeError):  # TypeError: an unhashable id
            pass
        known = ",".join(str(i) for i in self.ids)
        raise RotorIdError(f"rotor id {rotor_id!r} is not a rotor of {self.name} (ids: {known})")

    def without(self, ids: Iterable[int]) -> Vehicle:
        """The vehicle with rotors ``ids`` failed (removed); the other ids are kept.

        Raises :class:`RotorIdError` for an id that is not a healthy rotor, or when every rotor
        would be removed.
        """
        if isinstance(ids, str | bytes) or not isinstance(ids, Iterable):
            raise RotorIdError(
                f"failed rotor ids {ids!r} must be a collection of integer ids, e.g. {{3}}"
            )
        ids = list(ids)
        for rotor_id in ids:
            if isinstance(rotor_id, bool) or not isinstance(rotor_id, int | np.integer):
                raise RotorIdError(f"rotor id {rotor_id!r} is not an integer; give integer ids")
        ids = frozenset(int(i) for i in ids)
        if not ids:
            return self
        for rotor_id in sorted(ids):
            if rotor_id in self.failed:
                raise RotorIdError(f"rotor {rotor_id} of {self.name} has already failed")
            self.index(rotor_id)
        if len(ids) >= self.n:
            raise RotorIdError(
                f"failing rotors {sorted(ids)} leaves {self.name} with no rotor; fail fewer rotors"
            )
        rotors = tuple(r for r in self.rotors if r.id not in ids)
        # a subset of checked rotors of a checked vehicle: the fields copied, not checked again
        smaller = object.__new__(Vehicle)
        for name in _FIELD_NAMES:
            smaller.__dict__[name] = self.__dict__[name]
        smaller.__dict__.update(rotors=rotors, failed=self.failed | ids)
        keep = np.array([r.id not in ids for r in self.rotors])
        for name in _COLUMN_CACHES:  # the same numbers, sliced: no recomputation per failure
            if name in self.__dict__:
                arr = self.__dict__[name]
                smaller.__dict__[name] = _readonly(arr[..., keep].copy())
        return smaller

    # --- effectiveness ------------------------------------------------------------------------
    @cached_property
    def force_matrix(self) -> np.ndarray:
        """F1, 3 x n: column i is ``z_i`` (Michieletto et al. eq. 3) [N per N]."""
        return _readonly(np.array([r.force_column for r in self.rotors]).T.reshape(3, self.n))

    @cached_property
    def moment_matrix(self) -> np.ndarray:
        """F2, 3 x n: column i is ``p_i x z_i + s_i c_i z_i`` (Michieletto et al. eq. 4) [m]."""
        return _readonly(np.array([r.moment_column for r in self.rotors]).T.reshape(3, self.n))

    @cached_property
    def wrench_matrix(self) -> np.ndarray:
        """``[F1; F2]``, 6 x n: wrench (force [N], moment [N m]) per unit of thrust."""
        return _readonly(np.vstack([self.force_matrix, self.moment_matrix]))

    @cached_property
    def lower(self) -> np.ndarray:
        """Lower thrust bounds ``U_i`` [N], in column order."""
        return _readonly(np.array([r.thrust[0] for r in self.rotors], dtype=float))

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper thrust bounds ``U_i`` [N], in column order."""
        return _readonly(np.array([r.thrust[1] for r in self.rotors], dtype=float))

    @cached_property
    def hover_lower(self) -> np.ndarray:
        """Lower hover bounds ``H_i`` [N]."""
        return _readonly(np.array([r.hover[0] for r in self.rotors], dtype=float))

    @cached_property
    def hover_upper(self) -> np.ndarray:
        """Upper hover bounds ``H_i`` [N]."""
        return _readonly(np.array([r.hover[1] for r in self.rotors], dtype=float))

    @property
    def weight(self) -> float:
        """``m g`` [N]."""
        return self.mass * self.gravity

    @property
    def inertia_matrix(self) -> np.ndarray:
        """``J`` as a 3x3 array [kg m^2]."""
        return np.array(self.inertia)

    @property
    def tiltable(self) -> bool:
        """Whether any unit has a servo axis."""
        return any(r.tiltable for r in self.rotors)

    def by_id(self, values: Iterable[float]) -> dict[int, float]:
        """Map column-ordered ``values`` to ``{id: value}``."""
        return {rid: float(v) for rid, v in zip(self.ids, values, strict=True)}


#: the fields of :class:`Vehicle`, in order
_FIELD_NAMES = tuple(item.name for item in fields(Vehicle))

_COLUMN_CACHES = (
    "force_matrix",
    "moment_matrix",
    "wrench_matrix",
    "lower",
    "upper",
    "hover_lower",
    "hover_upper",
)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr
