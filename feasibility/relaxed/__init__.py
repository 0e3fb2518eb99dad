"""Relaxed hover: the vehicle spins about a fixed axis at constant rate (Mueller & D'Andrea).

* :mod:`.model` — the relaxed-hover equations as a nonlinear system in scaled variables;
* :mod:`.search` — multi-start solution and least violation;
* :mod:`.results` — the solutions and the result;
* :mod:`.attitude` — the reduced attitude model, its controllability and LQR;
* :mod:`.hover` — :func:`relaxed_hover`, which ties them together.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "analyze_attitude": ".attitude",
    "AttitudeAnalysis": ".attitude",
    "relaxed_hover": ".hover",
    "RelaxedHoverResult": ".results",
    "RelaxedSolution": ".results",
}

__all__ = [
    "AttitudeAnalysis",
    "RelaxedHoverResult",
    "RelaxedSolution",
    "analyze_attitude",
    "relaxed_hover",
]


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
