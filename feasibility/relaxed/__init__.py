"""Relaxed hover: the vehicle spins about a fixed axis at constant rate (Mueller & D'Andrea).

* :mod:`.model` — the relaxed-hover equations as a nonlinear system in scaled variables;
* :mod:`.search` — multi-start solution and least violation;
* :mod:`.results` — the solutions and the result;
* :mod:`.attitude` — the reduced attitude model, its controllability and LQR;
* :mod:`.hover` — :func:`relaxed_hover`, which ties them together.
"""

from .attitude import AttitudeAnalysis, analyze_attitude
from .hover import relaxed_hover
from .results import RelaxedHoverResult, RelaxedSolution

__all__ = [
    "AttitudeAnalysis",
    "RelaxedHoverResult",
    "RelaxedSolution",
    "analyze_attitude",
    "relaxed_hover",
]
