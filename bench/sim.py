"""``hoverkit bench sim``: the closed-loop figures against their targets.

Two figures, each the wall time of the library call in this process (imports and the warm-up
run excluded; the median of ``--repeat`` runs for the simulation), with the CPU time of this
process and its workers beside it (on a shared machine the wall time also measures the load):

* a 20 s simulation of the hummingbird at 500 Hz with the non-idealities of Michieletto et al.
  Sec. VI on, rotor 4 failing at 2 s (the spinning hover of Mueller & D'Andrea): target 3 s;
* ``audit tilted-hexarotor --closed-loop``: every single failure flown, with the critical
  detection delay by bisection (:func:`hoverkit.sim.closed_loop_audit.closed_loop_audit`), on
  ``--jobs`` processes: target 60 s;
* a 20 s simulation of the tilted hexarotor, rotor 3 failing at 2 s, with every disturbance on
  (5 m/s wind, moderate Dryden turbulence, a 3 m/s gust, typical model mismatch, a motor rate
  limit, the residual detector): target 3 s;
* with ``--monte-carlo``: ``audit tilted-hexarotor --closed-loop --runs N --wind 5``, every
  single failure's bisection at seed 0 and its Monte Carlo of ``--mc-runs`` runs (default 100)
  in 5 m/s wind from a drawn direction, the residual detector on, the cases spread over
  ``--jobs`` processes: target 180 s.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time

from hoverkit.arguments import in_range
from hoverkit.cli.exit_codes import EXIT_OK
from hoverkit.cli.options import add_jobs_argument, available_cores, jobs_from_args
from hoverkit.cli.render import print_json, table
from hoverkit.formats.loading import load_vehicle
from hoverkit.sim.closed_loop_audit import closed_loop_audit
from hoverkit.sim.scenario import simulate

#: The targets [s] of issue-stated performance figures.
SIMULATION_TARGET_S = 3.0
AUDIT_TARGET_S = 60.0
DISTURBED_TARGET_S = 3.0
MONTE_CARLO_TARGET_S = 180.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``hoverkit bench sim``."""
    parser.add_argument(
        "--repeat",
        type=int,
        default=3,
        metavar="N",
        help="timed simulations, >= 1; the median is reported (default 3)",
    )
    add_jobs_argument(parser)
    parser.add_argument(
        "--no-audit",
        action="store_true",
        help="time the simulation only (the audit takes about a minute; default: both)",
    )
    parser.add_argument(
        "--monte-carlo",
        action="store_true",
        help="also time audit tilted-hexarotor --closed-loop --runs N --wind 5: its 6 single "
        "failures, --mc-runs runs each (minutes; default: off)",
    )
    parser.add_argument(
        "--mc-runs",
        type=int,
        default=100,
        metavar="N",
        help="runs per failure of --monte-carlo, >= 1 (default 100)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def _figure(name: str, wall: float, cpu: float, target: float, detail: str) -> dict:
    return {
        "figure": name,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "target_s": target,
        "within_target": wall <= target,
        "detail": detail,
    }


def _cpu_s() -> float:
    """CPU time [s] of this process and of its finished worker processes."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def time_simulation(repeat: int) -> dict:
    """The median wall time [s] of the hummingbird's 20 s spinning-hover recovery."""
    vehicle = load_vehicle("hummingbird")
    simulate(vehicle, [(4, 0.5)], duration=1.0)  # warm-up: imports, relaxed-hover search
    walls, cpus, loops, status = [], [], [], ""
    for _ in range(repeat):
        start, cpu = time.perf_counter(), _cpu_s()
        result = simulate(vehicle, [(4, 2.0)], duration=20.0, rate_hz=500.0)
        walls.append(time.perf_counter() - start)
        cpus.append(_cpu_s() - cpu)
        loops.append(result.loop_wall_time_s)
        status = result.status
    return _figure(
        "simulate hummingbird --failed 4@2 (20 s, 500 Hz, non-idealities)",
        statistics.median(walls),
        statistics.median(cpus),
        SIMULATION_TARGET_S,
        f"{status}; control loop {statistics.median(loops):.2f} s; median of {repeat}",
    )


def time_audit(jobs: int) -> dict:
    """The wall time [s] of the tilted hexarotor's closed-loop audit on ``jobs`` processes."""
    vehicle = load_vehicle("tilted-hexarotor")
    start, cpu = time.perf_counter(), _cpu_s()
    audit = closed_loop_audit(vehicle, jobs=jobs)
    wall, cpu = time.perf_counter() - start, _cpu_s() - cpu
    runs = sum(c.runs for c in audit.cases)
    delays = ", ".join(
        f"{c.failed[0]}: {1000 * c.critical_detection_delay_s:g}"
        for c in audit.cases
        if c.critical_detection_delay_s is not None
    )
    return _figure(
        "audit tilted-hexarotor --closed-loop",
        wall,
        cpu,
        AUDIT_TARGET_S,
        f"{len(audit.cases)} cases, {runs} runs, {jobs} jobs; critical delay ms {delays}",
    )


def time_disturbed(repeat: int) -> dict:
    """The median wall time [s] of a 20 s run with every disturbance on."""
    import dataclasses

    from hoverkit.sim.detector import DetectorOptions
    from hoverkit.sim.disturbance import Disturbances, Gust, ModelMismatch
    from hoverkit.sim.plant import NonIdealities

    vehicle = load_vehicle("tilted-hexarotor")
    air = Disturbances(
        wind_m_s=(5.0, 0.0, 0.0),
        turbulence="moderate",
        gusts=(Gust(speed_m_s=3.0, start_s=10.0, duration_s=1.0),),
        mismatch=ModelMismatch.typical(),
    )
    nonideal = dataclasses.replace(NonIdealities(), motor_rate_limit_rad_s2=2e4)
    kwargs = {"disturbances": air, "nonideal": nonideal, "detector": DetectorOptions()}
    simulate(vehicle, [(3, 0.5)], duration=1.0, **kwargs)  # warm-up
    walls, cpus, status = [], [], ""
    for _ in range(repeat):
        start, cpu = time.perf_counter(), _cpu_s()
        result = simulate(vehicle, [(3, 2.0)], duration=20.0, **kwargs)
        walls.append(time.perf_counter() - start)
        cpus.append(_cpu_s() - cpu)
        status = result.status
    return _figure(
        "simulate tilted-hexarotor --failed 3@2, every disturbance on (20 s)",
        statistics.median(walls),
        statistics.median(cpus),
        DISTURBED_TARGET_S,
        f"{status}; median of {repeat}",
    )


def time_monte_carlo(runs: int, jobs: int) -> dict:
    """The wall time [s] of ``audit tilted-hexarotor --closed-loop --runs N --wind 5``."""
    from hoverkit.sim.closed_loop_audit import ClosedLoopOptions

    vehicle = load_vehicle("tilted-hexarotor")
    options = ClosedLoopOptions(runs=runs, wind_m_s=5.0)
    start, cpu = time.perf_counter(), _cpu_s()
    audit = closed_loop_audit(vehicle, options=options, jobs=jobs)
    wall, cpu = time.perf_counter() - start, _cpu_s() - cpu
    texts = [f"{c.failed[0]}: {c.monte_carlo.recovered}/{c.monte_carlo.runs}" for c in audit.cases]
    flown = sum(c.runs + c.monte_carlo.runs for c in audit.cases)
    return _figure(
        f"audit tilted-hexarotor --closed-loop --runs {runs} --wind 5 (6 single failures)",
        wall,
        cpu,
        MONTE_CARLO_TARGET_S,
        f"{jobs} jobs, {flown} runs; recovered " + ", ".join(texts),
    )


def run(args: argparse.Namespace) -> int:
    """``hoverkit bench sim``."""
    in_range("--repeat", args.repeat, 1, None, hint="e.g. --repeat 3")
    jobs = jobs_from_args(args, "bench sim") or available_cores()
    in_range("--mc-runs", args.mc_runs, 1, None, hint="e.g. --mc-runs 100")
    figures = [time_simulation(args.repeat), time_disturbed(args.repeat)]
    if not args.no_audit:
        figures.append(time_audit(jobs))
    if args.monte_carlo:
        figures.append(time_monte_carlo(args.mc_runs, jobs))
    if args.json:
        print_json({"figures": figures})
        return EXIT_OK
    rows = [
        (
            f["figure"],
            f"{f['wall_time_s']:.2f}",
            f"{f['cpu_time_s']:.2f}",
            f"{f['target_s']:g}",
            "yes" if f["within_target"] else "NO",
            f["detail"],
        )
        for f in figures
    ]
    print(table(["figure", "wall s", "cpu s", "target s", "within", "detail"], rows))
    print(
        "\nwall time against the target; cpu: this process and its workers (on a machine "
        "shared with other work, wall exceeds cpu / jobs)"
    )
    return EXIT_OK
