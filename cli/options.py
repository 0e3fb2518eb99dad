"""Arguments shared by the commands: the vehicle, its PX4 extras and ``--failed``; the parser
class of every command (one-line usage errors, negative numbers as option values) and the range
checks of the numeric options."""

from __future__ import annotations

import argparse
import math
import re
import sys
from typing import NoReturn

from hoverkit.alloc.errors import OptionError, RotorIdError
from hoverkit.alloc.loading import load_vehicle
from hoverkit.alloc.tolerances import TRIANGLE_RTOL
from hoverkit.alloc.vehicle import LIMITS, Vehicle

#: an argument that starts with ``-`` and then a digit, ``.digit``, ``inf`` or ``nan`` is a value
#: (``--inertia -1,1,1``, ``--wrench -5,0,0,0,0,0``, ``--seed -1``), never an option
NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

#: the loader warnings of the text reports, printed on stderr by ``main`` after the command
DEFERRED_WARNINGS: list[str] = []

#: ``--mass`` range [kg] and ``--inertia`` range of each diagonal entry [kg m^2]: the plausible
#: ranges of a vehicle file's fields
MASS_RANGE_KG = LIMITS["mass"][:2]
INERTIA_RANGE_KG_M2 = LIMITS["inertia"][:2]


class CliParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` for hoverkit and every subcommand (``add_subparsers`` makes
    the subparsers of this class too).

    - A usage error is one line on stderr, ``hoverkit COMMAND: error: MESSAGE; see 'hoverkit
      COMMAND --help'``, and exit code 2 (argparse prints the usage and the error on several).
    - An argument that looks like a negative number (:data:`NEGATIVE_VALUE`) is a value, so
      ``--inertia -1,1,1`` reaches the range check instead of being read as an option.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE

    def error(self, message: str) -> NoReturn:
        """Print one line and exit 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)}; see '{self.prog} --help'\n")


def one_line(text: object) -> str:
    """``text`` as one printable line: runs of whitespace (newlines too) become one space, other
    control characters their escape (``\\x1b``), so a message stays one stderr line."""
    flat = " ".join(str(text).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in flat)


def _number_text(value: float | int) -> str:
    return repr(value) if isinstance(value, float) else str(value)


def _bound_text(bound: float | int) -> str:
    return f"{bound:g}" if isinstance(bound, float) else str(bound)


def check_range(
    option: str,
    value: float | int,
    lo: float | int,
    hi: float | int,
    *,
    unit: str = "",
    lo_open: bool = False,
    hint: str = "",
) -> float | int:
    """``value`` of ``option`` if finite and within ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``),
    else :class:`OptionError`: ``"--seed -3 must be >= 0 and <= 4294967295; ..."`` (the option,
    the value, the range in ``unit`` and ``hint``, the fix)."""
    finite = not isinstance(value, float) or math.isfinite(value)
    if finite and (value > lo if lo_open else value >= lo) and value <= hi:
        return value
    units = f" {unit}" if unit else ""
    what = "" if finite else "a finite number "
    fix = f"; {hint}" if hint else ""
    raise OptionError(
        f"{option} {_number_text(value)} must be {what}{'>' if lo_open else '>='} "
        f"{_bound_text(lo)} and <= {_bound_text(hi)}{units}{fix}"
    )


def note(command: str, text: str) -> None:
    """One informational line on stderr (``hoverkit COMMAND: note: ...``)."""
    print(f"hoverkit {command}: note: {text}", file=sys.stderr)


def add_vehicle_arguments(parser: argparse.ArgumentParser, *, failed: bool = True) -> None:
    """``VEHICLE`` (file or bundled name), ``--mass``/``--inertia`` for PX4 files, ``--failed``."""
    parser.add_argument(
        "vehicle",
        metavar="VEHICLE",
        help="a vehicle TOML file, a PX4 airframe/.params file or a bundled name",
    )
    parser.add_argument(
        "--mass",
        type=float,
        metavar="KG",
        help=f"vehicle mass in kg, {MASS_RANGE_KG[0]:g}..{MASS_RANGE_KG[1]:g} (required for PX4 "
        "files; overrides a TOML file)",
    )
    parser.add_argument(
        "--inertia",
        metavar="JXX,JYY,JZZ",
        help=f"diagonal inertia in kg m^2, each {INERTIA_RANGE_KG_M2[0]:g}.."
        f"{INERTIA_RANGE_KG_M2[1]:g} and at most the sum of the other two (optional for PX4 "
        "files; overrides a TOML file)",
    )
    if failed:
        parser.add_argument(
            "--failed", metavar="IDS", default="", help="failed rotor ids, e.g. 3 or 3,6"
        )
    parser.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def parse_ids(text: str, option: str = "--failed") -> list[int]:
    """``"3,6"`` -> ``[3, 6]``; a bad item raises :class:`RotorIdError` naming the option."""
    ids = []
    for item in filter(None, (s.strip() for s in text.split(","))):
        try:
            ids.append(int(item))
        except ValueError:
            raise RotorIdError(
                f"{option} {text!r}: {item!r} is not a rotor id; give integer ids "
                "separated by commas, e.g. 3,6"
            ) from None
    if len(set(ids)) != len(ids):
        raise RotorIdError(f"{option} {text!r} names a rotor twice; list each id once")
    return ids


def parse_floats(text: str, count: int, option: str) -> list[float]:
    """``"1,2,3"`` -> floats, exactly ``count`` of them, all finite."""
    parts = [s.strip() for s in text.split(",")]
    try:
        values = [float(s) for s in parts]
    except ValueError:
        raise OptionError(f"{option} {text!r} is not {count} comma-separated numbers") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise OptionError(f"{option} {text!r} must be {count} finite comma-separated numbers")
    return values


def vehicle_from_args(args: argparse.Namespace, *, apply_failed: bool = True) -> Vehicle:
    """Load the vehicle named on the command line, with overrides and failures applied."""
    overrides = {}
    if args.mass is not None:
        lo, hi = MASS_RANGE_KG
        check_range("--mass", args.mass, 0.0, hi, unit="kg", lo_open=True, hint="e.g. --mass 1.5")
        overrides["mass"] = check_range("--mass", args.mass, lo, hi, unit="kg", hint="e.g. 1.5")
    if args.inertia is not None:
        overrides["inertia"] = parse_inertia(args.inertia)
    vehicle = load_vehicle(args.vehicle, **overrides)
    if apply_failed and getattr(args, "failed", ""):
        vehicle = vehicle.without(parse_ids(args.failed))
    command = getattr(args, "command", "")
    if getattr(args, "json", False):
        from .render import report_load_warnings

        report_load_warnings(vehicle, command, True)
    else:  # printed by main once the command did not end on bad input (then one line only)
        DEFERRED_WARNINGS.extend(
            f"hoverkit {command}: warning: {one_line(text)}"
            for text in getattr(vehicle, "load_warnings", ())
        )
    return vehicle


def parse_inertia(text: str) -> list[float]:
    """``--inertia JXX,JYY,JZZ`` [kg m^2]: three finite values in :data:`INERTIA_RANGE_KG_M2`
    that satisfy the triangle inequality of a rigid body's principal moments (each at most the
    sum of the other two, to a relative 1e-9)."""
    values = parse_floats(text, 3, "--inertia")
    lo, hi = INERTIA_RANGE_KG_M2
    for axis, j in zip(("JXX", "JYY", "JZZ"), values, strict=True):
        if not lo <= j <= hi:
            raise OptionError(
                f"--inertia {text!r}: {axis} {j!r} must be >= {lo:g} and <= {hi:g} kg m^2; e.g. "
                "--inertia 0.015,0.015,0.028"
            )
    total = sum(values)
    for axis, j in zip(("JXX", "JYY", "JZZ"), values, strict=True):
        if j > (total - j) * (1 + TRIANGLE_RTOL):
            raise OptionError(
                f"--inertia {text!r}: {axis} {j!r} exceeds the sum of the other two, which no "
                "rigid body has; give principal moments with each <= the sum of the others"
            )
    return values
