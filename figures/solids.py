"""Convex sets and balls in a 3-D axes: a hull's faces (with the edges between its faces for a
polytope) or its outline when flat, a sphere, the three rings of a sphere on the body planes,
the axes as a cube to scale.  The force set and the moment set figures draw with them."""

from __future__ import annotations

import math

import numpy as np

from hoverkit.numerics.hull import Hull, hull
from hoverkit.numerics.tolerances import PLOT_COPLANAR_TOL


def draw_hull(
    ax,
    pts: np.ndarray,
    *,
    colour: str,
    alpha: float,
    edges: bool,
    edge_width: float,
    edge_alpha: float,
) -> str:
    """The hull of ``pts`` filled (``alpha``), with the edges between its faces when ``edges``
    (a polytope's vertices, not support points), or its outline when flat; returns what was
    drawn: ``solid``, ``flat``, ``point`` or ``empty``."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    shape = hull(pts)
    if not shape.solid:
        if len(pts) >= 2:  # a segment or a flat polygon: draw its outline
            ax.plot(*flat_outline(shape).T, color=colour, lw=2.5)
            return "flat"
        if len(pts) == 1:
            ax.scatter(*pts.T, color=colour, s=30)
            return "point"
        return "empty"
    tris = pts[shape.simplices]
    ax.add_collection3d(Poly3DCollection(tris, facecolor=colour, alpha=alpha, edgecolor="none"))
    if edges:
        lines = Line3DCollection(
            hull_edges(shape), colors=colour, linewidths=edge_width, alpha=edge_alpha
        )
        ax.add_collection3d(lines)
    return "solid"


def hull_edges(shape: Hull) -> np.ndarray:
    """Edges between non-coplanar facets only (so the faces of a polytope read as faces)."""
    eq = shape.equations
    edges = {}
    for k, simplex in enumerate(shape.simplices):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            key = tuple(sorted((simplex[a], simplex[b])))
            edges.setdefault(key, []).append(k)
    keep = [
        key
        for key, fs in edges.items()
        if len(fs) == 2 and np.dot(eq[fs[0], :3], eq[fs[1], :3]) < 1 - PLOT_COPLANAR_TOL
    ]
    pts = shape.points
    return np.array([[pts[a], pts[b]] for a, b in keep]).reshape(-1, 2, 3)


def flat_outline(shape: Hull) -> np.ndarray:
    """The outline of a flat hull (:func:`hoverkit.numerics.hull.hull`): its polygon closed,
    a segment's two ends, a point."""
    ring = shape.points[shape.vertices]
    return np.vstack([ring, ring[:1]]) if shape.dimension == 2 else ring


def sphere(ax, radius: float, *, color: str, alpha: float) -> None:
    """A sphere of ``radius`` about the origin."""
    u, w = np.meshgrid(np.linspace(0, 2 * math.pi, 40), np.linspace(0, math.pi, 20))
    ax.plot_surface(
        radius * np.cos(u) * np.sin(w),
        radius * np.sin(u) * np.sin(w),
        radius * np.cos(w),
        color=color,
        alpha=alpha,
        linewidth=0,
    )


def body_plane_rings(ax, radius: float, *, color: str) -> None:
    """The circles of ``radius`` about the origin in the three body planes (dashed)."""
    t = np.linspace(0, 2 * math.pi, 120)
    c, s0, z = radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)
    for xs, ys, zs in ((c, s0, z), (c, z, s0), (z, c, s0)):
        ax.plot(xs, ys, zs, color=color, ls="--", lw=1.0, alpha=0.9, zorder=9)


def cube_axes(ax, extent: float, labels: tuple[str, str, str]) -> None:
    """The axes a cube from ``-extent`` to ``extent`` on every side, drawn to scale, with the
    three axis labels (x, y, z)."""
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-extent, extent)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_zlabel(labels[2])
