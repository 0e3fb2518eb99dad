"""Usage errors, the ranges of the numeric options, and simulate's metrics for a falling vehicle.

Every usage error (argparse's too) is one stderr line ``hoverkit COMMAND: error: ...`` with exit
code 2; a value that looks like a negative number is a value, not an option; every numeric option
has a stated range and a value outside it names the option, the value and the fix.
"""

from __future__ import annotations

import json
import math

import pytest
from cli_errors import assert_one_line_error

from hoverkit.alloc import OptionError, load_vehicle
from hoverkit.arguments import in_range
from hoverkit.cli.options import INERTIA_RANGE_KG_M2, one_line
from hoverkit.sim import simulate
from hoverkit.sim.scenario import MAX_STEPS


# --- usage errors: one line -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "prefix", "needle"),
    [
        ((), "hoverkit", "usage: hoverkit"),
        (("nosuchcommand",), "hoverkit", "invalid choice"),
        (("show",), "hoverkit show", "VEHICLE"),
        (("show", "quadrotor-x", "--bogus"), "hoverkit show", "unrecognized arguments: --bogus"),
        (("show", "quadrotor-x", "extra"), "hoverkit show", "unrecognized arguments: extra"),
        (("allocate", "quadrotor-x"), "hoverkit allocate", "--wrench"),
        (
            ("allocate", "quadrotor-x", "--wrench", "hover", "--method", "x"),
            "hoverkit allocate",
            "",
        ),
        (("audit", "quadrotor-x", "--jobs", "two"), "hoverkit audit", "invalid int value"),
        (("audit", "quadrotor-x", "--csv", "--markdown"), "hoverkit audit", "not allowed"),
        (("relaxed", "hummingbird", "--starts"), "hoverkit relaxed", "expected one argument"),
        (("simulate", "quadrotor-x", "--duration", "x"), "hoverkit simulate", "invalid float"),
        (("plot", "omnicopter"), "hoverkit plot", "--out"),
        (("bench",), "hoverkit bench", "no command given"),
        (("bench", "nosuch"), "hoverkit bench", "invalid choice"),
        (("bench", "audit", "--bogus"), "hoverkit bench audit", "unrecognized arguments"),
        (("bench", "audit", "--samples", "x"), "hoverkit bench audit", "invalid int value"),
    ],
)
def test_usage_errors_are_one_line(cli, argv, prefix, needle):
    code, out, err = cli(*argv)
    assert_one_line_error(code, out, err, prefix, needle)
    assert f"see '{prefix} --help'" in err or "usage:" in err


def test_usage_error_escapes_control_characters(cli):
    code, out, err = cli("audit", "quadrotor-x", "--jobs", "1\n\x1b[31m2")
    assert_one_line_error(code, out, err, "hoverkit audit", "\\x1b")
    assert "\x1b" not in err


def test_one_line():
    assert one_line("a\nb\t c\x07") == "a b c\\x07"


@pytest.mark.parametrize("command", ["", "show", "audit", "simulate", "bench audit"])
def test_help_still_works(cli, command):
    code, out, err = cli(*command.split(), "--help")
    assert code == 0 and err == ""
    assert out.startswith("usage: hoverkit")


# --- negative numbers are values ------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (("show", "quadrotor-x", "--inertia", "-1,1,1"), "--inertia '-1,1,1': JXX -1.0 must be"),
        (("show", "quadrotor-x", "--mass", "-2"), "--mass -2.0 must be > 0"),
        (("show", "quadrotor-x", "--mass", "-inf"), "--mass -inf must be a finite number"),
        (
            ("allocate", "quadrotor-x", "--wrench", "hover", "--weights", "-1,1,1,1,1,1"),
            "--weights '-1,1,1,1,1,1': the fx weight -1.0 must be > 0",
        ),
        (
            ("allocate", "quadrotor-x", "--wrench", "hover", "--regularization", "-.5"),
            "--regularization -0.5 must be > 0",
        ),
        (("relaxed", "hummingbird", "--seed", "-1"), "--seed -1 must be >= 0"),
        (("simulate", "quadrotor-x", "--rate", "-500"), "--rate: rate_hz -500.0"),
    ],
)
def test_negative_values_reach_the_range_check(cli, argv, needle):
    code, out, err = cli(*argv)
    assert_one_line_error(code, out, err, f"hoverkit {argv[0]}", needle)


@pytest.mark.parametrize("wrench", ["0,0,-5,0,0,0", "-1,0,10,0,0,-0.1", "-.5,0,10,0,0,0"])
def test_negative_wrench_components_are_values(cli, wrench):
    code, out, err = cli("allocate", "tilted-hexarotor", "--wrench", wrench, "--json")
    assert code == 0, err
    record = json.loads(out)
    assert record["wanted"] == pytest.approx([float(v) for v in wrench.split(",")])


# --- numeric ranges -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (("show", "quadrotor-x", "--mass", "1e308"), ("--mass 1e+308", "<= 100000 kg")),
        (("show", "quadrotor-x", "--mass", "1e-6"), ("--mass 1e-06", ">= 0.0001")),
        (("show", "quadrotor-x", "--inertia", "1,1,3"), ("--inertia '1,1,3'", "JZZ 3.0 exceeds")),
        (
            ("show", "quadrotor-x", "--inertia", f"1,1,{INERTIA_RANGE_KG_M2[1] * 10:g}"),
            ("--inertia", f"<= {INERTIA_RANGE_KG_M2[1]:g} kg m^2"),
        ),
        (
            ("allocate", "quadrotor-x", "--wrench", "0,0,1e300,0,0,0"),
            ("--wrench '0,0,1e300,0,0,0': fz 1e+300", "+-1e+12"),
        ),
        (
            ("allocate", "quadrotor-x", "--wrench", "hover", "--weights", "1,1,1,1,1,1e9"),
            ("the mz weight 1000000000.0", "<= 1e+06"),
        ),
        (
            ("allocate", "quadrotor-x", "--wrench", "hover", "--regularization", "5"),
            ("--regularization 5.0 must be > 0 and <= 1",),
        ),
        (("relaxed", "hummingbird", "--starts", "1000000"), ("--starts 1000000", "<= 1000")),
        (("relaxed", "hummingbird", "--starts", "0"), ("--starts 0 must be >= 1",)),
        (
            ("relaxed", "hummingbird", "--seed", str(2**40)),
            ("--seed 1099511627776", "<= 4294967295"),
        ),
        (("audit", "quadrotor-x", "--jobs", "0"), ("--jobs 0 must be >= 1",)),
        (("audit", "quadrotor-x", "--max-failures", "-1"), ("--max-failures -1 must be >= 0",)),
        (("audit", "quadrotor-x", "--require-tolerance", "-1"), ("--require-tolerance -1",)),
        (("audit", "quadrotor-x", "--require-tolerance", "4"), ("give at most 3",)),
        (("simulate", "quadrotor-x", "--duration", "1e9"), ("--duration 1000000000.0", "<= 600 s")),
        (("simulate", "quadrotor-x", "--duration", "1e-9"), ("--duration 1e-09", "at least 10")),
        (("simulate", "quadrotor-x", "--duration", "0"), ("--duration 0.0 must be > 0",)),
        (("simulate", "quadrotor-x", "--duration", "inf"), ("--duration inf must be a finite",)),
        (
            ("simulate", "quadrotor-x", "--duration", "600", "--rate", "1e5"),
            ("60000000 control steps", f"more than {MAX_STEPS}", "--duration <= 3 s"),
        ),
        (("simulate", "quadrotor-x", "--rate", "1e6"), ("--rate: rate_hz 1000000.0",)),
        (("simulate", "quadrotor-x", "--seed", "-1"), ("--seed -1 must be >= 0",)),
        (("simulate", "quadrotor-x", "--detection-delay", "1e9"), ("--detection-delay", "<= 10 s")),
        (("simulate", "quadrotor-x", "--fail", "1@20"), ("--fail '1@20'", "[0, 20.0)")),
    ],
)
def test_numeric_options_out_of_range(cli, argv, needles):
    code, out, err = cli(*argv)
    assert_one_line_error(code, out, err, f"hoverkit {argv[0]}", *needles)


def test_jobs_above_the_cores_are_capped_with_a_note(cli):
    code, out, err = cli("audit", "quadrotor-x", "--jobs", "1000", "--no-force-sets", "--json")
    assert code == 0
    json.loads(out)
    lines = [line for line in err.splitlines() if "elapsed" not in line]  # progress, when due
    assert len(lines) == 1 and lines[0].startswith(
        "hoverkit audit: note: --jobs 1000 capped at the"
    )


def test_in_range_wording():
    assert in_range("--x", 3, 1, 5) == 3 and isinstance(in_range("--x", 3, 1, 5), int)
    with pytest.raises(OptionError, match=r"--x 0.5 must be > 0.5 and <= 2 s; e.g. 1"):
        in_range("--x", 0.5, 0.5, 2.0, unit="s", low_open=True, hint="e.g. 1")
    with pytest.raises(OptionError, match="--x nan must be a finite number >= 0"):
        in_range("--x", math.nan, 0.0, 1.0)
    with pytest.raises(OptionError, match="--x '2' is not a number: it must be a finite number"):
        in_range("--x", "2", 0.0, 5.0)
    with pytest.raises(OptionError, match="--x True is not a number"):
        in_range("--x", True, 0, 5)


def test_simulate_api_limits():
    v = load_vehicle("quadrotor-x")
    for kwargs, match in [
        ({"duration": 1e9}, "<= 600 s"),
        ({"duration": 1e-9}, "at least 10"),
        ({"duration": True}, "finite number"),
        ({"seed": 2**33}, "<= 4294967295"),
        ({"rate_hz": 1e6}, r"\[20, 1e5\]"),
    ]:
        with pytest.raises(OptionError, match=match):
            simulate(v, {}, **kwargs)


# --- simulate: a vehicle that cannot hold its weight ----------------------------------------------
def test_a_falling_vehicle_is_reported_lost(cli):
    """32 N of thrust for 98 N of weight: it falls 3.3 m in 1 s."""
    code, out, err = cli("simulate", "quadrotor-x", "--mass", "10", "--duration", "1", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["status"] == "diverged" and r["recovered"] is False
    assert r["return_completed"] is False
    assert r["altitude_loss_m"] == pytest.approx(3.3, abs=0.2)
    assert r["final_position_error_m"] == pytest.approx(r["altitude_loss_m"], rel=0.1)
    assert r["note"].startswith("falling: ")
    assert r["hover"]["source"] == "least_squares"
    code, out, _ = cli("simulate", "quadrotor-x", "--mass", "10", "--duration", "1")
    assert "verdict: LOST (diverged) -- falling: " in out


def test_a_vehicle_that_flies_off_has_its_altitude_loss():
    r = simulate(load_vehicle("quadrotor-x", mass=10.0), {}, duration=5.0)
    assert r.status == "diverged" and not r.return_completed
    assert r.altitude_loss_m == pytest.approx(10.0, abs=0.05)  # 10 m up, down to the ground
    assert r.note.startswith("hit the ground (z = 0)") and r.ground_contact_s < 5.0
    # falling from rest, 10 m: the impact speed of a constant net acceleration a = 2 h / t^2
    a = 2 * 10.0 / r.ground_contact_s**2
    assert r.impact_vertical_speed_m_s == pytest.approx(a * r.ground_contact_s, rel=0.05)


def test_a_falling_vehicle_after_a_failure():
    """A quadrotor that loses a rotor has no static hover: lost, not "return completed"."""
    r = simulate(load_vehicle("quadrotor-x"), {1: 0.5}, duration=2.0)
    assert not r.recovered and not r.return_completed
    assert r.altitude_loss_m > 0.1


def test_a_hovering_vehicle_without_failures_is_unchanged():
    r = simulate(load_vehicle("quadrotor-x"), {}, duration=2.0)
    assert r.status == "recovered" and r.return_completed
    assert 0 <= r.altitude_loss_m < 0.05
    assert r.yaw["max_abs_after_failure"] >= 0
