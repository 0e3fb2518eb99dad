"""The flight-requirement options of ``check``, ``audit``, ``report``, ``compare``, ``design``,
``allocate`` and ``simulate`` (``--requirements``, ``--require-accel``, ``--require-headroom``,
``--require-max-tilt``, ``--require-disturbance``, ``--no-requirements``): added to a parser by
:func:`add_requirement_arguments`, read from its arguments by :func:`requirements_from_args`
(docs/design.md §3).  Importable without numpy: the vehicle-file readers are imported when the
requirements are read."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hoverkit.errors import OptionError
from hoverkit.model.requirements import (
    ACCEL_AXES,
    DEFAULT_REQUIREMENTS,
    REQUIREMENT_KEYS,
    FlightRequirements,
    layered_requirements,
    requirement_problem,
)


def add_requirement_arguments(p: argparse.ArgumentParser, description: str | None = None) -> None:
    """The flight-requirement options (read with :func:`requirements_from_args`);
    ``description`` replaces the group's text."""
    g = p.add_argument_group(
        "flight requirements",
        description
        or "what a hover must leave the controller to count (docs/design.md §3). Given by the "
        "vehicle file's [requirements] table, a --requirements file and these options, each "
        "overriding the one before; when none is given anywhere the defaults apply: "
        + DEFAULT_REQUIREMENTS.describe(),
    )
    g.add_argument(
        "--requirements",
        metavar="FILE",
        help="a TOML file with one [requirements] table (keys roll_accel, pitch_accel, "
        "yaw_accel [rad/s^2], thrust_headroom [fraction of the weight], max_tilt [deg], "
        "disturbance_moment [N m]); its values override the vehicle file's (default: none)",
    )
    g.add_argument(
        "--require-accel",
        metavar="AXIS=RAD_S2,...",
        help="angular acceleration about each body axis, both signs, the other axes at zero "
        "[rad/s^2, > 0]: e.g. roll=4,pitch=4,yaw=1 (axes roll, pitch, yaw; all=4 for every "
        "axis; default: from the files, else roll=4,pitch=4,yaw=1 when nothing is given)",
    )
    g.add_argument(
        "--require-headroom",
        type=float,
        metavar="FRACTION",
        help="collective thrust above the weight along the hover direction at zero moment, as "
        "a fraction of the weight, > 0 (default: from the files, else 0.2 when nothing is "
        "given)",
    )
    g.add_argument(
        "--require-max-tilt",
        type=float,
        metavar="DEG",
        help="largest angle of the hover force from body z [deg], 0 < DEG <= 180 (default: "
        "from the files, else 30 when nothing is given)",
    )
    g.add_argument(
        "--require-disturbance",
        type=float,
        metavar="NM",
        help="a moment to reject in every direction at once: the moment authority must reach "
        "it [N m, > 0] (default: from the files, else none)",
    )
    g.add_argument(
        "--no-requirements",
        action="store_true",
        help="grade by static hover alone (no flight requirements)",
    )


#: ``--require-...`` option -> the requirement key it sets.
_REQUIRE_OPTIONS = {
    "require_headroom": ("--require-headroom", "thrust_headroom"),
    "require_max_tilt": ("--require-max-tilt", "max_tilt"),
    "require_disturbance": ("--require-disturbance", "disturbance_moment"),
}


def requirements_from_args(
    args: argparse.Namespace, vehicle: str | None = None
) -> FlightRequirements | None:
    """The flight requirements of a ``check`` or ``audit``: the vehicle file's
    ``[requirements]`` table (``vehicle``'s, default ``args.vehicle``), then
    ``--requirements``, then the ``--require-...`` options, each overriding what the one before
    sets; :data:`DEFAULT_REQUIREMENTS` when none gives any; ``None`` with
    ``--no-requirements`` (which refuses any other)."""
    from hoverkit.formats.loading import input_format, vehicle_path
    from hoverkit.formats.vehicle_file import read_requirements_file, vehicle_requirements

    given = {}
    if args.require_accel is not None:
        given |= parse_accel(args.require_accel)
    for attr, (option, key) in _REQUIRE_OPTIONS.items():
        value = getattr(args, attr)
        if value is None:
            continue
        problem = requirement_problem(key, value)
        if problem:
            raise OptionError(f"{option} {value:g} {problem.replace(f'{key} = ', option + ' ')}")
        given[REQUIREMENT_KEYS[key][0]] = value
    if args.no_requirements:
        if given or args.requirements is not None:
            raise OptionError(
                "--no-requirements grades by static hover alone; give it without "
                "--requirements or --require-accel/-headroom/-max-tilt/-disturbance"
            )
        return None
    layers = []
    path = vehicle_path(args.vehicle if vehicle is None else vehicle)
    if input_format(path) == "toml":
        table = vehicle_requirements(path)
        if table is not None:
            layers.append(table)
    if args.requirements is not None:
        if not Path(args.requirements).is_file():  # a folder, a FIFO, a device: not read
            raise OptionError(
                f"--requirements {args.requirements}: no such file; give a TOML file holding "
                "one [requirements] table"
            )
        layers.append(read_requirements_file(args.requirements))
    if given:
        options = [o for o, v in requirement_option_names(args)]
        layers.append(FlightRequirements(**given, source=", ".join(options)))
    return layered_requirements(layers)


def given_requirements(args: argparse.Namespace) -> FlightRequirements | None:
    """The flight requirements given for ``allocate`` and ``simulate``: those of
    :func:`requirements_from_args` when the vehicle file, ``--requirements`` or a
    ``--require-...`` option gives some, ``None`` when none does (the defaults do not apply:
    without requirements these commands fly the largest-bound-margin hover)."""
    found = requirements_from_args(args)
    return None if found is DEFAULT_REQUIREMENTS else found


def requirement_option_names(args: argparse.Namespace) -> list[tuple[str, Any]]:
    """The ``--require-...`` options given, with their values."""
    names = [("--require-accel", args.require_accel)]
    names += [(option, getattr(args, attr)) for attr, (option, _) in _REQUIRE_OPTIONS.items()]
    return [(o, v) for o, v in names if v is not None]


def parse_accel(text: str) -> dict[str, float]:
    """``--require-accel roll=4,pitch=4,yaw=1`` (or ``all=4``) as requirement fields
    [rad/s^2]; :class:`OptionError` naming the option, the item and the fix."""
    fix = "e.g. --require-accel roll=4,pitch=4,yaw=1"
    out: dict[str, float] = {}
    for item in text.split(","):
        axis, sep, value = item.strip().partition("=")
        axis = axis.strip().lower()
        if not sep or axis not in (*ACCEL_AXES, "all"):
            raise OptionError(
                f"--require-accel {text!r}: {item.strip()!r} is not AXIS=VALUE with AXIS roll, "
                f"pitch, yaw or all; {fix}"
            )
        try:
            number = float(value)
        except ValueError:
            raise OptionError(
                f"--require-accel {text!r}: {value.strip()!r} is not a number; {fix}"
            ) from None
        problem = requirement_problem("roll_accel", number)
        if problem:
            raise OptionError(
                f"--require-accel {text!r}: {axis} {number:g} must be > 0 and <= "
                f"{REQUIREMENT_KEYS['roll_accel'][2]:g} rad/s^2 (leave the axis out for no "
                f"requirement); {fix}"
            )
        for name in ACCEL_AXES if axis == "all" else (axis,):
            out[f"{name}_accel_rad_s2"] = number
    return out
