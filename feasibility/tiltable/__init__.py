"""Vehicles with tiltable units (Hamandi et al. eq. 9): the per-unit force sets are cones or
discs, so hover and force-set questions are second-order-cone programs.

* :mod:`.conic` — the conic problem of the units' sets, built once, solved by the solver layer;
* :mod:`.force_set` — the force set's support function, its rank test and ODL bounds;
* :mod:`.hover` — :func:`tiltable_static_hover`: the certified static-hover verdict.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "force_span_rank": ".force_set",
    "tiltable_force_set": ".force_set",
    "tiltable_static_hover": ".hover",
    "TiltableForceSet": ".force_set",
    "TiltableHoverResult": ".hover",
}

__all__ = [
    "TiltableForceSet",
    "TiltableHoverResult",
    "force_span_rank",
    "tiltable_force_set",
    "tiltable_static_hover",
]


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
