"""``hoverkit sweep``, ``compare``, ``design min-thrust`` and ``plot-sweep``: design studies
(:mod:`hoverkit.study`)."""

from __future__ import annotations

import argparse
import csv
import io
import os
import sys
from collections import Counter
from pathlib import Path

from hoverkit.arguments import in_range
from hoverkit.errors import OptionError
from hoverkit.feasibility.assumption_effects import assumption_lines
from hoverkit.feasibility.audit import failed_label
from hoverkit.feasibility.vocabulary import ROBUSTNESS
from hoverkit.number_format import fmt
from hoverkit.study.compare import CASE_FIELDS, SUMMARY_FIELDS, ComparisonResult, compare_designs
from hoverkit.study.design import base_document, get_key
from hoverkit.study.min_thrust import min_thrust
from hoverkit.study.row import COLUMNS
from hoverkit.study.spec import read_spec
from hoverkit.study.store import read_results
from hoverkit.study.sweep import run_sweep
from hoverkit.study.vocabulary import ROW_STATUSES

from .exit_codes import EXIT_OK, EXIT_SIGINT, EXIT_UNANSWERED, exit_code_for
from .hover_commands import audit_assumptions
from .options import (
    jobs_from_args,
    parse_floats,
    require_extra,
    vehicle_from_args,
)
from .progress import Progress
from .render import (
    check_output_folder,
    check_plot_path,
    markdown_table,
    plot_format,
    print_json,
    printable,
    table,
    write_atomically,
    write_whole,
)
from .requirement_options import requirements_from_args


def engine_options(args: argparse.Namespace) -> tuple[str, int | None]:
    """The engine and worker count of ``sweep``'s and ``design optimize``'s options (one-line
    errors for conflicts; ``--batch`` is the sweep's alone); the Dask engine needs the
    ``cluster`` extra (one line naming it, exit 2, when it is missing)."""
    engine = args.engine
    if args.dask_local is not None and args.scheduler is not None:
        raise OptionError("--dask-local starts a cluster, --scheduler uses one; give one of them")
    if args.dask_local is not None or args.scheduler is not None:
        flag = "--dask-local" if args.dask_local is not None else "--scheduler"
        if engine not in (None, "dask"):
            raise OptionError(f"{flag} runs on Dask; drop --engine {engine} or use --engine dask")
        engine = "dask"
    if args.dask_local is not None:
        in_range("--dask-local", args.dask_local, 1, 1024, hint="e.g. --dask-local 2")
    jobs = jobs_from_args(args, getattr(args, "command", None) or "sweep")
    if jobs is not None and engine not in (None, "pool"):
        raise OptionError(f"--jobs sizes the process pool; with --engine {engine} drop it")
    if getattr(args, "batch", None) is not None:
        in_range("--batch", args.batch, 1, 10**6, hint="e.g. --batch 50")
    in_range("--chunk-seconds", args.chunk_seconds, 0, 3600, unit="s", hint="e.g. 2")
    engine = engine or "pool"
    if engine == "dask":
        require_extra("cluster", "distributed", why="the Dask engine")
    return engine, args.dask_local if engine == "dask" else jobs


def run_sweep_command(args: argparse.Namespace) -> int:
    """``hoverkit sweep``: exit 0 when every design is answered, 3 when some is not, 130 on
    Ctrl-C (every finished design stored: run the command again to resume)."""
    require_extra("cluster", "pyarrow")  # the store, before anything is read or written
    engine, workers = engine_options(args)
    check_output_folder(args.out, option="--out")  # a real folder or none: no link followed
    spec = read_spec(args.spec)
    if args.plot:
        check_plot_path(args.plot, "--plot")
        _plot_axes(args, list(spec.keys))
    bar = Progress("hoverkit sweep", unit="design", quiet=args.quiet)
    try:
        result = run_sweep(
            spec,
            args.out,
            engine=engine,
            workers=workers,
            scheduler=args.scheduler,
            batch=args.batch,
            chunk_seconds=args.chunk_seconds,
            progress=bar,
        )
    except KeyboardInterrupt:
        bar.close()
        print(
            f"hoverkit sweep: interrupted: {bar.done} of {bar.total} designs stored in "
            f"{args.out}; run the same command again to resume",
            file=sys.stderr,
        )
        return EXIT_SIGINT
    finally:
        bar.close()
    if args.plot:
        _write_map(args, args.out, args.plot, "--plot")
    if args.json:
        print_json(result.to_dict())
    else:
        print(_sweep_report(result))
    if result.not_answered:  # exit 3 says why on stderr too, in one line
        print(
            f"hoverkit sweep: {result.not_answered} of {result.designs} designs not answered; "
            f"their status and error are in {os.path.join(args.out, 'results.csv')}",
            file=sys.stderr,
        )
        return EXIT_UNANSWERED
    return EXIT_OK


def _sweep_report(result) -> str:
    frame, manifest = read_results(result.out)
    lines = [
        _sweep_verdict(frame, manifest["spec"]),
        f"{result.designs} designs in {result.out} (results.parquet, results.csv): "
        f"{result.computed} computed now, {result.skipped} stored before",
        f"engine {result.engine}, "
        + (f"{result.workers} worker(s)" if result.workers else "the cluster's workers")
        + f", {result.batch_size} designs per "
        f"task, {result.tasks} tasks, {result.wall_time_s:.1f} s"
        + (
            f", {1e3 * result.seconds_per_design:.1f} ms per design (calibration)"
            if result.seconds_per_design
            else ""
        ),
    ]
    counts = Counter(frame.column("robustness").to_pylist())
    lines.append("robustness: " + ", ".join(f"{c} {counts.get(c, 0)}" for c in ROBUSTNESS))
    if spec_graded(manifest["spec"]):
        static = Counter(frame.column("static_robustness").to_pylist())
        lines.append(
            "by static hover alone: " + ", ".join(f"{c} {static.get(c, 0)}" for c in ROBUSTNESS)
        )
    statuses = Counter(frame.column("status").to_pylist())
    lines.append("status: " + ", ".join(f"{s} {statuses.get(s, 0)}" for s in ROW_STATUSES))
    return "\n".join(lines)


def spec_graded(spec: dict) -> bool:
    """Whether a stored sweep's spec graded its designs against flight requirements."""
    return spec.get("requirements", True) is not False


def _sweep_verdict(frame, spec: dict) -> str:
    """The sweep's first line: how many designs meet the flight requirements after every set of
    up to ``max_failures`` failed rotors, the worst and best margin, or the static-only count."""
    depth = spec.get("max_failures", 1)
    n = frame.num_rows
    if not spec_graded(spec):
        tolerated = frame.column("tolerates_failures").to_pylist()
        tolerant = sum(t is not None and t >= depth for t in tolerated)
        return (
            f"{tolerant} of {n} designs hover statically after every set of <= {depth} failed "
            "rotors (static hover alone: requirements = false)"
        )
    given = spec.get("requirements")
    where = (
        "each design's [requirements], else the defaults"
        if given in (True, None)
        else "the spec's [requirements] over each design's"
    )
    meets = frame.column("meets_requirements").to_pylist()
    margins = [m for m in frame.column("worst_requirement_margin").to_pylist() if m is not None]
    line = (
        f"{sum(m is True for m in meets)} of {n} designs meet the flight requirements ({where}) "
        f"with every set of <= {depth} failed rotors"
    )
    if margins:
        line += (
            f"; worst requirement margin {100 * min(margins):+.1f} % .. "
            f"{100 * max(margins):+.1f} % over the designs whose failure cases all hover"
        )
    return line


def run_compare(args: argparse.Namespace) -> int:
    """``hoverkit compare``: exit 0 when every audit is answered, else 3."""
    in_range("--max-failures", args.max_failures, 0, 16, hint="e.g. --max-failures 1")
    designs, requirements = [], []
    for name in args.vehicles:
        one = argparse.Namespace(**{**vars(args), "vehicle": name})
        requirements.append(requirements_from_args(one))
        designs.append((name, vehicle_from_args(one, apply_failed=False)))
    result = compare_designs(
        designs,
        max_failures=args.max_failures,
        force_sets=args.force_sets,
        relaxed=not args.no_relaxed,
        requirements=requirements,
    )
    effects = {  # each design's defaults, their effect on its worst case
        label: audit_assumptions(vehicle, audited, "highs")
        for label, (_, vehicle), audited in zip(result.labels, designs, result.audits, strict=True)
        if vehicle.assumptions
    }
    if args.json:
        record = result.to_dict()
        if effects:
            record["assumptions"] = effects
        print_json(record)
    elif args.format == "csv":
        write_whole(compare_csv(result))
    else:
        print(compare_report(result, markdown=args.format == "markdown"))
        for label, found in effects.items():
            print(f"\n{label}: " + "\n".join(assumption_lines(found)))
    return exit_code_for("solver_error" if result.status == "not_answered" else "answered")


#: the per-case columns of the text and Markdown tables: (field, header)
_CASE_COLUMNS = (
    ("verdict", "verdict"),
    ("meets_requirements", "requirements"),
    ("bound_margin_n", "bound margin N"),
    ("moment_authority_nm", "authority N m"),
    ("moment_authority_pct", "authority %"),
    ("weakest_axis", "weakest"),
    ("weakest_axis_rad_s2", "weakest rad/s²"),
)


def compare_verdict(result: ComparisonResult) -> str:
    """The comparison's first line: per design, whether every failure set of up to K rotors
    hovers and meets its flight requirements, and the binding requirement where it does not."""
    k = result.max_failures
    parts = []
    for label, audit_result in zip(result.labels, result.audits, strict=True):
        summary = result.summary[label]
        if audit_result.requirements is None:
            ok = summary["tolerates_failures"] >= k
            parts.append(
                f"{label} {'hovers' if ok else 'does not hover'} statically after every set of "
                f"<= {k} failed rotors (static hover alone)"
                if ok
                else f"{label} tolerates {summary['tolerates_failures']} failure(s) by static "
                "hover alone"
            )
            continue
        source = audit_result.requirements.source
        missing = audit_result.missing_requirements()
        if summary["tolerates_failures"] >= k and summary["meets_requirements"]:
            parts.append(
                f"{label} hovers and meets the flight requirements ({source}) after every set "
                f"of <= {k} failed rotors"
            )
        elif missing:
            failed, case = missing[0]
            where = failed_label(failed)
            parts.append(
                f"{label} misses the flight requirements ({source}) with {len(missing)} "
                f"failure set(s) (failed {where}: {case.grade.binding_check.phrase()})"
            )
        else:
            parts.append(
                f"{label} does not hover after some set of <= {k} failed rotors (tolerates "
                f"{summary['tolerates_failures']}; requirements: {source})"
            )
    return "; ".join(parts)


def _requirements_cell(value) -> str | None:
    return None if value is None else ("meets" if value else "MISSES")


def compare_report(result: ComparisonResult, *, markdown: bool = False) -> str:
    """The comparison as text (aligned tables) or Markdown: the verdict line, how the rotors
    were matched, the lined-up cases, any unmatched design's own cases, then the summary."""
    render = markdown_table if markdown else table
    lines = [compare_verdict(result)]
    lines += [m.describe() for m in result.matches[1:]]
    matched = [result.labels[k] for k in result.matched]
    by_id = {result.labels[k]: result.matches[k].by_id for k in result.matched}
    header = [f"failed ({result.labels[0]})"]
    for label in matched:
        if not by_id[label]:
            header.append(f"{label} failed")
        header += [f"{label} {h}" if f == "verdict" else h for f, h in _CASE_COLUMNS]
    rows = []
    for entry in result.cases:
        row = [failed_label(entry["failed"])]
        for label in matched:
            values = entry["by_design"][label]
            if not by_id[label]:
                row.append(failed_label(values["failed"]))
            row += [
                _requirements_cell(values[f]) if f == "meets_requirements" else values[f]
                for f, _ in _CASE_COLUMNS
            ]
        rows.append(row)
    blocks = ["\n".join(lines), render(header, rows)]
    for label, own in result.unmatched_cases.items():
        own_rows = [
            [failed_label(c["failed"])]
            + [
                _requirements_cell(c[f]) if f == "meets_requirements" else c[f]
                for f, _ in _CASE_COLUMNS
            ]
            for c in own
        ]
        blocks.append(
            f"{label}, by its own rotor ids (not matched):\n"
            + render([f"failed ({label})", *(h for _, h in _CASE_COLUMNS)], own_rows)
        )
    summary = result.summary
    summary_rows = [[k, *(summary[label][k] for label in result.labels)] for k in SUMMARY_FIELDS]
    blocks.append(render(["summary", *result.labels], summary_rows))
    return "\n\n".join(blocks)


def compare_csv(result: ComparisonResult) -> str:
    """One row per design and each of its failure sets: the first design's set it lines up
    with (``reference_failed``, empty for a design not matched), its own set (``failed``), the
    case's quantities, then the design's summary (numbers as numbers, empty cells for missing
    values)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(
        [
            "design",
            "reference_failed",
            "failed",
            *CASE_FIELDS,
            *(f"design_{k}" for k in SUMMARY_FIELDS),
        ]
    )
    summary = result.summary
    for label in result.labels:
        if label in result.unmatched_cases:
            pairs = [(None, c) for c in result.unmatched_cases[label]]
        else:
            pairs = [(e["failed"], e["by_design"][label]) for e in result.cases]
        for reference, values in pairs:
            if values["verdict"] is None:
                continue
            writer.writerow(
                [
                    label,
                    "" if reference is None else failed_label(reference),
                    failed_label(values["failed"]),
                    *(_cell(values[k]) for k in CASE_FIELDS),
                ]
                + [_cell(summary[label][k]) for k in SUMMARY_FIELDS]
            )
    return out.getvalue()


def _cell(value) -> str:
    return "" if value is None else str(value)


def run_min_thrust(args: argparse.Namespace) -> int:
    """``hoverkit design min-thrust``: exit 0 when answered (found or none in the scan), 3 when
    a case could not be answered."""
    in_range("--tolerate", args.tolerate, 0, 16, hint="e.g. --tolerate 1")
    if args.authority is not None:
        in_range("--authority", args.authority, 0, 100, unit="%", hint="e.g. 5")
    in_range("--scan-points", args.scan_points, 2, 10_000, hint="e.g. 48")
    in_range("--tolerance", args.tolerance, 0, 1, low_open=True, hint="e.g. 1e-4")
    in_range("--max-evaluations", args.max_evaluations, 1, 100_000, hint="e.g. 400")
    scan = tuple(parse_floats(args.scan, 2, "--scan")) if args.scan else None
    requirements = requirements_from_args(args)
    bar = Progress("hoverkit design min-thrust", unit="check", quiet=args.quiet)
    try:
        result = min_thrust(
            args.vehicle,
            tolerate=args.tolerate,
            authority_pct=args.authority,
            requirements=requirements,
            scan=scan,
            scan_points=args.scan_points,
            tolerance=args.tolerance,
            max_evaluations=args.max_evaluations,
            progress=bar,
        )
    finally:
        bar.close()
    if args.json:
        print_json(result.to_dict())
    else:
        print(_min_thrust_report(result))
    code = exit_code_for(result.status)
    if code:  # exit 3 says why on stderr too, in one line
        why = printable(result.reason or result.status)
        print(f"hoverkit design min-thrust: not answered: {why[:300]}", file=sys.stderr)
    return code


def _min_thrust_report(r) -> str:
    need = f"every set of <= {r.tolerate} failed rotors hovers statically"
    if r.requirements is not None:
        need += (
            f" and meets the flight requirements ({r.requirements.source}: "
            f"{r.requirements.describe()})"
        )
    if r.authority_pct is not None:
        need += f" with >= {r.authority_pct:g} % of the intact moment authority"
    lines = [f"{r.vehicle}: least rated thrust-to-weight such that {need}"]
    if r.status == "feasible":
        lo, hi = r.bracket
        lines.append(
            f"  T/W {r.thrust_to_weight:.4f} (max thrust {fmt(r.max_thrust_n)} N per rotor): "
            f"in the bracket ({lo:.5f}, {hi:.5f}], tolerance {r.tolerance:g}"
        )
        lines += _answer_lines(r)
    else:
        lines.append(f"  {r.status}: {r.reason}")
    lines.append(
        f"  the vehicle's own T/W {r.base_thrust_to_weight:.4f}; scanned {r.scan[0]:g}.."
        f"{r.scan[1]:g} in steps of {r.scan_step:.4g}; {r.evaluations} evaluations "
        f"(budget {r.max_evaluations})"
    )
    if r.failing_above:
        shown = ", ".join(f"{t:.4g}" for t in r.failing_above[:8])
        lines.append(f"  not monotone: grid points above the answer that fail: {shown}")
    if r.reason and r.status == "feasible":
        lines.append(f"  note: {r.reason}")
    if r.requirements is None:
        lines.append("  static hover alone (--no-requirements): flight requirements not graded")
    return "\n".join(lines)


def _answer_lines(r) -> list[str]:
    """The answer's binding requirement and the rotors its hovers hold at a thrust bound."""
    lines = []
    case = r.binding_case
    if case is not None:
        where = failed_label(case.failed)
        lines.append(
            f"  at the answer the binding requirement is {case.binding_phrase} "
            f"({100 * case.binding_relative_margin:+.1f} %), failed {where}"
        )
    held = r.rotors_at_bound
    if not held:
        lines.append("  at the answer's hovers no rotor sits at a thrust bound")
        return lines
    lines.append("  at the answer's hovers rotors sit at a thrust bound:")
    cases = {failed_label(c.failed): c for c in r.answer_cases}
    for label, rotors in held.items():
        c = cases[label]
        parts = [
            f"rotor {i} at its {side} bound {c.thrust_at_bound_n[i]:.4g} N"
            + (" (held)" if i in c.constant_set else "")
            for i, side in rotors.items()
        ]
        authority = (
            ""
            if c.moment_authority_pct is None
            else f"; moment authority {fmt(c.moment_authority_nm)} N m, "
            f"{c.moment_authority_pct:.3g} % of intact"
        )
        if c.weakest_axis_rad_s2 is not None:
            authority += f", weakest {c.weakest_axis} {c.weakest_axis_rad_s2:.3g} rad/s²"
        lines.append(f"    failed {label}: {', '.join(parts)}{authority}")
    return lines


def run_plot_sweep(args: argparse.Namespace) -> int:
    """``hoverkit plot-sweep``: exit 0 once the image is written."""
    require_extra("cluster", "pyarrow")  # the sweep's table
    check_plot_path(args.out, "--out")
    frame = _write_map(args, args.folder, args.out)
    if args.json:
        print_json({"out": str(args.out), "designs": len(frame), "x": args.x, "y": args.y})
    else:
        print(f"wrote {args.out}: {len(frame)} designs over {args.x} and {args.y}")
    return EXIT_OK


def _plot_axes(args: argparse.Namespace, keys: list[str]) -> tuple[str, str]:
    x = args.x or (keys[0] if keys else None)
    y = args.y or (keys[1] if len(keys) > 1 else None)
    for option, key in (("--x", x), ("--y", y)):
        if key is None:
            raise OptionError(f"{option}: the sweep has fewer than two axes; a map needs two")
        if key not in keys:
            raise OptionError(f"{option} {key!r} is not an axis of the sweep; give one of {keys}")
    return x, y


def _parse_at(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        try:
            out[key] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise OptionError(f"--at {item!r} is not KEY=VALUE with a number; e.g. mass=2.0")
    return out


def _write_map(args: argparse.Namespace, folder: str, out: str, option: str = "--out"):
    """Draw the map of the sweep in ``folder`` into ``out`` (``option`` names it in errors);
    returns the designs drawn."""
    from hoverkit.figures.canvas import figure_bytes
    from hoverkit.figures.sweep_map import draw_sweep_map
    from hoverkit.study.sweep_view import color_column, slice_rows

    frame, manifest = read_results(folder)
    keys = [k for k in manifest["columns"] if k not in COLUMNS and k != "design"]
    x, y = _plot_axes(args, keys)
    numeric = [k for k, (t, _) in COLUMNS.items() if t in ("float64", "int64")]
    color = color_column(args.color, numeric)
    base, _ = base_document(manifest["spec"]["base"])
    at = {k: get_key(base, k) for k in keys if k not in (x, y)}
    at = {
        k: (v if isinstance(v, int | float) else frame.column(k)[0].as_py()) for k, v in at.items()
    }
    given = _parse_at(args.at)
    for key in given:
        if key not in keys or key in (x, y):
            raise OptionError(
                f"--at {key!r} is not one of the sweep's other axes; give one of "
                f"{[k for k in keys if k not in (x, y)]}"
            )
    at.update(given)
    shown = slice_rows(frame, x, y, at)
    if not len(shown):
        raise OptionError(f"{folder}: no stored design at {at}; check --at")
    point = tuple(
        v if isinstance(v, int | float) else None for v in (get_key(base, x), get_key(base, y))
    )
    graded = spec_graded(manifest["spec"])
    what = "worst requirement margin" if graded else "robustness"
    title = f"{Path(manifest['spec']['base']).stem}: {what} over {x}, {y}"
    if at:
        title += "\n" + ", ".join(f"{k} = {v:g}" for k, v in at.items())
    fig = draw_sweep_map(shown, x=x, y=y, color=color, base_point=point, title=title)
    option = "--out" if out == getattr(args, "out", None) else "--plot"
    write_atomically(out, figure_bytes(fig, plot_format(out)), option)
    return shown
