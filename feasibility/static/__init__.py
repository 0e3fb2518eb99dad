"""Static hover of one failure set (Michieletto et al. Sec. III; ``docs/design.md`` §3-§4).

* :mod:`.verdict` — :func:`static_hover`: the verdict, its witness, margin and evidence;
* :mod:`.hover_polytope` — the hover problem ``P(t)`` and its exact max-margin solution;
* :mod:`.vertex_kernel` — the compiled vertex walk behind it;
* :mod:`.certificates` — the checked witness and the Farkas certificate of "no hover";
* :mod:`.direction_search` — an independent sampled search over hover directions, a
  cross-check of the exact method, never a verdict.
"""

from .certificates import WitnessCheck, check_witness, farkas_certificate
from .direction_search import DirectionSearchResult, search_directions
from .hover_polytope import HoverProblem, MarginSolution, build_hover_problem, max_margin_hover
from .verdict import StaticHoverResult, static_hover

__all__ = [
    "DirectionSearchResult",
    "HoverProblem",
    "MarginSolution",
    "StaticHoverResult",
    "WitnessCheck",
    "build_hover_problem",
    "check_witness",
    "farkas_certificate",
    "max_margin_hover",
    "search_directions",
    "static_hover",
]
