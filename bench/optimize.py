"""``hoverkit bench optimize``: how fast ``design optimize`` evaluates designs, on one and on
two workers, and what the six-variable run costs.

1. *Evaluations per second*: the ring optimisation of the tilted hexarotor (``ring.alpha`` and
   ``ring.beta`` in 0..60 deg, the worst single-failure authority maximised, static hover
   alone, ``--budget`` evaluations, seed ``--seed``) run into a new folder on a process pool
   of one worker, then of ``--workers``: wall time, designs computed, designs per second and
   the speedup.  The same seed asks for the same designs on both, so both answers are the same
   (checked: exit 1 when they differ).
2. *Six per-rotor cants* (``--six``): ``rotor.1.alpha`` .. ``rotor.6.alpha`` in -60..60 deg,
   each rotor's ``beta`` fixed at the ring optimum's, on ``--workers``: wall time and the best
   worst-case authority against the ring optimum's (per-rotor designs break the ring's
   symmetry, so every failure set is analysed: a design costs about three ring designs).

Wall times depend on the machine and its load; the designs and answers do not.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK, EXIT_REQUIREMENT
from hoverkit.cli.options import JSON_HELP, require_extra
from hoverkit.cli.render import print_json, table
from hoverkit.number_format import fmt

RING_SPEC = {
    "base": "tilted-hexarotor",
    "tolerate": 1,
    "objectives": ["worst_authority"],
    "requirements": False,
    "variables": {"ring.alpha": [0.0, 60.0], "ring.beta": [0.0, 60.0]},
}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--budget",
        type=int,
        default=160,
        metavar="N",
        help="optimiser evaluations of the ring run (default 160: a tenth of a 41 x 41 grid)",
    )
    p.add_argument("--seed", type=int, default=4, metavar="S", help="the seed (default 4)")
    p.add_argument(
        "--workers", type=int, default=2, metavar="N", help="the second run's pool (default 2)"
    )
    p.add_argument(
        "--six",
        action="store_true",
        help="also run the six per-rotor cant variables on --workers (minutes)",
    )
    p.add_argument("--json", action="store_true", help=JSON_HELP)


def _run(spec, workers: int) -> dict:
    from hoverkit.study.optimize import run_optimize

    with tempfile.TemporaryDirectory(prefix="hoverkit-bench-optimize-") as folder:
        started = time.perf_counter()
        result = run_optimize(spec, Path(folder) / "out", engine="pool", workers=workers)
        wall = time.perf_counter() - started
    (objective,) = result.best_objectives.values()
    return {
        "workers": workers,
        "wall_time_s": wall,
        "designs": result.computed,
        "evaluations": result.evaluations,
        "designs_per_s": result.computed / wall if wall > 0 else None,
        "best": objective,
        "best_point": {k: result.best[k] for k in spec.keys} if result.best else None,
        "method": result.method,
    }


def run(args: argparse.Namespace) -> int:
    require_extra("optimize", "pymoo")
    require_extra("optimize", "pyarrow", why="the results store")
    in_range("--budget", args.budget, 8, 100_000, hint="e.g. 160")
    in_range("--seed", args.seed, 0, 2**32 - 1, hint="e.g. 4")
    in_range("--workers", args.workers, 1, 1024, hint="e.g. 2")
    from hoverkit.study.optimize_spec import default_population, parse_optimize_spec

    data = {**RING_SPEC, "seed": args.seed, "budget": args.budget, "population": 16}
    ring = parse_optimize_spec(data, "<bench ring spec>")
    runs = [_run(ring, 1), _run(ring, args.workers)]
    same = runs[0]["best_point"] == runs[1]["best_point"]
    out = {"ring": runs, "speedup": runs[0]["wall_time_s"] / runs[1]["wall_time_s"]}
    out["same_answer"] = same
    if args.six:
        beta = runs[1]["best_point"]["ring.beta"]
        alpha = runs[1]["best_point"]["ring.alpha"]
        variables = {f"rotor.{i}.alpha": [-60.0, 60.0] for i in range(1, 7)}
        fixed = {f"rotor.{i}.beta": beta for i in range(1, 7)}
        six = parse_optimize_spec(
            {
                **RING_SPEC,
                "seed": args.seed,
                "variables": variables,
                "fixed": fixed,
                "budget": 12 * default_population(6),
            },
            "<bench six-cant spec>",
        )
        result = _run(six, args.workers)
        result["ring_alpha_deg"], result["beta_deg"] = alpha, beta
        result["ring_best"] = runs[1]["best"]
        out["six"] = result
    if args.json:
        print_json(out)
    else:
        print(_report(out))
    return EXIT_OK if same else EXIT_REQUIREMENT


def _report(out: dict) -> str:
    rows = [
        [r["workers"], r["designs"], r["evaluations"], r["wall_time_s"], r["designs_per_s"],
         r["best"]]
        for r in out["ring"]
    ]  # fmt: skip
    header = ["workers", "designs", "evaluations", "wall s", "designs/s", "best N m"]
    lines = [
        "design optimize, tilted hexarotor ring (alpha, beta in 0..60 deg), worst single-failure "
        "authority:",
        table(header, rows),
        f"speedup {fmt(out['speedup'])}; same answer on both: {fmt(out['same_answer'])}; "
        f"{out['ring'][0]['method']}",
    ]
    six = out.get("six")
    if six:
        lines.append(
            f"six per-rotor cants (beta {fmt(six['beta_deg'])} deg) on {six['workers']} "
            f"workers: {six['designs']} designs in {fmt(six['wall_time_s'])} s "
            f"({fmt(six['designs_per_s'])} designs/s); best {fmt(six['best'])} N m against the "
            f"ring's {fmt(six['ring_best'])} N m"
        )
    return "\n".join(lines)
