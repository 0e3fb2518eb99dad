"""``hoverkit list/show/matrix/export``: the command-line contract (docs/design.md §8)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from conftest import OCTOROTOR_PARAMS, OMNICOPTER_PX4
from test_loading import BUNDLED
from test_px4 import EXPRESSIBLE
from test_vehicle_file import BAD_FILE_IDS, BAD_FILES

from hoverkit.alloc import load_vehicle
from hoverkit.cli.options import parse_ids
from hoverkit.errors import RotorIdError


def hoverkit_script() -> str:
    """The installed console script (next to this interpreter)."""
    script = Path(sys.executable).with_name("hoverkit")
    assert script.exists(), "the hoverkit console script is not installed"
    return str(script)


def run_script(*args: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HOVERKIT_DEBUG"}
    return subprocess.run(
        [hoverkit_script(), *map(str, args)], capture_output=True, text=True, env=env, timeout=120
    )


def assert_bad_input(code: int, out: str, err: str, command: str, match: str = "") -> None:
    """Exit code 2, one line on stderr naming the command, nothing on stdout, no traceback."""
    assert code == 2, err
    assert out == ""
    assert "Traceback" not in err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"hoverkit {command}: error: ")
    assert match in err


# --- answers -------------------------------------------------------------------------------------
def test_version(cli):
    code, out, _ = cli("--version")
    assert code == 0
    assert out.strip() == f"hoverkit {metadata.version('hoverkit')}"


def test_no_command_prints_help_and_fails(cli):
    code, out, err = cli()
    assert code == 2 and out == "" and "usage: hoverkit" in err


def test_list_shows_every_bundled_vehicle(cli):
    code, out, _ = cli("list")
    assert code == 0
    names = [line.split()[0] for line in out.splitlines()[2:]]
    assert names == BUNDLED
    code, out, _ = cli("list", "--json")
    assert code == 0
    listed = json.loads(out)["vehicles"]
    assert [v["name"] for v in listed] == BUNDLED
    assert {v["name"]: v["rotors"] for v in listed}["octorotor-x"] == 8


@pytest.mark.parametrize("name", BUNDLED)
def test_show_json(cli, name):
    code, out, err = cli("show", name, "--json")
    assert code == 0, err
    shown = json.loads(out)
    v = load_vehicle(name)
    assert shown["vehicle"] == name
    assert shown["ids"] == list(v.ids) == [r["id"] for r in shown["rotors"]]
    assert shown["mass_kg"] == v.mass
    assert shown["failed"] == []
    first = shown["rotors"][0]
    assert first["axis"] == list(v.rotors[0].axis)
    assert first["thrust_n"] == list(v.rotors[0].thrust)
    assert first["spin"] in (1, -1)


def test_show_text_and_failed(cli):
    code, out, _ = cli("show", "tilted-hexarotor", "--failed", "2,5")
    assert code == 0
    assert out.startswith("tilted-hexarotor: 4 rotors, mass 2 kg")
    assert "failed rotors: 2,5" in out
    first_words = [line.split()[0] for line in out.splitlines() if line.strip()]
    assert [word for word in first_words if word.isdigit()] == ["1", "3", "4", "6"]
    code, out, _ = cli("show", "hummingbird", "--failed", "1", "--json")
    assert json.loads(out)["failed"] == [1] and json.loads(out)["ids"] == [2, 3, 4]


@pytest.mark.parametrize("failed", ["", "3", "3,6"])
def test_matrix_json_contract(cli, failed):
    code, out, err = cli("matrix", "tilted-hexarotor", "--json", "--failed", failed)
    assert code == 0, err
    m = json.loads(out)
    assert {"vehicle", "ids", "force", "moment"} <= m.keys()
    v = load_vehicle("tilted-hexarotor")
    if failed:
        v = v.without(int(i) for i in failed.split(","))
    assert m["vehicle"] == "tilted-hexarotor"
    assert m["ids"] == list(v.ids)
    assert m["failed"] == sorted(v.failed)
    assert np.array(m["force"]).shape == (3, v.n)
    assert m["force"] == v.force_matrix.tolist()  # JSON floats round-trip exactly
    assert m["moment"] == v.moment_matrix.tolist()


def test_matrix_text(cli):
    code, out, _ = cli("matrix", "beta-hexarotor", "--failed", "3,6")
    assert code == 0
    assert "beta-hexarotor, rotors 3,6 failed" in out
    header = next(line for line in out.splitlines() if line.startswith("row"))
    assert header.split()[1:] == ["id", "1", "id", "2", "id", "4", "id", "5"]
    mz = next(line for line in out.splitlines() if line.startswith("mz")).split()[1:]
    assert [float(x) for x in mz] == pytest.approx(
        load_vehicle("beta-hexarotor").without({3, 6}).moment_matrix[2], abs=1e-5
    )


def test_matrix_of_px4_files(cli):
    code, out, _ = cli("matrix", OCTOROTOR_PARAMS, "--mass", "3", "--json")
    assert code == 0
    assert json.loads(out)["ids"] == list(range(1, 9))
    code, out, _ = cli(
        "show", OMNICOPTER_PX4, "--mass", "1", "--inertia", "0.01,0.01,0.01", "--json"
    )
    assert code == 0
    assert json.loads(out)["inertia"] == [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]


@pytest.mark.parametrize("name", EXPRESSIBLE)
def test_export_then_matrix_agrees(cli, tmp_path, name):
    out_file = tmp_path / f"{name}.px4"
    code, out, err = cli("export", name, "--px4", "--out", out_file)
    assert code == 0 and out == "" and f"wrote {out_file}" in err
    mass = load_vehicle(name).mass
    _, original, _ = cli("matrix", name, "--json")
    code, imported, err = cli("matrix", out_file, "--mass", mass, "--json")
    assert code == 0, err
    a, b = json.loads(original), json.loads(imported)
    assert a["ids"] == b["ids"]
    np.testing.assert_allclose(b["force"], a["force"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b["moment"], a["moment"], rtol=0, atol=1e-15)


def test_export_to_stdout(cli):
    code, out, _ = cli("export", "quadrotor-x", "--px4")
    assert code == 0
    assert "param set-default CA_ROTOR_COUNT 4\n" in out
    assert out.count("param set-default CA_ROTOR") == 1 + 4 * 8


# --- bad input -----------------------------------------------------------------------------------
@pytest.mark.parametrize(("case", "text", "field", "match"), BAD_FILES, ids=BAD_FILE_IDS)
def test_bad_vehicle_file(cli, write_file, case, text, field, match):
    path = write_file(text, f"{case}.toml")
    code, out, err = cli("matrix", path, "--json")
    assert_bad_input(code, out, err, "matrix", str(path))


def test_failed_none_is_the_intact_vehicle():
    """``--failed none`` names the empty set as every report labels it; every command and
    benchmark reads it through the one parser."""
    assert parse_ids("none") == parse_ids("None") == parse_ids("") == []
    assert parse_ids("3, 6") == [3, 6]
    with pytest.raises(RotorIdError, match="'none' is not a rotor id"):
        parse_ids("3,none")


@pytest.mark.parametrize(
    ("failed", "match"),
    [
        ("9", "rotor id 9 is not a rotor of quadrotor-x (ids: 1,2,3,4)"),
        ("0", "rotor id 0 is not a rotor"),
        ("x", "--failed 'x': 'x' is not a rotor id"),
        ("3.5", "'3.5' is not a rotor id"),
        ("1;2", "'1;2' is not a rotor id"),
        ("3,3", "names a rotor twice"),
        ("1,2,3,4", "leaves quadrotor-x with no rotor"),
    ],
)
@pytest.mark.parametrize("command", ["show", "matrix"])
def test_bad_failed_ids(cli, command, failed, match):
    code, out, err = cli(command, "quadrotor-x", "--failed", failed, "--json")
    assert_bad_input(code, out, err, command, match)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((OMNICOPTER_PX4,), "pass --mass KG"),
        ((OCTOROTOR_PARAMS,), "pass --mass KG"),
        ((OCTOROTOR_PARAMS, "--mass", "-1"), "mass -1.0 must be"),
        ((OCTOROTOR_PARAMS, "--mass", "nan"), "mass nan must be"),
        ((OCTOROTOR_PARAMS, "--mass", "1", "--inertia", "1,2"), "--inertia '1,2' must be 3"),
        ((OCTOROTOR_PARAMS, "--mass", "1", "--inertia", "a,b,c"), "is not 3 comma-separated"),
        (("no-such-vehicle",), "no such file or bundled vehicle"),
        (("quadrotor-x", "--mass", "0"), "must be > 0"),
    ],
)
def test_bad_vehicle_arguments(cli, args, match):
    code, out, err = cli("show", *args)
    assert_bad_input(code, out, err, "show", match)


@pytest.mark.parametrize(
    ("vehicle", "out_name", "match"),
    [
        ("radial-tilt-trirotor", "v.px4", "tiltable units"),
        ("bad", "v.px4", "not finite"),
        ("quadrotor-x", "missing/v.px4", "cannot write"),
        ("quadrotor-x", ".", "cannot write"),
    ],
)
def test_export_leaves_no_file_on_error(cli, write_file, tmp_path, vehicle, out_name, match):
    if vehicle == "bad":
        vehicle = write_file(BAD_FILES[BAD_FILE_IDS.index("nan-mass")][1], "bad.toml")
    target = tmp_path / out_name
    previous = target.exists()
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = cli("export", vehicle, "--px4", "--out", target)
    assert_bad_input(code, out, err, "export", match)
    assert target.exists() == previous
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no temporary left either


def test_failed_export_keeps_an_existing_file(cli, tmp_path):
    target = tmp_path / "v.px4"
    target.write_text("old\n")
    code, out, err = cli("export", "dual-tilt-trirotor", "--px4", "--out", target)
    assert_bad_input(code, out, err, "export", "tiltable units")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.px4"]


# --- the installed console script ----------------------------------------------------------------
def test_console_script_matrix_json():
    done = run_script("matrix", "tilted-hexarotor", "--json")
    assert done.returncode == 0, done.stderr
    m = json.loads(done.stdout)
    assert m["ids"] == [1, 2, 3, 4, 5, 6]
    assert m["moment"] == load_vehicle("tilted-hexarotor").moment_matrix.tolist()


def test_console_script_bad_file(write_file):
    path = write_file(BAD_FILES[BAD_FILE_IDS.index("syntax-error")][1], "syntax-error.toml")
    done = run_script("show", path, "--json")
    assert_bad_input(done.returncode, done.stdout, done.stderr, "show", f"{path}: line 13: ")
