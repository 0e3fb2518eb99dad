"""The report's figures as inline SVG (matplotlib, text kept as text so that it can be read and
found in the page): the rotor layout, the zero-moment force set, the attainable moment set at
hover and the closed-loop recovery.

Every figure is returned as an ``<svg>`` element (no XML prologue) whose ids carry a prefix of
their own, so that many figures live in one page without two elements sharing an id.  Sets in
three dimensions are drawn as their three projections on the body planes: the projection of a
convex set is the convex hull of its projected points, and a ball projects to a disc of the
same radius (so the ODL sphere and the inscribed moment ball show at their true size).
"""

from __future__ import annotations

import math

import numpy as np

from hoverkit.alloc.vehicle import Vehicle
from hoverkit.feasibility.audit import AuditCase
from hoverkit.figures.canvas import new_figure, svg_element
from hoverkit.figures.layout import layout_figure
from hoverkit.figures.recovery import recovery_figure
from hoverkit.sim.result import SimulationResult

#: The body planes of the three projections: (horizontal axis, vertical axis) indices.
PLANES = ((0, 1), (0, 2), (1, 2))


def layout_svg(vehicle: Vehicle, failed: frozenset[int] = frozenset(), prefix: str = "layout"):
    """The top view of ``vehicle`` (:func:`hoverkit.figures.layout.layout_figure`, the figure of
    ``hoverkit plot --kind layout``) as an inline SVG element."""
    fig, _ = layout_figure(vehicle, failed)
    return svg_element(fig, prefix)


def _hull_outline(points: np.ndarray) -> np.ndarray | None:
    """The closed outline of the convex hull of 2-D ``points`` (``None``: fewer than 2 distinct
    points); a segment for collinear points."""
    from scipy.spatial import ConvexHull, QhullError

    pts = np.unique(np.round(np.asarray(points, dtype=float), 12), axis=0)
    if len(pts) < 2:
        return None
    try:
        hull = ConvexHull(pts)
        ring = pts[hull.vertices]
    except (QhullError, ValueError):  # collinear: the segment between its extremes
        direction = pts[-1] - pts[0]
        order = np.argsort(pts @ direction)
        ring = pts[[order[0], order[-1]]]
    return np.vstack([ring, ring[:1]])


def projections_svg(
    points: np.ndarray,
    *,
    names: tuple[str, str, str],
    unit: str,
    radius: float | None,
    radius_label: str,
    marker: np.ndarray | None = None,
    marker_label: str = "",
    title: str,
    prefix: str,
) -> str:
    """A 3-D convex set (the hull of ``points``) as its three projections on the body planes,
    with the disc of ``radius`` (a ball's projection) and ``marker`` (a point, e.g. the hover
    force) in each; ``names`` label the axes, ``unit`` their unit."""
    fig = new_figure(9.6, 3.5, dpi=96)
    axes = fig.subplots(1, 3)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.15, top=0.88, wspace=0.32)
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    extent = max(
        [float(np.abs(pts).max()) if len(pts) else 0.0, radius or 0.0]
        + ([float(np.abs(marker).max())] if marker is not None else [])
    )
    extent = 1.15 * extent if extent > 0 else 1.0
    # a disc under 2 % of the plot's half-width is a dot at this scale: its label says so
    if radius and radius < 0.02 * extent:
        radius_label += " (too small to see at this scale)"
    for ax, (i, j) in zip(axes, PLANES, strict=True):
        ring = _hull_outline(pts[:, [i, j]]) if len(pts) else None
        if ring is not None:
            ax.fill(ring[:, 0], ring[:, 1], color="tab:blue", alpha=0.18)
            ax.plot(ring[:, 0], ring[:, 1], color="tab:blue", lw=1.2, label="the set")
        elif len(pts):
            ax.plot(pts[:1, i], pts[:1, j], "o", color="tab:blue", label="the set (a point)")
        if radius:
            theta = np.linspace(0, 2 * math.pi, 121)
            ax.plot(
                radius * np.cos(theta),
                radius * np.sin(theta),
                color="tab:green",
                lw=1.4,
                label=radius_label,
            )
        if marker is not None:
            ax.annotate(
                "",
                xy=(marker[i], marker[j]),
                xytext=(0, 0),
                arrowprops={"arrowstyle": "-|>", "color": "tab:red", "lw": 1.5},
            )
            ax.plot([], [], color="tab:red", label=marker_label)
        ax.plot(0, 0, "+", color="black")
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_aspect("equal")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.set_xlabel(f"{names[i]} [{unit}]", fontsize=8)
        ax.set_ylabel(f"{names[j]} [{unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].legend(loc="upper left", fontsize=7, framealpha=0.85)
    fig.suptitle(title, fontsize=9.5)
    return svg_element(fig, prefix)


def force_set_svg(vehicle: Vehicle, case: AuditCase, prefix: str) -> str | None:
    """The zero-moment force set of ``vehicle`` (one failure set; Hamandi et al. Def. 2: the
    forces with no moment, ``{F1 u : F2 u = 0, u in U}``) with its inscribed ODL sphere and the
    weight ``m g d`` along the case's hover direction; ``None`` without a force-set summary."""
    fs = case.force_sets
    if fs is None:
        return None
    if vehicle.tiltable:
        from hoverkit.feasibility.tiltable.force_set import tiltable_force_set

        pts = tiltable_force_set(vehicle).points
    else:
        from hoverkit.feasibility.force_sets.zero_moment import force_set

        pts = force_set(vehicle).polytope.vertices
    d = np.asarray(fs.hover_direction, dtype=float)
    return projections_svg(
        pts,
        names=("force x", "force y", "force z"),
        unit="N",
        radius=fs.odl_n,
        radius_label=f"ODL sphere {fs.odl_n:.3g} N",
        marker=vehicle.weight * d,
        marker_label=f"hover force m g d ({vehicle.weight:.3g} N)",
        title="zero-moment force set, projected on the body planes",
        prefix=prefix,
    )


def moment_set_points(vehicle: Vehicle, case: AuditCase) -> np.ndarray | None:
    """The vertices of the attainable moment set at the case's static hover [N m]:
    ``{F2 u : d . F1 u = m g, u in U, the constant set held}`` (Hamandi et al. eq. 13 with the
    weight held along ``d``, the set whose inscribed ball is the moment authority); ``None`` for
    a case that does not hover or a vehicle with tiltable units (no exact polytope)."""
    if not case.hovers or vehicle.tiltable or case.static.hover_direction is None:
        return None
    from hoverkit.feasibility.force_sets.polytope import projected_polytope

    d = np.asarray(case.static.hover_direction, dtype=float)
    d = d / np.linalg.norm(d)
    lower, upper = vehicle.lower.copy(), vehicle.upper.copy()
    for rid, thrust in case.static.constant_set.items():
        lower[vehicle.index(rid)] = upper[vehicle.index(rid)] = thrust
    poly, _ = projected_polytope(
        vehicle.moment_matrix,
        (d @ vehicle.force_matrix)[None, :],
        np.array([vehicle.weight]),
        lower,
        upper,
    )
    return poly.vertices


def moment_set_svg(vehicle: Vehicle, case: AuditCase, prefix: str) -> str | None:
    """The attainable moment set at hover (:func:`moment_set_points`) with its inscribed ball
    (radius: the moment authority); ``None`` when there is no such set to draw."""
    pts = moment_set_points(vehicle, case)
    if pts is None or case.authority is None:
        return None
    radius = case.authority.moment_authority_nm
    return projections_svg(
        pts,
        names=("roll moment", "pitch moment", "yaw moment"),
        unit="N m",
        radius=radius,
        radius_label=f"inscribed ball {radius:.3g} N m",
        title="attainable moment set at the hover, projected on the body planes",
        prefix=prefix,
    )


def simulation_svg(result: SimulationResult, prefix: str = "simulation") -> str:
    """The closed-loop recovery (:func:`hoverkit.figures.recovery.recovery_figure`, the plot of
    ``hoverkit simulate --plot``) as an inline SVG element."""
    fig, _ = recovery_figure(result)
    return svg_element(fig, prefix)
