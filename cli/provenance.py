"""What every JSON answer says about itself (docs/design.md §8): the hoverkit version, when it
was generated, which input it answers and that vehicle's parameters.

A command that loads its vehicle through :func:`hoverkit.cli.options.vehicle_from_args` notes the
input here (:func:`note_input`); :func:`hoverkit.cli.render.print_json` puts
:func:`run_header` ahead of the answer's own keys.  A command that reads no vehicle (``list``,
``bench``) still carries the version and the time.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

from hoverkit.alloc.loading import describe_input
from hoverkit.alloc.vehicle import Rotor, Vehicle

#: The keys :func:`run_header` may put ahead of an answer's own.
HEADER_KEYS = ("hoverkit_version", "generated_at", "input", "inputs", "vehicle_parameters")

#: The inputs of this run (``describe_input`` of each vehicle read) and their parameters, in
#: the order they were read; cleared by ``main`` around each command.
RUN_INPUTS: list[tuple[dict[str, str], dict[str, Any]]] = []


def version() -> str:
    """The installed distribution's version."""
    try:
        return metadata.version("hoverkit")
    except metadata.PackageNotFoundError:  # pragma: no cover - running from a bare checkout
        return "unknown"


def rotor_record(rotor: Rotor) -> dict[str, Any]:
    """A rotor as a JSON-ready dict (SI units, angles in degrees where named ``_deg``)."""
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


def vehicle_record(vehicle: Vehicle) -> dict[str, Any]:
    """A vehicle's parameters as a JSON-ready dict: mass [kg], gravity [m/s^2], inertia
    [kg m^2], body drag, the failed ids and every rotor (:func:`rotor_record`)."""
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
        "rotors": [rotor_record(r) for r in vehicle.rotors],
    }


def note_input(path_or_name: str | Path, vehicle: Vehicle) -> None:
    """Record a vehicle this run read, for :func:`run_header` (a file read twice, e.g. intact
    and with its failures, is one input: the first reading)."""
    source = describe_input(path_or_name)
    if all(source != seen for seen, _ in RUN_INPUTS):
        RUN_INPUTS.append((source, vehicle_record(vehicle)))


def run_header() -> dict[str, Any]:
    """The keys every JSON answer starts with: ``hoverkit_version``, ``generated_at`` (UTC, ISO
    8601, seconds), and, when the run read one vehicle, ``input`` (``path``, ``sha256``,
    ``format``) and ``vehicle_parameters`` (:func:`vehicle_record`); when it read several,
    ``inputs``: a list of ``{"input": ..., "vehicle_parameters": ...}`` in reading order."""
    header: dict[str, Any] = {
        "hoverkit_version": version(),
        "generated_at": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    if len(RUN_INPUTS) == 1:
        header["input"], header["vehicle_parameters"] = RUN_INPUTS[0]
    elif RUN_INPUTS:
        header["inputs"] = [
            {"input": source, "vehicle_parameters": record} for source, record in RUN_INPUTS
        ]
    return header
