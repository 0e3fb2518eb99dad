"""The direction search, and the cross-check of the exact max-margin hover against it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoverkit.alloc import Rotor, Vehicle, load_vehicle, tilted_axis
from hoverkit.feasibility.direction_search import (
    DirectionalMarginLP,
    fibonacci_sphere,
    force_subspace,
    search_directions,
)
from hoverkit.feasibility.hover_polytope import build_hover_problem, max_margin_hover


def test_fibonacci_sphere_is_unit_and_spread():
    d = fibonacci_sphere(200)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0)
    assert np.abs(d.mean(axis=0)).max() < 0.01


@pytest.mark.parametrize(
    ("name", "failed", "dim"),
    [
        ("hummingbird", (), 1),
        ("collinear-hexarotor", (3,), 1),
        ("tilted-hexarotor", (3,), 2),
        ("omnicopter", (), 3),
    ],
)
def test_force_subspace_dimension(name, failed, dim):
    p = build_hover_problem(load_vehicle(name).without(failed))
    assert force_subspace(p).shape == (3, dim)


def test_directional_lp_along_body_z_for_a_quadrotor():
    v = load_vehicle("hummingbird")
    lp = DirectionalMarginLP(build_hover_problem(v))
    t, u = lp.margin(np.array([0.0, 0.0, 1.0]))
    assert t == pytest.approx(v.weight / 4 - 0.2) and np.allclose(u, v.weight / 4)
    assert lp.margin(np.array([1.0, 0.0, 0.0]))[0] == -math.inf


def random_vehicle(rng: np.random.Generator, index: int) -> Vehicle:
    """4-8 rotors at random places with random tilts, spins, drag ratios, bounds (20 % of the
    vehicles reversible) and a mass giving a thrust-to-weight between 0.8 and 4."""
    n = int(rng.integers(4, 9))
    umax = rng.uniform(4.0, 10.0)
    reversible = rng.uniform() < 0.2
    margin = rng.uniform(0.0, 0.1)
    lo = -umax if reversible else 0.0
    rotors = []
    for k in range(n):
        gamma = rng.uniform(0, 2 * math.pi)
        radius = rng.uniform(0.15, 0.5)
        position = (radius * math.cos(gamma), radius * math.sin(gamma), rng.uniform(-0.05, 0.05))
        axis = tilted_axis(gamma, *np.radians(rng.uniform(-40, 40, size=2)))
        width = umax - lo
        rotors.append(
            Rotor(
                id=k + 1,
                position=position,
                axis=tuple(axis),
                spin=int(rng.choice([-1, 1])),
                drag_to_thrust=rng.uniform(0.01, 0.03),
                thrust=(lo, umax),
                hover=(lo + margin * width, umax - margin * width),
                reversible=reversible,
            )
        )
    twr = rng.uniform(0.8, 4.0)
    mass = n * umax / (twr * 9.81)
    return Vehicle(
        name=f"random-{index}", mass=mass, inertia=np.diag([0.02, 0.02, 0.04]), rotors=tuple(rotors)
    )


def cross_check(count: int, seed: int) -> list[str]:
    """Margins of the vertex method against the direction search; returns the disagreements."""
    rng = np.random.default_rng(seed)
    disagreements = []
    verdicts = {True: 0, False: 0}
    for k in range(count):
        v = random_vehicle(rng, k)
        for constant in ((), (v.ids[0],)) if v.n >= 5 and k % 5 == 0 else ((),):
            p = build_hover_problem(v, constant)
            exact = max_margin_hover(p).margin
            search = search_directions(p, samples=300, seed=k).margin
            scale = max(1.0, abs(exact)) if np.isfinite(exact) else 1.0
            same = (exact == search == -math.inf) or abs(exact - search) <= 1e-5 * scale
            if np.isfinite(exact):
                verdicts[exact >= 0] += 1
            if not same or search > exact + 1e-6 * scale or (exact >= 0) != (search >= 0):
                disagreements.append(f"vehicle {k} C={constant}: exact {exact}, search {search}")
    assert verdicts[True] > 0 and verdicts[False] > 0  # the sample has both verdicts
    return disagreements


def test_cross_check_on_random_vehicles_quick():
    assert cross_check(12, seed=1) == []


@pytest.mark.slow
def test_cross_check_on_500_random_vehicles():
    """Every verdict and margin of the exact method agrees with the direction search on 500
    seeded random vehicles: the same verdict, margins within 1e-5 N (relative above 1 N; the
    search's local refinement converges to about 1e-6), and the search never above the exact
    value by more than 1e-6 N (that would mean a missed vertex).  Every fifth vehicle is also
    checked with rotor 1 held constant.
    About 3 minutes on two cores."""
    assert cross_check(500, seed=2026) == []
