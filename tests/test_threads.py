"""What a process keeps between analyses (the HiGHS instance, the last vehicle's rotor
symmetries, the last moment sets) is kept per thread or replaced whole: analyses run in threads
at once answer exactly as one after another."""

from __future__ import annotations

import threading

from hoverkit.model.requirements import DEFAULT_REQUIREMENTS
from hoverkit.study.design import base_document, build_design
from hoverkit.study.row import design_row
from hoverkit.study.spec import parse_spec


def _designs(count: int):
    spec = parse_spec(
        {
            "base": "tilted-hexarotor",
            "sample": {
                "method": "lhs",
                "n": count,
                "seed": 4,
                "ranges": {"ring.alpha": [20.0, 40.0], "ring.beta": [5.0, 15.0]},
            },
        }
    )
    base, path = base_document("tilted-hexarotor")
    return [build_design(base, overrides, str(path)) for overrides in spec.designs()]


def _row(vehicle):
    return design_row(
        lambda: vehicle,
        max_failures=1,
        force_sets=False,
        relaxed=False,
        requirements=DEFAULT_REQUIREMENTS,
    )


def test_graded_rows_in_threads_are_the_rows_in_sequence():
    vehicles = _designs(6)
    in_sequence = [_row(v) for v in vehicles]
    at_once: list = [None] * len(vehicles)
    start = threading.Barrier(len(vehicles))

    def work(k: int) -> None:
        start.wait()
        at_once[k] = _row(vehicles[k])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(vehicles))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert at_once == in_sequence
    assert all(r["status"] == "answered" for r in in_sequence)
