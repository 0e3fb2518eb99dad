"""``hoverkit bench audit`` on a small audit: it runs, both methods agree, the JSON has the
figures (timings are not asserted: they are the benchmark's output, not a test)."""

from __future__ import annotations

import json

import pytest

from hoverkit.alloc.vehicle_file import parse_vehicle
from hoverkit.cli.bench_audit import BENCH_VEHICLE, baseline_margin
from hoverkit.feasibility.static.verdict import static_hover


@pytest.mark.parametrize("failed", [(), (1,), (1, 5, 9)])
def test_baseline_matches_the_exact_margin(failed):
    v = parse_vehicle(BENCH_VEHICLE).without(failed)
    s = static_hover(v)
    exact = s.margin_n if s.constant_set == {} else s.attempts[0]["margin_n"]
    base, lps = baseline_margin(v, 64)
    assert lps > 10
    assert base <= exact + 1e-6 and base == pytest.approx(exact, abs=1e-4)


@pytest.mark.slow
def test_bench_audit_single_failures(cli):
    code, out, _ = cli("bench", "audit", "--max-failures", "1", "--json")
    d = json.loads(out)
    assert code == 0 and d["agree"] and d["cases"] == 13 and d["verdicts_agree"] == 13
    assert d["hoverkit_s"] > 0 and d["baseline_cvxpy_s"] > 0 and d["baseline_lps"] > 13
    assert d["hoverkit_exact_verdicts"] == 13


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (("--max-failures", "-1"), "--max-failures -1"),
        (("--max-failures", "12"), "--max-failures 12"),
        (("--samples", "0"), "--samples 0"),
        (("--jobs", "0"), "--jobs 0"),
    ],
)
def test_bench_audit_bad_options_exit_2(cli, argv, field):
    code, out, err = cli("bench", "audit", *argv)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and field in err


def test_a_solver_error_reaching_the_command_line_exits_3(cli, monkeypatch):
    from hoverkit.alloc import SolverError
    from hoverkit.cli import bench_audit

    def failing(args):
        raise SolverError("the LP did not solve")

    monkeypatch.setattr(bench_audit, "run", failing)
    code, _, err = cli("bench", "audit")
    assert code == 3 and "solver error: the LP did not solve" in err


@pytest.mark.parametrize(
    ("argv", "field"),
    [(("--slow-count", "-1"), "--slow-count -1"), (("--seed", "-3"), "--seed -3")],
)
def test_bench_alloc_bad_options_exit_2(cli, argv, field):
    code, out, err = cli("bench", "alloc", *argv)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and field in err
