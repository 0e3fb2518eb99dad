"""Signals to a running ``hoverkit audit``: its worker processes end with it.

A real subprocess runs an audit of some 10 s in a pool of two workers (the octorotor with every
set of up to 4 failed rotors: 163 cases) in its own process group; once the workers run,
the test signals the parent and asserts, within a bounded time, that the parent exits with one
stderr line (SIGINT: after the finished cases, printed as a partial JSON object), that stderr
reaches end-of-file (no worker holds it open) and that no process of the group is left alive
(``/proc``: a zombie waiting for its reaper has ended).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="reads /proc for the process group"
)

AUDIT = ["audit", "octorotor-x", "--max-failures", "4", "--jobs", "2", "--json"]
START_TIMEOUT_S = 60.0  # for the workers to appear (imports, compiled kernels, the healthy case)
END_TIMEOUT_S = 5.0  # for everything to end after the signal (finishing the audit takes longer)


def group_members(pgid: int) -> list[tuple[int, str]]:
    """``(pid, state)`` of every live process in process group ``pgid`` (zombies excluded)."""
    members = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        state, group = fields[0], int(fields[2])
        if group == pgid and state not in ("Z", "X"):
            members.append((int(entry), state))
    return members


def start_audit() -> subprocess.Popen:
    """The audit in its own session and process group, once its workers have started."""
    env = {k: v for k, v in os.environ.items() if k != "HOVERKIT_DEBUG"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hoverkit.cli.main", *AUDIT],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        env=env,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if [pid for pid, _ in group_members(proc.pid) if pid != proc.pid]:
            time.sleep(0.3)  # the workers are busy with their first chunks
            return proc
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    proc.communicate()
    pytest.fail("the audit's worker processes did not start")


def assert_group_ends(proc: subprocess.Popen) -> tuple[int, str, str]:
    """Wait (bounded) for the parent and stderr's end-of-file; then no live process in the
    group.  Returns the exit code, stdout and stderr."""
    try:
        out, err = proc.communicate(timeout=END_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the audit (or a worker holding its stderr) did not end after the signal")
    deadline = time.monotonic() + END_TIMEOUT_S
    while group_members(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = group_members(proc.pid)
    if left:
        os.killpg(proc.pid, signal.SIGKILL)
    assert not left, f"processes left alive after the signal: {left}"
    return proc.returncode, out.decode(), err.decode()


def assert_interrupted(code: int, out: str, err: str) -> None:
    """Exit 130, the finished cases as one JSON object marked incomplete, one stderr line
    saying so (after the progress lines, if any were due)."""
    assert code == 130
    record = json.loads(out)
    assert record["complete"] is False and record["cases"][0]["failed"] == []
    assert len(record["cases"]) + len(record["not_run"]) == 163
    *progress, last = err.splitlines()
    assert all(line.startswith("hoverkit audit: ") and "elapsed" in line for line in progress)
    assert re.fullmatch(
        r"hoverkit audit: interrupted: \d+ of 163 cases finished \(printed, marked partial\)", last
    )
    assert "Traceback" not in err


def test_sigterm_to_the_parent_ends_the_workers():
    proc = start_audit()
    proc.send_signal(signal.SIGTERM)
    code, out, err = assert_group_ends(proc)
    assert code == 143
    assert out == ""  # no partial result: SIGTERM ends the job; only Ctrl-C keeps its cases
    *progress, last = err.splitlines()  # progress lines are due when a case takes long
    assert all(line.startswith("hoverkit audit: ") and "elapsed" in line for line in progress)
    assert last == "hoverkit audit: terminated (SIGTERM)" and err.endswith("\n")


@pytest.mark.slow
@pytest.mark.parametrize("to_group", [False, True], ids=["parent", "group"])
def test_sigint_is_clean(to_group):
    """Ctrl-C (SIGINT to the whole group) and SIGINT to the parent alone: exit 130, one line."""
    proc = start_audit()
    if to_group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    assert_interrupted(*assert_group_ends(proc))


@pytest.mark.slow
def test_sigkill_to_the_parent_ends_the_workers():
    """The parent cannot clean up: the kernel signals the workers (parent-death signal)."""
    proc = start_audit()
    proc.kill()
    code, _, _ = assert_group_ends(proc)
    assert code == -signal.SIGKILL


@pytest.mark.slow
def test_sigterm_to_an_api_caller_ends_the_workers():
    """``audit()`` called from a script with the default SIGTERM action: the parent dies at once
    and its workers follow it."""
    code = (
        "from hoverkit.alloc import load_vehicle\n"
        "from hoverkit.feasibility.audit import audit\n"
        "audit(load_vehicle('octorotor-x'), max_failures=4, jobs=2)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    while not [p for p, _ in group_members(proc.pid) if p != proc.pid]:
        assert time.monotonic() < deadline and proc.poll() is None, "no workers started"
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    rc, _, _ = assert_group_ends(proc)
    assert rc == -signal.SIGTERM


SPAWNED_CLI = (
    "import sys\n"
    "import hoverkit.feasibility.audit as A\n"
    "A.POOL_MIN_CASES['spawn'] = (1, 1)\n"
    "context = A.worker_context\n"
    "A.worker_context = lambda start_method=None: context('spawn')\n"
    "from hoverkit.cli.main import main\n"
    f"sys.exit(main({AUDIT!r}))\n"
)


def start_spawned(code: str) -> subprocess.Popen:
    """``code`` in its own process group, once it has started a worker process (spawned:
    the worker is still importing hoverkit)."""
    proc = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    while len([p for p, _ in group_members(proc.pid) if p != proc.pid]) < 2:
        assert time.monotonic() < deadline and proc.poll() is None, "no workers started"
        time.sleep(0.05)
    time.sleep(0.3)
    return proc


@pytest.mark.slow
def test_ctrl_c_while_spawned_workers_start_is_clean():
    """Spawned workers (macOS, Windows, a caller with threads) start with SIGINT blocked: a
    Ctrl-C during their imports gives the one line, no worker traceback."""
    proc = start_spawned(SPAWNED_CLI)
    os.killpg(proc.pid, signal.SIGINT)
    assert_interrupted(*assert_group_ends(proc))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["term", "kill"])
def test_spawned_workers_end_with_an_api_caller(sig):
    code = (
        "import hoverkit.feasibility.audit as A\n"
        "from hoverkit.formats.loading import load_vehicle\n"
        "A.POOL_MIN_CASES['spawn'] = (1, 1)\n"
        "A.audit(load_vehicle('octorotor-x'), max_failures=4, jobs=2, start_method='spawn')\n"
    )
    proc = start_spawned(code)
    proc.send_signal(sig)
    rc, _, _ = assert_group_ends(proc)
    assert rc == -sig
