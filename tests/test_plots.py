"""The plots (cli/plot_commands.py, figures/): every kind for a fixed and a tiltable
vehicle, PNG/SVG/PDF by the extension, the moment set's numbers, the layout's crosses, the
design point, the LHI scale and the simulation plot's units, styles and climb."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hoverkit.formats.loading import load_vehicle

PNG = b"\x89PNG\r\n\x1a\n"
SVG_NS = "{http://www.w3.org/2000/svg}"

#: The tilted hexarotor with a radial servo per unit and rate limits: a tiltable vehicle with
#: enough rotors for every kind (the tilt sweep needs five).
TILTABLE_HEXAROTOR = """
name = "tiltable-hexarotor"
description = "the tilted hexarotor with a radial servo per unit and rate limits"
mass = 2.0
inertia = [0.03, 0.03, 0.05]

[rotor_defaults]
thrust = [0.0, 12.0]
hover_margin = 0.05
drag_to_thrust = 0.016
tilt_axes = ["radial"]
tilt_rate = 200.0
thrust_rate = 200.0

[ring]
count = 6
radius = 0.4
alpha = 35.0
alpha_alternates = true
beta = 10.0
spin = "alternate"
"""

#: The tilted hexarotor (fixed rotors) with thrust rate limits, for its LHI map: the same file
#: without the servos.
FIXED_HEXAROTOR_WITH_RATES = (
    TILTABLE_HEXAROTOR.replace('name = "tiltable-hexarotor"', 'name = "tilted-hexarotor-rates"')
    .replace("with a radial servo per unit and rate limits", "with thrust rate limits")
    .replace('tilt_axes = ["radial"]\ntilt_rate = 200.0\n', "")
)


@pytest.fixture
def vehicles(tmp_path):
    """``{"fixed": path, "tiltable": path}`` of two hexarotor files (rate limits given)."""
    fixed, tiltable = tmp_path / "fixed.toml", tmp_path / "tiltable.toml"
    fixed.write_text(FIXED_HEXAROTOR_WITH_RATES)
    tiltable.write_text(TILTABLE_HEXAROTOR)
    return {"fixed": str(fixed), "tiltable": str(tiltable)}


KIND_ARGS = {
    "force-set": ["--failed", "2"],
    "lhi": ["--step", "45"],
    "tilt-sweep": ["--failed", "2", "--alphas", "0,35"],
    "moments": ["--failed", "2"],
    "layout": ["--failed", "2"],
}


@pytest.mark.parametrize("kind", sorted(KIND_ARGS))
@pytest.mark.parametrize("which", ["fixed", "tiltable"])
def test_every_kind_renders_for_a_fixed_and_a_tiltable_vehicle(
    cli, tmp_path, vehicles, kind, which
):
    out = tmp_path / f"{kind}.png"
    code, stdout, stderr = cli(
        "plot", vehicles[which], "--kind", kind, *KIND_ARGS[kind], "--out", out, "--json"
    )
    assert code == 0, stderr
    info = json.loads(stdout)
    assert info["kind"] == kind and info["out"] == str(out)
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["fixed.toml", "tiltable.toml", out.name]
    )


@pytest.mark.parametrize("kind", ["moments", "layout", "tilt-sweep"])
def test_svg_and_pdf_by_the_extension(cli, tmp_path, kind):
    svg, pdf = tmp_path / "f.svg", tmp_path / "f.PDF"
    args = ["--failed", "3"]
    for target in (svg, pdf):
        code, _, err = cli("plot", "tilted-hexarotor", "--kind", kind, *args, "--out", target)
        assert code == 0, err
    root = ET.fromstring(svg.read_bytes())  # parses as XML
    assert root.tag == f"{SVG_NS}svg"
    assert pdf.read_bytes().startswith(b"%PDF-")
    assert pdf.read_bytes().rstrip().endswith(b"%%EOF")


@pytest.mark.parametrize("name", ["f.jpg", "f.eps", "f", "f.svg.txt"])
@pytest.mark.parametrize(
    "argv",
    [
        ["plot", "quadrotor-x", "--out"],
        ["simulate", "quadrotor-x", "--duration", "0.05", "--ideal", "--plot"],
    ],
    ids=["plot", "simulate"],
)
def test_another_extension_is_one_line_and_exit_2(cli, tmp_path, argv, name):
    code, out, err = cli(*argv, tmp_path / name)
    assert code == 2 and out == ""
    assert err.count("\n") == 1
    assert argv[-1] in err  # the option
    assert ".png, .svg, .pdf" in err  # the extensions allowed
    assert list(tmp_path.iterdir()) == []


def test_simulate_writes_svg_and_pdf(cli, tmp_path):
    for name in ("run.svg", "run.pdf"):
        code, out, err = cli(
            "simulate",
            "quadrotor-x",
            "--duration",
            "0.3",
            "--ideal",
            "--plot",
            tmp_path / name,
            "--json",
        )
        assert code == 0, err
        assert json.loads(out)["plot"]["format"] == name[-3:]
    assert ET.fromstring((tmp_path / "run.svg").read_bytes()).tag == f"{SVG_NS}svg"
    assert (tmp_path / "run.pdf").read_bytes().startswith(b"%PDF-")


# --- layout ---------------------------------------------------------------------------------------


def _ids(svg_path) -> set[str]:
    """The ids of an SVG's elements (matplotlib writes an artist's gid as its group's id)."""
    return {e.get("id") for e in ET.parse(svg_path).iter() if e.get("id")}


def test_layout_crosses_out_the_failed_rotors_only(cli, tmp_path):
    out = tmp_path / "layout.svg"
    code, stdout, err = cli(
        "plot", "tilted-hexarotor", "--kind", "layout", "--failed", "2,5", "--out", out, "--json"
    )
    assert code == 0, err
    ids = _ids(out)
    crossed = {int(i.split("-")[1]) for i in ids if i.startswith("failed-")}
    assert crossed == {2, 5}
    assert {f"rotor-{k}" for k in range(1, 7)} <= ids  # every rotor drawn, failed ones too
    assert {f"spin-{k}" for k in range(1, 7)} <= ids
    assert {f"tilt-{k}" for k in range(1, 7)} <= ids  # every axis is tilted (36 deg)
    rotors = {r["id"]: r for r in json.loads(stdout)["rotors"]}
    assert [rotors[k]["failed"] for k in range(1, 7)] == [False, True, False, False, True, False]
    # spin +1 turns clockwise seen from the tip of an upward axis: cw seen from above
    v = load_vehicle("tilted-hexarotor")
    for r in v.rotors:
        assert rotors[r.id]["spin_seen_from_above"] == ("cw" if r.spin > 0 else "ccw")
        horizontal = np.array(r.axis[:2]) / np.linalg.norm(r.axis[:2])
        assert np.allclose(rotors[r.id]["tilt_direction_body"], horizontal)
        assert math.isclose(rotors[r.id]["tilt_deg"], math.degrees(math.acos(r.axis[2])))


def test_layout_of_an_upright_vehicle_draws_no_tilt_arrows(cli, tmp_path):
    out = tmp_path / "quad.svg"
    code, _, err = cli("plot", "quadrotor-x", "--kind", "layout", "--out", out)
    assert code == 0, err
    ids = _ids(out)
    assert not any(i.startswith(("tilt-", "failed-")) for i in ids)
    assert {f"rotor-{k}" for k in range(1, 5)} <= ids


# --- moments --------------------------------------------------------------------------------------


def test_moment_set_is_the_control_authority_set_at_the_static_hover():
    """The drawn polytope's inscribed radius and axis supports are the numbers of
    control_authority at the static hover witness (its constant set held)."""
    from hoverkit.feasibility.force_sets.polytope import inscribed_radius, polytope_from_points
    from hoverkit.feasibility.static.verdict import static_hover
    from hoverkit.figures.moments import moment_set_picture

    intact = load_vehicle("tilted-hexarotor")
    v = intact.without({3})
    base = moment_set_picture(intact)
    pic = moment_set_picture(v, base)
    s = static_hover(v)
    assert np.allclose(pic.hover["hover_direction"], s.hover_direction, atol=1e-9)
    assert pic.hover["constant_set"] == s.constant_set == {6: 0.0}
    poly = polytope_from_points(pic.points)
    radius, _ = inscribed_radius(poly)
    a = pic.authority
    assert math.isclose(radius, a.moment_authority_nm, rel_tol=1e-9)
    for k, e in enumerate(np.eye(3)):
        name = ("roll", "pitch", "yaw")[k]
        assert math.isclose(poly.ray_extent(e), a.axis_nm[f"{name}+"], rel_tol=1e-9)
        assert math.isclose(poly.ray_extent(-e), a.axis_nm[f"{name}-"], rel_tol=1e-9)
    # the acceptance: at most 1 % of the intact vehicle's authority after a failure
    assert a.moment_authority_pct < 1.0
    assert math.isclose(
        a.moment_authority_pct,
        100 * a.moment_authority_nm / base.authority.moment_authority_nm,
        rel_tol=1e-12,
    )


def test_moments_json_names_the_hover_and_the_weakest_axis(cli, tmp_path):
    code, out, err = cli(
        "plot",
        "tilted-hexarotor",
        "--kind",
        "moments",
        "--failed",
        "3",
        "--out",
        tmp_path / "m.png",
        "--json",
    )
    assert code == 0, err
    info = json.loads(out)
    assert info["hover"]["source"].startswith("static hover witness")
    assert info["hover"]["constant_set"] == {"6": 0.0}
    pct = info["authority"]["axis_pct"]
    accel = info["authority"]["axis_rad_s2"]
    weakest = info["weakest_axis"]
    # the least angular acceleration (yaw, 1.16 rad/s²), not the least share of intact (roll-)
    assert weakest["name"] == "yaw+" and min(pct, key=pct.get) == "roll-"
    assert weakest["acceleration_rad_s2"] == pytest.approx(min(accel.values()), rel=1e-9)
    assert weakest["percent_of_intact"] == pytest.approx(pct[weakest["name"]])
    assert weakest["moment_nm"] == pytest.approx(info["authority"]["axis_nm"][weakest["name"]])
    assert info["exact"] is True and info["drawn"] == "solid"
    assert info["intact"]["moment_authority_nm"] > 100 * info["authority"]["moment_authority_nm"]


def test_moments_of_a_case_without_a_hover_is_bad_input(cli, tmp_path):
    code, out, err = cli(
        "plot", "quadrotor-x", "--kind", "moments", "--failed", "1", "--out", tmp_path / "m.png"
    )
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "no static hover" in err
    assert list(tmp_path.iterdir()) == []


def test_tiltable_moment_set_is_an_inner_hull_within_the_certified_radius(cli, tmp_path):
    """A tiltable vehicle's set is drawn from support points: its hull lies inside the set, so
    its inscribed radius is at most the certified one (plus its gap)."""
    from hoverkit.feasibility.force_sets.polytope import inscribed_radius, polytope_from_points
    from hoverkit.figures.moments import moment_set_picture

    v = load_vehicle("dual-tilt-trirotor").without({3})
    pic = moment_set_picture(v)
    assert pic.exact is False and pic.hover["source"].startswith("hover by tilting")
    radius, _ = inscribed_radius(polytope_from_points(pic.points))
    a = pic.authority
    assert 0.9 * a.moment_authority_nm < radius <= a.moment_authority_nm + a.gap_nm + 1e-6


# --- tilt sweep, LHI ------------------------------------------------------------------------------


def test_tilt_sweep_marks_the_design_point(cli, tmp_path):
    from hoverkit.feasibility.authority.moment_set import moment_condition_sweep

    code, out, err = cli(
        "plot",
        "tilted-hexarotor",
        "--kind",
        "tilt-sweep",
        "--failed",
        "2",
        "--out",
        tmp_path / "t.png",
        "--json",
    )
    assert code == 0, err
    design = json.loads(out)["design"]
    assert design["alpha_deg"] == pytest.approx(35.0) and design["beta_deg"] == pytest.approx(10)
    assert design["of_the_family"] is True
    swept = moment_condition_sweep(
        load_vehicle("tilted-hexarotor"), 2, np.radians([35.0]), np.radians([10.0])
    )[0, 0]
    assert design["condition"] == pytest.approx(swept, rel=1e-9)


def test_tilt_sweep_of_a_flat_design_marks_its_rank_deficiency(cli, tmp_path):
    code, out, err = cli(
        "plot",
        "collinear-hexarotor",
        "--kind",
        "tilt-sweep",
        "--failed",
        "1",
        "--out",
        tmp_path / "t.png",
        "--json",
    )
    assert code == 0, err
    design = json.loads(out)["design"]
    assert design["condition"] is None and design["alpha_deg"] == 0 == design["beta_deg"]


def test_lhi_of_fixed_rotors_is_one_value_without_a_scale(cli, tmp_path, vehicles):
    """Fixed rotors: the LHI does not depend on the attitude, drawn as one colour with the value
    in the legend (no colour bar over a made-up range, no min/max at one spot)."""
    out = tmp_path / "lhi.svg"
    code, stdout, err = cli(
        "plot", vehicles["fixed"], "--kind", "lhi", "--step", "30", "--out", out, "--json"
    )
    assert code == 0, err
    info = json.loads(stdout)
    assert info["constant"] is True
    assert info["min"]["lhi_nm_s"] == pytest.approx(info["max"]["lhi_nm_s"], rel=1e-9)
    text = out.read_text()
    assert f"LHI = {info['min']['lhi_nm_s']:.4g} N m/s wherever it hovers" in text
    assert "min " not in text and "max " not in text


def test_lhi_that_varies_has_its_scale_from_least_to_largest(cli, tmp_path):
    out = tmp_path / "lhi.svg"
    code, stdout, err = cli(
        "plot", "dual-tilt-trirotor", "--kind", "lhi", "--step", "30", "--out", out, "--json"
    )
    assert code == 0, err
    info = json.loads(stdout)
    assert info["constant"] is False
    text = out.read_text()
    assert text.count("min ") == 1 and text.count("max ") == 1
    assert "wherever it hovers" not in text


# --- the simulation plot --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recovery():
    """tilted-hexarotor, rotor 3 fails at 1 s (mapper, non-ideal): it climbs about 0.2 m while
    it drops under 0.02 m."""
    from hoverkit.sim.scenario import simulate

    return simulate(load_vehicle("tilted-hexarotor"), [(3, 1.0)], duration=3.0)


def test_altitude_excursion_reports_the_climb_as_well_as_the_drop(recovery):
    from hoverkit.sim.result import altitude_excursion_m

    ex = altitude_excursion_m(recovery)
    assert ex["altitude_loss_m"] == pytest.approx(recovery.altitude_loss_m, abs=1e-12)
    z = recovery.series.position[:, 2] - recovery.reference_position[2]
    after = recovery.series.t >= 1.0
    assert ex["climb_m"] == pytest.approx(z[after].max())
    assert ex["climb_m"] > 0.1 > 0.05 > ex["altitude_loss_m"]
    assert 1.0 <= ex["climb_at_s"] <= 3.0


def test_simulation_plot_speeds_in_rad_s_and_one_style_per_neighbour(recovery):
    from hoverkit.figures.recovery import recovery_figure

    fig, info = recovery_figure(recovery)
    assert info["climb_m"] > 0.1
    speeds = fig.axes[3]
    assert speeds.get_ylabel() == "rotor speed [rad/s]"
    lines = [ln for ln in speeds.get_lines() if ln.get_label().startswith("rotor")]
    assert len(lines) == 6
    wanted = recovery.series.speed_hz * 2 * math.pi
    assert max(ln.get_ydata().max() for ln in lines) == pytest.approx(wanted.max(), rel=0.02)
    styles = [(ln.get_linestyle(), ln.get_linewidth()) for ln in lines]
    # rotors whose traces coincide (the failed and the held one both at 0 from the switch on)
    # are told apart by their style
    after = recovery.series.t >= 1.2
    same = [
        (i, j)
        for i in range(6)
        for j in range(i + 1, 6)
        if np.allclose(wanted[after, i], wanted[after, j], atol=1.0)
    ]
    assert same and all(styles[i] != styles[j] for i, j in same)
    title = fig._suptitle.get_text()
    assert "climb / drop" in title and f"+{info['climb_m']:.3f}" in title
