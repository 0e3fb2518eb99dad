"""``hoverkit design optimize``: the optimum against brute force, the Pareto front against its
definition, the sensitivities against direct evaluations, an infeasible spec said so, a killed
run resumed without recomputing, the chosen vehicle file audited the same, bad specs refused."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

pq = pytest.importorskip("pyarrow.parquet")
pytest.importorskip("pymoo")

from kill_after import run_killed  # noqa: E402

from hoverkit.study.design import base_document  # noqa: E402
from hoverkit.study.engines import SweepJob, evaluate_batch  # noqa: E402
from hoverkit.study.optimize import SENSITIVITY_STEP, run_optimize, violation  # noqa: E402
from hoverkit.study.optimize_spec import read_optimize_spec  # noqa: E402

TILT_1D = """base = "tilted-hexarotor"
tolerate = 1
objectives = ["worst_authority"]
seed = 4
budget = 32
population = 8
requirements = false
[variables]
"ring.alpha" = [0.0, 60.0]
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path, read_optimize_spec(path)


def _job() -> SweepJob:
    base, path = base_document("tilted-hexarotor")
    return SweepJob(base=base, source=str(path), max_failures=1, requirements=False)


def _authority(job: SweepJob, points: list[dict]) -> list[float | None]:
    rows = evaluate_batch(job, list(enumerate(points)))
    return [
        r["worst_moment_authority_nm"] if (r["tolerates_failures"] or 0) >= 1 else None
        for r in rows
    ]


def test_one_tilt_optimum_matches_brute_force(tmp_path):
    """One variable, the ring's cant alpha (beta 10 deg): the optimum is at least the best of
    1-degree grid over the whole range (61 designs) in 34 evaluations at most, within a grid
    step of the grid's best point, and it is a local maximum (no better design one
    finite-difference step to either side)."""
    _, spec = _spec(tmp_path, TILT_1D)
    result = run_optimize(spec, tmp_path / "out", engine="inline")
    grid = [float(a) for a in range(61)]
    values = _authority(_job(), [{"ring.alpha": a} for a in grid])
    best_value = max(v for v in values if v is not None)
    best_alpha = grid[values.index(best_value)]
    assert result.status == "feasible"
    found = result.best_objectives["worst_authority"]
    assert found >= best_value * (1 - 1e-9)
    assert abs(result.best["ring.alpha"] - best_alpha) <= 1.0
    assert result.evaluations <= 34 and result.computed == result.designs
    step = SENSITIVITY_STEP * 60.0
    around = _authority(
        _job(), [{"ring.alpha": result.best["ring.alpha"] + s * step} for s in (-1, 1)]
    )
    assert all(v is None or v <= found * (1 + 1e-12) for v in around)
    (authority,) = [s for s in result.sensitivities if s.quantity == "worst_moment_authority_nm"]
    assert authority.forward <= 0 <= authority.backward  # a maximum, seen from both sides
    # the finite differences are the stated formula on the designs next to the optimum
    assert authority.forward == pytest.approx((around[1] - found) / step, rel=1e-9, abs=1e-12)
    assert authority.backward == pytest.approx((found - around[0]) / step, rel=1e-9, abs=1e-12)
    assert authority.step == step


def test_the_same_seed_gives_the_same_designs_on_every_engine(tmp_path):
    _, spec = _spec(tmp_path, TILT_1D.replace("budget = 32", "budget = 16"))
    inline = run_optimize(spec, tmp_path / "a", engine="inline")
    pool = run_optimize(spec, tmp_path / "b", engine="pool", workers=2)
    table = pq.read_table(tmp_path / "a" / "results.parquet").to_pylist()
    other = pq.read_table(tmp_path / "b" / "results.parquet").to_pylist()
    assert [(r["design"], r["ring.alpha"]) for r in table] == [
        (r["design"], r["ring.alpha"]) for r in other
    ]
    assert inline.best == pool.best
    seeded = run_optimize(replace(spec, seed=spec.seed + 1), tmp_path / "c", engine="inline")
    assert seeded.best["ring.alpha"] != inline.best["ring.alpha"]  # the seed is used


PARETO = """base = "tilted-hexarotor"
tolerate = 1
objectives = ["worst_authority", "max_thrust"]
seed = 2
budget = 32
population = 8
requirements = false
[variables]
"ring.alpha" = [10.0, 50.0]
"rotor_defaults.thrust[1]" = [6.0, 14.0]
"""


def test_the_pareto_front_is_every_undominated_feasible_design(tmp_path):
    _, spec = _spec(tmp_path, PARETO)
    result = run_optimize(spec, tmp_path / "out", engine="inline")
    assert result.status == "feasible" and result.method.startswith("NSGA-II")

    def key(row):
        return (-row["worst_moment_authority_nm"], row["max_thrust_n"])

    def dominates(a, b):
        return all(x <= y for x, y in zip(a, b, strict=True)) and a != b

    rows = [r for r in result.rows if not r["_sensitivity"]]  # the front is the search's
    assert {r["design"] for r in result.rows} - {r["design"] for r in rows} == set(
        result.sensitivity_designs
    )
    feasible = [r for r in rows if violation(r, 1, False) == 0.0]
    assert len(feasible) < len(rows)  # the thrust range crosses the tolerance threshold
    front_numbers = {r["design"] for r in result.pareto}
    expected = {
        r["design"] for r in feasible if not any(dominates(key(o), key(r)) for o in feasible)
    }
    assert front_numbers == expected and len(expected) >= 2
    assert result.best["design"] in front_numbers
    # an infeasible design is on no front, however good its objectives
    assert all(violation(r, 1, False) == 0.0 for r in result.pareto)
    from hoverkit.cli.optimize_commands import FRONT_SHOWN, optimize_report

    text = optimize_report(spec, result, [])
    listed = text.split("\n  Pareto front: ")[1].split("sensitivities")[0].splitlines()[3:]
    shown = [int(line.split()[0]) for line in listed if line.strip()]
    best_first = sorted(result.pareto, key=lambda r: (-r["worst_moment_authority_nm"], r["design"]))
    assert shown == [r["design"] for r in best_first][:FRONT_SHOWN]


INFEASIBLE = """base = "tilted-hexarotor"
tolerate = 1
objectives = ["worst_authority"]
seed = 1
budget = 16
population = 8
[variables]
"ring.alpha" = [0.0, 40.0]
[requirements]
roll_accel = 500.0
"""


def test_no_design_meets_the_requirements_is_an_answer_with_the_best_margin(cli, tmp_path):
    """500 rad/s^2 of roll after a failure: no cant of the tilted hexarotor's ring gives it
    (1.72 at the base design), so the answer is the design of least violation, its margin and
    the variable that limits it."""
    path, spec = _spec(tmp_path, INFEASIBLE)
    code, out, err = cli("design", "optimize", path, "--out", tmp_path / "out", "--engine",
                         "inline", "--quiet", "--no-plots")  # fmt: skip
    assert code == 0, err
    assert "infeasible: no evaluated design in the bounds meets the constraint" in out
    assert "limited by: ring.alpha" in out
    data = json.loads((tmp_path / "out" / "optimize.json").read_text())
    assert data["status"] == "infeasible"
    rows = pq.read_table(tmp_path / "out" / "results.parquet").to_pylist()
    assert rows and all(violation(r, 1, True) > 0 for r in rows)
    least = min(violation(r, 1, True) for r in rows)
    assert violation(data["best"], 1, True) == least
    margin = data["binding"]["constraint_margin"]
    assert margin["column"] == "worst_requirement_margin" and -1 < margin["value"] < 0
    assert margin["value"] == max(r["worst_requirement_margin"] for r in rows
                                  if r["tolerates_failures"] is not None)  # fmt: skip
    assert data["binding"]["binding_requirement"].startswith("roll")
    assert data["limiting"]["variable"] == "ring.alpha"
    assert (tmp_path / "out" / "optimum.toml").exists()  # the nearest design, to look at


def test_no_hover_with_a_failure_names_why_no_margin_exists(tmp_path):
    """6 x 4 N rotors: no single failure of the ring hovers within the thrust bounds at any
    cant, so the nearest design has no margin to differentiate, and the answer says so."""
    text = INFEASIBLE.replace("[requirements]\nroll_accel = 500.0\n", "")
    text = text.replace("[variables]", 'requirements = false\n[fixed]\n'
                        '"rotor_defaults.thrust[1]" = 4.0\n[variables]')  # fmt: skip
    _, spec = _spec(tmp_path, text)
    result = run_optimize(spec, tmp_path / "out", engine="inline")
    assert result.status == "infeasible"
    assert result.limiting["variable"] is None
    assert "do not hover within the thrust bounds" in result.limiting["reason"]
    assert all(r["_violation"] >= 1 for r in result.rows)


def test_the_chosen_design_is_a_vehicle_file_that_audits_the_same(cli, tmp_path):
    path, _ = _spec(tmp_path, TILT_1D.replace("budget = 32", "budget = 12"))
    out = tmp_path / "out"
    code, text, err = cli("design", "optimize", path, "--out", out, "--engine", "inline",
                          "--quiet", "--json")  # fmt: skip
    assert code == 0, err
    answer = json.loads(text)
    assert answer["status"] == "feasible"
    names = sorted(p.name for p in out.iterdir() if p.is_file())
    for name in ("optimum.toml", "optimize.json", "pareto.png", "pareto.svg", "parallel.png",
                 "parallel.svg", "results.parquet", "results.csv"):  # fmt: skip
        assert name in names
    assert (out / "pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "parallel.svg").read_text().lstrip().startswith("<?xml")
    code, audit_out, err = cli("audit", out / "optimum.toml", "--json")
    assert code == 0, err
    audited = json.loads(audit_out)
    worst = audited["worst_case"]["moment_authority_nm"]
    row = answer["best"]
    assert worst == pytest.approx(row["worst_moment_authority_nm"], rel=1e-5)
    code, check_out, err = cli("check", out / "optimum.toml", "--json")
    assert code == 0, err
    pytest.importorskip("jinja2")
    code, report_out, err = cli("report", out / "optimum.toml", "--out", out / "r.html")
    assert code == 0, err
    assert "tilted-hexarotor-optimized" in (out / "r.html").read_text(encoding="utf-8")


def test_a_killed_run_resumes_without_recomputing_stored_designs(tmp_path):
    """SIGKILL mid-way (right after the store holds 6 designs: tests/kill_after.py), run
    again: every stored design is read back, the rest computed, and the answer and the table
    are those of a run that was never stopped."""
    path, spec = _spec(tmp_path, TILT_1D.replace("budget = 32", "budget = 24"))
    out = tmp_path / "killed"
    run_killed(
        ["design", "optimize", path, "--out", out, "--engine", "inline", "--chunk-seconds", "0",
         "--quiet", "--no-plots"],
        rows=6,
    )  # fmt: skip
    parts = sorted((out / "parts").glob("part-*.parquet"))
    before = {r["design"]: r for p in parts for r in pq.read_table(p).to_pylist()}
    assert len(before) >= 6 and not (out / "results.parquet").exists()
    resumed = run_optimize(spec, out, engine="inline")
    assert resumed.reused == len(before)
    assert resumed.computed == resumed.designs - len(before)
    fresh = run_optimize(spec, tmp_path / "fresh", engine="inline")
    assert fresh.reused == 0 and resumed.best == fresh.best
    table = pq.read_table(out / "results.parquet").to_pylist()
    reference = pq.read_table(tmp_path / "fresh" / "results.parquet").to_pylist()
    assert [(r["design"], r["ring.alpha"]) for r in table] == [
        (r["design"], r["ring.alpha"]) for r in reference
    ]
    for row in table:  # the stored rows are the ones read back, not computed again
        if row["design"] in before:
            assert row == before[row["design"]]
    again = run_optimize(spec, out, engine="inline")  # a finished run: nothing to compute
    assert again.computed == 0 and again.best == fresh.best


REQUIREMENTS = """base = "tilted-hexarotor"
tolerate = 1
objectives = ["requirement_margin"]
seed = 1
budget = 16
population = 8
[variables]
"ring.beta" = [5.0, 40.0]
[requirements]
roll_accel = 2.0
pitch_accel = 2.0
"""


def test_requirements_grade_every_design_and_name_the_binding_one(tmp_path):
    _, spec = _spec(tmp_path, REQUIREMENTS)
    assert spec.requirements is not None
    result = run_optimize(spec, tmp_path / "out", engine="inline")
    rows = list(result.rows)
    margins = [r["worst_requirement_margin"] for r in rows]
    assert all(m is not None for m in margins)
    best = result.best_objectives["requirement_margin"]
    feasible = [r["worst_requirement_margin"] for r in rows if r["_violation"] == 0.0]
    if result.status == "feasible":
        assert best == max(feasible) and best >= 0
    else:
        assert not feasible and best < 0
    assert result.binding["binding_requirement"]
    column = result.binding["constraint_margin"]["column"]
    assert column == "worst_requirement_margin"
    quantities = {s.quantity for s in result.sensitivities}
    assert quantities == {"worst_requirement_margin"}


HEAD = 'base = "tilted-hexarotor"\n'
GOOD = 'objectives = ["worst_authority"]\n'
ALPHA = '[variables]\n"ring.alpha" = [0.0, 60.0]\n'


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (HEAD + "objectives = ['speed']\n" + ALPHA, "'speed' is not an objective"),
        (HEAD + GOOD + '[variables]\n"ring.alpha" = [40.0, 10.0]\n', "give low < high"),
        (HEAD + GOOD + '[variables]\n"ring.alpha" = [0.0]\n', "is not [low, high]"),
        (HEAD + GOOD + "budget = 2\n" + ALPHA, "budget: 2; give an integer in 4..1000000"),
        (HEAD + GOOD + "population = 40\nbudget = 20\n" + ALPHA, "exceed the budget 20"),
        (HEAD + GOOD + "colour = 1\n" + ALPHA, "colour: unknown key"),
        (HEAD + GOOD + '[variables]\n"ring.alhpa" = [0.0, 10.0]\n', "ring.alhpa"),
        ('base = "no-such-vehicle"\n' + GOOD + ALPHA, "no-such-vehicle"),
        (GOOD + ALPHA, "give base = a vehicle file or a bundled vehicle name"),
        (HEAD + GOOD + "[variables]\n", "give [variables] with key = [low, high]"),
        (HEAD + GOOD + ALPHA + '[[start]]\n"ring.beta" = 1.0\n', "['ring.beta'] are not variables"),
        (HEAD + GOOD + ALPHA + "[[start]]\n", "gives no value for ['ring.alpha']"),
        (
            HEAD + GOOD + ALPHA + '[[start]]\n"ring.alpha" = 70.0\n',
            "70.0: give a number in [0, 60]",
        ),
    ],
)
def test_a_bad_spec_is_one_line_and_exit_2_with_nothing_written(cli, tmp_path, text, message):
    path = tmp_path / "spec.toml"
    path.write_text(text, encoding="utf-8")
    code, out, err = cli("design", "optimize", path, "--out", tmp_path / "out")
    assert (code, out) == (2, ""), err
    assert len(err.splitlines()) == 1 and message in err, err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_the_grid_of_a_finished_run_is_not_a_resume_of_another_spec(cli, tmp_path):
    path, _ = _spec(tmp_path, TILT_1D.replace("budget = 32", "budget = 8"))
    code, _, err = cli("design", "optimize", path, "--out", tmp_path / "out", "--engine",
                       "inline", "--quiet", "--no-plots")  # fmt: skip
    assert code == 0, err
    path.write_text(TILT_1D.replace("budget = 32", "budget = 8").replace("seed = 4", "seed = 5"))
    code, out, err = cli("design", "optimize", path, "--out", tmp_path / "out", "--quiet")
    assert (code, out) == (2, "") and "holds the results of another spec" in err


# --- the acceptance runs (slow) ----------------------------------------------------
GRID_BEST_RUN = """base = "tilted-hexarotor"
tolerate = 1
objectives = ["worst_authority"]
seed = {seed}
budget = 160
population = 16
requirements = false
[variables]
"ring.alpha" = [0.0, 60.0]
"ring.beta" = [0.0, 60.0]
"""


@pytest.mark.slow
def test_ring_optimum_is_within_one_percent_of_a_dense_grid_in_a_tenth_of_its_evaluations(
    tmp_path,
):
    """alpha, beta of the ring in [0, 60] deg, worst single-failure authority: a 41 x 41 grid
    (1681 designs) against one optimisation of at most 168 evaluations."""
    job = _job()
    steps = [1.5 * k for k in range(41)]
    points = [{"ring.alpha": a, "ring.beta": b} for a in steps for b in steps]
    values = _authority(job, points)
    grid_best = max(v for v in values if v is not None)
    _, spec = _spec(tmp_path, GRID_BEST_RUN.format(seed=4))
    result = run_optimize(spec, tmp_path / "out", engine="pool", workers=2)
    assert result.status == "feasible"
    assert result.evaluations <= len(points) // 10
    assert result.best_objectives["worst_authority"] >= 0.99 * grid_best


def test_bench_optimize_gives_the_same_answer_on_one_and_two_workers(cli):
    code, out, err = cli("bench", "optimize", "--budget", "16", "--workers", "2", "--json")
    assert code == 0, err
    data = json.loads(out)
    one, two = data["ring"]
    assert (one["workers"], two["workers"]) == (1, 2)
    assert data["same_answer"] is True and one["best_point"] == two["best_point"]
    assert one["designs"] == two["designs"] > 0 and one["evaluations"] >= 16
    assert data["speedup"] == pytest.approx(one["wall_time_s"] / two["wall_time_s"])


def test_start_designs_are_the_first_generation(tmp_path):
    """A [[start]] design is evaluated first (design 0), and an optimum never falls below it."""
    text = TILT_1D.replace("budget = 32", "budget = 12") + '[[start]]\n"ring.alpha" = 41.25\n'
    _, spec = _spec(tmp_path, text)
    assert spec.start == ((41.25,),)
    result = run_optimize(spec, tmp_path / "out", engine="inline")
    rows = {r["design"]: r for r in result.rows}
    assert rows[0]["ring.alpha"] == 41.25
    assert result.best_objectives["worst_authority"] >= rows[0]["worst_moment_authority_nm"]
    plain = run_optimize(replace(spec, start=()), tmp_path / "plain", engine="inline")
    assert {r["design"]: r["ring.alpha"] for r in plain.rows}[0] != 41.25


@pytest.mark.slow
def test_six_per_rotor_cants_cannot_improve_the_ring_optimum_locally(tmp_path):
    """The ring optimum (alpha, beta shared), then the six per-rotor cants started from it
    (beta fixed at the ring's): the six-variable answer is no worse than the ring's, and the
    sensitivities there show why it is no better -- every rotor's cant, moved either way by
    the finite-difference step, lowers the worst-case authority (a kink of the least value
    over the failure sets: both one-sided derivatives point back to the ring design)."""
    _, ring = _spec(tmp_path, GRID_BEST_RUN.format(seed=4), "ring.toml")
    ring_result = run_optimize(ring, tmp_path / "ring", engine="pool", workers=2)
    alpha, beta = ring_result.best["ring.alpha"], ring_result.best["ring.beta"]
    ring_best = ring_result.best_objectives["worst_authority"]
    lines = [
        'base = "tilted-hexarotor"',
        "tolerate = 1",
        'objectives = ["worst_authority"]',
        "seed = 4",
        "budget = 96",
        "requirements = false",
        "[variables]",
        *(f'"rotor.{i}.alpha" = [-60.0, 60.0]' for i in range(1, 7)),
        "[fixed]",
        *(f'"rotor.{i}.beta" = {beta!r}' for i in range(1, 7)),
        "[[start]]",
        *(f'"rotor.{i}.alpha" = {alpha if i % 2 else -alpha!r}' for i in range(1, 7)),
    ]
    _, six = _spec(tmp_path, "\n".join(lines) + "\n", "six.toml")
    result = run_optimize(six, tmp_path / "six", engine="pool", workers=2)
    found = result.best_objectives["worst_authority"]
    assert found >= ring_best * (1 - 1e-9)
    at_start = all(
        result.best[f"rotor.{i}.alpha"] == (alpha if i % 2 else -alpha) for i in range(1, 7)
    )
    if at_start:  # nothing better was found: the start is a maximum along every cant
        authority = [s for s in result.sensitivities if s.quantity == "worst_moment_authority_nm"]
        assert len(authority) == 6
        assert all(s.forward < 0 < s.backward for s in authority)


def test_a_dask_local_cluster_runs_the_generations_and_gives_the_same_designs(tmp_path):
    """One LocalCluster for every generation (``--dask-local 2``): the designs, in order,
    are the inline run's, and the run ends with nothing on stderr (no worker traceback)."""
    pytest.importorskip("distributed")
    path, spec = _spec(tmp_path, TILT_1D.replace("budget = 32", "budget = 16"))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.run(
        [sys.executable, "-m", "hoverkit.cli.main", "design", "optimize", str(path), "--out",
         str(tmp_path / "dask"), "--dask-local", "2", "--quiet", "--no-plots", "--json"],
        capture_output=True, text=True, env=env, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    answer = json.loads(proc.stdout)
    assert answer["engine"] == "dask" and answer["workers"] == 2
    inline = run_optimize(spec, tmp_path / "inline", engine="inline")
    dask_rows = pq.read_table(tmp_path / "dask" / "results.parquet").to_pylist()
    inline_rows = pq.read_table(tmp_path / "inline" / "results.parquet").to_pylist()
    assert [(r["design"], r["ring.alpha"]) for r in dask_rows] == [
        (r["design"], r["ring.alpha"]) for r in inline_rows
    ]
    assert answer["best"]["ring.alpha"] == inline.best["ring.alpha"]


def test_design_optimize_help_imports_neither_numpy_nor_the_handler():
    probe = (
        "import json, sys\n"
        "from hoverkit.cli.main import main\n"
        "try:\n    main(['design', 'optimize', '--help'])\n"
        "except SystemExit as exc:\n    code = exc.code\n"
        "print(json.dumps([code, sorted(sys.modules)]), file=sys.stderr)\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, timeout=120
    )
    code, modules = json.loads(proc.stderr.strip().splitlines()[-1])
    assert code == 0 and proc.stdout.startswith("usage: hoverkit design optimize")
    assert "numpy" not in modules and "pymoo" not in modules
    assert "hoverkit.cli.optimize_parser" in modules
    assert "hoverkit.cli.optimize_commands" not in modules
    assert not [
        m for m in modules if m.startswith("hoverkit.study.") and m != "hoverkit.study.vocabulary"
    ]


@pytest.mark.parametrize("spec_file", ["folder", "fifo"])
def test_a_spec_that_is_no_regular_file_is_refused_unread(tmp_path, spec_file):
    """A sweep's and an optimisation's spec are read by one reader: a folder or a FIFO (which
    would block the read) is refused naming the path, for both."""
    from hoverkit.errors import VehicleFileError
    from hoverkit.study.spec import read_spec

    path = tmp_path / "spec.toml"
    if spec_file == "folder":
        path.mkdir()
    else:
        os.mkfifo(path)
    want = "a folder" if spec_file == "folder" else "not a regular file"
    for read in (read_spec, read_optimize_spec):
        with pytest.raises(VehicleFileError, match=f"{want}; give a spec file") as err:
            read(path)
        assert err.value.source == str(path)
