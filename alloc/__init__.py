"""hoverkit.alloc — the allocators: the rotor commands that produce a wanted wrench.

* :mod:`.allocation_data` (the problem: matrix, bounds, weights), :mod:`.allocation` (the
  saturated QP and its methods), :mod:`.allocation_result`, :mod:`.tilt_allocation` (tiltable
  units), :mod:`.realtime` (the compiled real-time allocator, with :mod:`._rt_kernel`) and
  :mod:`.wrench_sets` (the benchmarks' wrench sets).  The public API's argument checks are
  :mod:`hoverkit.arguments`, beside the errors they raise.

The vehicle model is :mod:`hoverkit.model`, its files :mod:`hoverkit.formats`, the solver layer
:mod:`hoverkit.numerics` (``docs/design.md`` §1).  This package's face re-exports, for users,
the names a caller of the allocator needs with it (the vehicle, its loader, the errors).
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "allocate": "hoverkit.alloc.allocation",
    "AllocationResult": "hoverkit.alloc.allocation_result",
    "bundled_vehicles": "hoverkit.formats.loading",
    "format_px4_airframe": "hoverkit.formats.px4",
    "HoverkitError": "hoverkit.errors",
    "load_vehicle": "hoverkit.formats.loading",
    "OptionError": "hoverkit.errors",
    "px4_parameters": "hoverkit.formats.px4",
    "RealtimeAllocator": "hoverkit.alloc.realtime",
    "Rotor": "hoverkit.model.vehicle",
    "rotor_symmetries": "hoverkit.model.symmetry",
    "RotorIdError": "hoverkit.errors",
    "RotorSymmetry": "hoverkit.model.symmetry",
    "SolverError": "hoverkit.errors",
    "tilted_axis": "hoverkit.model.vehicle",
    "Vehicle": "hoverkit.model.vehicle",
    "vehicle_from_px4": "hoverkit.formats.px4",
    "VehicleFileError": "hoverkit.errors",
}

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


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
