"""Wind, Dryden turbulence, gusts, body drag, model mismatch, motor limits and partial losses:
each against a known answer (the spectra of MIL-F-8785C, a hover's steady offset in a PD loop,
the moment about a shifted centre of mass)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hoverkit.alloc import OptionError, load_vehicle
from hoverkit.cli.main import main
from hoverkit.sim import NonIdealities, simulate
from hoverkit.sim.disturbance import (
    AIR_DENSITY_KG_M3,
    Disturbances,
    Gust,
    ModelMismatch,
    PlantErrors,
    dryden_psd,
    dryden_scales,
    dryden_series,
)

TILTED = load_vehicle("tilted-hexarotor")
QUIET = NonIdealities.ideal()


def test_dryden_scales_of_mil_f_8785c_at_10_m():
    h_ft = 10.0 / 0.3048
    base = 0.177 + 0.000823 * h_ft
    sigma, length = dryden_scales(10.0, 15 * 1852 / 3600)  # light: W20 = 15 kt
    assert sigma[2] == pytest.approx(0.1 * 15 * 1852 / 3600)
    assert sigma[0] == sigma[1] == pytest.approx(sigma[2] / base**0.4)
    assert length[2] == pytest.approx(10.0)
    assert length[0] == pytest.approx(h_ft / base**1.2 * 0.3048)  # 67.5 m
    assert dryden_scales(0.5, 1.0)[1][2] == pytest.approx(10 * 0.3048)  # clamped to 10 ft


def test_dryden_series_has_the_stated_variance_and_spectra():
    """Variance sigma^2 and the one-sided spectra of MIL-F-8785C (Welch estimate, in bands)."""
    from scipy.signal import welch

    dt, steps, speed = 0.05, 120_000, 5.0
    sigma = np.array([1.5, 1.5, 0.8])
    length = np.array([20.0, 20.0, 10.0])
    rng = np.random.default_rng(7)
    uvw = dryden_series(steps, dt, sigma, length, speed, rng)
    assert np.std(uvw[:, 2]) == pytest.approx(0.8, rel=0.08)
    assert np.std(uvw[:, 0]) == pytest.approx(1.5, rel=0.1)  # 4 s correlation time
    for j, axis in ((0, "u"), (2, "w")):
        f, pxx = welch(uvw[:, j], fs=1 / dt, nperseg=8192)
        for lo, hi in ((0.05, 0.3), (0.3, 2.0)):  # well below the 10 Hz Nyquist frequency
            band = (f >= lo) & (f < hi)
            expected = 2 * np.pi * dryden_psd(2 * np.pi * f[band], sigma[j], length[j], speed, axis)
            assert np.mean(pxx[band]) == pytest.approx(np.mean(expected), rel=0.1), (axis, lo)
    again = dryden_series(1000, dt, sigma, length, speed, np.random.default_rng(7))
    assert np.array_equal(again, uvw[:1000])  # deterministic given the seed


def test_a_one_cosine_gust():
    g = Gust(speed_m_s=4.0, start_s=1.0, duration_s=0.5)
    t = np.linspace(0, 3, 30001)
    v = g.profile(t)
    assert v.max() == pytest.approx(4.0) and t[np.argmax(v)] == pytest.approx(1.25)
    assert np.all(v[(t < 1.0) | (t > 1.5)] == 0.0)
    assert np.trapezoid(v, t) == pytest.approx(4.0 * 0.5 / 2, rel=1e-4)
    air = Disturbances(wind_m_s=(0, 3, 0), gusts=(g,)).air_velocity(1500, 0.002, 10.0, 0)
    assert air[625] == pytest.approx([0.0, 7.0, 0.0])  # along the mean wind


def test_steady_wind_gives_the_pd_loops_offset_and_tilt():
    """In 5 m/s wind at rest the drag 1/2 rho C_D A V^2 is held by K_p e = m w_p^2 e (eq. 6 has
    no integral term): 0.0957 m downwind for C_D A = 0.05 m^2, tilted by atan(F / m g)."""
    area = 0.05
    wind = Disturbances(wind_m_s=(5.0, 0.0, 0.0), drag_area_m2=area)
    r = simulate(TILTED, {}, duration=8.0, nonideal=QUIET, disturbances=wind)
    force = 0.5 * AIR_DENSITY_KG_M3 * area * 25.0
    offset = r.series.position[-1] - r.reference_position
    assert offset[0] == pytest.approx(force / (2.0 * 4.0), rel=0.02)
    assert abs(offset[1]) < 1e-3 and abs(r.series.velocity[-1]).max() < 1e-3
    calm = simulate(TILTED, {}, duration=8.0, nonideal=QUIET)
    assert np.abs(calm.series.position[-1] - calm.reference_position).max() < 1e-6


def test_a_heavier_plant_sags_by_its_extra_weight_over_k_p():
    mismatch = Disturbances(mismatch=ModelMismatch(mass=0.1))
    r = simulate(TILTED, {}, duration=8.0, nonideal=QUIET, disturbances=mismatch, seed=3)
    s = r.plant_errors.mass_scale
    assert s != 1.0 and 0.9 <= s <= 1.1
    sag = r.series.position[-1, 2] - r.reference_position[2]
    assert sag == pytest.approx(-(s - 1) * TILTED.mass * TILTED.gravity / 8.0, rel=0.02)
    again = simulate(TILTED, {}, duration=0.1, disturbances=mismatch, seed=3)
    assert again.plant_errors == r.plant_errors  # drawn from the seed


def test_plant_errors_move_the_moments_to_the_true_centre_of_mass():
    c = np.array([0.01, -0.02, 0.005])
    errors = PlantErrors(
        com_offset_m=tuple(c), thrust_scale=(1.0,) * 6, drag_scale=(1.0, 1.0, 2.0, 1, 1, 1)
    )
    true = errors.plant_arrays(TILTED)
    u = np.linspace(1.0, 6.0, 6)
    F1 = np.asarray(TILTED.force_matrix)
    expected = np.zeros(3)
    for i, rotor in enumerate(TILTED.rotors):  # brute force, rotor by rotor
        f = F1[:, i] * u[i]
        drag = rotor.spin * rotor.drag_to_thrust * (2.0 if i == 2 else 1.0) * f
        expected += np.cross(np.asarray(rotor.position) - c, f) + drag
    assert true["moment_matrix"] @ u == pytest.approx(expected, abs=1e-12)
    assert true["force_matrix"] @ u == pytest.approx(F1 @ u)


def test_the_motor_rate_limit_and_a_partial_loss():
    """Speeds change no faster than the limit; a rotor that keeps 40 % of its thrust makes at most
    that until the controller switches it off."""
    limited = dataclasses.replace(QUIET, motor_time_constant_s=0.005, motor_rate_limit_rad_s2=3e3)
    r = simulate(TILTED, {3: 0.5}, duration=1.0, nonideal=limited, partial={3: 0.4}, seed=1).series
    w = r.speed_hz * 2 * np.pi
    assert np.abs(np.diff(w, axis=0)).max() <= 3e3 * 0.002 * (1 + 1e-9)
    assert np.abs(np.diff(w, axis=0)).max() >= 3e3 * 0.002 * 0.99  # the limit is reached
    k = TILTED.ids.index(3)
    between = (r.t > 0.5) & (r.t < 0.51)
    assert np.all(r.thrust[between, k] <= 0.4 * TILTED.upper[k] * (1 + 1e-9))
    assert np.all(r.thrust[between, k] > 0) and np.all(r.thrust[r.t > 0.7, k] < 1e-6)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--wind", "fast"], "--wind 'fast': the speed is not a number"),
        (["--wind", "80"], "--wind '80': the speed must be in [0, 50] m/s"),
        (["--gust", "4"], "--gust '4' is not SPEED@T[:DUR]"),
        (["--mismatch", "weight=0.1"], "--mismatch 'weight=0.1' is not KEY=X"),
        (["--mismatch", "mass=2"], "--mismatch: mismatch mass 2.0 must be in [0, 0.9]"),
        (["--failed", "3@1:1.5"], "the thrust left must be a fraction in [0, 1)"),
        (["--motor-tau", "-1"], "--motor-tau -1.0 must be >= 0 and <= 1 s"),
    ],
)
def test_bad_disturbance_options_are_one_line(argv, message, capsys):
    code = main(["simulate", "tilted-hexarotor", "--duration", "1", *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_gust_options_validate():
    with pytest.raises(OptionError, match="duration_s 0.0 must be finite and > 0"):
        Gust(speed_m_s=1.0, start_s=0.0, duration_s=0.0)
    with pytest.raises(OptionError, match="turbulence 'gale' is unknown"):
        Disturbances(turbulence="gale")
    assert math.isclose(Disturbances(wind_m_s=(3, 4, 0)).turbulence_speed_m_s(), 5.0)
