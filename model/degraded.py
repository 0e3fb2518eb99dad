"""Degraded rotors: a rotor that gives only a fraction of its thrust (a damaged propeller, a hot
ESC, a sagging motor) -- a partial failure, where a failure (``Vehicle.without``) is the whole.

A rotor at fraction ``f`` (``0 < f <= 1``) keeps its geometry and spin; its thrust's far end
scales by ``f`` -- ``U = [lo, f hi]`` for a one-way rotor (``[f lo, f hi]`` when reversible;
a floor ``lo >= f hi`` is refused), the hover bounds' far end likewise (``H_hi -> f H_hi``;
``H_lo`` falls back to ``lo`` when it would pass the new ``H_hi``) -- and so do ``k_f`` (the
same speed gives ``f`` times the thrust) and the thrust rate limit.  ``f = 1`` is the rotor as
it is; a failure is ``without``, not ``f = 0``.  The vehicle's description says which rotors
are degraded.
"""

from __future__ import annotations

import math
from dataclasses import replace

from hoverkit.errors import OptionError, RotorIdError
from hoverkit.model.vehicle import Rotor, Vehicle


def floor_problem(r: Rotor, f: float) -> str | None:
    """Why one-way rotor ``r`` cannot give ``f`` of its thrust (its floor would pass the far
    end), or ``None``."""
    lo, hi = r.thrust
    if not r.reversible and lo >= f * hi:
        return f"at {f:g} of its thrust ({f * hi:g} N) it is below its thrust floor {lo:g} N"
    return None


def thrust_scaled(r: Rotor, f: float) -> Rotor:
    """``r`` giving ``f`` of its thrust (module docstring: the far end of ``U`` and ``H``,
    ``k_f`` and the thrust rate times ``f``); check :func:`floor_problem` first."""
    lo, hi = r.thrust
    h_lo, h_hi = r.hover
    if r.reversible:
        thrust, hover = (f * lo, f * hi), (f * h_lo, f * h_hi)
    else:
        thrust = (lo, f * hi)
        hover = (h_lo if h_lo < f * h_hi else lo, f * h_hi)
    changes = {"thrust": thrust, "hover": hover}
    for key in ("k_f", "thrust_rate"):
        if getattr(r, key) is not None:
            changes[key] = f * getattr(r, key)
    return replace(r, **changes)


def rotors_scaled(rotors, factors: dict[int, float]) -> tuple[list[Rotor], tuple[int, str] | None]:
    """``(rotors, None)``: each rotor ``id`` of ``factors`` giving ``factors[id]`` of its thrust
    (:func:`thrust_scaled`), the others (and those at 1) as they are; ``([], (id, why))`` for
    the first one-way rotor a factor would put below its thrust floor (:func:`floor_problem`).
    A degraded rotor and a coaxial pair's lower rotor are scaled by it."""
    out = []
    for r in rotors:
        f = factors.get(r.id)
        if f is None or f == 1.0:
            out.append(r)
            continue
        problem = floor_problem(r, f)
        if problem:
            return [], (r.id, problem)
        out.append(thrust_scaled(r, f))
    return out, None


def degraded(vehicle: Vehicle, factors: dict[int, float]) -> Vehicle:
    """``vehicle`` with rotor ``id`` at ``factors[id]`` of its thrust (module docstring).

    Raises :class:`RotorIdError` for an id the vehicle has not (or has lost) and
    :class:`OptionError` for a factor outside ``(0, 1]``.
    """
    for rid, f in factors.items():
        if isinstance(f, bool) or not isinstance(f, int | float) or not math.isfinite(f):
            raise OptionError(f"rotor {rid}: degradation {f!r} must be a number in (0, 1]")
        if not 0.0 < f <= 1.0:
            raise OptionError(
                f"rotor {rid}: degradation {f!r} must be in (0, 1] (a fraction of its thrust; "
                "a rotor at 0 has failed: use --failed)"
            )
        if rid not in vehicle.ids:
            raise RotorIdError(
                f"no rotor {rid} to degrade; {vehicle.name} has {', '.join(map(str, vehicle.ids))}"
            )
    factors = {i: f for i, f in factors.items() if f != 1.0}  # 1: the rotor as it is
    if not factors:
        return vehicle
    rotors, refused = rotors_scaled(vehicle.rotors, factors)
    if refused is not None:
        rid, problem = refused
        raise OptionError(f"rotor {rid}: {problem}; give a larger fraction")
    listed = ", ".join(f"rotor {i} at {100 * f:g} %" for i, f in sorted(factors.items()))
    note = f"degraded: {listed}"
    description = f"{vehicle.description}; {note}" if vehicle.description else note
    return replace(vehicle, rotors=tuple(rotors), description=description)


def parse_degraded(text: str) -> dict[int, float]:
    """``"3=0.5,4=0.8"`` -> ``{3: 0.5, 4: 0.8}`` (:class:`OptionError` naming the bad item)."""
    out: dict[int, float] = {}
    for item in (t.strip() for t in text.split(",")):
        rid, sep, value = item.partition("=")
        try:
            key, f = int(rid), float(value)
        except ValueError:
            key = f = None
        if not sep or key is None:
            raise OptionError(
                f"--degraded {text!r}: {item!r} is not ID=FRACTION; e.g. --degraded 3=0.5"
            )
        if key in out:
            raise OptionError(f"--degraded {text!r}: rotor {key} given twice")
        out[key] = f
    return out
