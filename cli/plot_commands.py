"""``hoverkit plot VEHICLE --out FILE.png``: force set and ODL sphere, LHI map, tilt sweep.

Kinds:

* ``force-set`` (default): the zero-moment force set in the body frame, its inscribed sphere
  (radius ODL), the hover force ``m g`` along the hover direction and the hover point;
* ``lhi``: the local hoverability index over hover orientations (roll, pitch), as Hamandi et al.
  Fig. 4;
* ``tilt-sweep``: the condition number of the moment matrix with one rotor failed and its
  opposite off, against the tangential tilt beta for several radial tilts alpha (Michieletto et
  al. Fig. 4).
"""

from __future__ import annotations

import argparse
import io
import math

import numpy as np

from hoverkit.alloc.errors import OptionError
from hoverkit.alloc.tolerances import GRID_END_TOL, PLOT_COPLANAR_TOL, SOLVED_RTOL
from hoverkit.alloc.vehicle import Vehicle
from hoverkit.cli.exit_codes import EXIT_OK

from .options import add_vehicle_arguments, parse_floats, parse_ids, vehicle_from_args
from .render import check_plot_path, fmt, print_json, printable, quiet_command, write_atomically

KINDS = ("force-set", "lhi", "tilt-sweep")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``hoverkit plot``."""
    p = sub.add_parser("plot", help="force set and ODL sphere, LHI map, or tilt sweep (PNG)")
    add_vehicle_arguments(p)
    p.add_argument("--kind", choices=KINDS, default="force-set", help="what to draw")
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE.png",
        help="the PNG file to write (replaced whole; devices, FIFOs and links are refused)",
    )
    p.add_argument(
        "--step",
        type=float,
        default=10.0,
        metavar="DEG",
        help="grid step of the LHI map in degrees (default 10)",
    )
    p.add_argument(
        "--alphas",
        default="0,10,20,30,40",
        metavar="DEG,...",
        help="radial tilts of the tilt sweep in degrees (default 0,10,20,30,40)",
    )
    p.set_defaults(run=run_plot)


def _figure(width: float, height: float):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(figsize=(width, height), dpi=110)


def _save(plt, fig, path: str) -> None:
    """Write the figure as PNG to ``path`` whole (see :func:`.render.write_atomically`)."""
    check_plot_path(path, "--out")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    plt.close(fig)
    write_atomically(path, buf.getvalue(), "--out")


def _title(v: Vehicle) -> str:
    if not v.failed:
        return v.name
    ids = ",".join(map(str, sorted(v.failed)))
    return f"{v.name} (rotor{'s' if len(v.failed) > 1 else ''} {ids} failed)"


# --- force set --------------------------------------------------------------------------------


def force_set_figure(v: Vehicle, path: str) -> dict:
    """Draw the zero-moment force set, its ODL sphere and the hover force; return the numbers."""
    from hoverkit.feasibility.authority.classes import force_set_summary

    s = force_set_summary(v, lhi=False)
    if v.tiltable:
        from hoverkit.feasibility.tiltable.force_set import tiltable_force_set

        pts = tiltable_force_set(v).points
    else:
        from hoverkit.feasibility.force_sets.zero_moment import force_set

        pts = force_set(v).polytope.vertices
    plt, fig = _figure(8.0, 7.2)
    ax = fig.add_subplot(111, projection="3d")
    ax.computed_zorder = False  # draw in call order: the weight on top of the sets
    mg = v.weight
    hover_point = mg * s.hover_direction
    extent = max(mg, float(np.abs(pts).max()) if len(pts) else mg) * 1.1
    drawn = _draw_force_set(ax, pts, polytope=not v.tiltable)
    _draw_sphere_and_weight(ax, s.odl_n, mg, hover_point, s.hover_direction)
    for set_lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        set_lim(-extent, extent)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("force along body x (forward) [N]")
    ax.set_ylabel("force along body y (left) [N]")
    ax.set_zlabel("force along body z (up) [N]")
    cls = s.hover_class.hover_class
    ax.set_title(_force_set_title(v, s.odl_n, s.odl_over_weight, mg, cls), fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    _save(plt, fig, path)
    return {
        "kind": "force-set",
        "out": path,
        "odl_n": s.odl_n,
        "weight_n": mg,
        "class": cls,
        "hover_direction": s.hover_direction.tolist(),
        "drawn": drawn,
    }


def _draw_force_set(ax, pts: np.ndarray, *, polytope: bool) -> str:
    """The set's hull (with its face edges for a polytope), or its outline when flat; returns
    what was drawn: ``solid``, ``flat``, ``point`` or ``empty``."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
    from scipy.spatial import ConvexHull, QhullError

    drawn = "empty"
    try:
        hull = ConvexHull(pts)
        tris = pts[hull.simplices]
        ax.add_collection3d(
            Poly3DCollection(tris, facecolor="tab:blue", alpha=0.18, edgecolor="none")
        )
        if polytope:  # draw the edges between its faces
            edges = _hull_edges(hull)
            ax.add_collection3d(
                Line3DCollection(edges, colors="tab:blue", linewidths=0.5, alpha=0.6)
            )
        drawn = "solid"
    except (QhullError, ValueError):
        if len(pts) >= 2:  # a segment or a flat polygon: draw its outline
            ordered = _flat_outline(pts)
            ax.plot(*ordered.T, color="tab:blue", lw=2.5)
            drawn = "flat"
        elif len(pts) == 1:
            ax.scatter(*pts.T, color="tab:blue", s=30)
            drawn = "point"
    label = "zero-moment force set (forces with no moment)"
    ax.plot([], [], color="tab:blue", lw=6, alpha=0.4, label=label)
    return drawn


def _draw_sphere_and_weight(ax, odl_n: float, mg: float, hover_point, hover_direction) -> None:
    """The ODL sphere [N], the weight rings and the hover force ``m g d``."""
    if odl_n > 0:
        _sphere(ax, odl_n, color="tab:green", alpha=0.22)
        label = f"inscribed sphere: ODL = {fmt(odl_n)} N"
        ax.plot([], [], color="tab:green", lw=6, alpha=0.5, label=label)
    _circle_ring(ax, mg, color="tab:red")
    ax.plot([], [], color="tab:red", ls="--", lw=1, label=f"weight m g = {fmt(mg)} N (rings)")
    ax.quiver(0, 0, 0, *hover_point, color="tab:red", lw=2.5, arrow_length_ratio=0.08, zorder=10)
    ax.scatter(
        *hover_point,
        color="black",
        s=40,
        zorder=11,
        label=f"hover point: m g along body {_vec(hover_direction)}",
    )
    ax.scatter(0, 0, 0, color="black", marker="+", s=60)


def _force_set_title(v: Vehicle, odl_n: float, odl_over_weight: float, mg: float, cls: str) -> str:
    if odl_n > mg:
        note = "the weight rings lie inside the green sphere: it holds its weight at any attitude"
    elif odl_n > 0:
        note = "the weight rings poke out of the green sphere: some attitudes cannot be held"
    else:
        note = "no sphere fits: the set touches the origin (e.g. every thrust points up)"
    verdict = {
        "OD": "can hover in every orientation",
        "FA": "hovers in a range of orientations",
        "MDT": "hovers in a plane of orientations",
        "UDT": "hovers in one orientation only",
        "none": "cannot hover statically",
    }[cls]
    return (
        f"{_title(v)}: forces it can push with zero moment\n"
        f"ODL {fmt(odl_n)} N = {fmt(odl_over_weight, 3)} x weight; class {cls} "
        f"({verdict})\n{note}"
    )


def _vec(v) -> str:
    return "(" + ", ".join(f"{x:.2f}" for x in v) + ")"


def _hull_edges(hull) -> np.ndarray:
    """Edges between non-coplanar facets only (so the faces of a polytope read as faces)."""
    eq = hull.equations
    edges = {}
    for k, simplex in enumerate(hull.simplices):
        for a, b in ((0, 1), (1, 2), (2, 0)):
            key = tuple(sorted((simplex[a], simplex[b])))
            edges.setdefault(key, []).append(k)
    keep = [
        key
        for key, fs in edges.items()
        if len(fs) == 2 and np.dot(eq[fs[0], :3], eq[fs[1], :3]) < 1 - PLOT_COPLANAR_TOL
    ]
    pts = hull.points
    return np.array([[pts[a], pts[b]] for a, b in keep]).reshape(-1, 2, 3)


def _flat_outline(pts: np.ndarray) -> np.ndarray:
    centre = pts.mean(axis=0)
    _, s, Vt = np.linalg.svd(pts - centre)
    coords = (pts - centre) @ Vt[:2].T
    if len(s) < 2 or s[1] < SOLVED_RTOL * max(1.0, s[0]):
        i, j = np.argmin(coords[:, 0]), np.argmax(coords[:, 0])
        return pts[[i, j]]
    ang = np.arctan2(coords[:, 1], coords[:, 0])
    ordered = pts[np.argsort(ang)]
    return np.vstack([ordered, ordered[:1]])


def _sphere(ax, radius: float, *, color: str, alpha: float) -> None:
    u, w = np.meshgrid(np.linspace(0, 2 * math.pi, 40), np.linspace(0, math.pi, 20))
    ax.plot_surface(
        radius * np.cos(u) * np.sin(w),
        radius * np.sin(u) * np.sin(w),
        radius * np.cos(w),
        color=color,
        alpha=alpha,
        linewidth=0,
    )


def _circle_ring(ax, radius: float, *, color: str) -> None:
    t = np.linspace(0, 2 * math.pi, 120)
    c, s0, z = radius * np.cos(t), radius * np.sin(t), np.zeros_like(t)
    for xs, ys, zs in ((c, s0, z), (c, z, s0), (z, c, s0)):
        ax.plot(xs, ys, zs, color=color, ls="--", lw=1.0, alpha=0.9, zorder=9)


# --- LHI map ----------------------------------------------------------------------------------


def lhi_figure(v: Vehicle, path: str, step_deg: float) -> dict:
    """Draw the LHI over (roll, pitch); return the extremes."""
    from hoverkit.feasibility.authority.lhi import lhi_map

    if not (0.5 <= step_deg <= 90):
        raise OptionError(f"--step {step_deg} deg must be between 0.5 and 90")
    grid = np.radians(np.arange(-180.0, 180.0 + GRID_END_TOL, step_deg))
    m = lhi_map(v, roll=grid, pitch=grid)
    plt, fig = _figure(8.0, 6.4)
    ax = fig.add_subplot(111)
    roll, pitch = np.degrees(m.roll), np.degrees(m.pitch)
    values = np.ma.masked_invalid(m.values)
    if values.count() == 0:
        raise OptionError(f"{_title(v)} cannot hover at any orientation of the grid; no LHI map")
    ax.set_facecolor("0.85")
    mesh = ax.pcolormesh(roll, pitch, values, shading="nearest", cmap="viridis")
    if values.count() > 4 and np.ptp(values.compressed()) > 0:
        ax.contour(roll, pitch, values, levels=8, colors="white", linewidths=0.5, alpha=0.7)
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label("LHI: moment rate reachable in every direction [N m/s]")
    ext = m.extremes()
    for name, marker in (("min", "v"), ("max", "^")):
        val, r, p = ext[name]
        ax.plot(math.degrees(r), math.degrees(p), marker=marker, color="red", ms=9, mec="white")
        ax.annotate(
            f"{name} {fmt(val, 3)}",
            (math.degrees(r), math.degrees(p)),
            textcoords="offset points",
            xytext=(6, 6),
            color="white",
            fontsize=9,
            fontweight="bold",
        )
    ax.set_xlabel("roll phi (rotation about body x) [deg]")
    ax.set_ylabel("pitch theta (rotation about body y) [deg]")
    ax.set_xticks(np.arange(-180, 181, 45))
    ax.set_yticks(np.arange(-180, 181, 45))
    nan_note = " (grey: cannot hover there)" if values.count() < values.size else ""
    ax.set_title(
        f"{_title(v)}: local hoverability index at each hover attitude{nan_note}\n"
        "higher = reacts faster to a moment demand (servo and thrust rate limits)",
        fontsize=10,
    )
    _save(plt, fig, path)
    return {"kind": "lhi", "out": path, **{k: m.to_dict()[k] for k in ("min", "max")}}


# --- tilt sweep ---------------------------------------------------------------------------------


def tilt_sweep_figure(v: Vehicle, failed_id: int, alphas_deg: list[float], path: str) -> dict:
    """Draw the condition number of F2 (rotor ``failed_id`` failed, its opposite off) vs beta."""
    from hoverkit.feasibility.authority.moment_set import moment_condition_sweep, opposite_rotor

    betas = np.radians(np.linspace(0.0, 45.0, 181))
    cond = moment_condition_sweep(v, failed_id, np.radians(alphas_deg), betas)
    off = opposite_rotor(v, failed_id)
    plt, fig = _figure(8.0, 5.6)
    ax = fig.add_subplot(111)
    for a, row in zip(alphas_deg, cond, strict=True):
        ax.semilogy(
            np.degrees(betas), np.where(np.isfinite(row), row, np.nan), label=f"alpha = {a:g} deg"
        )
    ax.set_xlabel("tangential tilt beta of every rotor [deg]")
    ax.set_ylabel("condition number of the moment matrix F2 (log scale)")
    ax.set_title(
        f"{v.name}: rotor {failed_id} failed and rotor {off} (opposite) off\n"
        "lower = moments easier to produce; beta = 0 leaves F2 rank-deficient (infinite)",
        fontsize=10,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="radial tilt (alternating sign)", fontsize=8)
    _save(plt, fig, path)
    finite = np.isfinite(cond)
    return {
        "kind": "tilt-sweep",
        "out": path,
        "failed": failed_id,
        "off": off,
        "alphas_deg": alphas_deg,
        "condition_at_45deg": [float(c) if np.isfinite(c) else None for c in cond[:, -1]],
        "rank_deficient_at_beta0": bool(not finite[:, 0].any()),
    }


@quiet_command("plot")
def run_plot(args: argparse.Namespace) -> int:
    check_plot_path(args.out, "--out")  # before any work: a .png name, not a device or link
    if args.kind == "tilt-sweep":
        v = vehicle_from_args(args, apply_failed=False)
        ids = parse_ids(args.failed) if args.failed else [v.ids[0]]
        if len(ids) != 1:
            raise OptionError("--kind tilt-sweep takes one failed rotor, e.g. --failed 3")
        v.index(ids[0])
        if v.n < 5:
            raise OptionError(f"--kind tilt-sweep needs at least 5 rotors ({v.name} has {v.n})")
        alphas = parse_floats(args.alphas, len(args.alphas.split(",")), "--alphas")
        info = tilt_sweep_figure(v, ids[0], alphas, args.out)
    else:
        v = vehicle_from_args(args)
        info = (
            force_set_figure(v, args.out)
            if args.kind == "force-set"
            else lhi_figure(v, args.out, args.step)
        )
    if args.json:
        print_json({"vehicle": v.name, "failed": sorted(v.failed), **info})
    else:
        print(f"wrote {printable(args.out)}")
    return EXIT_OK
