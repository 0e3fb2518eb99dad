"""``hoverkit simulate``: the report, the JSON contract, the plot and bad input."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

from hoverkit.cli.sim_commands import parse_failures

JSON_KEYS = (
    "recovered",
    "final_position_error_m",
    "max_position_error_m",
    "max_tilt_deg",
    "altitude_loss_m",
    "saturated_fraction",
    "saturated_time_s",
    "longest_saturation_s",
    "yaw_error_deg",
    "phase_times_s",
    "hover",
    "commands_within_bounds",
    "wall_time_s",
)


def test_json_run_recovers_and_has_the_contract_keys(cli):
    code, out, err = cli(
        "simulate", "tilted-hexarotor", "--fail", "3@1", "--duration", "8", "--ideal", "--json"
    )
    assert code == 0, err
    data = json.loads(out)
    for key in JSON_KEYS:
        assert key in data, key
    assert data["recovered"] is True and data["status"] == "recovered"
    assert data["final_position_error_m"] < 0.1
    assert data["ideal"] is True
    assert data["failures"] == [{"id": 3, "time_s": 1.0}]
    assert data["hover"]["constant_set"] == {"6": 0.0}  # rotor ids as JSON keys
    assert data["hover"]["static_hover"]["feasible"] is True
    assert set(data["saturated_time_s"]) == {"1", "2", "3", "4", "5", "6"}
    assert data["plot"] is None


def test_text_report_and_plot(cli, tmp_path):
    png = tmp_path / "recovery.png"
    code, out, err = cli(
        "simulate",
        "tilted-hexarotor",
        "--fail",
        "3@1",
        "--duration",
        "8",
        "--controller",
        "allocator",
        "--seed",
        "2",
        "--detector",
        "fixed",
        "--plot",
        str(png),
    )
    assert code == 0, err
    assert "verdict: RECOVERED" in out
    assert "controller allocator; non-idealities on, seed 2" in out
    assert "rotor 6 held at 0 N" in out
    assert "final position error" in out and f"wrote {png}" in err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20_000


def test_collinear_failure_is_reported_honestly(cli):
    code, out, err = cli(
        "simulate",
        "collinear-hexarotor",
        "--fail",
        "3@1",
        "--duration",
        "5",
        "--controller",
        "allocator",
        "--recovery",
        "static",
        "--json",
    )
    assert code == 0, err  # the question was answered, whatever the verdict
    data = json.loads(out)
    assert data["recovered"] is False
    assert data["hover"]["static_hover"]["feasible"] is False
    assert data["hover"]["source"] == "thrust_bounds"
    assert data["saturated_fraction"] > 0.4  # rotor 6 on its bound about half of the time
    assert data["hover"]["u"]["6"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--fail", "3"], "--fail '3' is not ID@T"),
        (["--fail", "x@5"], "'x' is not a rotor id"),
        (["--fail", "3@soon"], "'soon' is not a time in seconds"),
        (["--fail", "3@-1"], "the time must be a finite number of s >= 0"),
        (["--fail", "9@1"], "rotor id 9 is not a rotor of tilted-hexarotor"),
        (["--fail", "3@30"], r"failure time 30.0 s of rotor 3 must lie in \[0, 20.0\)"),
        (["--fail", "3@1", "--duration", "nan"], "--duration nan must be a finite number"),
        (["--fail", "3@1", "--detection-delay", "-1"], "--detection-delay: detection_delay_s"),
        (["--fail", "3@1", "--seed", "-3"], "--seed -3 must be >= 0"),
        (["--fail", "3@1", "--rate", "5"], r"rate_hz 5.0 must be >= 20 and <= 100000 Hz"),
    ],
)
def test_bad_input_exits_2_with_a_message(cli, argv, match):
    import re

    code, out, err = cli("simulate", "tilted-hexarotor", *argv)
    assert code == 2
    assert out == ""
    assert re.search(match, err), err
    assert "Traceback" not in err


def test_unwritable_plot_is_bad_input(cli, tmp_path):
    code, out, err = cli(
        "simulate",
        "tilted-hexarotor",
        "--duration",
        "0.2",
        "--ideal",
        "--plot",
        str(tmp_path / "missing" / "x.png"),
    )
    assert code == 2 and "cannot write" in err


def test_parse_failures_reads_several():
    assert parse_failures(["3@5", "6@8.5"]) == [(3, 5.0), (6, 8.5)]
    assert parse_failures([]) == []


def test_a_spinning_hover_report_shows_the_hover_reached(cli):
    code, out, err = cli("simulate", "hummingbird", "--failed", "4@2", "--duration", "12")
    assert code == 0, err
    (line,) = [s for s in out.splitlines() if s.startswith("spinning hover over the last")]
    flown, relaxed = (
        float(x) for x in re.search(r"\|omega\| ([\d.]+) \(([\d.]+)\)", line).groups()
    )
    assert flown == pytest.approx(relaxed, rel=0.03) and relaxed == pytest.approx(19.86, abs=0.01)
    assert re.search(r"2: 0\.9\d* \(0\.94\) N", line)


def test_an_audit_without_closed_loop_imports_no_simulator():
    """``audit`` flies nothing unless asked: without ``--closed-loop`` (or an option that needs
    it) the simulator's modules are never imported (they cost about 0.3 s of start-up)."""
    code = (
        "import contextlib, io, sys\n"
        "from hoverkit.cli.main import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    code = main(['audit', 'quadrotor-x', '--json'])\n"
        "print(code, sorted(m for m in sys.modules if m.startswith('hoverkit.sim.')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    code, _, loaded = out.stdout.strip().partition(" ")
    assert code == "0"
    assert "hoverkit.sim.scenario" not in loaded and "hoverkit.sim.closed_loop_audit" not in loaded
