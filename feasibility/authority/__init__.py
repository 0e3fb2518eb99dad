"""How much control is left at hover (Hamandi et al. Sec. 4-5).

* :mod:`.classes` — the hover classes UDT/MDT/FA/OD, stuck servos, critical static hover;
* :mod:`.moment_set` — the moment set at a hover and its margin per body axis [N m];
* :mod:`.lhi` — the local hoverability index: the force rate the inputs' rates can produce.
"""

from hoverkit.lazy_exports import lazy_exports

#: public name -> the submodule that defines it, imported on first use (importing one
#: submodule does not import the others)
_HOME = {
    "force_set_summary": ".classes",
    "hover_class": ".classes",
    "HoverClass": ".classes",
    "lhi_map": ".lhi",
    "LHIResult": ".lhi",
    "local_hoverability": ".lhi",
    "moment_margin": ".moment_set",
    "MomentMargin": ".moment_set",
    "servo_stuck": ".classes",
}

__all__ = [
    "HoverClass",
    "LHIResult",
    "MomentMargin",
    "force_set_summary",
    "hover_class",
    "lhi_map",
    "local_hoverability",
    "moment_margin",
    "servo_stuck",
]


__getattr__, __dir__ = lazy_exports(globals(), _HOME)
