"""How much control is left at hover (Hamandi et al. Sec. 4-5).

* :mod:`.classes` — the hover classes UDT/MDT/FA/OD, stuck servos, critical static hover;
* :mod:`.moment_set` — the moment set at a hover and its margin per body axis [N m];
* :mod:`.lhi` — the local hoverability index: the force rate the inputs' rates can produce.
"""

from .classes import HoverClass, force_set_summary, hover_class, servo_stuck
from .lhi import LHIResult, lhi_map, local_hoverability
from .moment_set import MomentMargin, moment_margin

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
