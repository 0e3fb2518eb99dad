"""Static hover of one failure set (Michieletto et al. Sec. III; ``docs/design.md`` §3-§4).

* :mod:`.verdict` — :func:`static_hover`: the verdict, its witness, margin and evidence;
* :mod:`.hover_polytope` — the hover problem ``P(t)`` and its exact max-margin solution;
* :mod:`.vertex_kernel` — the compiled vertex walk behind it;
* :mod:`.certificates` — the checked witness and the Farkas certificate of "no hover";
* :mod:`.direction_search` — an independent sampled search over hover directions, a
  cross-check of the exact method, never a verdict.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "build_hover_problem": ".hover_polytope",
    "check_witness": ".certificates",
    "DirectionSearchResult": ".direction_search",
    "farkas_certificate": ".certificates",
    "HoverProblem": ".hover_polytope",
    "MarginSolution": ".hover_polytope",
    "max_margin_hover": ".hover_polytope",
    "search_directions": ".direction_search",
    "static_hover": ".verdict",
    "StaticHoverResult": ".verdict",
    "WitnessCheck": ".certificates",
}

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


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
