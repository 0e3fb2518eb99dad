"""``hoverkit design optimize``'s handler: the optimisation (:mod:`hoverkit.study.optimize`),
the files it writes into DIR and its report.  The parser is :mod:`.optimize_parser`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .exit_codes import EXIT_SIGINT, exit_code_for
from .optimize_parser import OUTPUT_FILES
from .options import require_extra
from .study_commands import engine_options

#: Pareto-front designs listed in the text report (all of them are in optimize.json)
FRONT_SHOWN = 12


def run_optimize_command(args: argparse.Namespace) -> int:
    """``hoverkit design optimize``: exit 0 when answered (a feasible design, or none in the
    bounds), 3 when no design could be evaluated, 130 on Ctrl-C (every finished design
    stored: run the command again to resume)."""
    require_extra("optimize", "pymoo")  # before anything is read or written
    require_extra("optimize", "pyarrow", why="the results store")
    engine, workers = engine_options(args)
    from hoverkit.study.optimize import optimize_job, run_optimize
    from hoverkit.study.optimize_spec import read_optimize_spec

    from .progress import Progress
    from .render import check_output_folder, print_json

    check_output_folder(args.out, OUTPUT_FILES, option="--out")
    spec = read_optimize_spec(args.spec)
    optimize_job(spec)  # the keys checked against the base before anything is written
    bar = Progress("hoverkit design optimize", unit="design", quiet=args.quiet)
    try:
        result = run_optimize(
            spec,
            args.out,
            engine=engine,
            workers=workers,
            scheduler=args.scheduler,
            chunk_seconds=args.chunk_seconds,
            progress=lambda done, total: bar(done, total),
        )
    except KeyboardInterrupt:
        bar.close()
        print(
            f"hoverkit design optimize: interrupted: {bar.done} designs stored in {args.out}; "
            "run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_SIGINT
    finally:
        bar.close()
    written = write_outputs(spec, result, args.out, plots=not args.no_plots)
    if args.json:
        print_json({**result.to_dict(), "files": written})
    else:
        print(optimize_report(spec, result, written))
    return exit_code_for(result.status)


def write_outputs(spec, result, out: str, *, plots: bool) -> list[str]:
    """Write optimize.json, optimum.toml and the figures into ``out``; the names written."""
    import json

    from hoverkit.results import jsonable
    from hoverkit.study.optimize import chosen_document
    from hoverkit.study.toml_text import document_toml

    from .render import write_files_atomically

    files: dict[str, str | bytes] = {
        "optimize.json": json.dumps(jsonable(result.to_dict()), indent=2) + "\n"
    }
    if result.best is not None:
        header = (
            f"design {result.best['design']} of 'hoverkit design optimize {spec.source}' "
            f"({result.status}; spec hash {result.spec_hash[:12]})"
        )
        files["optimum.toml"] = document_toml(chosen_document(spec, result.best), header)
    if plots and result.rows:
        files.update(figure_files(spec, result))
    write_files_atomically(out, files, "--out")
    return [str(Path(out) / name) for name in files]


def figure_files(spec, result) -> dict[str, bytes]:
    """pareto.png/.svg and parallel.png/.svg of the evaluated designs."""
    from hoverkit.figures.canvas import figure_bytes
    from hoverkit.figures.optimize_plots import draw_parallel, draw_pareto
    from hoverkit.study.optimize import constraint_margin
    from hoverkit.study.optimize_spec import OBJECTIVES

    rows = list(result.rows)
    feasible = [r["_violation"] == 0.0 for r in rows]
    axes = []
    for name in spec.objectives:
        objective = OBJECTIVES[name]
        axes.append((objective.column, f"{name} [{objective.unit}]", objective.maximize))
    if len(axes) == 1:
        column, _ = constraint_margin(rows[0], spec.requirements is not None)
        unit = "-" if column == "worst_requirement_margin" else "N"
        axes.append((column, f"{column} [{unit}]", True))
        front = _front_2d(rows, feasible, axes[0], axes[1])
    else:
        front = list(result.pareto)
    name = Path(spec.base).stem
    pareto = draw_pareto(
        rows,
        feasible=feasible,
        axes=(axes[0], axes[1]),
        front=front,
        chosen=result.best,
        title=f"{name}: {len(rows)} designs evaluated ({result.status})",
    )
    parallel = draw_parallel(
        rows,
        feasible=feasible,
        variables=spec.variables,
        objectives=tuple(axes[: len(spec.objectives)]),
        chosen=result.best,
        title=f"{name}: variables and objectives of {len(rows)} designs",
    )
    return {
        "pareto.png": figure_bytes(pareto, "png"),
        "pareto.svg": figure_bytes(pareto, "svg"),
        "parallel.png": figure_bytes(parallel, "png"),
        "parallel.svg": figure_bytes(parallel, "svg"),
    }


def _front_2d(rows, feasible, x, y) -> list[dict]:
    """The feasible rows that no other feasible row beats on both axes (each in its sense)."""

    def signed(row, axis):
        value = row.get(axis[0])
        return None if value is None else (-value if axis[2] else value)

    points = [
        (signed(r, x), signed(r, y), r)
        for r, ok in zip(rows, feasible, strict=True)
        if ok and signed(r, x) is not None and signed(r, y) is not None
    ]
    return [
        r
        for a, b, r in points
        if not any(c <= a and d <= b and (c < a or d < b) for c, d, _ in points)
    ]


def optimize_report(spec, result, written: list[str]) -> str:
    """The answer as text: what was asked, the answer, what binds, the sensitivities."""
    from hoverkit.number_format import fmt
    from hoverkit.study.optimize_spec import OBJECTIVES

    from .render import table

    goal = "; ".join(
        f"{'maximise' if OBJECTIVES[o].maximize else 'minimise'} {o} [{OBJECTIVES[o].unit}]"
        for o in spec.objectives
    )
    bounds = ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, lo, hi in spec.variables)
    need = f"every set of <= {spec.tolerate} failed rotors hovers statically"
    if spec.requirements is not None:
        need += f" and meets the flight requirements ({spec.requirements.describe()})"
    lines = [f"{Path(spec.base).stem}: {goal} over {bounds}", f"  constraint: {need}"]
    best = result.best
    if best is None:
        lines.append("  undetermined: no design could be evaluated (see the rows' error column)")
    else:
        values = ", ".join(f"{k} = {fmt(best[k], 6)}" for k in spec.keys)
        objectives = ", ".join(f"{o} {fmt(v)}" for o, v in result.best_objectives.items())
        if result.status == "feasible":
            what = "the chosen design of the Pareto front" if result.pareto else "the optimum"
            lines.append(f"  {what}: design {best['design']}: {values}")
            lines.append(f"    {objectives}")
        else:
            lines.append(
                "  infeasible: no evaluated design in the bounds meets the constraint; the "
                f"nearest is design {best['design']}: {values}"
            )
            lines.append(f"    {objectives}")
        binding = result.binding
        margin = binding["constraint_margin"]
        requirement = ""
        if binding["binding_requirement"]:
            requirement = (
                f", requirement {binding['binding_requirement']} (failed "
                f"{binding['binding_requirement_case'] or 'none'}: "
                f"{fmt(binding['binding_requirement_value'])})"
            )
        lines.append(
            f"  binding: worst failure case {binding['worst_case'] or 'none'} "
            f"({binding['worst_case_verdict']}), {margin['column']} {fmt(margin['value'])}"
            + requirement
        )
        at = binding["variables_at_bounds"]
        lines.append(
            "  at a bound: "
            + (", ".join(f"{k} ({side})" for k, side in at.items()) if at else "none")
        )
        if result.limiting is not None:
            limit = result.limiting
            lines.append(f"  limited by: {limit['variable'] or 'no variable'} ({limit['reason']})")
        if result.pareto:
            lines.append(
                f"  Pareto front: {len(result.pareto)} designs"
                + (
                    f" (the first {FRONT_SHOWN} by {spec.objectives[0]})"
                    if len(result.pareto) > FRONT_SHOWN
                    else ""
                )
            )
            columns = [OBJECTIVES[o].column for o in spec.objectives]
            first = OBJECTIVES[spec.objectives[0]]
            front = sorted(
                result.pareto,
                key=lambda r: (
                    -(r[first.column]) if first.maximize else r[first.column],
                    r["design"],
                ),
            )[:FRONT_SHOWN]
            header = ["design", *spec.keys, *spec.objectives]
            rows = [
                [r["design"], *(r[k] for k in spec.keys), *(r[c] for c in columns)] for r in front
            ]
            lines += ["    " + line for line in table(header, rows).splitlines()]
        rows = [
            [s.variable, s.quantity, fmt(s.forward), fmt(s.backward), fmt(s.step)]
            for s in result.sensitivities
        ]
        if rows:
            lines.append(
                f"  sensitivities (one-sided finite differences, step "
                f"{100 * result.sensitivity_step:g} % of each range; per unit of the variable):"
            )
            header = ["variable", "quantity", "forward", "backward", "step"]
            lines += ["    " + line for line in table(header, rows).splitlines()]
    lines.append(
        f"  {result.method}; {result.evaluations} evaluations, {result.designs} designs "
        f"({result.computed} computed now, {result.reused} stored before), engine "
        f"{result.engine}, {result.wall_time_s:.1f} s"
    )
    lines.append("  wrote " + ", ".join(Path(p).name for p in written) + f" in {result.out}")
    return "\n".join(lines)
