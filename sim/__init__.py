"""hoverkit.sim — closed-loop failure-recovery simulation (Michieletto et al. Sec. IV and VI).

Neither a feasibility question nor an allocation: the simulation flies a vehicle with the
cascaded hover controller, using the static-hover analysis (``hoverkit.feasibility``) for the
hover after a failure and the allocators (``hoverkit.alloc``) for the rotor commands.  Imports run
``cli -> sim -> feasibility -> alloc``.

* :mod:`.plant` — rigid body (eq. 5), RK4, motors and ESC;
* :mod:`.sensing` — state feedback at a reduced rate, delayed and noisy (Table III);
* :mod:`.controller` — position PD (eq. 6), desired orientation, attitude control (eq. 7-8),
  wrench mapper (eq. 9-11) or the real-time allocator;
* :mod:`.scenario` — the failure scenario (phases I-IV);
* :mod:`.result` — the frozen result, its time series and metrics.
"""

from .controller import ControllerGains, HoverController, HoverPoint, hover_point
from .plant import NonIdealities, Plant
from .result import SimulationResult, TimeSeries
from .scenario import RecoveryOptions, simulate

__all__ = [
    "ControllerGains",
    "HoverController",
    "HoverPoint",
    "hover_point",
    "NonIdealities",
    "Plant",
    "RecoveryOptions",
    "SimulationResult",
    "TimeSeries",
    "simulate",
]
