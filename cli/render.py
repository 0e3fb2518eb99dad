"""Rendering helpers shared by the commands: JSON on stdout, aligned text tables, safe writes."""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hoverkit.alloc import OptionError


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays, tuples, sets and non-finite floats made JSON-safe.

    Non-finite floats become ``null``; dict keys become strings (rotor ids: ``{"3": 1.2}``).
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, set | frozenset):
        return [jsonable(v) for v in sorted(value)]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating | float):
        return float(value) if math.isfinite(value) else None
    return value


def print_json(obj: Any) -> None:
    """Print exactly one JSON object on stdout."""
    sys.stdout.write(json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def fmt(value: Any, digits: int = 4) -> str:
    """A number for a report: ``None``/NaN as ``-``, floats with ``digits`` significant digits."""
    if value is None:
        return "-"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            return "-"
        if value == 0:
            return "0"
        return f"{value:.{digits}g}" if abs(value) < 1e5 else f"{value:.3e}"
    return str(value)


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


def write_atomically(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file, so nothing is left half-written.

    An unwritable ``path`` (missing folder, no permission, a directory) raises
    :class:`~hoverkit.alloc.OptionError`, which the command line reports as bad input (exit 2).
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    mode = "wb" if isinstance(data, bytes) else "w"
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise OptionError(
            f"cannot write {path}: {exc.strerror or exc}; give a path in an "
            "existing, writable folder"
        ) from None
    try:
        with os.fdopen(fd, mode) as handle:
            handle.write(data)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OptionError(
            f"cannot write {path}: {exc.strerror or exc}; give a writable file path"
        ) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
