"""``hoverkit allocate`` and ``hoverkit bench alloc``: the command-line contract."""

from __future__ import annotations

import json

import pytest

from hoverkit.alloc import allocate, load_vehicle
from hoverkit.cli.provenance import HEADER_KEYS


def test_new_user_example(cli):
    """The issue's example: thrusts per rotor, what was achieved, what saturated."""
    code, out, err = cli(
        "allocate", "tilted-hexarotor", "--wrench", "0,0,25,0,0,0.5", "--failed", "3"
    )
    assert code == 0, err
    assert "rotor(s) 3 failed" in out
    assert "status: unreachable" in out
    table = [line.split() for line in out.splitlines() if line[:5].strip().isdigit()]
    assert [int(row[0]) for row in table] == [1, 2, 4, 5, 6]
    for header in ("thrust N", "% of range", "wanted", "achieved", "unallocated"):
        assert header in out
    assert "saturated rotors: none" in out
    assert "hint: --method priority" in out


def test_saturated_rotors_are_marked(cli):
    code, out, _ = cli(
        "allocate", "tilted-hexarotor", "--wrench", "0,0,60,0,0,0.5", "--method", "direct"
    )
    assert code == 0
    assert "status: saturated" in out
    assert "achieved fraction of the wanted wrench" in out
    assert out.count("UPPER") == 3
    assert "saturated rotors: 2,4,6" in out


def test_json_contract(cli):
    code, out, _ = cli(
        "allocate",
        "tilted-hexarotor",
        "--wrench",
        "1,0,25,0.2,0,0.5",
        "--failed",
        "3",
        "--method",
        "priority",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    for key in (
        "u",
        "achieved",
        "unallocated",
        "saturated",
        "status",
        "wanted",
        "failed",
        "method",
        "iterations",
        "rank",
        "unreachable",
        "kkt_residual",
    ):
        assert key in data
    assert set(data["u"]) == {"1", "2", "4", "5", "6"}
    assert data["failed"] == [3]
    assert len(data["achieved"]) == len(data["unallocated"]) == 6
    expected = allocate(
        load_vehicle("tilted-hexarotor").without({3}), [1, 0, 25, 0.2, 0, 0.5], method="priority"
    )
    assert data["status"] == expected.status
    assert data["u"]["6"] == pytest.approx(expected.u[6], abs=1e-9)
    assert data["saturated"] == list(expected.saturated)


def test_hover_shortcut_and_weights(cli):
    code, out, _ = cli(
        "allocate",
        "quadrotor-x",
        "--wrench",
        "hover",
        "--json",
        "--weights",
        "1,1,1,10,10,10",
        "--regularization",
        "1e-8",
    )
    assert code == 0
    data = json.loads(out)
    assert data["status"] == "ok"
    assert data["wanted"][2] == pytest.approx(load_vehicle("quadrotor-x").weight)
    assert data["unreachable"] == [[1.0, 0, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0]]


def test_priority_groups_option(cli):
    code, out, _ = cli(
        "allocate",
        "tilted-hexarotor",
        "--wrench",
        "5,0,25,0,0,0.5",
        "--failed",
        "3",
        "--method",
        "priority",
        "--groups",
        "fx,fy;fz;moment",
        "--json",
    )
    assert code == 0
    data = json.loads(out)
    assert data["unallocated"][0] == pytest.approx(0, abs=1e-7)
    assert data["unallocated"][1] == pytest.approx(0, abs=1e-7)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--wrench", "0,0,25"], "--wrench '0,0,25' must be 6 finite"),
        (["--wrench", "0,0,nan,0,0,0"], "must be 6 finite"),
        (["--wrench", "a,b,c,d,e,f"], "is not 6 comma-separated numbers"),
        (["--wrench", "hover", "--failed", "9"], "rotor id 9 is not a rotor"),
        (["--wrench", "hover", "--groups", "fz"], "--groups applies to --method priority"),
        (["--wrench", "hover", "--method", "priority", "--groups", "fz;;mx"], "empty group"),
        (["--wrench", "hover", "--weights", "1,1"], "--weights '1,1' must be 6"),
        (["--wrench", "hover", "--regularization", "0"], "regularization 0.0 must be"),
    ],
)
def test_bad_input_exits_2(cli, args, message):
    code, out, err = cli("allocate", "tilted-hexarotor", *args)
    assert code == 2
    assert out == ""
    assert message in err
    assert "Traceback" not in err


def test_bench_alloc_json(cli):
    code, out, err = cli(
        "bench", "alloc", "--count", "40", "--peers", "hoverkit,pinv,daqp", "--json"
    )
    assert code == 0, err
    data = json.loads(out)
    assert data["vehicle"] == "tilted-hexarotor"
    assert [c["failed"] for c in data["cases"]] == [[], [3]]
    for case in data["cases"]:
        assert case["wrenches"] == 40
        assert 0.15 <= case["saturated_fraction"] <= 0.45
        assert case["reference_max_kkt_residual_n"] < 1e-9
        rows = {r["peer"]: r for r in case["rows"]}
        hk = rows["hoverkit RealtimeAllocator"]
        assert hk["calls"] == 40 and hk["max_error_n"] < 1e-9
        if not case["failed"]:  # the baseline is off when saturated
            assert rows["pinv + clip"]["max_error_n"] > 1e-2
        for r in case["rows"]:
            assert r["median_us"] <= r["p99_us"] <= r["max_us"]


def test_bench_alloc_table(cli):
    code, out, _ = cli(
        "bench", "alloc", "--count", "20", "--peers", "hoverkit,pinv", "--failed", ""
    )
    assert code == 0
    assert "intact" in out and "failed" not in out
    assert "hoverkit RealtimeAllocator" in out and "max error N" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--peers", "gurobi"], "unknown peer(s) ['gurobi']"),
        (["--count", "3"], "--count 3 must be an integer >= 10; give at least 10 wrenches"),
        (["--saturation", "1.5"], "--saturation 1.5 must be in (0, 1); give a fraction"),
        (["dual-tilt-trirotor"], "tiltable units"),
        (["--failed", "9"], "rotor id 9 is not a rotor"),
    ],
)
def test_bench_alloc_bad_input(cli, args, message):
    code, _, err = cli("bench", "alloc", *args)
    assert code == 2
    assert message in err


def test_tiltable_vehicle_reports_angles(cli):
    code, out, _ = cli("allocate", "dual-tilt-trirotor", "--wrench", "3,0,9.81,0,0,0")
    assert code == 0
    assert "alpha deg" in out and "beta deg" in out and "status: ok" in out
    code, out, _ = cli("allocate", "dual-tilt-trirotor", "--wrench", "3,0,9.81,0,0,0", "--json")
    data = json.loads(out)
    assert set(data["tilt_deg"]) == {"1", "2", "3"}
    assert data["achieved"][0] == pytest.approx(3.0, abs=1e-4)


def test_bench_alloc_skips_qpsolvers_when_it_cannot_be_imported(cli, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import qpsolvers -> ImportError
    code, out, err = cli(
        "bench", "alloc", "--count", "10", "--peers", "pinv,qpsolvers", "--failed", ""
    )
    assert code == 0, err
    notes = [line for line in err.splitlines() if "qpsolvers" in line]
    assert len(notes) == 1 and "skipped" in notes[0] and "not importable" in notes[0]
    assert "qpsolvers:" not in out and "pinv + clip" in out


def test_allocate_json_is_the_results_own_dict(cli):
    code, out, _ = cli("allocate", "quadrotor-x", "--wrench", "0,0,20,0,0,0", "--json")
    assert code == 0
    data = json.loads(out)
    v = load_vehicle("quadrotor-x")
    own = allocate(v, [0, 0, 20, 0, 0, 0]).to_dict()
    added = {"fraction_of_range", "wanted_source", "preferred_source", *HEADER_KEYS}
    assert [k for k in data if k not in added] == list(own)
    assert list(data).index("fraction_of_range") == list(data).index("at_upper") + 1
    assert data["u"] == pytest.approx(own["u"]) and data["status"] == own["status"] == "ok"


@pytest.mark.parametrize(("vehicle", "failed"), [("tilted-hexarotor", "3"), ("octorotor-x", "1,2")])
def test_wrench_hover_is_the_hover_of_check(cli, vehicle, failed):
    """One hover per case: ``allocate --wrench hover`` asks for the static hover ``check``
    reports (weight along its hover direction) and, preferring its thrusts, returns them."""
    _, out, _ = cli("check", vehicle, "--failed", failed, "--json")
    hover = json.loads(out)["static_hover"]
    code, out, err = cli("allocate", vehicle, "--failed", failed, "--wrench", "hover", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "ok" and data["preferred_source"] == "hover"
    assert "the static hover of 'hoverkit check'" in data["wanted_source"]
    weight = load_vehicle(vehicle).weight
    assert data["wanted"][:3] == pytest.approx([weight * c for c in hover["hover_direction"]])
    assert data["wanted"][3:] == [0.0, 0.0, 0.0]
    # to the allocation's accuracy (the face solve of a wls problem whose regularization makes
    # it ill-conditioned: about 1e-10 of the largest bound, whatever the BLAS kernel), with the
    # same rotors on their upper bounds
    assert data["u"] == pytest.approx(hover["u"], abs=1e-8)
    rotor = load_vehicle(vehicle).rotor
    at_upper = [int(k) for k, t in hover["u"].items() if t == rotor(int(k)).thrust[1]]
    assert data["at_upper"] == sorted(at_upper)


def test_wrench_hover_without_a_static_hover_says_so(cli):
    code, out, _ = cli("allocate", "hummingbird", "--failed", "4", "--wrench", "hover")
    assert code == 0
    assert "wanted: no static hover (" in out and "(0, 0, m g)" in out
    code, _, err = cli(
        "allocate", "hummingbird", "--failed", "4", "--wrench", "hover", "--preferred", "hover"
    )
    assert code == 2 and "--preferred hover: hummingbird has no static hover" in err
