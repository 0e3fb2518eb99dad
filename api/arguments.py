"""The arguments of the public API, checked once at its boundary (docs/design.md §7).

Two rules, each with one message: an argument that must be an object of a given type (a
:class:`~hoverkit.model.vehicle.Vehicle`, a design report) is refused naming the function, the
argument, the value's type and the fix; a vector of real numbers (a wrench) must be a flat
sequence or 1-D array of exactly ``size`` real numbers — a string, a boolean, a complex number
or a nested sequence is not one, and an array of another shape is refused, never flattened.
Either way the error is an :class:`~hoverkit.errors.OptionError`.

And one rule per kind of scalar, each returning the checked value or raising
:class:`~hoverkit.errors.OptionError` with one message naming the argument, the value and the
fix: :func:`count` (an integer in ``[low, high]``), :func:`positive_finite` (a real number,
finite and ``> 0``; :func:`non_negative_finite`: ``>= 0``), :func:`fraction` (a real number in
``[0, 1]``, or ``(0, 1)``), :func:`in_range` (a real number in ``[low, high]`` or ``(low,
high]``, with its unit: the command line's numeric options) and :func:`choice` (one of a fixed
set of words).  A string or a
boolean is never a number here: ``allocate(v, w, tolerance="x")`` is refused as not a number,
not converted.
"""

from __future__ import annotations

import math
import numbers
import os
import reprlib
from collections.abc import Iterable, Sequence

import numpy as np

from hoverkit.errors import OptionError

WRENCH_AXES = ("fx", "fy", "fz", "mx", "my", "mz")
WRENCH_UNITS = "fx, fy, fz [N], mx, my, mz [N m]"

_short = reprlib.Repr()
_short.maxstring = 40
_short.maxother = 40
_short.maxlist = 8


def described(value: object) -> str:
    """``value`` as its type and a short repr, e.g. ``str 'quadrotor-x'`` (``None`` alone)."""
    if value is None:
        return "None"
    return f"{type(value).__name__} {_short.repr(value)}"


def vehicle_fix(value: object) -> str:
    """How to get a Vehicle, with ``value`` as the name when it looks like one."""
    name = os.fspath(value) if isinstance(value, str | os.PathLike) else "quadrotor-x"
    return f"pass a Vehicle: hoverkit.load_vehicle({str(name)!r})"


def require_instance(
    value: object, expected: type, *, function: str, argument: str, fix: str
) -> None:
    """Raise :class:`OptionError` unless ``value`` is an ``expected``: the message names the
    function, the argument, what was given and ``fix``."""
    if not isinstance(value, expected):
        raise OptionError(
            f"{function}: {argument} is {described(value)}, not a {expected.__name__}; {fix}"
        )


def _is_real(x: object) -> bool:
    if isinstance(x, bool | np.bool_):
        return False
    if isinstance(x, np.ndarray):
        return x.ndim == 0 and x.dtype.kind in "iuf"
    return isinstance(x, numbers.Real)


def real_vector(
    value: object,
    *,
    name: str = "wrench",
    size: int = 6,
    labels: Sequence[str] = WRENCH_AXES,
    units: str = WRENCH_UNITS,
    finite: bool = True,
) -> np.ndarray:
    """``value`` as a contiguous float64 array of ``size``, or :class:`OptionError`.

    ``value`` is a list, tuple or other sequence of real numbers (Python or numpy ints and
    floats), or a 1-D integer or float array; never a string, a boolean, a complex number or a
    nested sequence, and an array of another shape is refused rather than flattened.  With
    ``finite`` every entry must be finite (the message names the entry by its label).
    """
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise OptionError(
                f"{name} is an array of shape {value.shape}; give {size} numbers ({units}) as a "
                f"flat list or a 1-D array (an array is never flattened)"
            )
        if value.dtype.kind == "O":
            items = list(value)
        elif value.dtype.kind in "iuf":
            items = None
        else:
            raise OptionError(
                f"{name} is an array of {value.dtype} (kind {value.dtype.kind!r}); give {size} "
                f"real numbers ({units})"
            )
    elif isinstance(value, Sequence) and not isinstance(value, str | bytes | bytearray):
        items = list(value)
    else:
        raise OptionError(
            f"{name} {_short.repr(value)} ({type(value).__name__}) is not {size} numbers; give "
            f"a list or a 1-D array of {size} real numbers ({units})"
        )
    if items is not None:
        for i, x in enumerate(items):
            if not _is_real(x):
                label = labels[i] if i < len(labels) else f"item {i}"
                raise OptionError(
                    f"{name} is not {size} numbers: {label} is {described(x)}; give real "
                    f"numbers ({units}) -- strings and booleans are not numbers"
                )
        w = np.array([float(x) for x in items], dtype=np.float64)
    else:
        w = np.ascontiguousarray(value, dtype=np.float64)
    if w.shape != (size,):
        raise OptionError(f"{name} has {w.size} entries; give {size} ({units})")
    if finite:
        for label, x in zip(labels, w, strict=False):
            if not math.isfinite(x):
                raise OptionError(
                    f"{name} {w.tolist()!r} must be {size} finite numbers ({units}): {label} is {x}"
                )
    return w


def _number(name: str, value: object, need: str, fix: str) -> float:
    """``value`` as a float if it is a real number (never a string or a boolean)."""
    if not _is_real(value):
        raise OptionError(f"{name} {_short.repr(value)} is not a number: it {need}; {fix}")
    return float(value)


def count(name: str, value: object, *, low: int = 1, high: int | None = None, fix: str = "") -> int:
    """``value`` as an ``int`` in ``[low, high]`` (``high=None``: no upper end); ``fix`` (default
    "give a whole number ...") ends the message.

    A float, even ``2.0``, a boolean or a string is refused: a count is an integer.
    """
    span = f">= {low}" if high is None else f">= {low} and <= {high}"
    fix = fix or f"give a whole number {span}"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise OptionError(f"{name} {_short.repr(value)} must be an integer {span}; {fix}")
    n = int(value)
    if n < low or (high is not None and n > high):
        raise OptionError(f"{name} {n!r} must be an integer {span}; {fix}")
    return n


def positive_finite(name: str, value: object, *, unit: str = "", fix: str = "") -> float:
    """``value`` as a float, finite and ``> 0``; ``unit`` (e.g. ``"N"``) is said in the message."""
    return _finite_from_zero(name, value, ">", unit, fix)


def non_negative_finite(name: str, value: object, *, unit: str = "", fix: str = "") -> float:
    """``value`` as a float, finite and ``>= 0`` (a delay, a noise level: 0 switches it off)."""
    return _finite_from_zero(name, value, ">=", unit, fix)


def _finite_from_zero(name: str, value: object, above: str, unit: str, fix: str) -> float:
    """The rule of :func:`positive_finite` (``above`` ``">"``) and :func:`non_negative_finite`
    (``">="``)."""
    units = f" ({unit})" if unit else ""
    fix = fix or f"give a finite {name} {above} 0{units}"
    need = f"must be finite and {above} 0{units}"
    x = _number(name, value, need, fix)
    if not math.isfinite(x) or x < 0 or (above == ">" and x == 0):
        raise OptionError(f"{name} {value!r} {need}; {fix}")
    return x


def fraction(name: str, value: object, *, open_ends: bool = False) -> float:
    """``value`` as a float in ``[0, 1]`` (``open_ends``: in ``(0, 1)``, both ends refused).

    NaN is never a fraction.
    """
    span = "in (0, 1)" if open_ends else "between 0 and 1"
    fix = "give a fraction such as 0.5"
    x = _number(name, value, f"must be {span}", fix)
    inside = 0 < x < 1 if open_ends else 0 <= x <= 1
    if not inside:  # NaN compares False, so it lands here too
        raise OptionError(f"{name} {value!r} must be {span}; {fix}")
    return x


def _number_text(value: float | int) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _bound_text(bound: float | int) -> str:
    return f"{bound:g}" if isinstance(bound, float) else str(bound)


def in_range(
    name: str,
    value: object,
    low: float | int,
    high: float | int | None,
    *,
    unit: str = "",
    low_open: bool = False,
    hint: str = "",
) -> float | int:
    """``value`` if a real number, finite and within ``[low, high]`` (``(low, high]`` with
    ``low_open``; ``high=None``: no upper end), else :class:`OptionError`: ``"--seed -3 must be
    >= 0 and <= 4294967295; e.g. --seed 1"`` (the name, the value, the range in ``unit`` and
    ``hint``, the fix).  An integer stays an integer (a command-line count); a string or a
    boolean is not a number."""
    units = f" {unit}" if unit else ""
    fix = f"; {hint}" if hint else ""
    top = "" if high is None else f" and <= {_bound_text(high)}"
    span = f"{'>' if low_open else '>='} {_bound_text(low)}{top}{units}"
    if not _is_real(value):
        raise OptionError(
            f"{name} {_short.repr(value)} is not a number: it must be a finite number {span}{fix}"
        )
    finite = math.isfinite(value)
    above = value > low if low_open else value >= low
    if finite and above and (high is None or value <= high):
        return value
    what = "" if finite else "a finite number "
    raise OptionError(f"{name} {_number_text(value)} must be {what}{span}{fix}")


def choice(name: str, value: object, options: Iterable[str]) -> str:
    """``value`` if it is one of ``options`` (compared as given, case-sensitive)."""
    options = tuple(options)
    if not isinstance(value, str) or value not in options:
        raise OptionError(f"unknown {name} {value!r}; choose one of {', '.join(options)}")
    return value
