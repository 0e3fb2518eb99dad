"""The report's figures as inline SVG (matplotlib, text kept as text so that it can be read and
found in the page): the rotor layout, the zero-moment force set, the attainable moment set at
hover and the closed-loop recovery.

Every figure is returned as an ``<svg>`` element (no XML prologue) whose ids carry a prefix of
their own, so that many figures live in one page without two elements sharing an id.  The
matplotlib figures are drawn in :mod:`hoverkit.figures` (sets in three dimensions as their
three projections on the body planes, :mod:`hoverkit.figures.projections`; the recovery's
caption read off its figure, :mod:`hoverkit.figures.captions`); the slices of the moment set
are written here by hand, as the interactive view reads them (classes and data attributes).
"""

from __future__ import annotations

import numpy as np

from hoverkit.feasibility.audit import AuditCase
from hoverkit.figures.canvas import svg_element
from hoverkit.figures.captions import figure_caption
from hoverkit.figures.force_set import force_set_points
from hoverkit.figures.layout import layout_figure
from hoverkit.figures.projections import projections_figure
from hoverkit.figures.recovery import recovery_figure
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import SOLVED_RTOL
from hoverkit.sim.result import SimulationResult


def layout_svg(vehicle: Vehicle, failed: frozenset[int] = frozenset(), prefix: str = "layout"):
    """The top view of ``vehicle`` (:func:`hoverkit.figures.layout.layout_figure`, the figure of
    ``hoverkit plot --kind layout``) as an inline SVG element."""
    fig, _ = layout_figure(vehicle, failed)
    return svg_element(fig, prefix)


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
    """:func:`hoverkit.figures.projections.projections_figure` of these arguments as an inline
    SVG element whose ids carry ``prefix``."""
    fig = projections_figure(
        points,
        names=names,
        unit=unit,
        radius=radius,
        radius_label=radius_label,
        marker=marker,
        marker_label=marker_label,
        title=title,
    )
    return svg_element(fig, prefix)


def force_set_svg(vehicle: Vehicle, case: AuditCase, prefix: str) -> str | None:
    """The zero-moment force set of ``vehicle`` (one failure set; Hamandi et al. Def. 2: the
    forces with no moment, ``{F1 u : F2 u = 0, u in U}``) with its inscribed ODL sphere and the
    weight ``m g d`` along the case's hover direction; ``None`` without a force-set summary."""
    fs = case.force_sets
    if fs is None:
        return None
    pts = force_set_points(vehicle)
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
    from hoverkit.feasibility.authority.moment_set import held_moment_set

    poly = held_moment_set(vehicle, case.static.hover_direction, case.static.constant_set)
    return None if poly is None else poly.vertices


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
    return simulation_figure(result, prefix)[0]


def simulation_figure(result: SimulationResult, prefix: str = "simulation") -> tuple[str, str]:
    """:func:`simulation_svg` and its caption, read off the figure drawn
    (:func:`figure_caption`)."""
    fig, _ = recovery_figure(result)
    caption = figure_caption(fig)
    return svg_element(fig, prefix), caption


# --- slices of the moment set, drawn by hand (presentation attributes, no style) ------------------

#: The names of the moment axes, in body order.
MOMENT_AXES = ("roll", "pitch", "yaw")
#: One panel of the slice figure [px] and the margin inside it for the labels.
PANEL_PX = 250
_PAD = 34
#: Below this share of a panel's half-width, the inscribed ball gets a zoomed row of its own.
ZOOM_BELOW = 0.08


def _fmt(x: float) -> str:
    """``x`` to 3 significant digits, ``"0"`` within round-off of zero (display only)."""
    return f"{x:.3g}" if abs(x) >= SOLVED_RTOL else "0"


def _panel(
    sl,
    radius: float,
    half: float,
    *,
    x0: float,
    y0: float,
    clip_id: str,
    title: str,
    label_below: float = 0.0,
) -> list[str]:
    """One slice panel (its outline, the ball's disc, the per-axis reach marked) at ``(x0,
    y0)``, showing ``[-half, half]`` on both axes (equal scales)."""
    from html import escape

    i, j, _ = sl.axes
    inner = PANEL_PX - 2 * _PAD
    scale = inner / (2 * half)
    cx, cy = x0 + _PAD + inner / 2, y0 + _PAD + inner / 2

    def px(u: float, v: float) -> tuple[float, float]:
        return cx + u * scale, cy - v * scale

    out = [
        f'<clipPath id="{clip_id}"><rect x="{x0 + _PAD:.1f}" y="{y0 + _PAD:.1f}" '
        f'width="{inner:.1f}" height="{inner:.1f}"/></clipPath>',
        f'<rect x="{x0 + _PAD:.1f}" y="{y0 + _PAD:.1f}" width="{inner:.1f}" '
        f'height="{inner:.1f}" fill="#ffffff" stroke="#b8c0c8" stroke-width="0.8"/>',
        f'<g clip-path="url(#{clip_id})">',
        f'<line x1="{x0 + _PAD:.1f}" y1="{cy:.1f}" x2="{x0 + PANEL_PX - _PAD:.1f}" '
        f'y2="{cy:.1f}" stroke="#9aa3ad" stroke-width="0.6"/>',
        f'<line x1="{cx:.1f}" y1="{y0 + _PAD:.1f}" x2="{cx:.1f}" '
        f'y2="{y0 + PANEL_PX - _PAD:.1f}" stroke="#9aa3ad" stroke-width="0.6"/>',
    ]
    poly = sl.polygon
    if len(poly) >= 3:
        pts = " ".join("{:.2f},{:.2f}".format(*px(float(u), float(v))) for u, v in poly)
        out.append(
            f'<polygon class="slice" points="{pts}" fill="#1f77b4" fill-opacity="0.2" '
            'stroke="#1f77b4" stroke-width="1.3"/>'
        )
    elif len(poly) == 2:
        (a, b), (c, d) = (px(float(u), float(v)) for u, v in poly)
        out.append(
            f'<line class="slice" x1="{a:.2f}" y1="{b:.2f}" x2="{c:.2f}" y2="{d:.2f}" '
            'stroke="#1f77b4" stroke-width="1.6"/>'
        )
    if radius > 0:
        out.append(
            f'<circle class="ball" cx="{cx:.2f}" cy="{cy:.2f}" r="{max(radius * scale, 0.6):.2f}" '
            'fill="none" stroke="#2ca02c" stroke-width="1.4"/>'
        )
    out.append("</g>")
    # the reach along each axis: a tick across the axis at each end, in red
    for axis, horizontal in ((i, True), (j, False)):
        for sign in (1, -1):
            t = sl.reach[(axis, sign)]
            shown = max(-half, min(half, sign * t))
            u, v = (shown, 0.0) if horizontal else (0.0, shown)
            x, y = px(u, v)
            if horizontal:
                line = f'x1="{x:.2f}" y1="{y - 5:.2f}" x2="{x:.2f}" y2="{y + 5:.2f}"'
            else:
                line = f'x1="{x - 5:.2f}" y1="{y:.2f}" x2="{x + 5:.2f}" y2="{y:.2f}"'
            beyond = abs(t) > half
            out.append(
                f'<line class="reach" data-axis="{MOMENT_AXES[axis]}{"+" if sign > 0 else "-"}" '
                f'data-nm="{t!r}" {line} stroke="#d62728" stroke-width="1.6"/>'
            )
            if t < label_below and not beyond:
                continue  # too near the origin to label at this scale: the zoomed row does
            text = ("+" if sign > 0 else "\u2212") + _fmt(t)
            if beyond:
                text = f"{text} \u2192" if sign > 0 else f"\u2190 {text}"
                if not horizontal:
                    text = (
                        ("+" if sign > 0 else "\u2212")
                        + _fmt(t)
                        + (" \u2191" if sign > 0 else " \u2193")
                    )
            if horizontal:
                lx, ly = (x - 2, y + 15) if sign > 0 else (x + 2, y - 8)
                anchor = "end" if sign > 0 else "start"
            else:
                lx, ly = (x + 8, y + 11) if sign > 0 else (x + 8, y - 3)
                anchor = "start"
            out.append(
                f'<text x="{lx:.1f}" y="{ly:.1f}" font-size="9.5" fill="#b3261e" '
                f'text-anchor="{anchor}">{escape(text)}</text>'
            )
    names = (MOMENT_AXES[i], MOMENT_AXES[j])
    out += [
        f'<text x="{x0 + PANEL_PX / 2:.1f}" y="{y0 + 14:.1f}" font-size="11" '
        f'text-anchor="middle" fill="#1d232b">{escape(title)}</text>',
        f'<text x="{x0 + PANEL_PX - _PAD:.1f}" y="{y0 + PANEL_PX - _PAD + 14:.1f}" '
        f'font-size="9.5" text-anchor="end" fill="#5b6470">{names[0]} [N m] \u2192 '
        f"(frame \u00b1{_fmt(half)})</text>",
        f'<text x="{x0 + _PAD - 4:.1f}" y="{y0 + _PAD - 4:.1f}" font-size="9.5" '
        f'text-anchor="start" fill="#5b6470">\u2191 {names[1]} [N m]</text>',
    ]
    return out


def _plane_name(axes: tuple[int, int, int]) -> str:
    """``roll–pitch at yaw = 0``."""
    i, j, k = axes
    return f"{MOMENT_AXES[i]}\u2013{MOMENT_AXES[j]} at {MOMENT_AXES[k]} = 0"


def moment_slices(vehicle: Vehicle, case: AuditCase):
    """The hull of the case's attainable moment set at hover (:func:`moment_set_points`) and
    its three body-plane slices through the origin; ``None`` when there is no solid set."""
    from .slices import SLICE_PLANES, convex_hull, plane_slice

    pts = moment_set_points(vehicle, case)
    if pts is None:
        return None
    hull = convex_hull(pts)
    if hull is None:
        return None
    return hull, [plane_slice(hull, axes) for axes in SLICE_PLANES]


def moment_slices_svg(vehicle: Vehicle, case: AuditCase, prefix: str) -> tuple[str, str] | None:
    """The three slices of the attainable moment set through the origin (roll-pitch at yaw =
    0, roll-yaw at pitch = 0, pitch-yaw at roll = 0) with the inscribed ball's disc (radius:
    the moment authority) and the largest pure moment about each axis marked; when the ball is
    too small to see, a second row zoomed onto it.  Returns the ``<svg>`` element and its
    caption, written from what is drawn (``None``: no solid moment set to slice)."""
    found = moment_slices(vehicle, case)
    if found is None or case.authority is None:
        return None
    hull, slices = found
    radius = float(case.authority.moment_authority_nm)
    rows = []
    halves = []
    for sl in slices:
        reach = max([*sl.reach.values(), radius, SOLVED_RTOL * hull.size])
        ext = float(np.abs(sl.polygon).max()) if len(sl.polygon) else reach
        halves.append(1.12 * max(ext, reach))
    rows.append(halves)
    zoom = radius > 0 and radius < ZOOM_BELOW * min(halves)
    if zoom:
        rows.append([3.0 * radius] * 3)
    width, height = 3 * PANEL_PX, len(rows) * PANEL_PX
    body = []
    for r, row in enumerate(rows):
        for k, (sl, half) in enumerate(zip(slices, row, strict=True)):
            i, j, z = sl.axes
            plane = f"{MOMENT_AXES[i]}\u2013{MOMENT_AXES[j]} at {MOMENT_AXES[z]} = 0"
            title = plane if r == 0 else f"{plane}, near the origin"
            body += _panel(
                sl,
                radius,
                half,
                x0=k * PANEL_PX,
                y0=r * PANEL_PX,
                clip_id=f"{prefix}-clip-{r}-{k}",
                title=title,
                label_below=ZOOM_BELOW * half if zoom and r == 0 else 0.0,
            )
    svg = (
        f'<svg xmlns="http://www.w3.org/2000/svg" id="{prefix}" class="slices" '
        f'viewBox="0 0 {width} {height}" width="{width}" height="{height}" '
        f'font-family="DejaVu Sans, sans-serif" role="img">' + "".join(body) + "</svg>"
    )
    marks = "; ".join(
        f"{MOMENT_AXES[a]} +{_fmt(sl.reach[(a, 1)])}/\u2212{_fmt(sl.reach[(a, -1)])}"
        for a, sl in ((0, slices[0]), (1, slices[0]), (2, slices[1]))
    )
    caption = (
        "Slices of the attainable moment set at the hover through the origin (not projections): "
        + ", ".join(_plane_name(s.axes) for s in slices)
        + f". Blue: the slice; green circle: the inscribed ball, radius {_fmt(radius)} N m (the "
        f"moment authority); red marks: the largest pure moment about each axis, {marks} N m. "
        "Each panel has its own frame, equal scales on both axes"
        + (
            f"; the lower row shows \u00b1{_fmt(3 * radius)} N m around the origin, where the "
            "ball is."
            if zoom
            else "."
        )
    )
    return svg, caption
