"""An independent reference for static hover: every constant set of every size, each margin from
the brute-force vertex enumeration of :mod:`hoverkit.feasibility.static.hover_polytope` (every basic
solution, numpy) and the low-thrust SOCP; no pruning, no compiled walk."""

from __future__ import annotations

import itertools
import math

from hoverkit.alloc import Vehicle
from hoverkit.feasibility.static.hover_polytope import (
    build_hover_problem,
    enumerate_vertices,
    largest_margin_with_low_thrust,
    largest_margin_with_thrust,
)
from hoverkit.feasibility.static.verdict import _controlled_conditions, strict_margin


def reference_margin(vehicle: Vehicle, constant: tuple[int, ...]) -> float:
    """The max margin [N] of ``vehicle`` with rotors ``constant`` held in ``U``."""
    p = build_hover_problem(vehicle, constant)
    t_high, _ = largest_margin_with_thrust(enumerate_vertices(p), p.weight)
    if not math.isfinite(t_high):
        return -math.inf
    t_low, u = largest_margin_with_low_thrust(p)
    return -math.inf if u is None else min(t_high, t_low)


def reference_static_hover(vehicle: Vehicle) -> tuple[tuple[int, ...], float] | None:
    """``(C, margin)`` of the smallest constant set admitting a strict hover (then the largest
    margin, ties lowest ids), or ``None`` when no constant set of any size does."""
    for size in range(0, vehicle.n - 3):
        found = []
        for constant in itertools.combinations(vehicle.ids, size):
            if _controlled_conditions(vehicle, constant):
                continue
            m = reference_margin(vehicle, constant)
            if m > strict_margin(vehicle, constant):
                found.append((m, constant))
        if found:
            best = max(m for m, _ in found)
            ties = [c for m, c in found if m >= best - 1e-9 * max(1.0, abs(best))]
            return min(ties), best
    return None


def pinned_rotor_vehicle(rng, index: int) -> Vehicle:
    """7-8 rotors: four lifting ones around a ring (tilts up to 30 deg, alternating spins) and
    3-4 pointing down, all with wide hover margins (25-40 % of the range at each end): a hover
    holds the downward rotors constant (at 0 N), so it often needs ``|C| = 3`` or ``4``."""
    import numpy as np

    from hoverkit.alloc import Rotor, tilted_axis

    n = int(rng.integers(7, 9))
    umax = rng.uniform(4.0, 10.0)
    margin = rng.uniform(0.25, 0.4)
    rotors = []
    for k in range(n):
        lifting = k < 4
        gamma = 2 * math.pi * k / 4 + rng.uniform(-0.3, 0.3) if lifting else rng.uniform(0, 6.3)
        radius = rng.uniform(0.15, 0.5)
        position = (radius * math.cos(gamma), radius * math.sin(gamma), rng.uniform(-0.05, 0.05))
        if lifting:
            axis = np.asarray(tilted_axis(gamma, *np.radians(rng.uniform(-30, 30, size=2))))
        else:
            axis = -np.asarray(tilted_axis(gamma, *np.radians(rng.uniform(-50, 50, size=2))))
        spin = (1 if k % 2 else -1) if lifting else int(rng.choice([-1, 1]))
        rotors.append(
            Rotor(
                id=k + 1,
                position=position,
                axis=tuple(axis),
                spin=spin,
                drag_to_thrust=rng.uniform(0.01, 0.03),
                thrust=(0.0, umax),
                hover=(margin * umax, umax - margin * umax),
            )
        )
    mass = 4 * umax / (rng.uniform(1.7, 2.5) * 9.81)
    return Vehicle(
        name=f"pinned-{index}", mass=mass, inertia=np.diag([0.02, 0.02, 0.04]), rotors=tuple(rotors)
    )
