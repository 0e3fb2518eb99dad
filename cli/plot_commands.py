"""``hoverkit plot VEHICLE --out FILE``: force set and ODL sphere, LHI map, tilt sweep, moment
set at hover, rotor layout; PNG, SVG or PDF by the extension of ``FILE``.  The options are
checked and the analysis run here; each kind is drawn by its module of :mod:`hoverkit.figures`
(``force_set``, ``lhi``, ``tilt_sweep``, ``moments``, ``layout``).

Kinds:

* ``force-set`` (default): the zero-moment force set in the body frame, its inscribed sphere
  (radius ODL), the hover force ``m g`` along the hover direction and the hover point;
* ``lhi``: the local hoverability index over hover orientations (roll, pitch), as Hamandi et al.
  Fig. 4;
* ``tilt-sweep``: the condition number of the moment matrix with one rotor failed and its
  opposite off, against the tangential tilt beta for several radial tilts alpha (Michieletto et
  al. Fig. 4), the vehicle's own design point marked;
* ``moments``: the attainable moment set at the case's hover (Hamandi et al. eq. 13 with the
  weight held along the hover direction, as :mod:`~.feasibility.authority.moment_set`), the
  intact vehicle's set overlaid, the inscribed ball (the moment margin) and the weakest axis;
* ``layout``: a top view of the rotors: ids, spin, tilt directions, failed rotors crossed out.
"""

from __future__ import annotations

import argparse

import numpy as np

from hoverkit.arguments import in_range, positive_finite
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.force_commands import case_hover, summary_at_hover
from hoverkit.errors import OptionError
from hoverkit.model.vehicle import Vehicle
from hoverkit.numerics.tolerances import GRID_END_TOL

from .options import (
    parse_floats,
    parse_ids,
    vehicle_from_args,
)
from .render import (
    check_plot_path,
    plot_format,
    print_json,
    quiet_command,
    report_written,
    write_atomically,
)


def _write_figure(fig, path: str) -> None:
    """Write a figure to ``path`` whole, as PNG, SVG or PDF by its extension (see
    :func:`.render.plot_format` and :func:`.render.write_atomically`)."""
    from hoverkit.figures.canvas import figure_bytes

    check_plot_path(path, "--out")
    write_atomically(path, figure_bytes(fig, plot_format(path)), "--out")


def plot_force_set(v: Vehicle, path: str, summary) -> dict:
    """Draw the zero-moment force set, its ODL sphere and the hover force of ``summary`` (a
    :class:`~hoverkit.feasibility.authority.classes.ForceSetSummary` at the case's hover, as
    ``odl`` computes it) (:func:`hoverkit.figures.force_set.force_set_figure`); return the
    numbers."""
    from hoverkit.figures.force_set import force_set_figure, force_set_points

    fig, drawn = force_set_figure(v, force_set_points(v), summary)
    _write_figure(fig, path)
    return {
        "kind": "force-set",
        "out": path,
        "odl_n": summary.odl_n,
        "weight_n": v.weight,
        "class": summary.hover_class.hover_class,
        "hover_direction": summary.hover_direction.tolist(),
        "drawn": drawn,
    }


def plot_lhi(v: Vehicle, path: str, step_deg: float, thrust_rate: float | None = None) -> dict:
    """Draw the LHI over (roll, pitch) (:func:`hoverkit.figures.lhi.lhi_figure`); return the
    extremes.  ``thrust_rate`` [N/s] replaces every rotor's rate limit (the LHI's input rates,
    Hamandi et al. Def. 7)."""
    from hoverkit.feasibility.authority.lhi import lhi_map
    from hoverkit.figures.labels import case_title
    from hoverkit.figures.lhi import lhi_figure

    in_range("--step", step_deg, 0.5, 90.0, unit="deg", hint="e.g. --step 5")
    if thrust_rate is not None:
        positive_finite("--thrust-rate", thrust_rate, unit="N/s", fix="e.g. --thrust-rate 200")
    missing = [r.id for r in v.rotors if r.thrust_rate is None]
    if thrust_rate is None and missing:
        raise OptionError(
            f"--kind lhi needs each rotor's thrust rate limit (N/s) and {case_title(v)} has none "
            f"for rotor(s) {','.join(map(str, missing))}; add thrust_rate = 200.0 (N/s) under "
            "[rotor_defaults] in the vehicle file, or give --thrust-rate 200"
        )
    grid = np.radians(np.arange(-180.0, 180.0 + GRID_END_TOL, step_deg))
    m = lhi_map(v, roll=grid, pitch=grid, thrust_rate=thrust_rate)
    if not np.isfinite(m.values).any():
        raise OptionError(
            f"{case_title(v)} cannot hover at any orientation of the grid; no LHI map"
        )
    fig, constant = lhi_figure(v, m)
    _write_figure(fig, path)
    return {
        "kind": "lhi",
        "out": path,
        **{k: m.to_dict()[k] for k in ("min", "max")},
        "constant": constant,
    }


def plot_tilt_sweep(v: Vehicle, failed_id: int, alphas_deg: list[float], path: str) -> dict:
    """Draw the condition number of F2 (rotor ``failed_id`` failed, its opposite off) vs beta
    (:func:`hoverkit.figures.tilt_sweep.tilt_sweep_figure`); return the numbers."""
    from hoverkit.figures.tilt_sweep import tilt_sweep, tilt_sweep_figure

    sweep = tilt_sweep(v, failed_id, alphas_deg)
    _write_figure(tilt_sweep_figure(v, sweep), path)
    cond = sweep.condition
    finite = np.isfinite(cond)
    return {
        "kind": "tilt-sweep",
        "out": path,
        "failed": failed_id,
        "off": sweep.off,
        "alphas_deg": alphas_deg,
        "condition_at_45deg": [float(c) if np.isfinite(c) else None for c in cond[:, -1]],
        "rank_deficient_at_beta0": bool(not finite[:, 0].any()),
        "design": sweep.design,
    }


def plot_moments(v: Vehicle, intact: Vehicle, path: str) -> dict:
    """Draw the moment set at the case's hover, the intact vehicle's set (at its own hover),
    the inscribed ball and the weakest axis (:func:`hoverkit.figures.moments.moments_figure`);
    return the numbers."""
    from hoverkit.figures.moments import moment_set_picture, moments_figure, weakest_axis

    base = moment_set_picture(intact) if v.failed else None
    case = moment_set_picture(v, base)
    fig, drawn = moments_figure(v, case, base)
    _write_figure(fig, path)
    return {
        "kind": "moments",
        "out": path,
        "hover": case.hover,
        "authority": case.authority.to_dict(),
        "weakest_axis": weakest_axis(case.authority),
        "exact": case.exact,
        "points": len(case.points),
        "drawn": drawn,
        "intact": None if base is None else {"hover": base.hover, **base.authority.to_dict()},
    }


@quiet_command("plot")
def run_plot(args: argparse.Namespace) -> int:
    check_plot_path(args.out, "--out")  # before any work: a plot name, not a device or link
    if args.kind == "tilt-sweep":
        v = vehicle_from_args(args, apply_failed=False)
        ids = parse_ids(args.failed) if args.failed else [v.ids[0]]
        if len(ids) != 1:
            raise OptionError("--kind tilt-sweep takes one failed rotor, e.g. --failed 3")
        v.index(ids[0])
        if v.n < 5:
            raise OptionError(f"--kind tilt-sweep needs at least 5 rotors ({v.name} has {v.n})")
        alphas = parse_floats(args.alphas, len(args.alphas.split(",")), "--alphas")
        info = plot_tilt_sweep(v, ids[0], alphas, args.out)
    elif args.kind in ("moments", "layout"):
        intact = vehicle_from_args(args, apply_failed=False)
        v = intact.without(parse_ids(args.failed)) if args.failed else intact
        if args.kind == "moments":
            info = plot_moments(v, intact, args.out)
        else:
            from hoverkit.figures.layout import layout_figure

            fig, rotors = layout_figure(intact, v.failed)
            _write_figure(fig, args.out)
            info = {"kind": "layout", "out": args.out, "rotors": rotors}
    else:
        v = vehicle_from_args(args)
        if args.kind == "force-set":
            case, source = case_hover(args, v)
            info = plot_force_set(v, args.out, summary_at_hover(v, case, source, lhi=False))
            info["hover_source"] = source
        else:
            info = plot_lhi(v, args.out, args.step, args.thrust_rate)
    if args.json:
        print_json({"vehicle": v.name, "failed": sorted(v.failed), **info})
    else:
        report_written(args.out)
    return EXIT_OK
