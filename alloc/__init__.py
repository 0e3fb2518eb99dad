"""hoverkit.alloc — the vehicle model, its files, the solver layer and the allocators.

The vehicle model lives here, not in a package of its own, because the model *is* its
allocation matrix: a :class:`~hoverkit.alloc.vehicle.Vehicle` is the rotors' positions, axes and
bounds, and everything the rest of the project asks of it goes through ``A = [F1; F2]``
(Michieletto et al. eq. 3-4).  This is the bottom layer: it imports nothing else of hoverkit
(``docs/design.md`` §1).

* model: :mod:`.vehicle`, :mod:`.tilting` (tiltable units), :mod:`.symmetry` (rotor
  symmetries), :mod:`.errors`;
* files: :mod:`.vehicle_file` (TOML), :mod:`.px4` (PX4 airframes), :mod:`.loading`;
* numerics: :mod:`.numerics` (the one rank rule), :mod:`.tolerances` (every named tolerance);
* solver layer: :mod:`.qp_backends` (every LP, QP and conic solve, with residual checks),
  :mod:`.qp_exact` (the exact polish on a face of the box);
* allocation: :mod:`.allocation_data`, :mod:`.allocation`, :mod:`.allocation_result`,
  :mod:`.tilt_allocation`, :mod:`.realtime` (with its compiled kernel).
"""

from .allocation import allocate
from .allocation_result import AllocationResult
from .errors import HoverkitError, OptionError, RotorIdError, SolverError, VehicleFileError
from .loading import bundled_vehicles, load_vehicle
from .px4 import format_px4_airframe, px4_parameters, vehicle_from_px4
from .realtime import RealtimeAllocator
from .symmetry import RotorSymmetry, rotor_symmetries
from .vehicle import Rotor, Vehicle, tilted_axis

__all__ = [
    "AllocationResult",
    "HoverkitError",
    "OptionError",
    "RealtimeAllocator",
    "Rotor",
    "RotorIdError",
    "RotorSymmetry",
    "SolverError",
    "Vehicle",
    "VehicleFileError",
    "allocate",
    "bundled_vehicles",
    "format_px4_airframe",
    "load_vehicle",
    "px4_parameters",
    "rotor_symmetries",
    "tilted_axis",
    "vehicle_from_px4",
]
