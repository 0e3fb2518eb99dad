"""The values of the disturbance and model-error options of ``simulate`` and ``audit
--closed-loop``: ``--wind``, ``--turbulence``, ``--gust``, ``--drag-area``, ``--mismatch``,
``--motor-tau`` and ``--motor-rate-limit`` (:mod:`hoverkit.sim.disturbance`), read when the
command runs; the options themselves are added by :func:`.sim_parser.add_disturbance_arguments`.
Each is off by default, which flies the run of Michieletto et al. Sec. VI."""

from __future__ import annotations

import argparse
import dataclasses
import math

from hoverkit.arguments import in_range, positive_finite
from hoverkit.errors import OptionError
from hoverkit.sim.disturbance import Disturbances, Gust, ModelMismatch
from hoverkit.sim.plant import NonIdealities

from .sim_parser import MISMATCH_KEYS


def _number(text: str, option: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise OptionError(f"{option} {text!r}: {what} is not a number") from None
    if not math.isfinite(value):
        raise OptionError(f"{option} {text!r}: {what} must be finite")
    return value


def parse_wind(text: str) -> tuple[float, float, float]:
    """``"5@90"`` -> the air's velocity [m/s] (world)."""
    if not text.strip():
        return (0.0, 0.0, 0.0)
    speed_text, _, az_text = text.partition("@")
    speed = _number(speed_text, "--wind", "the speed")
    azimuth = _number(az_text, "--wind", "the azimuth") if az_text else 0.0
    if not 0 <= speed <= 50:
        raise OptionError(f"--wind {text!r}: the speed must be in [0, 50] m/s, e.g. --wind 5")
    a = math.radians(azimuth)
    return (speed * math.cos(a), speed * math.sin(a), 0.0)


def parse_gust(text: str) -> Gust:
    """``"4@6:0.5"`` -> a :class:`Gust`."""
    speed_text, at, rest = text.partition("@")
    if not at:
        raise OptionError(f"--gust {text!r} is not SPEED@T[:DUR]; e.g. --gust 4@6:0.5")
    start_text, _, duration_text = rest.partition(":")
    speed = _number(speed_text, "--gust", "the speed")
    start = _number(start_text, "--gust", "the start time")
    duration = _number(duration_text, "--gust", "the duration") if duration_text else 1.0
    if not (0 <= speed <= 50 and start >= 0 and 0 < duration <= 60):
        raise OptionError(
            f"--gust {text!r}: give a speed in [0, 50] m/s, a start >= 0 s and a duration in "
            "(0, 60] s, e.g. --gust 4@6:0.5"
        )
    return Gust(speed_m_s=speed, start_s=start, duration_s=duration)


def parse_mismatch(text: str) -> ModelMismatch:
    """``"mass=0.1,com=0.02"`` (or ``"typical"``) -> a :class:`ModelMismatch`."""
    if not text:
        return ModelMismatch()
    if text == "typical":
        return ModelMismatch.typical()
    values = {}
    for item in text.split(","):
        key, eq, value = item.strip().partition("=")
        if not eq or key not in MISMATCH_KEYS:
            raise OptionError(
                f"--mismatch {item!r} is not KEY=X with KEY one of {', '.join(MISMATCH_KEYS)}; "
                "e.g. --mismatch mass=0.1,com=0.01"
            )
        values[MISMATCH_KEYS[key]] = _number(value, "--mismatch", key)
    try:
        return ModelMismatch(**values)
    except OptionError as exc:
        raise OptionError(f"--mismatch: {exc}") from None


def disturbances_from_args(args: argparse.Namespace) -> Disturbances:
    """The :class:`Disturbances` of the options (checked; each bad one a one-line error)."""
    if args.drag_area is not None:
        in_range("--drag-area", args.drag_area, 0.0, 10.0, unit="m^2", hint="e.g. 0.03")
    return Disturbances(
        wind_m_s=parse_wind(args.wind),
        turbulence=args.turbulence,
        drag_area_m2=args.drag_area,
        gusts=tuple(parse_gust(g) for g in args.gust),
        mismatch=parse_mismatch(args.mismatch),
    )


def nonideal_from_args(args: argparse.Namespace) -> NonIdealities:
    """The non-idealities of ``--ideal``, ``--motor-tau`` and ``--motor-rate-limit``."""
    base = NonIdealities.ideal() if args.ideal else NonIdealities()
    changes = {}
    if args.motor_tau is not None:
        in_range("--motor-tau", args.motor_tau, 0.0, 1.0, unit="s", hint="e.g. 0.02")
        changes["motor_time_constant_s"] = args.motor_tau or None
    if args.motor_rate_limit is not None:
        positive_finite(
            "--motor-rate-limit", args.motor_rate_limit, unit="rad/s^2", fix="e.g. 20000"
        )
        changes["motor_rate_limit_rad_s2"] = args.motor_rate_limit
    return dataclasses.replace(base, **changes) if changes else base


def split_partial(items: list[str], option: str) -> tuple[list[str], dict[int, float]]:
    """``ID@T[:LEFT]`` items -> the ``ID@T`` items and ``{id: LEFT}`` of the partial losses (the
    fraction in [0, 1) of the rotor's largest thrust that it keeps)."""
    plain, partial = [], {}
    for item in items:
        head, colon, left = item.partition(":")
        plain.append(head)
        if colon:
            rid_text = head.partition("@")[0]
            fraction = _number(left, option, "the thrust left")
            if not 0 <= fraction < 1:
                raise OptionError(
                    f"{option} {item!r}: the thrust left must be a fraction in [0, 1) of the "
                    "rotor's largest, e.g. 3@5:0.4"
                )
            try:
                partial[int(rid_text)] = fraction
            except ValueError:
                raise OptionError(f"{option} {item!r}: {rid_text!r} is not a rotor id") from None
    return plain, partial
