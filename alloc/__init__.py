"""hoverkit.alloc — the vehicle model, vehicle files and effectiveness matrices."""

from .errors import HoverkitError, OptionError, RotorIdError, SolverError, VehicleFileError
from .loading import bundled_vehicles, load_vehicle
from .px4 import format_px4_airframe, px4_parameters, vehicle_from_px4
from .vehicle import Rotor, Vehicle, tilted_axis

__all__ = [
    "HoverkitError",
    "OptionError",
    "RotorIdError",
    "SolverError",
    "VehicleFileError",
    "Rotor",
    "Vehicle",
    "tilted_axis",
    "load_vehicle",
    "bundled_vehicles",
    "px4_parameters",
    "format_px4_airframe",
    "vehicle_from_px4",
]
from .allocation import AllocationResult, allocate  # noqa: E402
from .realtime import RealtimeAllocator  # noqa: E402

__all__ += ["AllocationResult", "allocate", "RealtimeAllocator"]
