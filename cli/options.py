"""Arguments shared by the commands: the vehicle, its PX4 extras and ``--failed``; the parser
class of every command (one-line usage errors, negative numbers as option values, help that
keeps its examples' lines), the help texts several commands share (examples, exit codes) and the
range checks of the numeric options."""

from __future__ import annotations

import argparse
import functools
import importlib
import math
import os
import re
import textwrap
from typing import TYPE_CHECKING, Any, NoReturn

from hoverkit.cli import exit_codes
from hoverkit.errors import OptionError, RotorIdError
from hoverkit.numerics.tolerances import TRIANGLE_RTOL

if TYPE_CHECKING:  # the model, the loaders and the analyses (numpy and up) are imported where
    # they are used: hoverkit --version loads none of them, a command's --help what it shows
    from hoverkit.model.vehicle import Vehicle

#: an argument that starts with ``-`` and then a digit, ``.digit``, ``inf`` or ``nan`` is a value
#: (``--inertia -1,1,1``, ``--wrench -5,0,0,0,0,0``, ``--seed -1``), never an option
NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

#: the loader warnings of the text reports, printed on stderr by ``main`` after the command
DEFERRED_WARNINGS: list[str] = []


@functools.cache
def vehicle_ranges() -> dict[str, Any]:
    """The ranges of the vehicle options, from the plausible ranges of a vehicle file's fields
    (``alloc.limits.LIMITS``): ``MASS_RANGE_KG`` (``--mass``, kg), ``INERTIA_RANGE_KG_M2``
    (each diagonal entry of ``--inertia``, kg m^2) and ``ARDUPILOT_OPTIONS`` (option ->
    ``load_vehicle`` keyword, lower bound (excluded unless 0), upper bound, unit, hint); also
    this module's attributes of those names."""
    from hoverkit.model.limits import LIMITS

    return {
        "MASS_RANGE_KG": LIMITS["mass"][:2],
        "INERTIA_RANGE_KG_M2": LIMITS["inertia"][:2],
        "ARDUPILOT_OPTIONS": {
            "--arm-length": (
                "arm_length",
                0.0,
                LIMITS["position"][1],
                "m",
                "e.g. --arm-length 0.3",
            ),
            "--thrust-max": ("thrust_max", 0.0, LIMITS["thrust"][1], "N", "e.g. --thrust-max 8"),
            "--drag-to-thrust": (
                "drag_to_thrust",
                0.0,
                LIMITS["drag_to_thrust"][1],
                "m",
                "e.g. --drag-to-thrust 0.016",
            ),
        },
    }


def __getattr__(name: str) -> Any:
    if name in ("MASS_RANGE_KG", "INERTIA_RANGE_KG_M2", "ARDUPILOT_OPTIONS"):
        return vehicle_ranges()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class HelpFormatter(argparse.HelpFormatter):
    """argparse's formatter, except that a description or epilog paragraph (text between blank
    lines) with an indented line keeps its lines as written: examples, tables and lists stay
    readable while prose is wrapped to the terminal width."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        paragraphs = []
        for paragraph in textwrap.dedent(text).strip("\n").split("\n\n"):
            if any(line[:1].isspace() for line in paragraph.splitlines()):
                paragraphs.append("\n".join(indent + line for line in paragraph.splitlines()))
            else:
                paragraphs.append(super()._fill_text(paragraph, width, indent))
        return "\n\n".join(paragraphs) + "\n"


class CliParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` for hoverkit and every subcommand (``add_subparsers`` makes
    the subparsers of this class too).

    - A usage error is one line on stderr, ``hoverkit COMMAND: error: MESSAGE; see 'hoverkit
      COMMAND --help'``, and exit code 2 (argparse prints the usage and the error on several).
    - An argument that looks like a negative number (:data:`NEGATIVE_VALUE`) is a value, so
      ``--inertia -1,1,1`` reaches the range check instead of being read as an option.
    - The help is formatted by :class:`HelpFormatter` (examples keep their lines).
    - An option is spelled out: a prefix (``--max-failure``) is a usage error, not a silent
      guess at which option was meant.
    """

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_VALUE

    def error(self, message: str) -> NoReturn:
        """Print one line and exit 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)}; see '{self.prog} --help'\n")


class Handler:
    """A command's handler named, not imported: ``hoverkit.cli.<module>.<name>(args)``, the
    module imported when the command runs.  A command's parser is built from its ``*_parser``
    module, which imports no analysis, so ``hoverkit COMMAND --help`` stays quick (docs/design.md
    §8); the handler's module brings numpy and the analyses."""

    __slots__ = ("module", "__name__")

    def __init__(self, module: str, name: str) -> None:
        self.module = module
        self.__name__ = name

    def __call__(self, args: argparse.Namespace) -> int:
        module = importlib.import_module(f"{__package__}.{self.module}")
        return getattr(module, self.__name__)(args)

    def __repr__(self) -> str:
        return f"Handler({self.module!r}, {self.__name__!r})"


def examples(*pairs: tuple[str, str], notes: str = "") -> str:
    """The epilog of a command's help: ``notes`` (paragraphs, wrapped; indented paragraphs kept
    as written), then an ``examples:`` section of ``(command line, what it answers)`` pairs, each
    command on its own line (``tests/test_help.py`` parses every one)."""
    lines = ["examples:"]
    for command, meaning in pairs:
        lines.append(f"  {command}")
        lines.extend(textwrap.wrap(meaning, 90, initial_indent=" " * 6, subsequent_indent=" " * 6))
    section = "\n".join(lines)
    return f"{notes.strip()}\n\n{section}" if notes else section


def exit_code_table() -> str:
    """The exit codes as an indented text table (code, meaning), read from the table in the
    docstring of :mod:`.exit_codes` (the one place that defines them), its markup removed."""
    lines = (exit_codes.__doc__ or "").splitlines()
    rules = [i for i, line in enumerate(lines) if line.startswith("====")]
    if len(rules) < 3:  # no table there: the constants' names, never a broken parser
        names = {v: k for k, v in sorted(vars(exit_codes).items()) if k.startswith("EXIT_")}
        return "\n".join(f"  {code:<5}{name}" for code, name in sorted(names.items()))
    rows: list[list[str]] = []
    for line in lines[rules[1] + 1 : rules[2]]:
        code, _, text = line.partition(" ")
        if code:
            rows.append([code, text.strip()])
        else:  # a continuation line of the meaning
            rows[-1][1] += " " + text.strip()
    out = []
    for code, text in rows:
        text = re.sub(r":\w+:`~?(?:[\w.]*\.)?(\w+)`", r"\1", text).replace("``", "")
        out.append(
            textwrap.fill(text, 88, initial_indent=f"  {code:<5}", subsequent_indent=" " * 7)
        )
    return "\n".join(out)


#: a case's verdict (the audit's verdict column, ``verdict`` in the JSON of check and audit)
VERDICT_MEANINGS = {
    "static": "hovers statically: constant thrusts within the rotors' hover bounds hold the "
    "weight with zero moment (Michieletto et al.)",
    "relaxed": "no static hover, but a relaxed hover: the body spins about a fixed axis at a "
    "constant rate, at the least mechanical power (Mueller & D'Andrea)",
    "none": "no hover of either kind; the reason column says which condition fails",
}  # and the statuses that are no answer (solver_error, undetermined): see hover_terms
#: the status of a hover question (``status`` in the JSON); the last two are not answers
HOVER_STATUSES = ("feasible", "infeasible", "undetermined", "solver_error")
#: the robustness class of an audit over the single-rotor failures (Michieletto et al. Def. 2-5)
ROBUSTNESS_MEANINGS = {
    "fully robust": "it hovers statically with any one rotor failed",
    "partially robust": "it hovers statically with some, not all, single rotors failed",
    "fully vulnerable": "it hovers statically with no single rotor failed",
    "undetermined": "an unanswered single-failure case could change the class",
}
#: the hover class of a case (Hamandi et al. Def. 2-6), from the ranks of A' = [A'_f; A'_m]
CLASS_MEANINGS = {
    "none": "no static hover (rank A'_m < 3, or the zero-moment forces miss the weight); the "
    "class reason says which",
    "UDT": "uni-directional thrust: hovers in one orientation only (rank A' = 4)",
    "MDT": "multi-directional thrust: hover force directions span a plane (rank A' = 5)",
    "FA": "fully actuated: force and moment independent, hovers over a range of orientations "
    "(rank A' = 6, rank A'_f = 3)",
    "OD": "omnidirectional: FA and the omnidirectional lift (ODL) exceeds the weight, so it "
    "holds its weight at every orientation",
}


def term_list(title: str, names, meanings) -> str:
    """``title`` and one wrapped line per name of ``names`` with its meaning from ``meanings``,
    for a help's epilog (kept as written by :class:`HelpFormatter`)."""
    lines = [title]
    for name in names:
        lines.extend(
            textwrap.wrap(
                f"{name:<17} {meanings[name]}",
                88,
                initial_indent="  ",
                subsequent_indent=" " * 20,
            )
        )
    return "\n".join(lines)


def hover_class_terms() -> str:
    """The hover classes with their meanings, for the help of the commands that report one."""
    from hoverkit.feasibility.vocabulary import CLASSES

    return term_list("hover classes (Hamandi et al. Def. 2-6):", CLASSES, CLASS_MEANINGS)


def hover_terms(*, robustness: bool) -> str:
    """The vocabulary of ``check`` and ``audit`` for their help: verdicts, statuses, hover classes,
    (with ``robustness``) the robustness classes, and the exit codes; the names are read from
    the modules that define them."""
    from hoverkit.feasibility.vocabulary import ROBUSTNESS, VERDICTS
    from hoverkit.vocabulary import STATUS_MEANINGS

    unanswered = {s: STATUS_MEANINGS[s] for s in ("solver_error", "undetermined")}
    verdicts = {**VERDICT_MEANINGS, **unanswered}
    parts = [
        term_list("verdicts (does the case hover, and how?):", VERDICTS, verdicts),
        term_list(
            "statuses (JSON 'status' of the hover question; the last two are not answers):",
            HOVER_STATUSES,
            STATUS_MEANINGS,
        ),
        hover_class_terms(),
    ]
    if robustness:
        parts.append(
            term_list(
                "robustness (Michieletto et al. Def. 2-5, over the single-rotor failures):",
                ROBUSTNESS,
                ROBUSTNESS_MEANINGS,
            )
        )
    parts.append("exit codes:\n" + exit_code_table())
    return "\n\n".join(parts)


def one_line(text: object) -> str:
    """``text`` as one printable line: runs of whitespace (newlines too) become one space, other
    control characters their escape (``\\x1b``), so a message stays one stderr line."""
    flat = " ".join(str(text).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in flat)


def note(command: str, text: str) -> None:
    """One informational line for stderr (``hoverkit COMMAND: note: ...``), printed when the
    command has run (:data:`DEFERRED_WARNINGS`): a run refused as bad input prints its one
    error line alone."""
    DEFERRED_WARNINGS.append(f"hoverkit {command}: note: {text}")


#: ``--jobs``: the largest count accepted (more than the available cores is capped, with a note)
JOBS_MAX = 1024
#: The one help text of ``--jobs`` (every command that has it: audit, report, simulate --runs,
#: sweep, design optimize, bench audit, bench sim).
JOBS_HELP = (
    f"worker processes, 1..{JOBS_MAX}; more than the available cores runs on the cores, with a "
    "note on stderr (default: every available core)"
)


def add_jobs_argument(parser: argparse.ArgumentParser) -> None:
    """``--jobs N`` (read with :func:`jobs_from_args`): one definition for every command."""
    parser.add_argument("--jobs", type=int, default=None, metavar="N", help=JOBS_HELP)


def add_engine_arguments(parser: argparse.ArgumentParser, *, dask_for: str = "") -> None:
    """The options of a study's engine, one definition for ``sweep`` and ``design optimize``:
    ``--out DIR`` (the resumable results folder), ``--engine``, ``--jobs``, ``--dask-local N``
    and ``--scheduler`` (``dask_for``: what the LocalCluster runs, in its help)."""
    from hoverkit.study.vocabulary import ENGINES  # pure data

    parser.add_argument(
        "--out", required=True, metavar="DIR", help="the results folder (created; resumed)"
    )
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        default=None,
        help="where designs are computed: inline (this process), pool (local processes) or "
        "dask (default: pool; dask with --dask-local or --scheduler)",
    )
    add_jobs_argument(parser)
    parser.add_argument(
        "--dask-local",
        type=int,
        metavar="N",
        help=f"start a Dask LocalCluster of N worker processes{dask_for} (default: none)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on the Dask cluster of this scheduler (default: none)",
    )


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def jobs_from_args(args: argparse.Namespace, command: str) -> int | None:
    """``--jobs``, the one rule: an integer ``1..JOBS_MAX`` (else the one-line usage error),
    capped at :func:`available_cores` with a note on stderr (``hoverkit COMMAND: note: --jobs
    N capped at the C available cores``); ``None`` when not given (every available core)."""
    from hoverkit.arguments import in_range  # numpy: not on --help's path

    jobs = getattr(args, "jobs", None)
    if jobs is None:
        return None
    in_range("--jobs", jobs, 1, JOBS_MAX, hint="e.g. --jobs 2 (1: no worker processes)")
    cores = available_cores()
    if jobs > cores:
        note(command, f"--jobs {jobs} capped at the {cores} available cores")
        return cores
    return jobs


def add_vehicle_arguments(parser: argparse.ArgumentParser, *, failed: bool = True) -> None:
    """``VEHICLE`` (file or bundled name), ``--mass``/``--inertia`` for PX4 files, ``--failed``."""
    parser.add_argument(
        "vehicle",
        metavar="VEHICLE",
        help="a vehicle TOML file, a PX4 airframe script or QGroundControl .params file, an "
        "ArduPilot .param file (FRAME_CLASS, FRAME_TYPE), or a bundled name ('hoverkit list' "
        "names them)",
    )
    add_vehicle_overrides(parser)
    parser.add_argument(
        "--degraded",
        metavar="ID=F[,...]",
        help="rotors giving only a fraction F in (0, 1] of their thrust (a damaged propeller, "
        "a hot ESC), e.g. 3=0.5 (default: none)",
    )
    if failed:
        parser.add_argument(
            "--failed",
            metavar="IDS",
            default="",
            help="the failed rotors: their ids in the vehicle file ('hoverkit show' lists them), "
            "comma-separated, e.g. 3 or 3,6 (default: none)",
        )
    parser.add_argument("--json", action="store_true", help=JSON_HELP)


def add_vehicle_overrides(parser: argparse.ArgumentParser) -> None:
    """``--mass``, ``--inertia`` and the ArduPilot options (:func:`vehicle_from_args`)."""
    mass, inertia = (vehicle_ranges()[k] for k in ("MASS_RANGE_KG", "INERTIA_RANGE_KG_M2"))
    parser.add_argument(
        "--mass",
        type=float,
        metavar="KG",
        help=f"vehicle mass in kg, {mass[0]:g}..{mass[1]:g} (required for PX4 "
        "and ArduPilot files; overrides a TOML file; default: the file's mass)",
    )
    parser.add_argument(
        "--inertia",
        metavar="JXX,JYY,JZZ",
        help=f"diagonal inertia in kg m^2, each {inertia[0]:g}.."
        f"{inertia[1]:g} and at most the sum of the other two (optional for PX4 "
        "files; overrides a TOML file; default: the file's inertia)",
    )
    add_ardupilot_arguments(parser)
    add_strict_argument(parser)
    parser.add_argument(
        "--px4-defaults",
        action="store_true",
        help="analyse a PX4 file whose rotors all sit at one point (no CA_ROTORn_PX/PY/PZ: "
        "PX4's defaults put every rotor at the origin) as it is (default: refused as an "
        "incomplete file, exit 2)",
    )


def add_strict_argument(parser: argparse.ArgumentParser) -> None:
    """``--strict``: refuse a vehicle whose import needs a default (``model/assumptions.py``)."""
    parser.add_argument(
        "--strict",
        action="store_true",
        help="refuse a PX4 or ArduPilot file whose import needs a default (hover bounds, an "
        "estimated inertia, PX4's parameter defaults, ...); exit 2 naming each (default: off: "
        "the defaults are used and every output says so)",
    )


def check_strict(args: argparse.Namespace, vehicle) -> None:
    """The :class:`VehicleFileError` of ``--strict`` for a vehicle that needed defaults."""
    from hoverkit.errors import VehicleFileError
    from hoverkit.model.assumptions import strict_refusal

    if getattr(args, "strict", False):
        reason = strict_refusal(getattr(vehicle, "assumptions", ()))
        if reason:
            raise VehicleFileError(reason, source=vehicle.source)


def add_ardupilot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--arm-length``, ``--thrust-max``, ``--drag-to-thrust``: what an ArduPilot ``.param``
    file does not store (its side file ``<stem>.frame.toml`` may give them instead)."""
    parser.add_argument(
        "--arm-length",
        type=float,
        metavar="M",
        help="ArduPilot .param files: arm length in m, the motors' distance from the centre "
        "(raw-factor frames: the lateral distance of a roll factor of 1); required for them "
        "(default: the side file <stem>.frame.toml's arm_length)",
    )
    parser.add_argument(
        "--thrust-max",
        type=float,
        metavar="N",
        help="ArduPilot .param files: each rotor's full thrust in N (thrust range [0, N]); "
        "required for them (default: the side file's thrust_max)",
    )
    parser.add_argument(
        "--drag-to-thrust",
        type=float,
        metavar="C",
        help="ArduPilot .param files: propeller drag-torque-to-thrust ratio in m, 0..1 "
        "(default: the side file's drag_to_thrust, else 0.016 m with a warning)",
    )


def ardupilot_overrides(args: argparse.Namespace) -> dict[str, float]:
    """The ``load_vehicle`` keywords of the ArduPilot options given, range-checked (arm length
    and thrust > 0, the drag ratio >= 0)."""
    from hoverkit.arguments import in_range  # numpy: not on --help's path

    overrides = {}
    for option, (key, lo, hi, unit, hint) in vehicle_ranges()["ARDUPILOT_OPTIONS"].items():
        value = getattr(args, key, None)
        if value is not None:
            overrides[key] = in_range(
                option, value, lo, hi, unit=unit, low_open=key != "drag_to_thrust", hint=hint
            )
    return overrides


#: the help of ``--json``, the same for every command
JSON_HELP = "print one JSON object on stdout instead of the text report"


def parse_ids(text: str, option: str = "--failed") -> list[int]:
    """``"3,6"`` -> ``[3, 6]``; ``""`` or ``"none"`` (the empty set as the reports label it,
    :func:`~hoverkit.feasibility.audit.failed_label`) -> ``[]``; a bad item raises
    :class:`RotorIdError` naming the option."""
    if text.strip().lower() == "none":
        return []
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
    from hoverkit.arguments import in_range  # numpy: not on --help's path
    from hoverkit.formats.loading import load_vehicle

    from .provenance import note_input

    overrides = {}
    if args.mass is not None:
        lo, hi = vehicle_ranges()["MASS_RANGE_KG"]
        in_range("--mass", args.mass, 0.0, hi, unit="kg", low_open=True, hint="e.g. --mass 1.5")
        overrides["mass"] = in_range("--mass", args.mass, lo, hi, unit="kg", hint="e.g. 1.5")
    if args.inertia is not None:
        overrides["inertia"] = parse_inertia(args.inertia)
    overrides.update(ardupilot_overrides(args))
    px4_defaults = bool(getattr(args, "px4_defaults", False))
    vehicle = load_vehicle(args.vehicle, px4_defaults=px4_defaults, **overrides)
    check_strict(args, vehicle)
    if getattr(args, "degraded", None):
        from hoverkit.model.degraded import degraded, parse_degraded

        try:
            vehicle = degraded(vehicle, parse_degraded(args.degraded))
        except RotorIdError as exc:
            raise RotorIdError(f"--degraded {args.degraded}: {exc}") from None
    note_input(args.vehicle, vehicle)
    if apply_failed and getattr(args, "failed", ""):
        try:
            vehicle = vehicle.without(parse_ids(args.failed))
        except RotorIdError as exc:
            raise RotorIdError(
                f"--failed {args.failed}: {exc}; give ids of {vehicle.name}'s rotors"
            ) from None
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
    lo, hi = vehicle_ranges()["INERTIA_RANGE_KG_M2"]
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


def add_marginal_below(p: argparse.ArgumentParser) -> None:
    """``--marginal-below PCT`` (check, audit, report; read with :func:`marginal_below`)."""
    from hoverkit.feasibility.vocabulary import DEFAULT_MARGINAL_BELOW_PCT

    p.add_argument(
        "--marginal-below",
        type=float,
        metavar="PCT",
        default=DEFAULT_MARGINAL_BELOW_PCT,
        help="flag a hover as marginal when its moment authority is below PCT %% of the intact "
        f"vehicle's, 0..100 (default {DEFAULT_MARGINAL_BELOW_PCT:g})",
    )


def marginal_below(args: argparse.Namespace) -> float:
    """``--marginal-below``, checked: a percentage 0..100 (one-line usage error otherwise)."""
    from hoverkit.arguments import in_range  # numpy: not on --help's path

    return in_range(
        "--marginal-below",
        args.marginal_below,
        0.0,
        100.0,
        unit="%",
        hint="e.g. --marginal-below 10",
    )


class MissingExtra(OptionError):
    """A command (or one of its options) needs an optional dependency that is not installed:
    ``main`` prints ``hoverkit COMMAND: needs the 'EXTRA' extra (...): pip install ...`` and
    exits 2, before the command has done any work."""


def require_extra(extra: str, *modules: str, why: str = "") -> None:
    """:class:`MissingExtra` unless every one of ``modules`` (import names, e.g. ``pyarrow``)
    imports; ``extra`` is the extra of ``pyproject.toml`` that installs them and ``why`` what
    needs them when only an option does (``"--dask-local"``).  Called first in a handler."""
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError:
            for_what = f" for {why}" if why else ""
            raise MissingExtra(
                f"needs the {extra!r} extra{for_what} ({module} is not installed): "
                f"pip install 'hoverkit[{extra}]'"
            ) from None
