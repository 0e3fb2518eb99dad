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

import io
import math
import re

import numpy as np

from hoverkit.alloc.vehicle import Rotor, Vehicle
from hoverkit.feasibility.audit import AuditCase
from hoverkit.sim.result import SimulationResult

#: Disc colours by the sense of turning seen from above (the CLI's layout plot uses the same).
SPIN_COLOURS = {"ccw": "#cfe3f5", "cw": "#d8f0d2"}
#: The body planes of the three projections: (horizontal axis, vertical axis) indices.
PLANES = ((0, 1), (0, 2), (1, 2))
#: The smallest axis tilt drawn as an arrow [deg] (below it the axis counts as vertical).
TILT_SHOWN_DEG = 0.5
#: Samples drawn per simulation trace (a 20 s run at 500 Hz is thinned to every 12th).
MAX_TRACE_POINTS = 800


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def svg_element(fig, prefix: str) -> str:
    """``fig`` as an inline ``<svg>`` element: text as ``<text>``, no prologue, no metadata,
    every id (and every reference to one) prefixed with ``prefix``; the figure is closed."""
    import matplotlib

    plt = _pyplot()
    buf = io.StringIO()
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": prefix}):
        fig.savefig(buf, format="svg", metadata={"Date": None})
    plt.close(fig)
    text = buf.getvalue()
    text = text[text.index("<svg") :]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    text = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    text = re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{prefix}-\1"', text)
    return text.strip()


def spin_seen_from_above(rotor: Rotor) -> str:
    """``"cw"`` or ``"ccw"``: the rotor's turning seen from above (body +z); ``spin = +1`` turns
    clockwise seen from the tip of its axis, and an axis below the horizontal is seen from its
    other end."""
    from_tip = "cw" if rotor.spin > 0 else "ccw"
    if rotor.axis[2] >= 0:
        return from_tip
    return "ccw" if from_tip == "cw" else "cw"


def axis_tilt_deg(rotor: Rotor) -> float:
    """The angle of the rotor's thrust axis from the body vertical [deg]."""
    return math.degrees(math.acos(max(-1.0, min(1.0, abs(rotor.axis[2])))))


def layout_svg(vehicle: Vehicle, failed: frozenset[int] = frozenset(), prefix: str = "layout"):
    """The top view of ``vehicle``: forward (body x) up, body y to the left; each rotor's disc
    coloured by its sense of turning, its id, ``cw``/``ccw`` and its axis tilt (an arrow along
    the axis's horizontal lean, the angle from vertical in degrees); ``failed`` crossed out."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 5.2), dpi=96)
    fig.subplots_adjust(left=0.14, right=0.97, bottom=0.1, top=0.94)
    arm = max([math.hypot(*r.position[:2]) for r in vehicle.rotors] + [0.1])
    xy = np.array([r.position[:2] for r in vehicle.rotors], dtype=float)
    gaps = np.linalg.norm(xy[:, None] - xy[None, :], axis=2)
    gaps = gaps[gaps > 0]
    disc = float(min(0.3 * arm, 0.32 * gaps.min())) if len(gaps) else 0.3 * arm
    for r in vehicle.rotors:
        _layout_rotor(ax, r, disc, failed=r.id in failed)
    ax.plot(0, 0, marker="+", color="black", ms=10)
    reach = arm + 2.2 * disc
    ax.set_xlim(reach, -reach)  # body y to the left, seen from above
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.set_xlabel("body y (left) [m]")
    ax.set_ylabel("body x (forward) [m]")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_title(f"{vehicle.name} seen from above ({vehicle.n} rotors)", fontsize=10)
    from matplotlib.patches import Patch

    handles = [
        Patch(facecolor=SPIN_COLOURS["ccw"], edgecolor="0.35", label="ccw (seen from above)"),
        Patch(facecolor=SPIN_COLOURS["cw"], edgecolor="0.35", label="cw (seen from above)"),
    ]
    ax.legend(handles=handles, loc="lower left", fontsize=7.5, framealpha=0.9)
    return svg_element(fig, prefix)


def _layout_rotor(ax, r: Rotor, disc: float, *, failed: bool) -> None:
    """One rotor of the top view (page coordinates: body y, body x)."""
    from matplotlib.patches import Circle, FancyArrowPatch

    x, y = r.position[0], r.position[1]
    ax.plot([0, y], [0, x], color="0.6", lw=2, zorder=1)
    sense = spin_seen_from_above(r)
    ax.add_patch(Circle((y, x), disc, facecolor=SPIN_COLOURS[sense], edgecolor="0.35", zorder=2))
    tilt = axis_tilt_deg(r)
    lean = np.array(r.axis[:2], dtype=float)
    if tilt >= TILT_SHOWN_DEG:
        tip = np.array([x, y]) + lean / np.linalg.norm(lean) * disc * 1.6
        ax.add_patch(
            FancyArrowPatch(
                (y, x),
                (tip[1], tip[0]),
                arrowstyle="-|>",
                mutation_scale=12,
                color="tab:purple",
                zorder=3,
            )
        )
    ax.text(y, x + 0.2 * disc, str(r.id), ha="center", va="center", fontsize=12, weight="bold")
    label = sense + (f" {tilt:.0f}\u00b0" if tilt >= TILT_SHOWN_DEG else "")
    ax.text(y, x - 0.35 * disc, label, ha="center", va="center", fontsize=7.5)
    if failed:
        k = 0.7 * disc
        ax.plot([y - k, y + k], [x - k, x + k], color="tab:red", lw=3, zorder=5)
        ax.plot([y - k, y + k], [x + k, x - k], color="tab:red", lw=3, zorder=5)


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
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(9.6, 3.5), dpi=96)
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
    """The closed-loop recovery over time: position error [m], tilt of body z and attitude error
    [deg], and every rotor's command [N], with the failure and detection times marked."""
    plt = _pyplot()
    s = result.series
    stride = max(1, len(s.t) // MAX_TRACE_POINTS)
    t = s.t[::stride]
    fig, axes = plt.subplots(3, 1, figsize=(9.6, 6.6), dpi=96, sharex=True)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.93, hspace=0.12)
    error = np.linalg.norm(s.position - s.reference, axis=1)[::stride]
    axes[0].plot(t, error, color="tab:blue", label="|p - p_r|")
    height = s.position[::stride, 2] - s.reference[::stride, 2]
    axes[0].plot(t, height, color="tab:orange", label="height error")
    axes[0].set_ylabel("position [m]")
    axes[1].plot(t, s.tilt_deg[::stride], color="tab:purple", label="tilt of body z")
    axes[1].plot(t, s.attitude_error_deg[::stride], color="tab:green", label="attitude error")
    axes[1].set_ylabel("angle [deg]")
    for k, rid in enumerate(s.ids):
        axes[2].plot(t, s.command[::stride, k], lw=1.2, label=f"rotor {rid}")
    axes[2].set_ylabel("command [N]")
    axes[2].set_xlabel("time [s]")
    for rid, when in result.failures:
        for ax in axes:
            ax.axvline(when, color="tab:red", lw=1, ls="--")
        where = axes[0].get_xaxis_transform()
        axes[0].text(when, 0.95, f" rotor {rid} fails", transform=where, color="tab:red", va="top")
    for when in result.detections_s:
        for ax in axes:
            ax.axvline(when, color="0.4", lw=0.8, ls=":")
    for ax in axes:
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="upper right", fontsize=7, ncol=3, framealpha=0.85)
    fig.suptitle(f"{result.vehicle}: closed-loop recovery ({result.status})", fontsize=10)
    return svg_element(fig, prefix)
