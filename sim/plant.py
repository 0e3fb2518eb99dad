"""The simulated vehicle: rigid body (Michieletto et al. eq. 1, 5), RK4, motors and ESC (Sec. VI).

State ``x = (p, v, q, omega, w)``: position ``p`` and velocity ``v`` in the world frame (ENU,
gravity ``-g e3``) [m, m/s], the unit quaternion ``q = (q_w, q_x, q_y, q_z)`` of the body-to-world
rotation ``R``, the body rate ``omega`` (FLU) [rad/s] and the rotor speeds ``w`` [rad/s].

    m dv/dt = -m g e3 + R F1 u,     dR/dt = R [omega]x,
    J d(omega)/dt = -omega x (J omega + H) + F2 u - |omega| K_d omega,

with ``u_i = k_f w_i |w_i|`` (docs/design.md §2).  The last two terms are Mueller & D'Andrea's
(eq. 3, 8, 29) and vanish for a vehicle file without them: ``H = sum_i -s_i I_P,i w_i z_i`` the
propellers' angular momentum (``rotor_inertia``; the reaction of a propeller's own acceleration
is neglected, as in their Sec. 4) and ``K_d`` the body drag (``body_drag``).  The speed state
``w`` is the speed the thrust sees (their air-relative speed; the speed relative to the body is
``w + s_i (omega . z_i)``), so a spinning hover's thrusts are those of ``hoverkit relaxed``.

The actuator chain of Sec. VI, each stage switchable through :class:`NonIdealities`:

* ESC: the thrust command becomes a speed command ``sqrt(u / k_f)``, quantised to ``2^bits``
  levels over the rotor's speed range (10 bits over 0-120 Hz in the paper; here the range is the
  rotor's own, ``0 .. sqrt(U_max / k_f)``, which is 0-120 Hz for the bundled hexarotors);
* motor: ``G(s) = 10 / (0.05 s + 10) = 1 / (0.005 s + 1)`` on the speed, i.e. a first-order lag
  with time constant 5 ms;
* speed-dependent thrust noise (Table III column ``u``, "0-0.32"): read here as a thrust noise
  whose standard deviation grows linearly with the rotor speed from 0 N at rest to 0.32 N at full
  speed, drawn once per step and held over it (the paper gives no units; 0.32 N is 2.7 % of the
  12 N bound, a harsher reading than 0.32 in units of ``w^2``, which would be negligible).

The body and the motor lag are integrated together by classical RK4 with the speed command held
over the step (zero-order hold), compiled (:mod:`hoverkit.sim._plant_kernel`); the quaternion is
renormalised after every step.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, fields

import numpy as np

from hoverkit.arguments import non_negative_finite, positive_finite
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.feasibility.relaxed.model import body_drag_matrix
from hoverkit.model.vehicle import Vehicle
from hoverkit.results import Result

from .disturbance import AIR_DENSITY_KG_M3
from .tilting_plant import TiltServos
from .vocabulary import PAPER_MOTOR_TIME_CONSTANT_S

#: The ESC's speed range of Sec. VI, used for a rotor whose file gives no k_f.
PAPER_SPEED_RANGE_HZ = 120.0


@dataclass(frozen=True, kw_only=True)
class NonIdealities(Result):
    """The real-world effects of Michieletto et al. Sec. VI; each one switchable (its JSON:
    every field).

    Parameters
    ----------
    feedback_rate_hz : float or None
        State feedback sampling rate [Hz] (paper: 100); ``None`` feeds back every control step.
    feedback_delay_s : float
        Feedback latency [s] (paper: 0.012); rounded to whole control steps.
    position_noise_m, velocity_noise_m_s, attitude_noise_rad, rate_noise_rad_s : float
        Standard deviations of the feedback noise (Table III): position 6.4e-4 m, velocity
        1.4e-3 m/s, attitude 1.2e-3 rad (a random rotation vector in the body frame), body rate
        2.7e-3 rad/s.
    thrust_noise_n : float
        Standard deviation of the thrust noise at full speed [N] (Table III "0-0.32"), linear in
        the rotor speed.
    motor_time_constant_s : float or None
        First-order motor lag on the speed [s] (paper: 0.005); ``None``: speed follows at once.
    esc_bits : int or None
        ESC speed quantisation (paper: 10 bits); ``None``: continuous.
    motor_rate_limit_rad_s2 : float or None
        Largest rate of change of a rotor's speed [rad/s^2] (the motor and ESC's current
        limit); ``None`` (default, the paper's): no limit.
    """

    feedback_rate_hz: float | None = 100.0
    feedback_delay_s: float = 0.012
    position_noise_m: float = 6.4e-4
    velocity_noise_m_s: float = 1.4e-3
    attitude_noise_rad: float = 1.2e-3
    rate_noise_rad_s: float = 2.7e-3
    thrust_noise_n: float = 0.32
    motor_time_constant_s: float | None = PAPER_MOTOR_TIME_CONSTANT_S
    esc_bits: int | None = 10
    motor_rate_limit_rad_s2: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None and f.name in (
                "feedback_rate_hz",
                "motor_time_constant_s",
                "esc_bits",
                "motor_rate_limit_rad_s2",
            ):
                continue
            if f.name == "esc_bits":
                if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 24:
                    raise OptionError(
                        f"esc_bits {value!r} must be an integer from 1 to 24 (paper: 10), or "
                        "None for a continuous ESC"
                    )
                continue
            if f.name in ("feedback_rate_hz", "motor_time_constant_s", "motor_rate_limit_rad_s2"):
                x = positive_finite(f.name, value, fix="give a value > 0, or None to switch it off")
            else:
                x = non_negative_finite(f.name, value, fix="give a value >= 0; 0 switches it off")
            object.__setattr__(self, f.name, x)

    @classmethod
    def ideal(cls) -> NonIdealities:
        """No effect at all: exact feedback every step, instant motors, no quantisation/noise."""
        return cls(
            feedback_rate_hz=None,
            feedback_delay_s=0.0,
            position_noise_m=0.0,
            velocity_noise_m_s=0.0,
            attitude_noise_rad=0.0,
            rate_noise_rad_s=0.0,
            thrust_noise_n=0.0,
            motor_time_constant_s=None,
            esc_bits=None,
        )

    @property
    def is_ideal(self) -> bool:
        """Whether every effect is off."""
        return self == NonIdealities.ideal()


def rotor_thrust_coefficients(vehicle: Vehicle) -> np.ndarray:
    """``k_f`` per rotor [N s^2/rad^2], column order; a rotor without one gets the value that puts
    its upper thrust bound at :data:`PAPER_SPEED_RANGE_HZ`."""
    w_max = 2 * math.pi * PAPER_SPEED_RANGE_HZ
    return np.array(
        [
            r.k_f if r.k_f is not None else max(abs(r.thrust[0]), abs(r.thrust[1])) / w_max**2
            for r in vehicle.rotors
        ]
    )


def thrust_to_speed(u: np.ndarray, k_f: np.ndarray) -> np.ndarray:
    """Signed speed ``w`` [rad/s] with ``k_f w |w| = u`` [N]."""
    return np.copysign(np.sqrt(np.abs(u) / k_f), u)


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion ``(q_w, q_x, q_y, q_z)``."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()  # Python floats: the same IEEE sums, faster
    return np.array(
        [
            *(1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            *(2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            *(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
        ]
    ).reshape(3, 3)


def rotation_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(q_w, q_x, q_y, q_z)`` (``q_w >= 0``) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0] * 4
        q[0] = (R[k, j] - R[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[0] < 0 else q


class Plant:
    """The vehicle in flight: eq. (5) with the actuator chain of Sec. VI, stepped by RK4.

    Parameters
    ----------
    vehicle : Vehicle
        The healthy vehicle; rotors fail through :meth:`fail`, servos of tiltable units stick
        through :meth:`stick` (their angles: :attr:`servos`,
        :class:`~hoverkit.sim.tilting_plant.TiltServos`).
    dt : float
        Step [s] (the controller period, 0.002 s at 500 Hz).
    nonideal : NonIdealities
        Which effects are on (only the actuator ones are used here; feedback is
        :class:`hoverkit.sim.sensing.Feedback`).
    rng : numpy.random.Generator
        Source of the thrust noise.
    position : 3 floats
        Initial position [m] (world); the vehicle starts at rest.
    rotation : 3x3, optional
        Initial attitude ``R`` (default identity).
    thrust : array, optional
        Initial rotor thrusts [N] (column order): the motors start at these speeds.
    errors : PlantErrors, optional
        How the plant differs from ``vehicle`` (:mod:`hoverkit.sim.disturbance`): its mass,
        inertia, centre of mass, thrust and drag coefficients; the ESC keeps the nominal ``k_f``
        (the commands' model), the thrust is the true ``k_f w |w|``.
    air : array, optional
        Air velocity [m/s] (world) per step, ``steps`` x 3; with ``drag_area_m2`` the body drag
        ``-1/2 rho C_D A |v_a| v_a`` of the air-relative velocity at the step's start, held over
        it.
    drag_area_m2 : float
        ``C_D A`` [m^2] (0: no body drag).
    """

    def __init__(
        self,
        vehicle: Vehicle,
        *,
        dt: float,
        nonideal: NonIdealities,
        rng: np.random.Generator,
        position: Iterable[float] = (0.0, 0.0, 0.0),
        rotation: np.ndarray | None = None,
        thrust: np.ndarray | None = None,
        errors=None,
        air: np.ndarray | None = None,
        drag_area_m2: float = 0.0,
    ) -> None:
        if not (isinstance(dt, int | float) and math.isfinite(dt) and 0 < dt <= 0.05):
            raise OptionError(f"dt {dt!r} s must be in (0, 0.05]; e.g. 0.002 for 500 Hz")
        from ._plant_kernel import rk4_step  # compiled (numba): loaded by a plant, not on import

        self._rk4_step = rk4_step
        self._plant_step = None  # the whole step compiled: fixed rotors (set below)
        n = vehicle.n
        self.vehicle = vehicle
        self.ids = vehicle.ids
        self.n = n
        self.dt = float(dt)
        self.nonideal = nonideal
        self._rng = rng
        self.gravity = vehicle.gravity
        if errors is None or errors.is_exact:
            self.mass = vehicle.mass
            J = vehicle.inertia_matrix
            F1, F2 = np.asarray(vehicle.force_matrix), np.asarray(vehicle.moment_matrix)
            thrust_scale = np.ones(n)
        else:
            true = errors.plant_arrays(vehicle)
            self.mass, J = true["mass"], true["inertia"]
            F1, F2, thrust_scale = true["force_matrix"], true["moment_matrix"], true["thrust_scale"]
        self.errors = errors
        self._J = np.ascontiguousarray(J, dtype=float)
        self._J_inv = np.linalg.inv(self._J)
        # rows: F1 / m (acceleration per N), F2 (moment per N)
        self._A = np.vstack([F1 / self.mass, F2])
        self._air = None if air is None else np.asarray(air, dtype=float)
        self._drag_per_mass = 0.5 * AIR_DENSITY_KG_M3 * float(drag_area_m2) / self.mass
        self._f_ext = np.zeros(3)
        self._step_index = 0
        # tiltable units: servo angle states, F1 and F2 at the current angles every step
        self.servos = TiltServos(vehicle, dt=dt) if vehicle.tiltable else None
        if self.servos is not None:
            self._set_wrench_matrix()
        # Mueller & D'Andrea eq. (8), (29): body drag K_d, propeller momentum H = G w
        self._drag_matrix = np.ascontiguousarray(body_drag_matrix(vehicle), dtype=float)
        i_p = np.array([r.rotor_inertia or 0.0 for r in vehicle.rotors])
        spins = np.array([r.spin for r in vehicle.rotors], dtype=float)
        axes = np.asarray(vehicle.force_matrix, dtype=float)
        self._momentum_matrix = np.ascontiguousarray(axes * (-spins * i_p))  # kg m^2 per rad/s
        self._work = np.zeros((6, 13 + n))  # the RK4 stages (sim/_plant_kernel.py)
        self.k_f_model = rotor_thrust_coefficients(vehicle)  # the ESC's
        self.k_f = self.k_f_model * thrust_scale  # the true thrust per squared speed
        lower = np.asarray(vehicle.lower, dtype=float)
        upper = np.asarray(vehicle.upper, dtype=float)
        self.speed_lower = thrust_to_speed(lower, self.k_f_model)
        self.speed_upper = thrust_to_speed(upper, self.k_f_model)
        self.speed_max = np.maximum(np.abs(self.speed_lower), np.abs(self.speed_upper))
        bits = nonideal.esc_bits
        self._esc_step = (
            (self.speed_upper - self.speed_lower) / (2**bits - 1) if bits is not None else None
        )
        tau = nonideal.motor_time_constant_s
        self._lag = None if tau is None else 1.0 / tau
        limit = nonideal.motor_rate_limit_rad_s2
        self._rate_limit = math.inf if limit is None else float(limit)
        self._speed_cap = self.speed_upper.copy()  # a partly failed rotor's is lower
        self._noise_per_speed = nonideal.thrust_noise_n / self.speed_max  # N per rad/s
        self._noisy = nonideal.thrust_noise_n > 0
        self._healthy = np.ones(n)
        self._failed: frozenset[int] = frozenset()
        self.time = 0.0
        x = np.zeros(13 + n)
        x[0:3] = np.asarray(tuple(position), dtype=float)
        x[6:10] = (1.0, 0.0, 0.0, 0.0) if rotation is None else rotation_to_quaternion(rotation)
        u0 = np.zeros(n) if thrust is None else np.clip(np.asarray(thrust, float), lower, upper)
        x[13:] = thrust_to_speed(u0, self.k_f_model)
        self.x = x
        self.speed_command = x[13:].copy()
        self.thrust = self.k_f * x[13:] * np.abs(x[13:])
        if self.servos is None and type(self).step is Plant.step:
            self._pack_compiled_step()

    def _pack_compiled_step(self) -> None:
        """The arrays of the compiled step, packed so that a step passes few arguments (each
        costs the call some 0.2 us): ``_rotor`` (8 x n, the layout of
        :func:`._plant_kernel.plant_step`) holds ``_speed_cap`` and ``_healthy`` as views, so
        :meth:`fail` reaches it; ``_columns`` ``[F1 / m; F2; G]`` (9 x n), ``_body``
        ``[J; J^-1; K_d]`` (9 x 3), ``_scalars`` ``(g, 1 / tau or 0, rate limit, dt,
        quantised)``."""
        from ._plant_kernel import plant_step

        n = self.n
        levels = np.ones(n) if self._esc_step is None else self._esc_step
        rotor = np.array(
            [
                self.k_f_model,
                self.speed_lower,
                self.speed_upper,
                levels,
                self._speed_cap,
                self._healthy,
                self._noise_per_speed * np.ones(n),
                self.k_f,
            ],
            dtype=float,
        )
        self._rotor = rotor
        self._speed_cap, self._healthy = rotor[4], rotor[5]  # views: fail() writes the pack
        self._columns = np.ascontiguousarray(np.vstack([self._A, self._momentum_matrix]))
        self._body = np.ascontiguousarray(np.vstack([self._J, self._J_inv, self._drag_matrix]))
        # the plant's matrices become views of the packs: a change to one reaches the step
        self._A, self._momentum_matrix = self._columns[0:6], self._columns[6:9]
        self._J, self._J_inv, self._drag_matrix = self._body[0:3], self._body[3:6], self._body[6:9]
        self._scalars = np.array(
            [
                self.gravity,
                0.0 if self._lag is None else self._lag,
                self._rate_limit,
                self.dt,
                0.0 if self._esc_step is None else 1.0,
            ]
        )
        self._plant_step = plant_step
        self._gauss = np.zeros(n)
        self._no_air = np.zeros(3)

    # --- state --------------------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """``p`` [m] (world; a view)."""
        return self.x[0:3]

    @property
    def velocity(self) -> np.ndarray:
        """``v`` [m/s] (world; a view)."""
        return self.x[3:6]

    @property
    def quaternion(self) -> np.ndarray:
        """``q`` (body to world; a view)."""
        return self.x[6:10]

    @property
    def rotation(self) -> np.ndarray:
        """``R`` (body to world)."""
        return quaternion_to_rotation(self.x[6:10])

    @property
    def rate(self) -> np.ndarray:
        """``omega`` [rad/s] (body; a view)."""
        return self.x[10:13]

    @property
    def speeds(self) -> np.ndarray:
        """Rotor speeds ``w`` [rad/s] (column order; a view)."""
        return self.x[13:]

    @property
    def failed(self) -> frozenset[int]:
        """Ids of the failed rotors."""
        return self._failed

    # --- actuators ----------------------------------------------------------------------------
    def fail(self, ids: Iterable[int], remaining: float = 0.0) -> None:
        """Rotors ``ids`` stop at once: zero speed and thrust from now on (Definition 1); with
        ``remaining`` in (0, 1) they keep that fraction of their largest thrust instead (a
        partial loss: the speed is capped at ``sqrt(remaining)`` of the top speed)."""
        ids = frozenset(int(i) for i in ids)
        if remaining > 0.0:
            for rid in ids:
                if rid not in self.ids:
                    break
                k = self.ids.index(rid)
                self._speed_cap[k] = min(
                    self._speed_cap[k], self.speed_upper[k] * math.sqrt(remaining)
                )
                self.x[13 + k] = min(self.x[13 + k], self._speed_cap[k])
            else:
                return
        unknown = sorted(ids - set(self.ids))
        if unknown:
            raise RotorIdError(
                f"rotor id(s) {unknown} are not rotors of {self.vehicle.name} "
                f"(ids: {','.join(map(str, self.ids))})"
            )
        self._failed = self._failed | ids
        for rid in ids:
            k = self.ids.index(rid)
            self._healthy[k] = 0.0
            self.x[13 + k] = 0.0

    def stick(self, ids: Iterable[int]) -> None:
        """The servos of tiltable units ``ids`` stop where they are."""
        if self.servos is None:
            raise RotorIdError(f"{self.vehicle.name} has no tiltable units whose servo could stick")
        self.servos.stick(ids)

    def set_tilt(self, angles: np.ndarray) -> None:
        """Put the servos of tiltable units at ``angles`` (n x 2 ``alpha, beta`` [rad]) at once
        (the initial state)."""
        self.servos.angles = np.array(angles, dtype=float).reshape(self.n, 2)
        self._set_wrench_matrix()

    def _set_wrench_matrix(self) -> None:
        """``[F1 / m; F2]`` at the servos' current angles."""
        A = self.servos.wrench_matrix()
        A[:3] /= self.mass
        self._A = A

    def esc(self, u: np.ndarray) -> np.ndarray:
        """The speed command [rad/s] the ESC makes of thrust commands ``u`` [N] (quantised)."""
        w = np.clip(thrust_to_speed(u, self.k_f_model), self.speed_lower, self.speed_upper)
        if self._esc_step is not None:
            w = (
                self.speed_lower
                + np.round((w - self.speed_lower) / self._esc_step) * self._esc_step
            )
        return np.minimum(w, self._speed_cap) * self._healthy

    # --- dynamics -----------------------------------------------------------------------------
    def _compiled_step(self, u_command: np.ndarray) -> None:
        """:meth:`step` of fixed rotors in one compiled call (:func:`._plant_kernel.plant_step`:
        the same operations in the same order; the noise drawn here, from the same stream)."""
        n = self.n
        if self._noisy:
            gauss = self._rng.standard_normal(n)
        else:
            gauss = self._gauss
        air = self._air
        if air is not None and self._drag_per_mass > 0.0:
            air_velocity, drag_per_mass = (
                air[min(self._step_index, len(air) - 1)],
                self._drag_per_mass,
            )
        else:
            air_velocity, drag_per_mass = self._no_air, 0.0
        self._step_index += 1
        out = np.empty((3, n))  # speed command, noise, thrust: new arrays, as the step's
        self._plant_step(
            self.x,
            np.asarray(u_command, dtype=float),
            gauss,
            air_velocity,
            drag_per_mass,
            self._rotor,
            self._columns,
            self._body,
            self._scalars,
            self._f_ext,
            self._work,
            out,
        )
        self.speed_command = out[0]
        self.thrust = out[2]
        self.time += self.dt

    def step(self, u_command: np.ndarray, tilt_command: np.ndarray | None = None) -> None:
        """Advance one ``dt`` under thrust commands ``u_command`` [N] (column order) and, for
        tiltable units, tilt commands ``tilt_command`` (n x 2 ``alpha, beta`` [rad]; the servos
        move at their rate limits, then hold over the step)."""
        if self.servos is not None:
            self.servos.step(tilt_command)
            self._set_wrench_matrix()
        elif self._plant_step is not None:
            self._compiled_step(u_command)
            return
        w_cmd = self.esc(u_command)
        self.speed_command = w_cmd
        x = self.x
        if self._lag is None:
            step = self._rate_limit * self.dt
            x[13:] = x[13:] + np.clip(w_cmd - x[13:], -step, step) if step < math.inf else w_cmd
        if self._air is not None and self._drag_per_mass > 0.0:
            k = min(self._step_index, len(self._air) - 1)
            v_a = x[3:6] - self._air[k]
            self._f_ext = -self._drag_per_mass * math.sqrt(float(v_a @ v_a)) * v_a
        self._step_index += 1
        if self._noisy:
            noise = self._noise_per_speed * np.abs(x[13:]) * self._rng.standard_normal(self.n)
            noise *= self._healthy
        else:
            noise = np.zeros(self.n)
        h = self.dt
        self._rk4_step(
            x,
            w_cmd,
            noise,
            self._A,
            self.k_f,
            self._J,
            self._J_inv,
            self.gravity,
            0.0 if self._lag is None else self._lag,
            self._drag_matrix,
            self._momentum_matrix,
            self._f_ext,
            self._rate_limit,
            h,
            self._work,
        )
        x[6:10] /= math.sqrt(float(x[6:10] @ x[6:10]))
        x[13:] *= self._healthy
        w = x[13:]
        self.thrust = self.k_f * w * np.abs(w) + noise
        self.time += h
