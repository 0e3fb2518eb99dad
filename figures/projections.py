"""A 3-D convex set as its three projections on the body planes (the report's force set and
moment set at hover): the projection of a convex set is the convex hull of its projected
points, and a ball projects to a disc of the same radius (so the ODL sphere and the inscribed
moment ball show at their true size)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from .canvas import new_figure

#: The body planes of the three projections: (horizontal axis, vertical axis) indices.
PLANES = ((0, 1), (0, 2), (1, 2))


def _hull_outline(points: np.ndarray) -> np.ndarray | None:
    """The closed outline of the convex hull of 2-D ``points`` (``None``: fewer than 2 distinct
    points); a segment for collinear points."""
    from hoverkit.numerics.hull import hull

    pts = np.unique(np.round(np.asarray(points, dtype=float), 12), axis=0)
    outline = hull(pts)
    if outline.dimension < 1:
        return None
    # a segment from its lexicographically first end (the rows are sorted)
    ring = pts[np.sort(outline.vertices) if outline.dimension == 1 else outline.vertices]
    return np.vstack([ring, ring[:1]])


def projections_figure(
    points: np.ndarray,
    *,
    names: tuple[str, str, str],
    unit: str,
    radius: float | None,
    radius_label: str,
    marker: np.ndarray | None = None,
    marker_label: str = "",
    title: str,
) -> Figure:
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
    return fig
