"""The zero-moment force set of a fixed-rotor vehicle and its omnidirectional lift (Hamandi
et al. Sec. 3, Def. 6).

* :mod:`.zero_moment` — :func:`force_set`: the polytope ``F = {F1 u : F2 u = 0, u in box}`` [N]
  and its ODL, with the support LP that cross-checks it;
* :mod:`.polytope` — convex polytopes from points, their inscribed radius, projections;
* :mod:`.support` — radius bounds from support values over a sphere lattice.
"""

from .polytope import Polytope, inscribed_radius, polytope_from_points, projected_polytope
from .support import RadiusBound, radius_from_support
from .zero_moment import ForceSet, bounded_vehicle, force_set, support_function

__all__ = [
    "ForceSet",
    "Polytope",
    "RadiusBound",
    "bounded_vehicle",
    "force_set",
    "inscribed_radius",
    "polytope_from_points",
    "projected_polytope",
    "radius_from_support",
    "support_function",
]
