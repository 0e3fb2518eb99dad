"""``hoverkit relaxed``: JSON contract, readable report, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hoverkit.cli.main import build_parser, main

DATA = Path(__file__).parent / "data" / "relaxed"

REQUIRED_KEYS = {
    "feasible",
    "speeds_rad_s",
    "thrust_n",
    "omega_body",
    "power_w",
    "radius_m",
    "stabilizable",
    "controllable",
    "lqr_gain",
    "eigenvalues",
    "reason",
    "status",
    "vehicle",
    "failed",
}


def run_json(capsys, *argv):
    code = main(["relaxed", *argv, "--json"])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_relaxed_is_registered():
    parser = build_parser()
    args = parser.parse_args(["relaxed", "hummingbird"])
    assert args.run.__name__ == "run_relaxed"


def test_json_single_failure(capsys):
    code, data = run_json(capsys, "hummingbird", "--failed", "4")
    assert code == 0
    assert REQUIRED_KEYS <= set(data)
    assert data["feasible"] is True and data["status"] == "feasible" and data["reason"] is None
    assert set(data["speeds_rad_s"]) == {"1", "2", "3"} == set(data["thrust_n"])
    assert data["speeds_rad_s"]["1"] == pytest.approx(585, rel=0.01)
    assert len(data["omega_body"]) == 3 and data["omega_body"][2] == pytest.approx(19.5, rel=0.01)
    assert data["power_w"] == pytest.approx(46.8, rel=0.01)
    assert data["radius_m"] == pytest.approx(0.0055, abs=5e-4)
    assert data["stabilizable"] is True and data["controllable"] is True
    assert len(data["lqr_gain"]) == 2 and len(data["lqr_gain"][0]) == 5
    assert data["lqr_inputs"] == [1, 2] and data["lqr_balancing_rotor"] == 3
    assert len(data["eigenvalues"]) == 5 and all(re < 0 for re, _ in data["eigenvalues"])
    assert data["failed"] == [4] and data["uncontrollable_modes"] == []


def test_json_two_opposing_names_the_uncontrollable_mode(capsys):
    code, data = run_json(capsys, "hummingbird", "--failed", "2,4")
    assert code == 0 and data["controllable"] is False and data["stabilizable"] is True
    (mode,) = data["uncontrollable_modes"]
    assert mode["states"] == ["alpha3"] and mode["stable"] is True


def test_json_infeasible_gives_reason_and_needed_thrust(capsys):
    code, data = run_json(capsys, "hummingbird", "--failed", "3,4")
    assert code == 0
    assert data["feasible"] is False and data["status"] == "infeasible"
    assert "3.8 N" in data["reason"]
    assert data["speeds_rad_s"] is None and data["lqr_gain"] is None
    assert max(data["needed_thrust_n"].values()) > 3.8
    assert data["unbounded"]["power_w"] == pytest.approx(129, rel=0.02)


def test_no_bounds_flag_lifts_the_bound(capsys):
    code, data = run_json(capsys, "hummingbird", "--failed", "3,4", "--no-bounds")
    assert code == 0 and data["feasible"] is True
    assert data["bounds"]["1"] == [0.0, None]  # inf is not JSON: null


def test_not_applicable_vehicle(capsys):
    code, data = run_json(capsys, "tilted-hexarotor")
    assert code == 0 and data["status"] == "not_applicable" and "parallel" in data["reason"]


def test_text_report(capsys):
    assert main(["relaxed", "hummingbird", "--failed", "4", "--no-bounds"]) == 0
    out = capsys.readouterr().out
    assert "relaxed hover: feasible, spinning at 19.86 rad/s" in out
    assert "power 46.77 W" in out and "controllable" in out
    assert "other local minima" in out and "54.13" in out


def test_text_report_infeasible_and_static(capsys):
    assert main(["relaxed", "hummingbird", "--failed", "2,3,4"]) == 0
    out = capsys.readouterr().out
    assert "relaxed hover: NONE" in out and "7.44 N > upper bound 3.8 N" in out
    assert main(["relaxed", "hummingbird"]) == 0
    out = capsys.readouterr().out
    assert "static (no rotation)" in out and "q_rate" in out


def test_spinner_file(capsys):
    code, data = run_json(capsys, str(DATA / "bispinner.toml"))
    assert code == 0 and data["feasible"]
    assert max(re for re, _ in data["open_loop_eigenvalues"]) == pytest.approx(33.8, abs=0.1)


@pytest.mark.parametrize(
    "argv, match",
    [
        (["hummingbird", "--failed", "9"], "rotor id 9"),
        (["hummingbird", "--failed", "x"], "'x' is not a rotor id"),
        (["hummingbird", "--starts", "0"], "--starts 0"),
        (["no-such-vehicle"], "no-such-vehicle"),
    ],
)
def test_bad_input_exits_2(capsys, argv, match):
    assert main(["relaxed", *argv]) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
