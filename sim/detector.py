"""A rotor-failure detector on the measured angular acceleration: the controller learns of a
failure when the body's angular acceleration stops matching what its commands should produce.

Per feedback sample (100 Hz in Sec. VI, delayed) the detector compares

* the **measured** angular acceleration, the difference of the last two delivered body rates
  over the time between their samples, ``alpha_m = (omega_k - omega_{k-1}) / (t_k - t_{k-1})``
  [rad/s^2], with
* the **predicted** one over the same interval, Euler's equation with the plant's body drag and
  propeller momentum (eq. 1; Mueller & D'Andrea eq. 8, 29)
  ``alpha_p = J^-1 (F2 u_hat - omega x (J omega + H) - |omega| K_d omega)``, ``F2 u_hat`` and
  ``H = G w_hat`` their means over the control steps in it and ``omega`` the mean rate, where
  ``u_hat = k_f w_hat^2`` are the thrusts the motors should make: the commanded speeds
  ``sqrt(u / k_f)`` (clipped to the ESC's range) through the first-order motor lag of the
  controller's model (``tau`` and ``k_f`` nominal; the motors' actual speeds are not used); a
  rotor once found failed is modelled as making nothing.  A vehicle with a rotor drag
  ``K_r`` (``Vehicle.rotor_drag``, set on the controller's model of the RotorPy plant) adds its
  moment ``sum_i |w_hat_i| B_i omega`` (:func:`~hoverkit.feasibility.relaxed.model.
  rotor_drag_moments`, ``w_hat`` the modelled speeds' mean over the interval).

The residual ``r = alpha_m - alpha_p`` is zero to round-off in ideal healthy flight and noise
otherwise (the rate noise of Sec. VI, 2.7e-3 rad/s per sample over 10 ms, gives about
0.4 rad/s^2; the thrust noise a few rad/s^2 on the hexarotors, about 10 on the hummingbird;
wind and a 1 cm centre-of-mass error add a few more).  A rotor ``i`` that loses thrust
``c`` adds ``c b_i`` with ``b_i = -J^-1 F2[:, i]`` (its moment per newton, angular acceleration).

**Threshold**: ``threshold_fraction`` (default 0.5) of the smallest ``|b_i| u_i`` over the
healthy rotors at the hover flown (the angular acceleration the weakest rotor's total loss
would cause), but at least :data:`NOISE_FLOOR_SIGMAS` (6) times the rms of the healthy
residual's noise there (:meth:`ResidualDetector.noise_sigma`: the differenced rate noise and the
rotors' thrust noise); computed again at every switch of hover.  A sample whose interval began
before a switch is not judged (its commands were the old hover's, with the rotor just found
failed among them).  **Decision**: ``|r|`` above the
threshold on ``confirm_samples`` consecutive samples (default 1).  **Isolation**: the healthy
rotor whose signature explains ``r`` best, least squares ``c_i = max(0, r.b_i / |b_i|^2)`` and
the smallest ``|r - c_i b_i|``; a tie to within 1e-9 of ``|r|`` goes to the earlier column (a
stated rule, so round-off cannot pick).  The **detection delay** is the time from the failure to
the control step at which the confirming sample arrived: the sampling period, the feedback
latency (12 ms) and the confirmation make it, nothing is fixed beforehand.

The thrust noise and unmodelled torques (centre-of-mass offset, propeller inertia, body drag)
stay in ``r``; a false alarm is a detection with nothing failed, reported as such.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hoverkit.arguments import count, in_range
from hoverkit.feasibility.relaxed.model import body_drag_matrix, rotor_drag_moments
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import ISOLATION_TIE_RTOL
from hoverkit.results import Result

from .plant import rotor_thrust_coefficients, thrust_to_speed

#: The threshold is at least this many standard deviations of the healthy residual's noise.
NOISE_FLOOR_SIGMAS = 6.0


@dataclass(frozen=True, kw_only=True)
class DetectorOptions(Result):
    """The residual detector's settings (module docstring; its JSON: every field).

    Parameters
    ----------
    threshold_fraction : float
        The threshold as a fraction in (0, 1] of the weakest rotor's loss signature at the hover.
    confirm_samples : int
        Consecutive feedback samples above the threshold that confirm a failure, 1..10.
    """

    threshold_fraction: float = 0.5
    confirm_samples: int = 1

    def __post_init__(self) -> None:
        super().__post_init__()
        f = in_range(
            "threshold_fraction", self.threshold_fraction, 0, 1, low_open=True, hint="e.g. 0.5"
        )
        object.__setattr__(self, "threshold_fraction", float(f))
        count("confirm_samples", self.confirm_samples, low=1, high=10, fix="e.g. 2")


class ResidualDetector:
    """The detector in flight (module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        The controller's model (healthy vehicle).
    options : DetectorOptions
    dt : float
        Control period [s].
    steps : int
        Control steps of the run.
    motor_time_constant_s : float or None
        The motors' time constant in the controller's model [s] (``None``: instant).
    sample_period_s, rate_noise_rad_s, thrust_noise_n : float
        The feedback's sampling period [s], body-rate noise [rad/s] and the thrust noise at full
        speed [N] (the sensors' and motors' specification, for the noise floor).
    """

    def __init__(
        self,
        vehicle: Vehicle,
        options: DetectorOptions,
        *,
        dt: float,
        steps: int,
        motor_time_constant_s: float | None,
        sample_period_s: float | None = None,
        rate_noise_rad_s: float = 0.0,
        thrust_noise_n: float = 0.0,
    ) -> None:
        self.options = options
        self.dt = dt
        self.sample_period_s = dt if sample_period_s is None else sample_period_s
        self.rate_noise = float(rate_noise_rad_s)
        self.thrust_noise = float(thrust_noise_n)
        self.ids = vehicle.ids
        self.k_f = rotor_thrust_coefficients(vehicle)
        self.speed_lower = thrust_to_speed(np.asarray(vehicle.lower, float), self.k_f)
        self.speed_upper = thrust_to_speed(np.asarray(vehicle.upper, float), self.k_f)
        self.J = np.asarray(vehicle.inertia_matrix, dtype=float)
        self.J_inv = np.linalg.inv(self.J)
        self.signature = -self.J_inv @ np.asarray(vehicle.moment_matrix, dtype=float)  # 3 x n
        self.drag = np.asarray(body_drag_matrix(vehicle), dtype=float)
        i_p = np.array([r.rotor_inertia or 0.0 for r in vehicle.rotors])
        spins = np.array([r.spin for r in vehicle.rotors], dtype=float)
        self.momentum = np.asarray(vehicle.force_matrix, dtype=float) * (-spins * i_p)
        self.rotor_drag = rotor_drag_moments(vehicle)  # n x 3 x 3, or None
        self._speeds = None if self.rotor_drag is None else np.zeros((steps + 1, vehicle.n))
        tau = motor_time_constant_s
        self._decay = 0.0 if tau is None else math.exp(-dt / tau)
        self._speed = None  # the motors' modelled speeds [rad/s]
        self._alpha = np.zeros((steps + 1, 3))  # J^-1 F2 u_hat per step (mean of its ends)
        self._momentum = np.zeros((steps + 1, 3))  # H = G w_hat per step
        self.healthy = np.ones(vehicle.n, dtype=bool)
        self._healthy_f = np.ones(vehicle.n)  # the same as 1.0 / 0.0, for the kernel
        self.signature = np.ascontiguousarray(self.signature)
        self.momentum = np.ascontiguousarray(self.momentum)
        from ._detector_kernel import model_motors  # compiled: loaded by a run, not on import

        self._kernel = model_motors
        self.threshold_rad_s2 = math.inf
        self._last_sample: tuple[int, np.ndarray] | None = None
        self._above = 0
        self.residual_norm = np.full(steps, np.nan)  # |r| at each step's latest sample
        self._latest = math.nan
        self._step = 0
        self._blind_until = 0  # samples from before this step are not judged

    def set_hover(self, u_hover: np.ndarray, failed_columns=()) -> None:
        """The hover flown (thrusts per column [N]; the columns ``failed_columns`` lost): the
        threshold from the weakest healthy rotor's loss signature there."""
        for j in failed_columns:
            self.healthy[j] = False
            self._healthy_f[j] = 0.0
            self._speed[j] = 0.0
            self._blind_until = self._step
        u = np.asarray(u_hover, dtype=float)
        size = np.linalg.norm(self.signature, axis=0) * np.abs(u)
        size = size[self.healthy & (size > 0)]
        weakest = self.options.threshold_fraction * float(size.min()) if size.size else math.inf
        self.threshold_rad_s2 = max(weakest, NOISE_FLOOR_SIGMAS * self.noise_sigma(u))

    def noise_sigma(self, u_hover: np.ndarray) -> float:
        """The root-mean-square [rad/s^2] of ``|r|`` in healthy flight at thrusts ``u_hover``
        [N] (the root sum of the three components' variances): the rate noise differenced,
        ``sqrt(2) sigma_omega / T``, and each healthy rotor's thrust noise
        ``sigma_f w_i / w_max`` (white per control step, so averaged over the ``T / dt`` steps of
        a sample interval) through its signature."""
        T = self.sample_period_s
        rate_part = math.sqrt(2.0) * self.rate_noise / T
        w = np.abs(thrust_to_speed(np.abs(np.asarray(u_hover, float)), self.k_f))
        w_max = np.maximum(np.abs(self.speed_lower), np.abs(self.speed_upper))
        per_rotor = self.thrust_noise * w / w_max / math.sqrt(max(1.0, T / self.dt))
        moment = np.linalg.norm(self.signature * (per_rotor * self.healthy), axis=1)
        return math.sqrt(3.0 * rate_part**2 + float(moment @ moment))

    def start(self, u0: np.ndarray) -> None:
        """The motors at the speeds of thrusts ``u0`` [N] before the first step."""
        self._speed = np.clip(thrust_to_speed(u0, self.k_f), self.speed_lower, self.speed_upper)
        self._speed = np.array(self._speed, dtype=float)  # the kernel's, updated in place

    def command(self, k: int, u: np.ndarray) -> None:
        """Step ``k``'s thrust commands ``u`` [N]: the modelled motor speeds over the step and
        the angular acceleration their moment gives (the mean of the step's two ends)."""
        w0 = None if self._speeds is None else self._speed.copy()
        self._kernel(  # a rotor found failed makes nothing, whatever it is sent
            np.asarray(u, dtype=float),
            self.k_f,
            self.speed_lower,
            self.speed_upper,
            self._healthy_f,
            self._decay,
            self._speed,
            self.signature,
            self.momentum,
            self._alpha[k],
            self._momentum[k],
        )
        if w0 is not None:
            self._speeds[k] = 0.5 * np.abs(w0 + self._speed)

    def observe(self, k: int, sampled_step: int, rate: np.ndarray) -> int | None:
        """At step ``k`` with the newest delivered body rate ``rate`` [rad/s] (sampled at step
        ``sampled_step``): the column of the rotor found failed, or ``None``."""
        last = self._last_sample
        if last is not None and sampled_step == last[0]:
            self.residual_norm[k] = self._latest
            return None
        self._last_sample = (sampled_step, np.array(rate, dtype=float))
        if last is None or sampled_step <= last[0]:
            return None
        s0, omega0 = last
        self._step = k
        if s0 < self._blind_until:  # the interval began under the commands before a switch
            return None
        span = (sampled_step - s0) * self.dt
        alpha_m = (rate - omega0) / span
        omega = 0.5 * (rate + omega0)
        H = self._momentum[s0:sampled_step].sum(axis=0) / (sampled_step - s0)  # np.mean's sum
        ox, oy, oz = omega
        hx, hy, hz = self.J @ omega + H
        cross = np.array([oy * hz - oz * hy, oz * hx - ox * hz, ox * hy - oy * hx])  # np.cross's
        other = cross + math.sqrt(omega @ omega) * (self.drag @ omega)
        if self._speeds is not None:  # the rotor drag's moment, at the modelled mean speeds
            w_mean = self._speeds[s0:sampled_step].sum(axis=0) / (sampled_step - s0)
            other = other - np.einsum("i,ijk,k->j", w_mean, self.rotor_drag, omega)
        alpha = self._alpha[s0:sampled_step].sum(axis=0) / (sampled_step - s0)
        alpha_p = alpha - self.J_inv @ other
        r = alpha_m - alpha_p
        norm = float(math.sqrt(r @ r))
        self._latest = norm
        self.residual_norm[k] = norm
        if not norm > self.threshold_rad_s2:
            self._above = 0
            return None
        self._above += 1
        if self._above < self.options.confirm_samples:
            return None
        self._above = 0
        return self.isolate(r)

    def isolate(self, r: np.ndarray) -> int | None:
        """The healthy column whose loss signature fits the residual ``r`` best (module
        docstring), ``None`` when no rotor is left."""
        best, best_error = None, math.inf
        if np.count_nonzero(self.healthy) <= 1:
            return None
        tie = ISOLATION_TIE_RTOL * float(np.linalg.norm(r))
        for j in np.flatnonzero(self.healthy):
            b = self.signature[:, j]
            bb = float(b @ b)
            if bb == 0.0:
                continue
            c = max(0.0, float(r @ b) / bb)
            error = float(np.linalg.norm(r - c * b))
            if error < best_error - tie:
                best, best_error = int(j), error
        return best


__all__ = ["DetectorOptions", "ResidualDetector"]
