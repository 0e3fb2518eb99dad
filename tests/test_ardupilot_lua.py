"""ArduPilot Lua export: the ``add_motor_raw`` / ``Motors_6DoF:add_motor`` calls of the tilted
hexarotor and the omnicopter, parsed and checked against the vehicle's F1 and F2."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from hoverkit.alloc import VehicleFileError, load_vehicle
from hoverkit.alloc.ardupilot_lua import format_ardupilot_lua

NUMBER = r"(-?[0-9.eE+-]+)"
RAW = re.compile(rf"^Motors_matrix:add_motor_raw\((\d+), {', '.join([NUMBER] * 3)}, (\d+)\)")
THROTTLE = re.compile(rf"^Motors_matrix:set_throttle_factor\((\d+), {NUMBER}\)")
SIX_DOF = re.compile(
    rf"^Motors_6DoF:add_motor\((\d+), {', '.join([NUMBER] * 6)}, (true|false), (\d+)\)"
)
FRD = np.diag([1.0, -1.0, -1.0])


def parse(text: str) -> dict[str, np.ndarray]:
    """The factors of every call, by motor number (independent of hoverkit's writer)."""
    rows: dict[int, dict] = {}
    for line in text.splitlines():
        if m := RAW.match(line):
            k = int(m.group(1))
            roll, pitch, yaw = (float(g) for g in m.group(2, 3, 4))
            rows[k] = {"roll": roll, "pitch": pitch, "yaw": yaw, "throttle": 1.0}
            rows[k]["order"] = int(m.group(5))
        elif m := THROTTLE.match(line):
            rows[int(m.group(1))]["throttle"] = float(m.group(2))
        elif m := SIX_DOF.match(line):
            values = [float(g) for g in m.group(2, 3, 4, 5, 6, 7)]
            keys = ("roll", "pitch", "yaw", "throttle", "forward", "right")
            rows[int(m.group(1))] = dict(zip(keys, values, strict=True))
            rows[int(m.group(1))]["reversible"] = m.group(8) == "true"
            rows[int(m.group(1))]["order"] = int(m.group(9))
    assert sorted(rows) == list(range(len(rows)))
    return {key: np.array([rows[k][key] for k in sorted(rows)]) for key in rows[0]}


def moment_rows(vehicle) -> np.ndarray:
    """F2 at full thrust in FRD, each row scaled to a largest magnitude of 0.5."""
    rows = FRD @ vehicle.moment_matrix * vehicle.upper
    return 0.5 * rows / np.max(np.abs(rows), axis=1, keepdims=True)


def test_tilted_hexarotor_scripted_matrix():
    v = load_vehicle("tilted-hexarotor")
    text = format_ardupilot_lua(v)
    assert "Motors_6DoF" not in text and 'assert(Motors_matrix:init(6), "' in text
    f = parse(text)
    np.testing.assert_allclose(
        np.array([f["roll"], f["pitch"], f["yaw"]]), moment_rows(v), rtol=0, atol=1e-15
    )
    up = v.force_matrix[2] * v.upper
    np.testing.assert_allclose(f["throttle"], up / up.max(), rtol=0, atol=1e-15)
    assert list(f["order"]) == [1, 2, 3, 4, 5, 6]
    assert np.max(np.abs(f["roll"])) == 0.5 and np.max(np.abs(f["yaw"])) == 0.5


def test_omnicopter_six_dof_matrix():
    v = load_vehicle("omnicopter")
    text = format_ardupilot_lua(v)
    assert "FRAME_CLASS 16" in text and "Motors_matrix" not in text
    f = parse(text)
    np.testing.assert_allclose(
        np.array([f["roll"], f["pitch"], f["yaw"]]), moment_rows(v), rtol=0, atol=1e-15
    )
    force = v.force_matrix * v.upper / v.upper.max()  # FLU: forward x, right -y, up z
    np.testing.assert_allclose(f["forward"], force[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(f["right"], -force[1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(f["throttle"], force[2], rtol=0, atol=1e-15)
    assert f["reversible"].all()
    # the factors recompose the vehicle's wrench directions: each rotor's force is unit
    np.testing.assert_allclose(np.hypot(np.hypot(f["forward"], f["right"]), f["throttle"]), 1.0)


def test_six_dof_on_request_and_the_cli(cli, tmp_path):
    text = format_ardupilot_lua(load_vehicle("tilted-hexarotor"), six_dof=True)
    assert parse(text)["reversible"].tolist() == [False] * 6
    out = tmp_path / "hexa.lua"
    code, _, err = cli("export", "tilted-hexarotor", "--ardupilot-lua", "--out", out)
    assert code == 0 and f"wrote {out}" in err and out.read_text().count("add_motor_raw") == 6
    code, out_text, _ = cli("export", "omnicopter", "--ardupilot-lua", "--json")
    d = json.loads(out_text)
    assert d["frame_class"] == 16 and len(d["factors"]["forward"]) == 8


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("quadrotor-x",), "give one format"),
        (("quadrotor-x", "--px4", "--ardupilot-lua"), "give one format"),
        (("quadrotor-x", "--px4", "--six-dof"), "--six-dof applies to --ardupilot-lua"),
        (("quadrotor-x", "--ardupilot-lua", "--out", "x.params"), "is a .lua file"),
        (("radial-tilt-trirotor", "--ardupilot-lua"), "tiltable units"),
    ],
)
def test_export_bad_input(cli, args, match):
    code, out, err = cli("export", *args)
    assert code == 2 and out == "" and match in err and len(err.strip().splitlines()) == 1


def test_tiltable_units_are_refused():
    with pytest.raises(VehicleFileError, match="tiltable units"):
        format_ardupilot_lua(load_vehicle("dual-tilt-trirotor"))
