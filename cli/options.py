"""Arguments shared by the commands: the vehicle, its PX4 extras and ``--failed``."""

from __future__ import annotations

import argparse

from hoverkit.alloc import OptionError, RotorIdError, Vehicle, load_vehicle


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
        help="vehicle mass in kg (required for PX4 files; overrides a TOML file)",
    )
    parser.add_argument(
        "--inertia",
        metavar="JXX,JYY,JZZ",
        help="diagonal inertia in kg m^2 (optional for PX4 files)",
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
    import math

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
        overrides["mass"] = args.mass
    if args.inertia is not None:
        overrides["inertia"] = parse_floats(args.inertia, 3, "--inertia")
    vehicle = load_vehicle(args.vehicle, **overrides)
    if apply_failed and getattr(args, "failed", ""):
        vehicle = vehicle.without(parse_ids(args.failed))
    return vehicle
