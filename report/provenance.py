"""What a report says about itself: the hoverkit version, when it was generated, the input
file (path, sha256, format) and the vehicle's parameters.

The keys are those of the JSON answers of ``check`` and ``audit`` (docs/design.md §8):
``hoverkit_version``, ``generated_at``, ``input`` and ``vehicle_parameters``.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from hoverkit.alloc.loading import describe_input
from hoverkit.alloc.vehicle import Rotor, Vehicle


def hoverkit_version() -> str:
    """The installed distribution's version (``"unknown"`` in a bare checkout)."""
    try:
        return metadata.version("hoverkit")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def rotor_parameters(rotor: Rotor) -> dict[str, Any]:
    """A rotor as JSON-ready values: SI units, angles in degrees where the key says ``_deg``."""
    return {
        "id": rotor.id,
        "position_m": list(rotor.position),
        "axis": list(rotor.axis),
        "alpha_deg": math.degrees(rotor.alpha),
        "beta_deg": math.degrees(rotor.beta),
        "spin": rotor.spin,
        "drag_to_thrust_m": rotor.drag_to_thrust,
        "thrust_n": list(rotor.thrust),
        "hover_n": list(rotor.hover),
        "speed_rad_s": list(rotor.speed_bounds) if rotor.speed_bounds else None,
        "k_f": rotor.k_f,
        "rotor_inertia": rotor.rotor_inertia,
        "reversible": rotor.reversible,
        "tilt_axes": list(rotor.tilt_axes),
        "tilt_range_deg": [[math.degrees(a), math.degrees(b)] for a, b in rotor.tilt_range],
        "tilt_rate_deg_s": [None if r is None else math.degrees(r) for r in rotor.tilt_rate],
    }


def vehicle_parameters(vehicle: Vehicle) -> dict[str, Any]:
    """A vehicle's parameters: mass [kg], gravity [m/s^2], inertia [kg m^2], body drag, the
    failed ids and every rotor (:func:`rotor_parameters`)."""
    return {
        "vehicle": vehicle.name,
        "source": vehicle.source,
        "description": vehicle.description,
        "mass_kg": vehicle.mass,
        "gravity": vehicle.gravity,
        "inertia": vehicle.inertia,
        "body_drag": vehicle.body_drag,
        "failed": sorted(vehicle.failed),
        "ids": list(vehicle.ids),
        "rotors": [rotor_parameters(r) for r in vehicle.rotors],
    }


def provenance(path_or_name: str | Path, vehicle: Vehicle) -> dict[str, Any]:
    """``hoverkit_version``, ``generated_at`` (UTC, ISO 8601, seconds), ``input``
    (:func:`~hoverkit.alloc.loading.describe_input`: resolved path, sha256, format) and
    ``vehicle_parameters`` of the vehicle read from ``path_or_name``."""
    return {
        "hoverkit_version": hoverkit_version(),
        "generated_at": datetime.now(UTC).isoformat(timespec="seconds"),
        "input": describe_input(path_or_name),
        "vehicle_parameters": vehicle_parameters(vehicle),
    }
