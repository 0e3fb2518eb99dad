"""Every numeric option and argument is checked by the one validation module
(``api/arguments.py``): a value outside its range exits 2 with one stderr line naming the
option, the value and the range (docs/design.md §7, §8), or, in the API, raises an
``OptionError`` saying the same -- never a builtin ``ValueError`` or a traceback."""

from __future__ import annotations

import math

import pytest
from cli_errors import assert_one_line_error

from hoverkit import OptionError, load_vehicle
from hoverkit.arguments import count, fraction, in_range
from hoverkit.feasibility.relaxed.attitude import lqr_weights
from hoverkit.feasibility.tiltable.force_set import tiltable_force_set
from hoverkit.sim import simulate
from hoverkit.sim.detector import DetectorOptions
from hoverkit.sim.disturbance import Disturbances
from hoverkit.sim.monte_carlo import MonteCarloOptions
from hoverkit.sim.scenario import check_rate
from hoverkit.study.min_thrust import min_thrust


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (("bench", "alloc", "--saturation", "0"), ("--saturation 0.0 must be in (0, 1)",)),
        (("bench", "alloc", "--saturation", "1"), ("--saturation 1.0 must be in (0, 1)",)),
        (("bench", "alloc", "--saturation", "nan"), ("--saturation nan must be in (0, 1)",)),
        (("bench", "alloc", "--seed", "-1"), ("--seed -1 must be an integer >= 0",)),
        (("bench", "alloc", "--count", "9"), ("--count 9 must be an integer >= 10",)),
        (("bench", "alloc", "--slow-count", "0"), ("--slow-count 0 must be an integer >= 1",)),
        (("bench", "alloc-c", "--saturation", "2"), ("--saturation 2.0 must be in (0, 1)",)),
        (("bench", "alloc-c", "--seed", "-3"), ("--seed -3 must be an integer >= 0",)),
        (("bench", "alloc-c", "--ring", "2"), ("--ring 2 must be an integer >= 3 and <= 32",)),
        (("bench", "alloc-c", "--ring", "33"), ("--ring 33 must be an integer >= 3 and <= 32",)),
        (("bench", "alloc-arm", "--saturation", "-0.5"), ("--saturation -0.5 must be in (0, 1)",)),
        (("bench", "alloc-arm", "--count", "5"), ("--count 5 must be an integer >= 10",)),
        (("bench", "best-hover", "--repeat", "0"), ("--repeat 0 must be >= 1 and <= 100000",)),
        (("bench", "best-hover", "--warmup", "-1"), ("--warmup -1 must be >= 0 and <= 100000",)),
        (("bench", "odl", "--repeat", "0"), ("--repeat 0 must be >= 1; e.g. --repeat 3",)),
        (("bench", "odl", "--directions", "3"), ("--directions 3 must be >= 4",)),
        (("bench", "sim", "--mc-runs", "0"), ("--mc-runs 0 must be >= 1",)),
        (("bench", "audit", "--samples", "0"), ("--samples 0 must be >= 1",)),
        (("bench", "audit", "--max-failures", "12"), ("--max-failures 12 must be >= 0 and <= 11",)),
        (
            ("simulate", "quadrotor-x", "--drag-area", "11"),
            ("--drag-area 11.0 must be >= 0 and <= 10 m^2",),
        ),
        (("simulate", "quadrotor-x", "--motor-tau", "2"), ("--motor-tau 2.0 must be >= 0",)),
        (
            ("simulate", "quadrotor-x", "--motor-rate-limit", "0"),
            ("--motor-rate-limit 0.0 must be finite and > 0 (rad/s^2)",),
        ),
        (
            ("simulate", "quadrotor-x", "--motor-rate-limit", "inf"),
            ("--motor-rate-limit inf must be finite and > 0",),
        ),
        (("simulate", "quadrotor-x", "--rate", "10"), ("--rate: rate_hz 10.0 must be >= 20",)),
        (("audit", "quadrotor-x", "--require-tolerance", "-2"), ("--require-tolerance -2",)),
        (("check", "quadrotor-x", "--marginal-below", "150"), ("--marginal-below 150.0",)),
    ],
)
def test_out_of_range_options_exit_2_with_one_line(cli, tmp_path, monkeypatch, argv, needles):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(*argv)
    prefix = f"hoverkit {argv[0]}"
    assert_one_line_error(code, out, err, prefix, *needles)
    assert list(tmp_path.iterdir()) == []  # nothing written half-way


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (("--step", "91"), "--step 91.0 must be >= 0.5 and <= 90 deg"),
        (("--step", "0.4"), "--step 0.4 must be >= 0.5 and <= 90 deg"),
        (("--thrust-rate", "0"), "--thrust-rate 0.0 must be finite and > 0 (N/s)"),
        (("--thrust-rate", "nan"), "--thrust-rate nan must be finite and > 0 (N/s)"),
    ],
)
def test_plot_lhi_step_and_thrust_rate(cli, tmp_path, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli(
        "plot", "tilted-hexarotor", "--kind", "lhi", "--thrust-rate", "200", *argv, "--out", "f.png"
    )
    assert_one_line_error(code, out, err, "hoverkit plot", needle)
    assert list(tmp_path.iterdir()) == []


QUAD = load_vehicle("quadrotor-x")


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: check_rate(True), "rate_hz True is not a number"),
        (lambda: check_rate("500"), "rate_hz '500' is not a number"),
        (lambda: check_rate(math.nan), "rate_hz nan must be a finite number >= 20"),
        (lambda: simulate(QUAD, {}, duration=math.inf), "duration inf must be a finite number"),
        (lambda: simulate(QUAD, {}, duration=0), "duration 0 must be > 0 and <= 600 s"),
        (lambda: lqr_weights(2, q_normal=-1.0), r"q_normal -1\.0 must be finite and >= 0"),
        (lambda: lqr_weights(2, r_input="1"), "r_input '1' is not a number"),
        (lambda: lqr_weights(2, q_rate=math.inf), "q_rate inf must be finite"),
        (
            lambda: tiltable_force_set(load_vehicle("dual-tilt-trirotor"), tol=0.0),
            r"tol 0\.0 must be finite and > 0 \(N\)",
        ),
        (
            lambda: tiltable_force_set(load_vehicle("dual-tilt-trirotor"), tol="x"),
            "tol 'x' is not a number",
        ),
        (lambda: DetectorOptions(threshold_fraction=0.0), "threshold_fraction 0.0 must be > 0"),
        (lambda: DetectorOptions(threshold_fraction=True), "threshold_fraction True is not a"),
        (lambda: DetectorOptions(confirm_samples=11), "confirm_samples 11 must be an integer"),
        (lambda: MonteCarloOptions(runs=0), "runs 0 must be an integer >= 1"),
        (lambda: MonteCarloOptions(wind_m_s=60.0), "wind_m_s 60.0 must be >= 0 and <= 50 m/s"),
        (lambda: Disturbances(drag_area_m2=11), "drag_area_m2 11 must be >= 0 and <= 10 m"),
        (lambda: min_thrust("quadrotor-x", tolerate=1, authority_pct=101.0), "--authority 101.0"),
        (lambda: min_thrust("quadrotor-x", tolerate=1, scan_points=1), "scan_points 1 must be"),
        (lambda: min_thrust("quadrotor-x", tolerate=1, tolerance=0.0), "tolerance 0.0 must be"),
    ],
)
def test_api_arguments_out_of_range_are_option_errors(call, match):
    with pytest.raises(OptionError, match=match):
        call()


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: in_range("--n", 3, 4, None), r"--n 3 must be >= 4$"),
        (lambda: in_range("--n", 3, 4, None, hint="e.g. 5"), r"--n 3 must be >= 4; e.g. 5$"),
        (lambda: in_range("--x", -1.5, 0.0, None, unit="s"), r"--x -1\.5 must be >= 0 s$"),
        (lambda: in_range("--x", math.inf, 0, None), "--x inf must be a finite number >= 0"),
        (lambda: in_range("--x", None, 0, 1), "--x None is not a number"),
        (lambda: count("--k", 2, low=3, fix="e.g. 4"), r"--k 2 must be an integer >= 3; e.g. 4$"),
        (lambda: fraction("--f", 1.0, open_ends=True), r"--f 1\.0 must be in \(0, 1\)"),
    ],
)
def test_the_helpers_say_name_value_range_and_fix(call, match):
    with pytest.raises(OptionError, match=match):
        call()


def test_in_range_passes_values_inside_unchanged():
    assert in_range("--n", 4, 4, None) == 4
    assert in_range("--x", 0.5, 0.0, 1.0, low_open=True) == 0.5
    assert in_range("--x", 1.0, 0.0, 1.0, low_open=True) == 1.0
    with pytest.raises(OptionError):
        in_range("--x", 0.0, 0.0, 1.0, low_open=True)
