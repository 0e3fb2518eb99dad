"""``hoverkit check`` and ``hoverkit audit``: the command-line contract."""

from __future__ import annotations

import csv
import io
import json

import pytest

CHECK_KEYS = {
    "vehicle",
    "failed",
    "static_hover",
    "ranks",
    "thrust_to_weight",
    "odl_n",
    "odl_over_weight",
    "class",
    "moment_margin_nm",
    "verdict",
}
STATIC_KEYS = {
    "feasible",
    "u",
    "direction_body",
    "margin_n",
    "margin_fraction",
    "constant_set",
    "reason",
}


def test_check_json_contract(cli):
    code, out, err = cli("check", "tilted-hexarotor", "--failed", "3", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert CHECK_KEYS <= d.keys() and STATIC_KEYS <= d["static_hover"].keys()
    s = d["static_hover"]
    assert s["feasible"] and d["failed"] == [3] and d["verdict"] == "static"
    assert set(s["u"]) == {"1", "2", "4", "5", "6"}  # rotor ids, as strings in JSON maps
    assert s["constant_set"] == {"6": 0.0}
    assert 0 < s["margin_n"] < 6 and d["ranks"] == {"moment": 3, "wrench": 5}
    assert abs(sum(x * x for x in s["direction_body"]) - 1) < 1e-12
    assert s["check"]["passed"]


def test_check_text_of_an_infeasible_case(cli):
    code, out, _ = cli("check", "collinear-hexarotor", "--failed", "3")
    assert code == 0
    assert "does NOT hover statically" in out and "thrust_bounds" in out
    assert "rotor 6 is forced to 0 N" in out and "Farkas" in out


def test_check_tiltable_vehicle_hovers_by_tilting_and_is_od(cli):
    code, out, _ = cli("check", "dual-tilt-trirotor")
    assert code == 0
    assert "hovers statically by tilting" in out and "hover class OD" in out
    d = json.loads(cli("check", "dual-tilt-trirotor", "--json")[1])
    assert d["static_hover"]["feasible"] and d["class"] == "OD" and d["csh"] is True
    assert d["odl_over_weight"] > 1 and d["lhi"] > 0
    assert d["static_hover"]["fixed_servos"]["reason"] == "too_few_rotors"


@pytest.mark.parametrize(
    ("vehicle", "robustness", "tolerates"),
    [
        ("tilted-hexarotor", "fully robust", 1),
        ("collinear-hexarotor", "fully vulnerable", 0),
    ],
)
def test_audit_json(cli, vehicle, robustness, tolerates):
    code, out, _ = cli("audit", vehicle, "--json")
    d = json.loads(out)
    assert code == 0
    assert {"vehicle", "cases", "robustness", "tolerates_failures", "worst_case"} <= d.keys()
    assert d["robustness"] == robustness and d["tolerates_failures"] == tolerates
    assert [c["failed"] for c in d["cases"]] == [[]] + [[k] for k in range(1, 7)]
    assert all(CHECK_KEYS <= c.keys() for c in d["cases"])


def test_audit_text_says_the_class_and_why(cli):
    out = cli("audit", "collinear-hexarotor")[1]
    assert "fully vulnerable" in out and "rotor 6 forced to 0 N" in out
    out = cli("audit", "tilted-hexarotor")[1]
    assert "fully robust (6 of 6 single failures hover statically)" in out


def test_audit_relaxed_column(cli):
    d = json.loads(cli("audit", "hummingbird", "--max-failures", "2", "--json")[1])
    verdicts = {tuple(c["failed"]): c["verdict"] for c in d["cases"]}
    assert verdicts[()] == "static" and verdicts[(4,)] == "relaxed"
    assert verdicts[(2, 4)] == "relaxed" and verdicts[(3, 4)] == "none"
    assert d["counts"] == {
        "static": 1,
        "relaxed": 6,
        "none": 4,
        "solver_error": 0,
        "undetermined": 0,
    }
    relaxed = next(c for c in d["cases"] if c["failed"] == [4])["relaxed_hover"]
    assert relaxed["feasible"] and 40 < relaxed["power_w"] < 55


def test_audit_csv_and_markdown(cli):
    out = cli("audit", "quadrotor-x", "--csv", "--no-relaxed")[1]
    rows = list(csv.reader(io.StringIO(out)))
    assert rows[0][:2] == ["failed", "verdict"] and len(rows) == 1 + 5
    md = cli("audit", "quadrotor-x", "--markdown", "--no-relaxed")[1]
    assert "| failed | verdict |" in md


@pytest.mark.parametrize(
    ("args", "code"),
    [
        (("audit", "tilted-hexarotor", "--require-tolerance", "1"), 0),
        (("audit", "tilted-hexarotor", "--require-tolerance", "2", "--max-failures", "2"), 1),
        (("audit", "collinear-hexarotor", "--require-tolerance", "1"), 1),
    ],
)
def test_require_tolerance_exit_codes(cli, args, code):
    assert cli(*args)[0] == code


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("check", "tilted-hexarotor", "--failed", "9"), "rotor id 9 is not a rotor"),
        (("check", "tilted-hexarotor", "--failed", "x"), "'x' is not a rotor id"),
        (("check", "quadrotor-x", "--failed", "1,2,3,4"), "no rotor"),
        (("audit", "quadrotor-x", "--max-failures", "4"), "only 4 rotors"),
        (("audit", "quadrotor-x", "--max-failures", "-1"), "must be >= 0"),
        (("audit", "quadrotor-x", "--jobs", "0"), "--jobs 0"),
        (("check", "no-such-vehicle"), "no such file or bundled vehicle"),
    ],
)
def test_bad_input_exits_2_with_one_line(cli, args, message):
    code, out, err = cli(*args)
    assert code == 2 and out == ""
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
