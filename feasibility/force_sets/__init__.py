"""The zero-moment force set of a fixed-rotor vehicle and its omnidirectional lift (Hamandi
et al. Sec. 3, Def. 6).

* :mod:`.zero_moment` — :func:`force_set`: the polytope ``F = {F1 u : F2 u = 0, u in box}`` [N]
  and its ODL, with the support LP that cross-checks it;
* :mod:`.polytope` — convex polytopes from points, their inscribed radius, projections;
* :mod:`.support` — radius bounds from support values over a sphere lattice.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "bounded_vehicle": ".zero_moment",
    "force_set": ".zero_moment",
    "ForceSet": ".zero_moment",
    "inscribed_radius": ".polytope",
    "Polytope": ".polytope",
    "polytope_from_points": ".polytope",
    "projected_polytope": ".polytope",
    "radius_from_support": ".support",
    "RadiusBound": ".support",
    "support_function": ".zero_moment",
}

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


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
