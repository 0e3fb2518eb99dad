"""hoverkit.sim — closed-loop failure-recovery simulation (Michieletto et al. Sec. IV and VI).

Neither a feasibility question nor an allocation: the simulation flies a vehicle with the
cascaded hover controller, using the static-hover analysis (``hoverkit.feasibility``) for the
hover after a failure and the allocators (``hoverkit.alloc``) for the rotor commands.  Imports run
``cli -> sim -> feasibility -> alloc``.

* :mod:`.plant` — rigid body (eq. 5, with Mueller & D'Andrea's body drag and propeller
  momentum), RK4 (compiled in :mod:`._plant_kernel`), motors and ESC;
* :mod:`.tilting_plant` — servo angle states of tiltable units, rate-limited (Hamandi et al.);
* :mod:`.disturbance` — wind, Dryden turbulence, gusts, body drag and model mismatch;
* :mod:`.sensing` — state feedback at a reduced rate, delayed and noisy (Table III);
* :mod:`.controller` — position PD (eq. 6), desired orientation, attitude control (eq. 7-8),
  wrench mapper (eq. 9-11) or the real-time allocator;
* :mod:`.spinning` — the relaxed-hover controller of Mueller & D'Andrea Sec. 5.3 (reduced
  attitude LQR about the spinning hover) and the choice of controller per failure set;
* :mod:`.tilting_control` — the level hover of tiltable units, allocated through A' each step;
* :mod:`.scenario` — the failure scenario (phases I-IV);
* :mod:`.result` — the frozen result, its time series and metrics;
* :mod:`.series` — the time series as a CSV or Parquet table;
* :mod:`.detector` — the residual fault detector on the measured angular acceleration;
* :mod:`.monte_carlo` — runs over seeds, disturbances and model errors, the recovery
  probability with its Wilson interval;
* :mod:`.rotorpy_plant` — RotorPy's Multirotor as an alternative plant (extra ``rotorpy``);
* :mod:`.closed_loop_audit` — every single failure flown, the critical detection delay.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "ControllerGains": ".controller",
    "Disturbances": ".disturbance",
    "Gust": ".disturbance",
    "ModelMismatch": ".disturbance",
    "hover_point": ".controller",
    "HoverController": ".controller",
    "HoverPoint": ".controller",
    "NonIdealities": ".plant",
    "Plant": ".plant",
    "RecoveryOptions": ".scenario",
    "simulate": ".scenario",
    "SimulationResult": ".result",
    "TimeSeries": ".result",
}

__all__ = [
    "ControllerGains",
    "Disturbances",
    "Gust",
    "HoverController",
    "HoverPoint",
    "hover_point",
    "ModelMismatch",
    "NonIdealities",
    "Plant",
    "RecoveryOptions",
    "SimulationResult",
    "TimeSeries",
    "simulate",
]


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
