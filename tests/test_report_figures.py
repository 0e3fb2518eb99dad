"""The report's first page and pictures (no browser): the failure classes are the symmetry orbits
of the audit's cases (each set once, the members of a class alike), the first page grades every
class against the flight requirements as the audit does, the moment-set slices are the set cut
by the body planes (their reach the per-axis authority, the ball the nearest facet), and the
captions say what the figures draw; the page's Content-Security-Policy hashes exactly its
inline code."""

from __future__ import annotations

import math
import re
from itertools import combinations

import numpy as np
import pytest

from hoverkit.feasibility.audit import failed_label
from hoverkit.formats.loading import load_vehicle
from hoverkit.model.requirements import FlightRequirements
from hoverkit.model.symmetry import rotor_symmetries
from hoverkit.report import csp, svg
from hoverkit.report.html import class_row, render_html
from hoverkit.report.model import build_report, failure_classes, requirements_verdict
from hoverkit.report.slices import SLICE_PLANES, convex_hull, plane_slice

#: Body axis index -> the name of its signed authorities.
AXIS = ("roll", "pitch", "yaw")


@pytest.fixture(scope="module")
def graded():
    """The tilted hexarotor, every set of up to 2 rotors, graded against roll, pitch >= 4 and
    yaw >= 1 rad/s^2 and 20 % headroom."""
    req = FlightRequirements(
        roll_accel_rad_s2=4, pitch_accel_rad_s2=4, yaw_accel_rad_s2=1, thrust_headroom=0.2
    )
    return build_report(
        load_vehicle("tilted-hexarotor"),
        "tilted-hexarotor",
        max_failures=2,
        jobs=1,
        requirements=req,
        requirement_options=("--require-accel", "roll=4,pitch=4,yaw=1"),
    )


@pytest.fixture(scope="module")
def graded_page(graded) -> str:
    return render_html(graded)


def test_the_classes_are_the_symmetry_orbits_each_set_once(graded):
    classes = failure_classes(graded)
    sets = [c.failed for fc in classes for c in fc.cases]
    n = graded.vehicle.n
    assert sorted(sets) == sorted(
        tuple(sorted(f)) for k in range(3) for f in combinations(graded.vehicle.ids, k)
    )
    assert len(sets) == sum(math.comb(n, k) for k in range(3))
    symmetries = rotor_symmetries(graded.vehicle)
    for fc in classes:
        first = set(fc.first.failed)
        images = {tuple(sorted(s.image[i] for i in first)) for s in symmetries}
        assert {c.failed for c in fc.cases} == images  # the whole orbit and nothing else
        assert len(symmetries) % fc.size == 0
        for c in fc.cases:  # what the symmetry carries over is the same for every member
            assert c.verdict == fc.first.verdict
            if c.hovers:
                assert c.moment_authority_nm == pytest.approx(
                    fc.first.moment_authority_nm, rel=1e-6
                )
    assert any(fc.size == 6 for fc in classes) and len(classes) < len(sets)


def test_a_row_per_class_folded_with_its_count_and_graded_as_the_audit(graded, graded_page):
    classes = failure_classes(graded)
    rows = re.findall(r'<tr id="row-(case-[\w-]+)" data-members="([^"]*)"', graded_page)
    assert len(rows) == len(classes)
    for fc, (anchor, members) in zip(classes, rows, strict=True):
        assert members.split("; ") == [failed_label(c.failed) for c in fc.cases]
        row = class_row(graded, fc)
        assert row["times"] == fc.size
        if fc.size > 1:
            assert f"&times; {fc.size}</span>" in graded_page.split(f'id="row-{anchor}"')[1][:400]
        assert row["meets"] == ("yes" if all(c.flies for c in fc.cases) else "no")
        a = fc.worst.authority
        if a is not None:  # per axis: the least acceleration over the signs and the class
            least = min(
                c.authority.axis_rad_s2[f"{axis}{s}"]
                for c in fc.cases
                for axis in ("pitch",)
                for s in "+-"
            )
            assert float(row["accel"][1]["sort"]) == pytest.approx(least, rel=1e-12)


def test_the_requirements_verdict_counts_the_sets_as_the_audit_grades_them(graded):
    v = requirements_verdict(graded.audit)
    failed = [c for c in graded.audit.cases if c.failed]
    assert v["sets"] == len(failed)
    assert v["fly"] == sum(c.flies for c in failed)
    assert v["no_hover"] == sum(not c.hovers for c in failed)
    assert v["miss"] == sum(c.hovers and not c.flies for c in failed)
    assert v["fly"] + v["no_hover"] + v["miss"] == v["sets"]
    assert v["status"] == ("meets" if v["fly"] == v["sets"] else "misses")
    assert v["text"].startswith("DOES NOT MEET") == (v["status"] == "misses")
    assert f"{v['sets'] - v['fly']} of {v['sets']} failure sets" in v["text"]


def test_the_commands_carry_the_requirements(graded):
    assert "--require-accel roll=4,pitch=4,yaw=1" in graded.commands[0]
    assert "--require-accel roll=4,pitch=4,yaw=1" in graded.commands[1]


def _hulls(report):
    for c in report.audit.cases:
        found = svg.moment_slices(report.case_vehicle(c), c) if c.hovers else None
        if found is not None:
            yield c, *found


def test_a_slice_reaches_the_pure_moment_about_each_axis_and_holds_the_ball(graded):
    seen = 0
    for case, hull, slices in _hulls(graded):
        a = case.authority
        assert min(-hull.offsets) == pytest.approx(a.moment_authority_nm, rel=1e-6, abs=1e-9)
        for sl in slices:
            for (axis, sign), t in sl.reach.items():
                name = f"{AXIS[axis]}{'+' if sign > 0 else '-'}"
                assert t == pytest.approx(a.axis_nm[name], rel=1e-6, abs=1e-9)
                assert t >= a.moment_authority_nm * (1 - 1e-9)
        seen += 1
    assert seen >= 3


def _inside_polygon(poly: np.ndarray, p: np.ndarray) -> bool:
    """Whether ``p`` is inside the counter-clockwise convex ``poly``."""
    edges = np.roll(poly, -1, axis=0) - poly
    rel = p - poly
    return bool(np.all(edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0] >= 0))


def test_a_slice_is_the_set_cut_by_the_plane_not_its_projection(graded):
    rng = np.random.default_rng(3)
    case = graded.case((1,))
    hull, slices = svg.moment_slices(graded.case_vehicle(case), case)
    for sl in slices:
        i, j, k = sl.axes
        half = 1.2 * float(np.abs(sl.polygon).max())
        checked = 0
        for uv in rng.uniform(-half, half, size=(4000, 2)):
            x = np.zeros(3)
            x[i], x[j] = uv
            depth = float(np.max(hull.normals @ x + hull.offsets))
            if abs(depth) < 1e-6 * hull.size:
                continue  # on the boundary to round-off: either answer is right
            assert _inside_polygon(sl.polygon, uv) == (depth < 0), (sl.axes, uv)
            checked += 1
        assert checked > 3000
    # the marginal axis: the projection reaches far further than the slice (the old pictures)
    roll_pitch = slices[0]
    projected = float(np.abs(hull.vertices[:, 1]).max())
    assert projected > 20 * max(roll_pitch.reach[(1, 1)], roll_pitch.reach[(1, -1)])


def test_a_flat_set_has_no_slices():
    square = np.array([[x, y, 0.0] for x in (-1, 1) for y in (-1, 1)])
    assert convex_hull(square) is None
    cube = np.array([[x, y, z] for x in (-1, 2) for y in (-1, 1) for z in (-3, 1)], dtype=float)
    hull = convex_hull(cube)
    sl = plane_slice(hull, SLICE_PLANES[0])
    assert sl.reach == {(0, 1): 2.0, (0, -1): 1.0, (1, 1): 1.0, (1, -1): 1.0}
    assert sorted(map(tuple, np.round(sl.polygon, 12))) == [(-1, -1), (-1, 1), (2, -1), (2, 1)]


def test_the_slice_caption_says_what_the_figure_draws(graded):
    for case in (graded.case(()), graded.case((1,))):
        drawn, caption = svg.moment_slices_svg(graded.case_vehicle(case), case, "t")
        panels = drawn.count('class="slice"')
        assert drawn.count('class="ball"') == panels and panels in (3, 6)
        assert ("lower row" in caption) == (panels == 6)
        assert f"radius {svg._fmt(case.authority.moment_authority_nm)} N m" in caption
        for axis, nm in re.findall(r'data-axis="(\w+[+-])" data-nm="([^"]+)"', drawn):
            sign = "+" if axis.endswith("+") else "\u2212"
            assert f"{axis[:-1]} " in caption and f"{sign}{svg._fmt(float(nm))}" in caption
            assert float(nm) == pytest.approx(case.authority.axis_nm[axis], rel=1e-9)
        assert "not projections" in caption


def test_the_recovery_caption_names_each_line_as_it_is_drawn():
    from hoverkit.figures.captions import figure_caption, vertical_lines
    from hoverkit.figures.recovery import recovery_figure
    from hoverkit.sim.scenario import simulate

    run = simulate(load_vehicle("tilted-hexarotor"), {1: 1.0}, duration=3.0)
    fig, _ = recovery_figure(run)
    caption = figure_caption(fig)
    lines = vertical_lines(fig)
    assert ("solid", "black", 1.0) in lines  # the failure as drawn ...
    assert "the solid black line: rotor 1 fails, 1 s" in caption  # ... and as captioned
    for style, colour, _ in lines:
        assert f"the {style} {colour} line" in caption
    labels = [ax.get_ylabel() for ax in fig.axes if ax.get_ylabel()]
    assert caption.startswith("Panels, top to bottom: ") and all(lb in caption for lb in labels)
    assert "dashed failure" not in caption and "dotted detection" not in caption


def test_the_policy_allows_exactly_the_pages_inline_code(graded_page):
    policy = re.search(r'http-equiv="Content-Security-Policy" content="([^"]+)"', graded_page)
    policy = policy.group(1).replace("&#39;", "'")
    assert policy.startswith("default-src 'none'; script-src 'sha256-")
    scripts = re.findall(r"<script>(.*?)</script>", graded_page, re.S)
    styles = re.findall(r"<style>(.*?)</style>", graded_page, re.S)
    assert scripts and styles
    script_src = policy.split("script-src ")[1].split(";")[0].split()
    style_src = policy.split("style-src ")[1].split(";")[0].split()
    assert sorted(script_src) == sorted({csp.source_hash(s) for s in scripts})
    assert sorted(style_src) == sorted({csp.source_hash(s) for s in styles})
    # a hash policy blocks style attributes and inline handlers: the page has none
    assert not re.search(r"<[^>]+\sstyle=", graded_page)
    assert not re.search(r"<[^>]+\son[a-z]+=", graded_page)
    assert csp.PLACEHOLDER not in graded_page


def test_style_attributes_become_presentation_attributes():
    out = csp.presentation_attributes(
        '<svg><style>*{stroke-linejoin: round}</style><path style="fill: #fff; stroke-width: 0.8"'
        "/></svg>"
    )
    assert out == '<svg stroke-linejoin="round"><path fill="#fff" stroke-width="0.8"/></svg>'


@pytest.mark.slow
def test_the_class_row_gives_the_closed_loop_answers_of_its_sets():
    """The critical delay and the Monte Carlo's recovery probability of the flown set."""
    from dataclasses import replace

    from hoverkit.sim.closed_loop_audit import ClosedLoopOptions, closed_loop_audit

    vehicle = load_vehicle("tilted-hexarotor")
    report = build_report(vehicle, "tilted-hexarotor", jobs=1)
    options = ClosedLoopOptions(duration_s=4.0, runs=3, max_delay_s=0.02)
    flown = closed_loop_audit(vehicle, options=options, rotors=(1,), jobs=1)
    report = replace(report, closed_loop=flown)
    (single,) = [fc for fc in failure_classes(report) if fc.first.failed == (1,)]
    row = class_row(report, single)
    (case,) = flown.cases
    mc = case.monte_carlo
    assert row["recovered"] == f"rotor 1: {mc.text()}"  # the Monte Carlo's, not one run's
    delay = case.critical_detection_delay_s
    assert row["delay"] == ("none recovers" if delay is None else f"{1000 * delay:.0f}")
    lo, hi = mc.interval
    assert mc.runs == 3 and 0 <= lo <= mc.recovery_probability <= hi <= 1
