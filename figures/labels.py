"""The texts the figures of one case share: the case's title (the vehicle and its failed
rotors) and a direction written out."""

from __future__ import annotations

from hoverkit.feasibility.audit import failed_label
from hoverkit.model.vehicle import Vehicle


def case_title(v: Vehicle) -> str:
    """``name`` for the intact vehicle, ``name (rotor 2 failed)`` / ``name (rotors 1+2
    failed)`` with the failure set's label (:func:`~hoverkit.feasibility.audit.failed_label`)."""
    if not v.failed:
        return v.name
    ids = failed_label(v.failed)
    return f"{v.name} (rotor{'s' if len(v.failed) > 1 else ''} {ids} failed)"


def vector_text(v) -> str:
    """A vector as ``(x, y, z)`` with two decimals."""
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ")"
