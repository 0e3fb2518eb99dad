"""Acceptance: ``hoverkit audit`` on every PX4 airframe (``tests/data/px4_airframes``).

Each airframe that imports is audited at the masses that make its thrust-to-weight ratio 2 and
3 (thrust-to-weight: the sum of the rotors' full thrusts CT [N] over the weight m g [N]).  Never
exit 3, never a traceback, one JSON object; and the physics that any correct tool must
reproduce (Michieletto et al.): a planar hexarotor with parallel axes is fully vulnerable
(Prop. 2: with any rotor failed, zero moment forces the opposite one to exactly 0 N, its bound),
a planar octorotor tolerates one failure, a quadrotor none.  The airframes that do not import
fail as bad input: exit 2 and one line on stderr.

The default run audits a representative subset; ``pytest -m slow`` audits all of them.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hoverkit.alloc import VehicleFileError, load_vehicle
from hoverkit.alloc.px4 import read_px4_parameters

DATA = Path(__file__).parent / "data" / "px4_airframes"
AIRFRAMES = {p.name[: -len(".params")]: p for p in sorted(DATA.glob("*/*.params"))}
# PX4's own airframe scripts, where they sit next to the checkout (not in a user's clone)
SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "px4" / "airframes"
THRUST_TO_WEIGHT = (2, 3)

# what the loader says about the airframes that do not import (bad input, exit 2)
NOT_IMPORTED = {  # PX4's own data bug: rotors without a count (PX4 itself sees 0 rotors)
    "4901_crazyflie21": "no CA_ROTOR_COUNT; the file sets CA_ROTORn parameters without it",
    "3011_jsbsim_hexarotor_x": "no CA_ROTOR_COUNT; the file sets CA_ROTORn parameters without it",
}
PLANAR_HEXAROTORS = {
    "6001_hexa_x",
    "6002_draco_r",
    "7001_hexa_+",
    "10044_sihsim_hex",
    "6011_gazebo-classic_typhoon_h480",
}
PLANAR_OCTOROTORS = {"8001_octo_x", "9001_octo_+"}
STANDARD_VTOLS = {  # four lift rotors and a pusher: a lift rotor lost leaves no static hover
    "1103_standard_vtol_sih.hil",
    "13000_generic_vtol_standard",
    "10043_sihsim_standard_vtol",
    "1040_gazebo-classic_standard_vtol",
    "1043_gazebo-classic_standard_vtol_drop",
    "4004_gz_standard_vtol",
}
# one of each kind, audited in the default run
SUBSET = {
    "4001_quad_x",
    "10040_sihsim_quadx",
    "13030_generic_vtol_quad_tiltrotor",
    "6001_hexa_x",
    "6011_gazebo-classic_typhoon_h480",
    "11001_hexa_cox",
    "8001_octo_x",
    "12001_octo_cox",
    "13000_generic_vtol_standard",
    "1102_tailsitter_duo_sih.hil",
    "10019_gazebo-classic_omnicopter",
    "60002_uuv_bluerov2_heavy",
    "70000_atmos",
    "2100_standard_plane",
}


def kind(vehicle) -> str | None:
    """``"quadrotor"``, ``"planar hexarotor"`` or ``"planar octorotor"`` for rotors with one
    common axis, in one plane normal to it, at distinct points of that plane, one-way (not
    reversible); ``None`` for anything else."""
    axes = np.array([r.axis for r in vehicle.rotors])
    positions = np.array([r.position for r in vehicle.rotors])
    if not np.allclose(axes, axes[0], atol=1e-9) or any(r.reversible for r in vehicle.rotors):
        return None
    heights = positions @ axes[0]
    flat = positions - np.outer(heights, axes[0])
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(flat) for b in flat[i + 1 :]]
    if np.ptp(heights) > 1e-9 or min(gaps, default=1.0) < 1e-6:
        return None
    return {4: "quadrotor", 6: "planar hexarotor", 8: "planar octorotor"}.get(vehicle.n)


def mass_for(path: Path, thrust_to_weight: float) -> float:
    """The mass [kg] at which the sum of the rotors' full thrusts is ``thrust_to_weight`` times
    the weight."""
    vehicle = load_vehicle(path, mass=1.0)
    return sum(r.thrust[1] for r in vehicle.rotors) / (thrust_to_weight * vehicle.gravity)


def _imports(name: str) -> bool:
    return name not in NOT_IMPORTED


def _cases(names):
    for name in sorted(names):
        if not _imports(name):
            continue
        for k in THRUST_TO_WEIGHT:
            yield pytest.param(name, k, id=f"{name}-tw{k}")


def check_audit(cli, name: str, thrust_to_weight: int) -> None:
    """``hoverkit audit FILE --mass M --json``: answered, one JSON object, the physics."""
    path = AIRFRAMES[name]
    mass = mass_for(path, thrust_to_weight)
    code, out, err = cli("audit", path, "--mass", repr(mass), "--json")
    assert code != 3, err
    assert "Traceback" not in err and code == 0 and err == "", err
    d = json.loads(out)  # exactly one object
    assert d["status"] == "answered" and d["unanswered_cases"] == []
    assert all(c["status"] in ("feasible", "infeasible") for c in d["cases"])
    n = load_vehicle(path, mass=mass).n
    assert d["checked_up_to"] == min(1, n - 1)
    expected = kind(load_vehicle(path, mass=mass))
    if name in STANDARD_VTOLS:  # a lift rotor lost: no static hover; the pusher lost: a quad
        assert d["robustness"] == "partially robust"
        assert d["tolerates_failures"] == 0 and d["tolerates_failures_exact"]
    if expected == "planar hexarotor":  # Prop. 2
        assert d["robustness"] == "fully vulnerable"
        assert d["tolerates_failures"] == 0 and d["tolerates_failures_exact"]
    elif expected == "planar octorotor":
        assert d["robustness"] == "fully robust"
        assert d["tolerates_failures"] == 1  # at least 1: every single failure hovers
    elif expected == "quadrotor":  # three rotors left cannot hover statically (n - |C| >= 4)
        assert d["robustness"] == "fully vulnerable"
        assert d["tolerates_failures"] == 0 and d["tolerates_failures_exact"]


@pytest.mark.parametrize(("name", "thrust_to_weight"), list(_cases(SUBSET)))
def test_audit_of_px4_airframes(cli, name, thrust_to_weight):
    check_audit(cli, name, thrust_to_weight)


@pytest.mark.slow
@pytest.mark.parametrize(("name", "thrust_to_weight"), list(_cases(set(AIRFRAMES) - SUBSET)))
def test_audit_of_every_other_px4_airframe(cli, name, thrust_to_weight):
    check_audit(cli, name, thrust_to_weight)


@pytest.mark.parametrize("name", sorted(NOT_IMPORTED))
def test_airframes_that_do_not_import_are_bad_input(cli, name):
    code, out, err = cli("audit", AIRFRAMES[name], "--mass", "2", "--json")
    assert code == 2 and out == "" and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1 and NOT_IMPORTED[name] in err
    assert err.startswith("hoverkit audit: error: ")


def test_every_airframe_is_imported_or_named_as_not_importing():
    assert len(AIRFRAMES) == 98
    assert set(NOT_IMPORTED) <= set(AIRFRAMES)
    assert SUBSET | PLANAR_HEXAROTORS | PLANAR_OCTOROTORS | STANDARD_VTOLS <= set(AIRFRAMES)
    for name, path in AIRFRAMES.items():
        if name in NOT_IMPORTED:
            with pytest.raises(VehicleFileError):
                load_vehicle(path, mass=1.0)
        else:
            load_vehicle(path, mass=1.0)


def test_the_geometry_classes():
    """The airframes that the physics assertions are about, found from their geometry."""
    found = {}
    for name, path in AIRFRAMES.items():
        if _imports(name):
            found.setdefault(kind(load_vehicle(path, mass=1.0)), set()).add(name)
    assert found["planar hexarotor"] == PLANAR_HEXAROTORS
    assert found["planar octorotor"] == PLANAR_OCTOROTORS
    assert {"4001_quad_x", "10015_gazebo-classic_iris", "4018_gz_quadtailsitter"} <= found[
        "quadrotor"
    ]
    assert "11001_hexa_cox" not in found["planar hexarotor"]  # coaxial pairs


def test_thrust_to_weight_mass():
    """8001_octo_x: 8 rotors at PX4's default CT 6.5 N, thrust-to-weight 2 at 2.6504 kg."""
    assert mass_for(AIRFRAMES["8001_octo_x"], 2) == pytest.approx(8 * 6.5 / (2 * 9.81))
    assert math.isclose(mass_for(AIRFRAMES["8001_octo_x"], 2), 2.650356778797146)


def test_the_console_script_on_an_airframe():
    """The installed ``hoverkit`` outside this process: one JSON object, exit 0."""
    script = Path(sys.executable).with_name("hoverkit")
    if not script.exists():
        pytest.skip("the hoverkit console script is not installed next to this interpreter")
    path = AIRFRAMES["4001_quad_x"]
    env = {k: v for k, v in os.environ.items() if k != "HOVERKIT_DEBUG"}
    run = subprocess.run(
        [str(script), "audit", str(path), "--mass", repr(mass_for(path, 2)), "--json"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert run.returncode == 0 and run.stderr == ""
    assert json.loads(run.stdout)["tolerates_failures"] == 0


@pytest.mark.skipif(
    not SHARED.is_dir(), reason=f"PX4's airframe scripts are not at {SHARED} (a clone has none)"
)
def test_the_data_files_say_what_px4s_scripts_say():
    """Each ``.params`` file holds exactly the ``CA_*`` values hoverkit reads from the script,
    and the script imports (or fails) as its file does."""
    scripts = {p.name: p for p in sorted(SHARED.glob("*/*")) if p.is_file()}
    assert set(scripts) == set(AIRFRAMES)
    for name, script in scripts.items():
        data = AIRFRAMES[name]
        assert data.parent.name == script.parent.name
        theirs = read_px4_parameters(script.read_text(encoding="utf-8"), str(script))
        ours = read_px4_parameters(data.read_text(encoding="utf-8"), str(data))
        assert ours == {k: v for k, v in theirs.items() if k.startswith("CA_")}, name
        try:
            a = load_vehicle(script, mass=1.0)
        except VehicleFileError:
            assert name in NOT_IMPORTED
            continue
        b = load_vehicle(data, mass=1.0)
        assert np.array_equal(a.force_matrix, b.force_matrix)
        assert np.array_equal(a.moment_matrix, b.moment_matrix)
        assert a.rotors == b.rotors
