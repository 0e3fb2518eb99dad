"""What a process keeps between analyses (the HiGHS instance, the last vehicle's rotor
symmetries, the last moment sets, the compiled kernels) is kept per thread, replaced whole or
made once under a lock: analyses run in threads at once answer exactly as one after another,
also when they are the process's first (each kernel then compiled or loaded by one thread)."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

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


def _rows_at_once(vehicles) -> list:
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
    return at_once


def test_graded_rows_in_threads_are_the_rows_in_sequence():
    vehicles = _designs(6)
    in_sequence = [_row(v) for v in vehicles]
    assert _rows_at_once(vehicles) == in_sequence
    assert all(r["status"] == "answered" for r in in_sequence)


COLD = """
import json, sys
sys.path.insert(0, sys.argv[1])
import test_threads as t
vehicles = t._designs(4)
at_once = t._rows_at_once(vehicles)  # the process's first analyses: no kernel compiled yet
in_sequence = [t._row(v) for v in vehicles]
print(json.dumps({"same": at_once == in_sequence, "status": [r["status"] for r in at_once]}))
"""


def test_the_first_analyses_of_a_process_in_threads_are_the_rows_in_sequence():
    """Four threads start a fresh process's first graded rows at once: every kernel is made
    by one of them and the rows are those computed one after another."""
    out = subprocess.run(
        [sys.executable, "-c", COLD, str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    )
    record = json.loads(out.stdout)
    assert record["status"] == ["answered"] * 4
    assert record["same"]
