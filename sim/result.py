"""What a failure-recovery run measured: the frozen result, its time series and the metrics.

Attitude errors compare the true attitude ``R`` with the controller's desired ``R_d``: the
attitude error is the angle of ``R_d^T R``; the yaw error the component about the world vertical
of the rotation vector of ``R R_d^T`` (at hover ``R_d d*`` is vertical, so this is the rotation
about the thrust that the hover leaves free); the tilt the angle of body z from the vertical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .controller import HoverPoint
from .plant import NonIdealities

STATUSES = ("recovered", "not_recovered", "diverged")


@dataclass(frozen=True)
class TimeSeries:
    """The run sampled at every control step (read-only arrays; ``N`` samples).

    ``t`` [s]; ``position``, ``reference`` [m] (N x 3, world); ``velocity`` [m/s];
    ``attitude_deg`` (N x 3: roll, pitch, yaw, ZYX Euler angles of ``R``); ``desired_deg`` (the
    same for ``R_d``); ``rate`` [rad/s] (body); ``command`` [N] (N x n, what the controller sent);
    ``speed_hz`` (N x n, the rotor speeds); ``at_bound`` (N x n, command on a thrust bound, only
    rotors under control); ``phase`` (1-4); ``attitude_error_deg`` (angle of ``R_d^T R``);
    ``yaw_error_deg`` (rotation of ``R`` from ``R_d`` about the world vertical); ``tilt_deg``
    (body z from the vertical).  Columns of the rotor arrays follow ``ids``.
    """

    ids: tuple[int, ...]
    t: np.ndarray
    position: np.ndarray
    reference: np.ndarray
    velocity: np.ndarray
    attitude_deg: np.ndarray
    desired_deg: np.ndarray
    rate: np.ndarray
    command: np.ndarray
    speed_hz: np.ndarray
    at_bound: np.ndarray
    phase: np.ndarray
    attitude_error_deg: np.ndarray
    yaw_error_deg: np.ndarray
    tilt_deg: np.ndarray

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)


@dataclass(frozen=True)
class SimulationResult:
    """A failure-recovery run: the verdict, its numbers and the time series.

    Attributes
    ----------
    status : str
        ``"recovered"`` (phase IV completed and the final position, attitude and yaw errors
        within tolerance), ``"not_recovered"`` or ``"diverged"`` (the vehicle is lost: the run
        stopped early, or it flies on a hover that no thrusts within the bounds produce --
        ``hover.source == "least_squares"`` -- and ends more than the position tolerance below
        ``p_r``: it is falling).
    return_completed : bool
        After a failure: phase IV reached ``p_r`` and the run did not stop early.  With no
        failure there is no return: whether the vehicle ended within the position tolerance of
        ``p_r`` after the whole run.
    final_position_error_m, max_position_error_m : float
        ``|p - p_r|`` at the end and its maximum [m].
    max_tilt_deg : float
        Largest angle of body z from the vertical [deg].
    altitude_loss_m : float
        Largest drop below ``p_r``'s height after the (first) failure, over the whole run when
        nothing fails [m].
    saturated_fraction : float
        Fraction of the control steps from the (first) detection on with some controlled rotor's
        command on a thrust bound (the whole run when nothing fails).
    saturated_time_s, longest_saturation_s : dict
        Per rotor id: total time and longest stretch [s] with its command on a bound.
    yaw : dict
        Yaw error statistics [deg]: ``max_abs_after_failure``, ``rms_after_settle`` (phase III
        on), ``max_abs_after_settle``, ``final``, and ``drift_deg_per_s`` (slope over the last
        quarter of the run).
    hover : HoverPoint or None
        The hover flown after the (last) failure, with what static hover predicted for it.
    phase_times : dict
        Start [s] of phases ``"I"`` .. ``"IV"`` and ``"return_end"`` (back at ``p_r``), for the
        recovery from the latest failure (``None``: not reached).
    commands_within_bounds, max_command_excess_n
        Whether every command sent lay within the thrust bounds, and how far the mapper's raw
        eq. (11) went beyond them before it was brought back [N] (0 for the allocator).
    wall_time_s, loop_wall_time_s : float
        Wall-clock time of the whole call and of the control loop alone [s].
    """

    status: str
    vehicle: str
    controller: str
    failures: tuple[tuple[int, float], ...]
    detections: tuple[float, ...]
    duration_s: float
    rate_hz: float
    seed: int
    nonideal: NonIdealities
    reference_position: tuple[float, float, float]
    phase_times: dict[str, float | None]
    return_completed: bool
    final_position_error_m: float
    max_position_error_m: float
    max_tilt_deg: float
    altitude_loss_m: float
    final_attitude_error_deg: float
    max_attitude_error_deg: float
    saturated_fraction: float
    saturated_time_s: dict[int, float]
    longest_saturation_s: dict[int, float]
    commands_within_bounds: bool
    max_command_excess_n: float
    yaw: dict[str, float]
    hover: HoverPoint | None
    wall_time_s: float
    loop_wall_time_s: float
    gains: dict[str, list[float]]
    series: TimeSeries = field(repr=False)
    note: str = ""

    @property
    def recovered(self) -> bool:
        return self.status == "recovered"

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``hoverkit simulate --json`` (no time series)."""
        return {
            "vehicle": self.vehicle,
            "controller": self.controller,
            "status": self.status,
            "recovered": self.recovered,
            "failures": [{"id": rid, "time_s": t} for rid, t in self.failures],
            "detections_s": list(self.detections),
            "duration_s": self.duration_s,
            "rate_hz": self.rate_hz,
            "seed": self.seed,
            "ideal": self.nonideal.is_ideal,
            "nonideal": self.nonideal.to_dict(),
            "reference_position_m": list(self.reference_position),
            "phase_times_s": self.phase_times,
            "return_completed": self.return_completed,
            "final_position_error_m": self.final_position_error_m,
            "max_position_error_m": self.max_position_error_m,
            "max_tilt_deg": self.max_tilt_deg,
            "altitude_loss_m": self.altitude_loss_m,
            "final_attitude_error_deg": self.final_attitude_error_deg,
            "max_attitude_error_deg": self.max_attitude_error_deg,
            "saturated_fraction": self.saturated_fraction,
            "saturated_time_s": self.saturated_time_s,
            "longest_saturation_s": self.longest_saturation_s,
            "commands_within_bounds": self.commands_within_bounds,
            "max_command_excess_n": self.max_command_excess_n,
            "yaw_error_deg": self.yaw,
            "hover": self.hover.to_dict() if self.hover else None,
            "gains": self.gains,
            "wall_time_s": self.wall_time_s,
            "loop_wall_time_s": self.loop_wall_time_s,
            "note": self.note,
        }


def quaternions_to_rotations(q: np.ndarray) -> np.ndarray:
    """N x 3 x 3 rotation matrices of N unit quaternions."""
    w, x, y, z = q.T
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def euler_zyx_deg(R: np.ndarray) -> np.ndarray:
    """ZYX (roll, pitch, yaw) [deg] of N rotations."""
    roll = np.arctan2(R[:, 2, 1], R[:, 2, 2])
    pitch = -np.arcsin(np.clip(R[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(R[:, 1, 0], R[:, 0, 0])
    return np.degrees(np.column_stack([roll, pitch, yaw]))


def rotation_vectors(E: np.ndarray) -> np.ndarray:
    """Rotation vectors [rad] of N rotations (the log map)."""
    cos = np.clip((np.trace(E, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos)
    v = np.column_stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]])
    s = np.sin(angle)
    scale = np.where(s > 1e-9, angle / np.where(s > 1e-9, 2 * s, 1.0), 0.5)
    return v * scale[:, None]


def longest_run(mask: np.ndarray) -> int:
    """Length of the longest run of True in a boolean vector."""
    if not mask.any():
        return 0
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return int(np.max(edges[1::2] - edges[0::2]))


def build_result(
    *,
    vehicle: str,
    controller: str,
    schedule: list[tuple[int, float]],
    detections: list[float],
    duration: float,
    rate_hz: float,
    seed: int,
    nonideal: NonIdealities,
    p_r: np.ndarray,
    phase_times: dict[str, float | None],
    fail_steps: list[int],
    detect_steps: list[int],
    steps: int,
    stopped: int,
    ids: tuple[int, ...],
    lower: np.ndarray,
    upper: np.ndarray,
    record: dict[str, np.ndarray],
    excess: float,
    hover: HoverPoint,
    position_tolerance_m: float,
    attitude_tolerance_deg: float,
    divergence_m: float,
    wall_time_s: float,
    loop_wall_time_s: float,
    gains: dict[str, list[float]],
) -> SimulationResult:
    """The result of a run from what the loop recorded (``record``: per step ``X`` the plant
    state, ``U`` the commands, ``RD`` the desired attitudes, ``REF`` the position references,
    ``PH`` the phases, ``BOUND`` the commands on a bound)."""
    dt = 1.0 / rate_hz
    X, U, RD, REF, PH, BOUND = (record[k][:stopped] for k in ("X", "U", "RD", "REF", "PH", "BOUND"))
    T = np.arange(stopped) * dt
    R_true = quaternions_to_rotations(X[:, 6:10])
    err = np.linalg.norm(X[:, 0:3] - p_r, axis=1)
    E_body = np.einsum("kji,kjl->kil", RD, R_true)  # R_d^T R
    att_err = np.degrees(np.arccos(np.clip((np.trace(E_body, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    E_world = np.einsum("kij,klj->kil", R_true, RD)  # R R_d^T
    yaw_err = np.degrees(rotation_vectors(E_world)[:, 2])
    tilt = np.degrees(np.arccos(np.clip(R_true[:, 2, 2], -1.0, 1.0)))
    speed_hz = X[:, 13:] / (2 * math.pi)
    series = TimeSeries(
        ids=ids,
        t=T,
        position=X[:, 0:3].copy(),
        reference=REF,
        velocity=X[:, 3:6].copy(),
        attitude_deg=euler_zyx_deg(R_true),
        desired_deg=euler_zyx_deg(RD),
        rate=X[:, 10:13].copy(),
        command=U,
        speed_hz=speed_hz,
        at_bound=BOUND,
        phase=PH,
        attitude_error_deg=att_err,
        yaw_error_deg=yaw_err,
        tilt_deg=tilt,
    )

    # "after the failure": from the first failure on, the whole run when nothing fails
    first_fail = fail_steps[0] if schedule else 0
    first_detect = min(detect_steps[0], stopped) if schedule else 0
    after_fail = slice(min(first_fail, stopped), stopped)
    settle_k = int(round(phase_times["III"] / dt)) if phase_times["III"] is not None else stopped
    sat_window = BOUND[first_detect:]
    saturated_fraction = float(np.mean(sat_window.any(axis=1))) if len(sat_window) else 0.0
    yaw_after = yaw_err[after_fail]
    yaw_settled = yaw_err[settle_k:]
    tail = max(2, stopped // 4)
    drift = float(np.polyfit(T[-tail:], yaw_err[-tail:], 1)[0]) if stopped >= 4 else float("nan")
    yaw = {
        "max_abs_after_failure": float(np.max(np.abs(yaw_after))) if len(yaw_after) else 0.0,
        "max_abs_after_settle": float(np.max(np.abs(yaw_settled))) if len(yaw_settled) else None,
        "rms_after_settle": float(np.sqrt(np.mean(yaw_settled**2))) if len(yaw_settled) else None,
        "final": float(yaw_err[-1]),
        "drift_deg_per_s": drift,
    }
    z_after = X[after_fail, 2]
    altitude_loss = float(max(0.0, np.max(p_r[2] - z_after))) if len(z_after) else 0.0
    within = bool(np.all(U >= lower - 1e-9) and np.all(U <= upper + 1e-9))
    final_err = float(err[-1])
    final_att = float(att_err[-1])
    final_drop = float(p_r[2] - X[-1, 2])
    if stopped < steps:
        return_done = False
    elif schedule:
        return_done = phase_times["return_end"] is not None
    else:  # nothing to return from: whether it stayed at p_r
        return_done = final_err < position_tolerance_m
    falling = hover.source == "least_squares" and final_drop > position_tolerance_m
    tol = attitude_tolerance_deg
    if stopped < steps:
        status = "diverged"
        note = f"stopped at t = {stopped * dt:.2f} s: position error above {divergence_m} m"
    elif falling:
        status = "diverged"
        note = (
            f"falling: {final_drop:.3g} m below p_r at the end, sinking at "
            f"{max(0.0, -float(X[-1, 5])):.3g} m/s; no thrusts within the bounds hover it "
            "(the least-squares hover leaves a wrench error)"
        )
    elif (
        return_done
        and final_err < position_tolerance_m
        and final_att < tol
        and abs(yaw["final"]) < tol
    ):
        status, note = "recovered", ""
    else:
        status = "not_recovered"
        why = []
        if not return_done:
            why.append("the return (phase IV) did not complete within the run")
        if final_err >= position_tolerance_m:
            why.append(f"final position error {final_err:.3g} m")
        if final_att >= tol or abs(yaw["final"]) >= tol:
            why.append(f"final attitude error {final_att:.3g} deg, yaw {yaw['final']:.3g} deg")
        note = "; ".join(why)
    return SimulationResult(
        status=status,
        vehicle=vehicle,
        controller=controller,
        failures=tuple(schedule),
        detections=tuple(detections),
        duration_s=float(duration),
        rate_hz=float(rate_hz),
        seed=int(seed),
        nonideal=nonideal,
        reference_position=tuple(float(v) for v in p_r),
        phase_times=phase_times,
        return_completed=return_done,
        final_position_error_m=final_err,
        max_position_error_m=float(np.max(err)),
        max_tilt_deg=float(np.max(tilt)),
        altitude_loss_m=altitude_loss,
        final_attitude_error_deg=final_att,
        max_attitude_error_deg=float(np.max(att_err[after_fail])),
        saturated_fraction=saturated_fraction,
        saturated_time_s={rid: float(BOUND[:, i].sum() * dt) for i, rid in enumerate(ids)},
        longest_saturation_s={rid: longest_run(BOUND[:, i]) * dt for i, rid in enumerate(ids)},
        commands_within_bounds=within,
        max_command_excess_n=float(excess),
        yaw=yaw,
        hover=hover,
        wall_time_s=wall_time_s,
        loop_wall_time_s=loop_wall_time_s,
        gains=gains,
        series=series,
        note=note,
    )
