"""The local hoverability index map (``hoverkit plot --kind lhi``): the LHI over hover
orientations (roll, pitch), as Hamandi et al. Fig. 4; grey where the vehicle cannot hover."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from hoverkit.feasibility.authority.lhi import LHIMap
from hoverkit.model.vehicle import Vehicle
from hoverkit.number_format import fmt
from hoverkit.numerics.tolerances import SOLVED_RTOL

from .canvas import new_figure
from .labels import case_title


def lhi_figure(v: Vehicle, m: LHIMap) -> tuple[Figure, bool]:
    """The map ``m`` of ``v`` (at least one orientation where it hovers) on a colour scale, or
    in one colour when the LHI is the same wherever it hovers (to ``SOLVED_RTOL`` of its
    largest value).  Returns the figure and whether the LHI was that constant."""
    fig = new_figure(8.0, 6.4)
    ax = fig.add_subplot(111)
    roll, pitch = np.degrees(m.roll), np.degrees(m.pitch)
    values = np.ma.masked_invalid(m.values)
    ax.set_facecolor("0.85")
    hovering = values.compressed()
    constant = bool(np.ptp(hovering) <= SOLVED_RTOL * float(np.abs(hovering).max()))
    if constant:
        _constant_lhi(ax, v, roll, pitch, values, float(hovering[0]))
    else:
        _graded_lhi(fig, ax, roll, pitch, values, m.extremes())
    ax.set_xlabel("roll phi (rotation about body x) [deg]")
    ax.set_ylabel("pitch theta (rotation about body y) [deg]")
    ax.set_xticks(np.arange(-180, 181, 45))
    ax.set_yticks(np.arange(-180, 181, 45))
    nan_note = " (grey: cannot hover there)" if values.count() < values.size else ""
    ax.set_title(
        f"{case_title(v)}: local hoverability index at each hover attitude{nan_note}\n"
        "higher = reacts faster to a moment demand (servo and thrust rate limits)",
        fontsize=10,
    )
    return fig, constant


def _constant_lhi(ax, v: Vehicle, roll, pitch, values, value: float) -> None:
    """One LHI wherever it hovers (fixed rotors: the reachable moment rates do not depend on
    the attitude): the hover region in one colour and the value in the legend, no scale."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    ax.pcolormesh(
        roll,
        pitch,
        np.ma.where(values.mask, values, 1.0),
        shading="nearest",
        cmap=ListedColormap(["#5ab4ac"]),
        vmin=0.0,
        vmax=2.0,
    )
    why = (
        "fixed rotors: the moment rates do not depend on the attitude"
        if not v.tiltable
        else ("the same at every attitude where it hovers")
    )
    handles = [Patch(facecolor="#5ab4ac", label=f"LHI = {fmt(value, 4)} N m/s wherever it hovers")]
    if values.count() < values.size:
        handles.append(Patch(facecolor="0.85", edgecolor="0.6", label="cannot hover there"))
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.12),
        ncol=2,
        fontsize=8.5,
        title=f"one value: {why}",
        title_fontsize=8.5,
        frameon=False,
    )


def _graded_lhi(fig, ax, roll, pitch, values, extremes: dict) -> None:
    """The LHI on a colour scale from its least to its largest value, with contours and the
    two extremes marked; their labels boxed and turned inwards so that they stay readable."""
    lo, hi = float(values.min()), float(values.max())
    mesh = ax.pcolormesh(roll, pitch, values, shading="nearest", cmap="viridis", vmin=lo, vmax=hi)
    if values.count() > 4:
        ax.contour(roll, pitch, values, levels=8, colors="white", linewidths=0.5, alpha=0.7)
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label("LHI: moment rate reachable in every direction [N m/s]")
    for name, marker, dy in (("min", "v", -1), ("max", "^", 1)):
        val, r, p = extremes[name]
        x, y = math.degrees(r), math.degrees(p)
        ax.plot(x, y, marker=marker, color="red", ms=9, mec="white")
        ax.annotate(
            f"{name} {fmt(val, 3)} at ({x:.0f}, {y:.0f}) deg",
            (x, y),
            textcoords="offset points",
            xytext=(-8 if x > 60 else 8, 10 * dy if abs(y) < 150 else -10 * np.sign(y)),
            ha="right" if x > 60 else "left",
            va="center",
            color="white",
            fontsize=8.5,
            fontweight="bold",
            bbox={"boxstyle": "round,pad=0.25", "facecolor": "black", "alpha": 0.6, "lw": 0},
        )
