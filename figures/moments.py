"""The attainable moment set at hover (``hoverkit plot --kind moments``): Hamandi et al. eq. 13
with the weight held along the hover direction, as
:func:`~hoverkit.feasibility.authority.moment_set.held_moment_set` builds it, the intact
vehicle's set overlaid, the inscribed ball (the moment margin) and the weakest axis."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from matplotlib.figure import Figure

from hoverkit.errors import OptionError, SolverError
from hoverkit.model.vehicle import Vehicle
from hoverkit.number_format import fmt
from hoverkit.numerics.tolerances import HULL_FACET_RTOL
from hoverkit.results import Result

from .canvas import new_figure
from .labels import case_title, vector_text
from .solids import cube_axes, draw_hull, sphere

if TYPE_CHECKING:
    from hoverkit.feasibility.authority.moment_set import ControlAuthority

#: Support directions sampled for a tiltable vehicle's moment set (one SOCP each; the hull of
#: the support points is an inner approximation, drawn without face edges).
TILTABLE_MOMENT_DIRECTIONS = 162


@dataclass(frozen=True, kw_only=True)
class MomentSetPicture(Result):
    """What the ``moments`` plot draws for one vehicle: the set at its hover and its numbers.

    ``points`` [N m] are the vertices (fixed rotors: the exact polytope's) or the support points
    (tiltable units, an inner approximation); ``hover`` says which hover (``source``,
    ``hover_direction``, ``tilt_deg``, ``constant_set``); ``authority`` is
    :func:`~.authority.moment_set.control_authority` there (the numbers ``check`` and ``audit``
    report).
    """

    points: np.ndarray
    hover: dict
    authority: ControlAuthority
    exact: bool

    _dict_fields: ClassVar[tuple[str, ...]] = ("hover", "authority", "exact")


def hover_for_moments(v: Vehicle) -> dict:
    """The case's hover: the static hover's witness (fixed rotors, ``static_hover``: its
    direction and constant set) or the hover by tilting (tiltable units,
    ``tiltable_static_hover``), as the audit takes it.

    Raises :class:`OptionError` when the case has no such hover (no moment set at hover to
    draw) and :class:`SolverError` when the verdict was not answered.
    """
    if v.tiltable:
        from hoverkit.feasibility.tiltable.hover import tiltable_static_hover

        th = tiltable_static_hover(v)
        status, d, reason = th.status, th.direction, th.reason
        source, constant = "hover by tilting (tiltable_static_hover)", {}
    else:
        from hoverkit.feasibility.static.verdict import static_hover

        sh = static_hover(v)
        status, d, reason = sh.status, sh.hover_direction, sh.reason
        source, constant = "static hover witness (static_hover)", dict(sh.constant_set)
    if status not in ("feasible", "infeasible"):
        raise SolverError(f"{case_title(v)}: the hover is not known ({status}: {reason})")
    if status == "infeasible" or d is None:
        raise OptionError(
            f"{case_title(v)} has no static hover ({reason}), so no moment set at hover to draw; "
            "plot --kind force-set shows why"
        )
    d = np.asarray(d, dtype=float) / np.linalg.norm(d)
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(d[2])))))
    return {"source": source, "hover_direction": d, "tilt_deg": tilt, "constant_set": constant}


def moment_set_picture(v: Vehicle, intact: MomentSetPicture | None = None) -> MomentSetPicture:
    """The attainable moment set at the hover of :func:`hover_for_moments` [N m]:
    ``M = {F2 u : d . F1 u = m g, u in U, the constant set held}`` (Hamandi et al. eq. 13 with
    the weight held along ``d``; the set :func:`~.authority.moment_set.control_authority`
    measures), its percentages relative to ``intact``'s."""
    from hoverkit.feasibility.authority.moment_set import control_authority, held_moment_set

    hover = hover_for_moments(v)
    d, held = hover["hover_direction"], hover["constant_set"]
    authority = control_authority(
        v, d, constant_set=held or None, intact=None if intact is None else intact.authority
    )
    if v.tiltable:
        return MomentSetPicture(
            points=_tiltable_moment_points(v, d), hover=hover, authority=authority, exact=False
        )
    poly = held_moment_set(v, d, held)
    points = np.zeros((0, 3)) if poly is None else poly.vertices
    return MomentSetPicture(points=points, hover=hover, authority=authority, exact=True)


def _tiltable_moment_points(v: Vehicle, d: np.ndarray) -> np.ndarray:
    """Support points of a tiltable vehicle's ``M(d)`` in evenly spread directions (one SOCP
    each, :class:`~.tiltable.force_set.SupportOracle`)."""
    from hoverkit.feasibility.tiltable.force_set import SupportOracle
    from hoverkit.model.tilting import vector_allocation
    from hoverkit.numerics.linalg import fibonacci_sphere

    alloc = vector_allocation(v)
    oracle = SupportOracle(
        alloc, alloc.moment_rows, (d @ alloc.force_rows)[None, :], np.array([v.weight])
    )
    return np.array([oracle(e)[1] for e in fibonacci_sphere(TILTABLE_MOMENT_DIRECTIONS)])


def weakest_axis(authority: ControlAuthority) -> dict:
    """The signed body axis a controller runs out of first at hover (the least angular
    acceleration, as :attr:`ControlAuthority.weakest_axis`): name, moment [N m], acceleration
    [rad/s²], share [%]."""
    name = authority.weakest_axis
    pct = authority.axis_pct
    return {
        "name": name,
        "moment_nm": authority.axis_nm[name],
        "acceleration_rad_s2": authority.weakest_axis_rad_s2,
        "percent_of_intact": None if pct is None else pct[name],
    }


def moments_figure(
    v: Vehicle, case: MomentSetPicture, base: MomentSetPicture | None
) -> tuple[Figure, str]:
    """The moment set ``case`` of ``v``, the intact vehicle's set ``base`` (translucent, at its
    own hover; ``None``: ``v`` is intact), the inscribed ball and the weakest axis.  Returns the
    figure and what was drawn of the case's set (``solid``, ``flat``, ``point``, ``empty``)."""
    weakest = weakest_axis(case.authority)
    fig = new_figure(8.6, 7.6)
    ax = fig.add_subplot(111, projection="3d")
    ax.computed_zorder = False
    if base is not None:
        _draw_moment_hull(ax, base.points, colour="0.45", alpha=0.07, edges=base.exact)
        ax.plot([], [], color="0.45", lw=6, alpha=0.3, label="intact vehicle, at its own hover")
    drawn = _draw_moment_hull(ax, case.points, colour="tab:blue", alpha=0.22, edges=case.exact)
    label = "moment set at hover" + ("" if case.exact else " (hull of support points)")
    ax.plot([], [], color="tab:blue", lw=6, alpha=0.5, label=label)
    both = [case.points] + ([base.points] if base is not None else [])
    extent = max(float(np.abs(p).max()) for p in both if len(p)) * 1.1
    _draw_ball_and_axes(ax, case, weakest, extent)
    cube_axes(
        ax,
        extent,
        (
            "roll moment (about body x) [N m]",
            "pitch moment (about body y) [N m]",
            "yaw moment (about body z) [N m]",
        ),
    )
    ax.set_title(_title(v, case, weakest), fontsize=9.5)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    return fig, drawn


def _draw_moment_hull(ax, pts: np.ndarray, *, colour: str, alpha: float, edges: bool) -> str:
    """A moment set's hull (face edges for an exact polytope) or its outline when flat."""
    return draw_hull(
        ax, pts, colour=colour, alpha=alpha, edges=edges, edge_width=0.6, edge_alpha=0.7
    )


def _draw_ball_and_axes(ax, case: MomentSetPicture, weakest: dict, extent: float) -> None:
    """The inscribed ball (radius = moment authority), the limiting direction with the face of
    the set the ball touches, and the six axis moments as dots (the weakest one larger, red)."""
    authority = case.authority
    r = authority.moment_authority_nm
    if r > 0:
        sphere(ax, r, color="tab:green", alpha=0.45)
    ax.plot([], [], color="tab:green", lw=6, alpha=0.5, label=f"inscribed ball r = {fmt(r, 3)} N m")
    if authority.limiting_direction is not None:
        n = np.asarray(authority.limiting_direction, dtype=float)
        ax.plot(*np.array([[0, 0, 0], n * extent]).T, color="tab:orange", lw=1.2, ls="--")
        label = f"direction {vector_text(n)} the ball is limited in"
        if case.exact:
            on = np.abs(case.points @ n - r) <= HULL_FACET_RTOL * max(1.0, extent)
            if np.count_nonzero(on) >= 3:
                _draw_face(ax, case.points[on], n)
                label += "\n(orange: the face it touches)"
        ax.plot([], [], color="tab:orange", lw=1.2, ls="--", label=label)
    for k, e in enumerate(np.eye(3)):
        for sign in ("+", "-"):
            name = f"{('roll', 'pitch', 'yaw')[k]}{sign}"
            tip = e * authority.axis_nm[name] * (1 if sign == "+" else -1)
            weak = name == weakest["name"]
            ax.plot(*np.array([[0, 0, 0], tip]).T, color="black", lw=0.8, alpha=0.6)
            ax.scatter(*tip, color="tab:red" if weak else "black", s=70 if weak else 14, zorder=12)
    ax.scatter(
        [], [], color="black", s=14, label="moment about each body axis alone (the others at zero)"
    )
    weak_label = f"weakest axis: {weakest['name']} {fmt(weakest['moment_nm'], 3)} N m"
    ax.scatter([], [], color="tab:red", s=70, label=weak_label)
    ax.scatter(0, 0, 0, color="black", marker="+", s=60)


def _draw_face(ax, face: np.ndarray, normal: np.ndarray) -> None:
    """One planar face (its vertices, any order) filled in orange."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    centre = face.mean(axis=0)
    a = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    order = np.argsort(np.arctan2((face - centre) @ b, (face - centre) @ a))
    ax.add_collection3d(
        Poly3DCollection([face[order]], facecolor="tab:orange", alpha=0.55, edgecolor="tab:orange")
    )


def _title(v: Vehicle, case: MomentSetPicture, weakest: dict) -> str:
    h, authority = case.hover, case.authority
    held = ", ".join(f"rotor {k} held at {fmt(u, 3)} N" for k, u in h["constant_set"].items())
    share = weakest["percent_of_intact"]
    of_intact = "" if share is None else f" ({fmt(share, 3)} % of intact)"
    ball_share = authority.moment_authority_pct
    ball_of_intact = "" if ball_share is None or not v.failed else f" ({fmt(ball_share, 3)} %)"
    return (
        f"{case_title(v)}: moments it can add while holding its weight [N m]\n"
        f"at the {h['source']}: thrust along body {vector_text(h['hover_direction'])}, "
        f"{h['tilt_deg']:.1f} deg from body z{'; ' + held if held else ''}\n"
        f"inscribed ball (moment authority) {fmt(authority.moment_authority_nm, 3)} N m"
        f"{ball_of_intact}; weakest axis {weakest['name']}: "
        f"{fmt(weakest['moment_nm'], 3)} N m{of_intact}"
    )
