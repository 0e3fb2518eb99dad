"""The zero-moment force set (``hoverkit plot --kind force-set``): the forces the vehicle can
push with no moment, in the body frame, its inscribed sphere (radius ODL), the weight ``m g``
as rings and the hover force along the hover direction (Hamandi et al. Sec. 4)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from hoverkit.feasibility.authority.classes import ForceSetSummary
from hoverkit.model.vehicle import Vehicle
from hoverkit.number_format import fmt

from .canvas import new_figure
from .labels import case_title, vector_text
from .solids import body_plane_rings, cube_axes, draw_hull, sphere

#: What the class of the hover says, in the title.
CLASS_VERDICTS = {
    "OD": "can hover in every orientation",
    "FA": "hovers in a range of orientations",
    "MDT": "hovers in a plane of orientations",
    "UDT": "hovers in one orientation only",
    "none": "cannot hover statically",
}


def force_set_points(v: Vehicle) -> np.ndarray:
    """The points [N] a force set figure draws the hull of: the zero-moment polytope's vertices
    (fixed rotors, :func:`~hoverkit.feasibility.force_sets.zero_moment.force_set`) or the
    support points of a tiltable vehicle's set
    (:func:`~hoverkit.feasibility.tiltable.force_set.tiltable_force_set`)."""
    if v.tiltable:
        from hoverkit.feasibility.tiltable.force_set import tiltable_force_set

        return tiltable_force_set(v).points
    from hoverkit.feasibility.force_sets.zero_moment import force_set

    return force_set(v).polytope.vertices


def force_set_figure(
    v: Vehicle, points: np.ndarray, summary: ForceSetSummary
) -> tuple[Figure, str]:
    """The force set of ``v`` (``points`` [N], :func:`force_set_points`), its ODL sphere and
    the hover force of ``summary`` (at the case's hover, as ``odl`` computes it).  Returns the
    figure and what was drawn of the set (``solid``, ``flat``, ``point``, ``empty``)."""
    s = summary
    fig = new_figure(8.0, 7.2)
    ax = fig.add_subplot(111, projection="3d")
    ax.computed_zorder = False  # draw in call order: the weight on top of the sets
    mg = v.weight
    hover_point = mg * s.hover_direction
    extent = max(mg, float(np.abs(points).max()) if len(points) else mg) * 1.1
    drawn = draw_hull(
        ax,
        points,
        colour="tab:blue",
        alpha=0.18,
        edges=not v.tiltable,
        edge_width=0.5,
        edge_alpha=0.6,
    )
    label = "zero-moment force set (forces with no moment)"
    ax.plot([], [], color="tab:blue", lw=6, alpha=0.4, label=label)
    _draw_sphere_and_weight(ax, s.odl_n, mg, hover_point, s.hover_direction)
    cube_axes(
        ax,
        extent,
        (
            "force along body x (forward) [N]",
            "force along body y (left) [N]",
            "force along body z (up) [N]",
        ),
    )
    cls = s.hover_class.hover_class
    ax.set_title(_title(v, s.odl_n, s.odl_over_weight, mg, cls), fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    return fig, drawn


def _draw_sphere_and_weight(ax, odl_n: float, mg: float, hover_point, hover_direction) -> None:
    """The ODL sphere [N], the weight rings and the hover force ``m g d``."""
    if odl_n > 0:
        sphere(ax, odl_n, color="tab:green", alpha=0.22)
        label = f"inscribed sphere: ODL = {fmt(odl_n)} N"
        ax.plot([], [], color="tab:green", lw=6, alpha=0.5, label=label)
    body_plane_rings(ax, mg, color="tab:red")
    ax.plot([], [], color="tab:red", ls="--", lw=1, label=f"weight m g = {fmt(mg)} N (rings)")
    ax.quiver(0, 0, 0, *hover_point, color="tab:red", lw=2.5, arrow_length_ratio=0.08, zorder=10)
    ax.scatter(
        *hover_point,
        color="black",
        s=40,
        zorder=11,
        label=f"hover point: m g along body {vector_text(hover_direction)}",
    )
    ax.scatter(0, 0, 0, color="black", marker="+", s=60)


def _title(v: Vehicle, odl_n: float, odl_over_weight: float, mg: float, cls: str) -> str:
    if odl_n > mg:
        note = "the weight rings lie inside the green sphere: it holds its weight at any attitude"
    elif odl_n > 0:
        note = "the weight rings poke out of the green sphere: some attitudes cannot be held"
    else:
        note = "no sphere fits: the set touches the origin (e.g. every thrust points up)"
    return (
        f"{case_title(v)}: forces it can push with zero moment\n"
        f"ODL {fmt(odl_n)} N = {fmt(odl_over_weight, 3)} x weight; class {cls} "
        f"({CLASS_VERDICTS[cls]})\n{note}"
    )
