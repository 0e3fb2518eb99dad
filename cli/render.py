"""Rendering helpers shared by the commands: JSON on stdout, aligned text tables, safe writes."""

from __future__ import annotations

import contextlib
import functools
import json
import os
import signal
import stat
import sys
import tempfile
import threading
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from hoverkit.errors import OptionError
from hoverkit.formats.vehicle_file import escaped_text
from hoverkit.number_format import fmt
from hoverkit.results import jsonable

from .provenance import run_header

#: Loader warnings of this run's vehicle (``Vehicle.load_warnings``) that the JSON object on
#: stdout carries under ``"warnings"`` (see :func:`report_load_warnings`).
PENDING_WARNINGS: list[str] = []


def report_load_warnings(vehicle: Any, command: str, as_json: bool) -> None:
    """A vehicle's loader warnings: on stderr (``hoverkit CMD: warning: ...``, one line each),
    or, with ``--json``, inside the JSON object under ``"warnings"`` (stderr stays empty)."""
    for text in getattr(vehicle, "load_warnings", ()):
        if as_json:
            PENDING_WARNINGS.append(text)
        else:
            print(f"hoverkit {command}: warning: {text}", file=sys.stderr)


@contextlib.contextmanager
def captured_warnings() -> Iterator[list[str]]:
    """Record the Python warnings raised inside instead of letting them print.

    numpy's ``RuntimeWarning`` on overflow, cvxpy's ``UserWarning`` and solver deprecation
    notes would otherwise reach stderr line by line, ahead of the answer or of the one-line
    error.  Yields a list that, when the block ends, holds each distinct warning once as one
    printable line ``"RuntimeWarning: overflow encountered in matmul"``, for the caller to
    report inside its result or with :func:`report_warnings`.  Python warnings only: native
    solver output is captured per solver call by the solver layer.  Not thread-safe (the
    warnings filters are process-wide): use it in the main thread around one command.
    """
    notes: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield notes
        finally:
            lines = (f"{w.category.__name__}: {' '.join(str(w.message).split())}" for w in caught)
            notes.extend(printable(line) for line in dict.fromkeys(lines))


def report_warnings(command: str, notes: Sequence[str]) -> None:
    """One stderr line ``hoverkit COMMAND: note: ...`` for the captured warnings, if any."""
    if notes:
        sys.stderr.write(
            f"hoverkit {command}: note: the numerical libraries warned: {'; '.join(notes)}\n"
        )


def quiet_command(command: str) -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Decorate a command handler: its warnings are captured (:func:`captured_warnings`) and,
    when it returns, reported on one stderr line; when it raises, dropped, so that the error
    stays the only line."""

    def decorate(run: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(run)
        def wrapped(*args: Any, **kwargs: Any) -> int:
            with captured_warnings() as notes:
                code = run(*args, **kwargs)
            report_warnings(command, notes)
            return code

        return wrapped

    return decorate


def report_written(*paths: str | os.PathLike[str]) -> None:
    """``wrote FILE`` on stderr for each file a command wrote: a note, not the answer (stdout
    carries only the answer; with ``--json`` the JSON names the files)."""
    for path in paths:
        print(f"wrote {printable(str(path))}", file=sys.stderr)


def print_json(obj: Any) -> None:
    """Print exactly one JSON object on stdout: :func:`~hoverkit.cli.provenance.run_header`
    (version, time, input, vehicle parameters), then the answer's keys, then the pending loader
    warnings."""
    if isinstance(obj, dict):
        obj = {**run_header(), **obj}
    if PENDING_WARNINGS and isinstance(obj, dict):
        obj = {**obj, "warnings": [*obj.get("warnings", ()), *PENDING_WARNINGS]}
        PENDING_WARNINGS.clear()
    write_whole(json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


#: the signals :func:`signals_held` defers: Ctrl-C and ``kill``
HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Defer SIGINT and SIGTERM while the block runs, then act on them as they would have.

    Inside, a signal is only recorded (a system call it interrupts is retried, PEP 475, so a
    write goes on to its end); when the block ends the handlers are put back and each signal
    that arrived is raised again, once, so Ctrl-C still ends the command (exit 130) -- after
    the block, not inside it.  The main thread only (elsewhere Python cannot set handlers:
    the block runs as is).  A writer blocked on a reader that never reads waits with them
    held, as any writer does; SIGKILL still ends it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    arrived: list[int] = []

    def hold(signum, frame) -> None:
        arrived.append(signum)

    previous = {s: signal.signal(s, hold) for s in HELD_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        for s in dict.fromkeys(arrived):
            signal.raise_signal(s)


def write_whole(text: str) -> None:
    """Write ``text`` to stdout whole and flushed, with SIGINT and SIGTERM held
    (:func:`signals_held`): an interrupt never leaves part of an answer (a JSON object cut
    at the pipe's 64 KiB) on stdout.  A signal that arrived meanwhile acts once the answer
    is out."""
    with signals_held():
        sys.stdout.flush()  # what was printed before goes first
        try:
            fd = sys.stdout.fileno()
        except (AttributeError, OSError, ValueError):  # not a file (a test's capture)
            fd = None
        if fd is None:
            sys.stdout.write(text)
            sys.stdout.flush()
            return
        # os.write, not sys.stdout: CPython's buffered writer drops the rest of a write that a
        # signal cut short at a full pipe (300 000 characters written, 65 536 arriving)
        data = memoryview(
            text.encode(sys.stdout.encoding or "utf-8", sys.stdout.errors or "strict")
        )
        while data:
            data = data[os.write(fd, data) :]


def table(header: Sequence[str], rows: Iterable[Sequence[Any]], *, digits: int = 4) -> str:
    """An aligned text table (numbers right-aligned)."""
    cells = [[fmt(c, digits) for c in row] for row in rows]
    numeric = [all(_is_number(r[k]) for r in cells) if cells else False for k in range(len(header))]
    widths = [max([len(h)] + [len(r[k]) for r in cells]) for k, h in enumerate(header)]

    def line(row: Sequence[str]) -> str:
        return "  ".join(
            c.rjust(w) if num else c.ljust(w)
            for c, w, num in zip(row, widths, numeric, strict=True)
        ).rstrip()

    out = [line(list(header)), line(["-" * w for w in widths])]
    out += [line(r) for r in cells]
    return "\n".join(out)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return text == "-"


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]], *, digits: int = 4) -> str:
    """A GitHub-flavoured Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(fmt(c, digits) for c in row) + " |" for row in rows]
    return "\n".join(out)


def printable(text: Any) -> str:
    """``text`` as one printable line for a terminal: control characters (newline, ESC, ...)
    and bidirectional overrides are written as escapes (``\\n``, ``\\x1b``); letters of any
    script pass unchanged."""
    return escaped_text(str(text))


def _where(path: Path, option: str | None) -> str:
    shown = printable(path)
    return f"{option} {shown}" if option else shown


def _kind_of(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _no_link(path: Path, option: str | None, fix: str) -> os.stat_result | None:
    """What is at ``path`` (``lstat``; ``None``: nothing yet), refused when it is a symbolic
    link (the message names its target) or cannot be looked at (``fix`` says what to give)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise OptionError(
            f"{_where(path, option)}: cannot write there ({exc.strerror or exc}); {fix}"
        ) from None
    if stat.S_ISLNK(st.st_mode):
        raise OptionError(
            f"{_where(path, option)}: cannot write there: it is a symbolic link (to "
            f"{printable(os.path.realpath(path))}) and links are not written through; give the "
            "target's path, or remove the link"
        )
    return st


def check_output_path(path: str | Path, option: str | None = None) -> Path:
    """Refuse an output path that exists and is not a regular file; return it as a Path.

    Call it before the work that produces the file, so that bad input costs nothing.  A
    character device (``/dev/null``), FIFO, socket, directory or symbolic link raises
    :class:`~hoverkit.alloc.OptionError` (exit 2), one line naming the path and the fix.

    Symbolic links are refused, not written through: renaming a new file into place would
    replace the link itself, and following it would let a link planted in a shared folder
    (``/tmp``) send a run as root to any file.  The message names the link's target, the path
    to give instead.
    """
    path = Path(path)
    st = _no_link(path, option, "give the path of a file in an existing, writable folder")
    if st is None:
        return path
    if not stat.S_ISREG(st.st_mode):
        raise OptionError(
            f"{_where(path, option)}: cannot write there: it is {_kind_of(st.st_mode)}, not a "
            "regular file; give the path of a regular file to create or replace"
        )
    return path


def _umask() -> int:
    """The process's file-creation mask, read without changing it where Linux allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)  # elsewhere: read it by setting it, then put it back
    os.umask(mask)
    return mask


def _staged(path: Path, payload: bytes, option: str | None) -> str:
    """Write ``payload`` to a new temporary file beside ``path`` (flushed to disk, with the mode
    ``path`` will have) and return its name; on an error nothing is left behind."""
    folder = path.parent if str(path.parent) else Path(".")
    try:
        existing = os.lstat(path)
        mode = existing.st_mode & 0o777
    except OSError:
        mode = 0o666 & ~_umask()
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OptionError(
            f"{_where(path, option)}: cannot write there ({exc.strerror or exc}); give the path "
            "of a file in an existing, writable folder"
        ) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fchmod(handle.fileno(), mode)
            os.fsync(handle.fileno())
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OptionError(
            f"{_where(path, option)}: cannot write there ({exc.strerror or exc}); nothing was "
            "written: free some space or give a writable file path"
        ) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return tmp


def _put_in_place(staged: Sequence[tuple[str, Path]], option: str | None) -> None:
    """Rename each staged temporary file onto its target, every target checked again first
    (still not a device, FIFO, directory or link: it might have changed); on an error every
    temporary file not yet renamed is removed."""
    done = 0
    try:
        for _, path in staged:
            check_output_path(path, option)
        for tmp, path in staged:
            try:
                os.replace(tmp, path)
            except OSError as exc:
                raise OptionError(
                    f"{_where(path, option)}: cannot write there ({exc.strerror or exc}); "
                    "nothing was written: free some space or give a writable file path"
                ) from None
            done += 1
    finally:
        for tmp, _ in staged[done:]:
            Path(tmp).unlink(missing_ok=True)


def write_atomically(path: str | Path, data: str | bytes, option: str | None = None) -> None:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` so that it is whole or absent.

    ``data`` goes to a temporary file in the target's folder, is flushed to disk and renamed
    into place; on any error (disk full, interrupt) the temporary file is removed and ``path``
    keeps its old content.  A new file gets the mode ``0666`` less the umask (as ``>`` in a
    shell); a replaced regular file keeps its mode.  An existing target that is not a regular
    file -- a device such as ``/dev/null``, a FIFO, a directory, a symbolic link (see
    :func:`check_output_path`) -- is refused, as is a missing or unwritable folder: each raises
    :class:`~hoverkit.alloc.OptionError`, which the command line reports as bad input (exit
    2).  ``option`` (e.g. ``"--out"``) names the command-line option in the message.
    """
    path = check_output_path(path, option)
    payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
    _put_in_place([(_staged(path, payload, option), path)], option)


def check_output_folder(
    folder: str | Path, names: Iterable[str] = (), option: str | None = None
) -> Path:
    """Refuse an output folder, or a file ``names`` in it, that cannot take new files.

    The folder may be missing (:func:`write_files_atomically` creates it) or a real directory;
    a symbolic link to one is refused, as :func:`check_output_path` refuses a link to a file,
    and so is a file, device or FIFO in its place.  Each of ``names`` inside it must pass
    :func:`check_output_path` (no link, FIFO, device or directory where a file goes).  Raises
    :class:`~hoverkit.alloc.OptionError` (exit 2), one line naming the path and the fix.
    """
    if not str(folder).strip():
        raise OptionError(f"{option or 'the folder'} is empty; give a folder (created if missing)")
    folder = Path(folder)
    fix = "give a folder (created if missing) in an existing, writable folder"
    st = _no_link(folder, option, fix)
    if st is None:
        return folder
    if not stat.S_ISDIR(st.st_mode):
        kind = "a file" if stat.S_ISREG(st.st_mode) else _kind_of(st.st_mode)
        raise OptionError(
            f"{_where(folder, option)} is {kind}, not a folder; give a folder (created if missing)"
        )
    for name in names:
        check_output_path(folder / name, option)
    return folder


def write_files_atomically(
    folder: str | Path, files: dict[str, str | bytes], option: str | None = None
) -> list[Path]:
    """Write ``files`` (name -> text or bytes) into ``folder`` all or nothing.

    Every target is checked first (:func:`check_output_folder`); the folder is created if
    missing; each file is staged under a temporary name in the folder (as
    :func:`write_atomically` does) and only when all are staged are they renamed into place.
    On an error nothing is renamed, no temporary file is left and the folders made here are
    removed again.  Returns the paths written, in the order of ``files``.
    """
    folder = check_output_folder(folder, files, option)
    made = _missing_folders(folder)
    staged: list[tuple[str, Path]] = []
    try:
        if made:
            try:
                folder.mkdir(parents=True)
            except OSError as exc:
                raise OptionError(
                    f"{_where(folder, option)}: cannot make that folder ({exc.strerror or exc}); "
                    "give a folder in an existing, writable folder"
                ) from None
            check_output_folder(folder, files, option)
        for name, data in files.items():
            payload = data.encode("utf-8") if isinstance(data, str) else bytes(data)
            staged.append((_staged(folder / name, payload, option), folder / name))
        check_output_folder(folder, option=option)  # still a folder, not a link put in its place
        _put_in_place(staged, option)
    except BaseException:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
        for made_here in made:  # the folders made here, deepest first, if still empty
            with contextlib.suppress(OSError):
                made_here.rmdir()
        raise
    return [path for _, path in staged]


def _missing_folders(folder: Path) -> list[Path]:
    """``folder`` and those of its parents that do not exist, deepest first."""
    missing = []
    while True:
        try:
            os.lstat(folder)
            return missing
        except FileNotFoundError:
            missing.append(folder)
        except OSError:
            return missing
        if folder.parent == folder:
            return missing
        folder = folder.parent


#: The plot formats, by file extension (any case), as matplotlib names them: PNG (raster, for a
#: quick look), SVG and PDF (vector, for a document or a design review).
PLOT_FORMATS = {".png": "png", ".svg": "svg", ".pdf": "pdf"}
PLOT_SUFFIX = ".png"


def _png_name(path: Path) -> str:
    try:
        return path.with_suffix(PLOT_SUFFIX).name
    except ValueError:  # no file name at all ("", ".", "dir/")
        return "plot.png"


def plot_format(path: str | Path) -> str:
    """The matplotlib format of a plot path accepted by :func:`check_plot_path` (``"png"``,
    ``"svg"`` or ``"pdf"``, from its extension in any case)."""
    return PLOT_FORMATS[Path(path).suffix.lower()]


def check_plot_path(path: str | Path, option: str) -> Path:
    """A plot's output path: a ``.png``, ``.svg`` or ``.pdf`` name (any case) that
    :func:`check_output_path` accepts.

    The format comes from the extension (:func:`plot_format`); another extension (``.jpg``,
    none) is refused, in one line naming the option and the extensions allowed, rather than
    given data under a name that promises another format.
    """
    path = Path(path)
    if path.suffix.lower() not in PLOT_FORMATS:
        allowed = ", ".join(PLOT_FORMATS)
        raise OptionError(
            f"{_where(path, option)}: the plot format comes from the extension, which must be "
            f"one of {allowed} (any case); give e.g. {printable(_png_name(path))}"
        )
    return check_output_path(path, option)
