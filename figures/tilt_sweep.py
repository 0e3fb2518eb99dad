"""The tilt sweep (``hoverkit plot --kind tilt-sweep``): the condition number of the moment
matrix with one rotor failed and its opposite off, against the tangential tilt beta for
several radial tilts alpha (Michieletto et al. Sec. V-B, Fig. 4), the vehicle's own design
point marked."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure

from hoverkit.feasibility.authority.moment_set import moment_condition_sweep, opposite_rotor
from hoverkit.model.vehicle import Vehicle
from hoverkit.number_format import fmt
from hoverkit.numerics.linalg import rank_decision

from .canvas import new_figure

#: Largest difference [deg] between a rotor's tilt and the swept pattern (``alpha_i =
#: (-1)^(i-1) alpha``, ``beta_i = beta``) for the vehicle to count as a member of the family.
DESIGN_MATCH_DEG = 0.05

#: The swept tangential tilts beta [deg]: 0 to 45 in steps of 0.25.
BETA_RANGE_DEG = (0.0, 45.0, 181)


@dataclass(frozen=True, kw_only=True)
class TiltSweep:
    """What the tilt sweep draws: rotor ``failed`` failed and ``off`` (its opposite) off, the
    condition number ``condition[i, j]`` at radial tilt ``alphas_deg[i]`` and tangential tilt
    ``betas[j]`` [rad] (``inf``: rank below 3), the vehicle's own :func:`design_point` and,
    when the vehicle is of the swept family at an alpha not swept, its own curve
    (``own_curve``, over ``betas``)."""

    failed: int
    off: int
    alphas_deg: list[float]
    betas: np.ndarray
    condition: np.ndarray
    design: dict
    own_curve: np.ndarray | None


def tilt_sweep(v: Vehicle, failed_id: int, alphas_deg: list[float]) -> TiltSweep:
    """The sweep of :func:`~hoverkit.feasibility.authority.moment_set.moment_condition_sweep`
    over :data:`BETA_RANGE_DEG` for ``alphas_deg``, and the vehicle's own point."""
    betas = np.radians(np.linspace(*BETA_RANGE_DEG))
    cond = moment_condition_sweep(v, failed_id, np.radians(alphas_deg), betas)
    off = opposite_rotor(v, failed_id)
    design = design_point(v, failed_id, off)
    alpha = design["alpha_deg"]
    swept = any(abs(alpha - a) <= DESIGN_MATCH_DEG for a in alphas_deg)
    own = None
    if design["of_the_family"] and not swept:
        own = moment_condition_sweep(v, failed_id, np.radians([alpha]), betas)[0]
    return TiltSweep(
        failed=failed_id,
        off=off,
        alphas_deg=alphas_deg,
        betas=betas,
        condition=cond,
        design=design,
        own_curve=own,
    )


def design_point(v: Vehicle, failed_id: int, off: int) -> dict:
    """The vehicle's own point of the tilt sweep: its first rotor's tilts ``alpha``, ``beta``
    [deg], whether every rotor follows the swept pattern with them, and the condition number
    of its own ``F2`` with ``failed_id`` and ``off`` removed (``None``: rank below 3)."""
    alpha = math.degrees(v.rotors[0].alpha) + 0.0  # + 0.0: no "-0"
    beta = math.degrees(v.rotors[0].beta) + 0.0
    member = all(
        abs(math.degrees(r.alpha) - alpha * (-1) ** k) <= DESIGN_MATCH_DEG
        and abs(math.degrees(r.beta) - beta) <= DESIGN_MATCH_DEG
        for k, r in enumerate(v.rotors)
    )
    decision = rank_decision(v.without({failed_id, off}).moment_matrix)
    s = decision.singular_values
    condition = float(s[0] / s[-1]) if decision.rank == 3 else None
    return {"alpha_deg": alpha, "beta_deg": beta, "of_the_family": member, "condition": condition}


def tilt_sweep_figure(v: Vehicle, sweep: TiltSweep) -> Figure:
    """One curve per swept alpha (log scale), the vehicle's design point marked."""
    fig = new_figure(8.0, 5.6)
    ax = fig.add_subplot(111)
    betas_deg = np.degrees(sweep.betas)
    for a, row in zip(sweep.alphas_deg, sweep.condition, strict=True):
        ax.semilogy(betas_deg, np.where(np.isfinite(row), row, np.nan), label=f"alpha = {a:g} deg")
    _mark_design_point(ax, sweep)
    ax.set_xlabel("tangential tilt beta of every rotor [deg]")
    ax.set_ylabel("condition number of the moment matrix F2 (log scale)")
    ax.set_title(
        f"{v.name}: rotor {sweep.failed} failed and rotor {sweep.off} (opposite) off\n"
        "lower = moments easier to produce; beta = 0 leaves F2 rank-deficient (infinite)",
        fontsize=10,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="radial tilt (alternating sign)", fontsize=8)
    return fig


def _mark_design_point(ax, sweep: TiltSweep) -> None:
    """A star at the vehicle's own (beta, condition number), with its alpha's curve dashed
    when the sweep does not hold it; a rank-deficient design is a line at its beta."""
    design = sweep.design
    alpha, beta, cond = design["alpha_deg"], design["beta_deg"], design["condition"]
    if sweep.own_curve is not None:
        row = sweep.own_curve
        ax.semilogy(
            np.degrees(sweep.betas),
            np.where(np.isfinite(row), row, np.nan),
            color="black",
            ls="--",
            lw=1.2,
            label=f"alpha = {alpha:.3g} deg (this vehicle)",
        )
    family = "" if design["of_the_family"] else " (its tilts are not of this pattern)"
    if cond is None:
        ax.axvline(beta, color="black", ls=":", lw=1.5, label=f"this vehicle: rank < 3{family}")
        return
    ax.semilogy(
        [beta],
        [cond],
        marker="*",
        ms=16,
        color="gold",
        mec="black",
        ls="none",
        zorder=10,
        label=f"this vehicle: alpha {alpha:.3g}, beta {beta:.3g} deg: {fmt(cond, 3)}{family}",
    )
