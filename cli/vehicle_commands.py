"""``hoverkit list``, ``show``, ``matrix`` and ``export``: the vehicle itself."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from hoverkit.errors import OptionError
from hoverkit.export.ardupilot_lua import (
    SIX_DOF_AXES,
    format_ardupilot_lua,
    lua_factors,
    lua_frame_class,
    motor_order,
)
from hoverkit.export.c_export import c_file_names, generate_c
from hoverkit.export.px4_allocator import generate_px4_allocator, px4_file_names
from hoverkit.feasibility.audit import failed_label
from hoverkit.formats.loading import bundled_vehicles, load_vehicle
from hoverkit.formats.provenance import vehicle_record
from hoverkit.formats.px4 import format_px4_airframe, format_qgc_params, px4_parameters
from hoverkit.formats.stack_numbering import px4_ordered

from .exit_codes import EXIT_OK
from .options import vehicle_from_args
from .render import (
    check_output_folder,
    check_output_path,
    print_json,
    printable,
    quiet_command,
    table,
    write_atomically,
    write_files_atomically,
)


@quiet_command("list")
def run_list(args: argparse.Namespace) -> int:
    names = bundled_vehicles()
    vehicles = [load_vehicle(name) for name in names]
    if args.json:
        print_json(
            {
                "vehicles": [
                    {
                        "name": v.name,
                        "rotors": v.n,
                        "mass_kg": v.mass,
                        "tiltable": v.tiltable,
                        "description": v.description,
                    }
                    for v in vehicles
                ]
            }
        )
        return EXIT_OK
    rows = [
        (printable(v.name), v.n, v.mass, "yes" if v.tiltable else "no", printable(v.description))
        for v in vehicles
    ]
    print(table(["vehicle", "rotors", "mass kg", "tilt", "source"], rows))
    return EXIT_OK


@quiet_command("show")
def run_show(args: argparse.Namespace) -> int:
    v = vehicle_from_args(args)
    if args.json:
        print_json(vehicle_record(v))
        return EXIT_OK
    lines = [
        f"{printable(v.name)}: {v.n} rotors, mass {v.mass:g} kg, weight {v.weight:.4g} N",
        f"  from {printable(v.source)}"
        + (f" -- {printable(v.description)}" if v.description else ""),
    ]
    if v.failed:
        lines.append(f"  failed rotors: {failed_label(v.failed)}")
    lines.append(f"  inertia diag {[round(v.inertia[k][k], 6) for k in range(3)]} kg m^2")
    print("\n".join(lines) + "\n")
    rows = []
    for r in v.rotors:
        rows.append(
            (
                r.id,
                ", ".join(f"{c:.3f}" for c in r.position),
                ", ".join(f"{c:.3f}" for c in r.axis),
                math.degrees(r.alpha),
                math.degrees(r.beta),
                "cw" if r.spin > 0 else "ccw",
                f"{r.thrust[0]:g}..{r.thrust[1]:g}",
                f"{r.hover[0]:.3g}..{r.hover[1]:.3g}",
                "/".join(r.tilt_axes) or "-",
            )
        )
    print(
        table(
            ["id", "position m", "axis", "alpha deg", "beta deg", "spin", "U N", "H N", "tilt"],
            rows,
        )
    )
    return EXIT_OK


@quiet_command("matrix")
def run_matrix(args: argparse.Namespace) -> int:
    v = vehicle_from_args(args)
    if args.json:
        print_json(
            {
                "vehicle": v.name,
                "failed": sorted(v.failed),
                "ids": list(v.ids),
                "force": v.force_matrix,
                "moment": v.moment_matrix,
            }
        )
        return EXIT_OK
    header = ["row"] + [f"id {i}" for i in v.ids]
    names = ["fx", "fy", "fz", "mx", "my", "mz"]
    rows = [[names[k]] + [f"{x:+.5f}" for x in v.wrench_matrix[k]] for k in range(6)]
    failed = f", rotors {failed_label(v.failed)} failed" if v.failed else ""
    print(
        f"{printable(v.name)}{failed}: F1 (force, N per N of thrust) and F2 (moment, N m per N)\n"
    )
    print(table(header, rows))
    return EXIT_OK


# --out FILE: the format follows the extension (any case); others are refused (exit 2).
AIRFRAME_SUFFIXES = ("", ".txt", ".sh", ".px4")  # a PX4 airframe script (param set-default)
PARAMS_SUFFIX = ".params"  # a QGroundControl parameter file (tab-separated)


def export_format(out: str | None) -> str:
    """``"airframe"`` or ``"params"`` for ``--out`` (``"airframe"`` on stdout).

    ``.params`` is a QGroundControl parameter file; no extension (as PX4's own airframe files,
    e.g. ``4001_quad_x``), ``.txt``, ``.sh`` or ``.px4`` an airframe script; anything else
    (``.toml``, ``.json`` ...) is refused rather than given text in another format.
    """
    if not out:
        return "airframe"
    suffix = Path(out).suffix.lower()
    if suffix == PARAMS_SUFFIX:
        return "params"
    if suffix in AIRFRAME_SUFFIXES:
        return "airframe"
    raise OptionError(
        f"--out {printable(out)}: {printable(suffix)} is not a PX4 format; name the file "
        "*.params (QGroundControl parameters) or give no extension, .txt, .sh or .px4 (an "
        "airframe script)"
    )


def export_target(args: argparse.Namespace) -> str:
    """``"px4"`` or ``"ardupilot-lua"``: exactly one of ``--px4`` and ``--ardupilot-lua``."""
    chosen = [name for name, on in (("px4", args.px4), ("ardupilot-lua", args.ardupilot_lua)) if on]
    if len(chosen) != 1:
        raise OptionError(
            "give one format: --px4 (PX4 parameters), --ardupilot-lua (an ArduPilot Lua "
            "motor-matrix script) or --c DIR (the C allocator)"
        )
    if args.six_dof and chosen[0] != "ardupilot-lua":
        raise OptionError("--six-dof applies to --ardupilot-lua; drop it or export the Lua script")
    if chosen[0] == "ardupilot-lua" and args.out and Path(args.out).suffix.lower() != ".lua":
        raise OptionError(
            f"--out {printable(args.out)}: an ArduPilot script is a .lua file; name it *.lua"
        )
    return chosen[0]


def run_export_lua(args: argparse.Namespace) -> int:
    """``export --ardupilot-lua``: the Lua script (export/ardupilot_lua.py)."""
    if args.out:
        check_output_path(args.out, "--out")
    v = vehicle_from_args(args, apply_failed=False)
    six_dof = True if args.six_dof else None
    text = format_ardupilot_lua(v, six_dof=six_dof)
    if args.out:
        write_atomically(args.out, text, "--out")
        print(f"wrote {printable(args.out)}", file=sys.stderr)
    if args.json:
        numbering, order, _ = motor_order(v, lua_frame_class(v, six_dof))
        factors = lua_factors(v)
        keys = ("roll", "pitch", "yaw", "throttle") + tuple(f"six_dof_{a}" for a in SIX_DOF_AXES)
        print_json(
            {
                "vehicle": v.name,
                "format": "ardupilot-lua",
                "frame_class": lua_frame_class(v, six_dof),
                "ids": list(v.ids),
                "numbering": numbering,
                "motors": [v.ids[j] for j in order],
                "factors": {k: factors[k].tolist() for k in keys},
                "out": args.out,
                "text": None if args.out else text,
            }
        )
    elif not args.out:
        sys.stdout.write(text)
    return EXIT_OK


def _write_export(target, files: dict[str, str | bytes], summary, option: str):
    """Write an export's ``files`` into the folder ``target`` (all checked again, then all or
    nothing), name each on stderr and return ``summary`` with its ``directory``."""
    write_files_atomically(target, files, option)
    summary = dataclasses.replace(summary, directory=str(target))
    for name in summary.files:
        print(f"wrote {printable(str(target / name))}", file=sys.stderr)
    return summary


def run_export_c(args: argparse.Namespace) -> int:
    """``export --c DIR``: the C allocator (export/c_export.py); the files named on stderr."""
    if getattr(args, "px4", False) or getattr(args, "ardupilot_lua", False):
        raise OptionError("--c writes C source; give it without --px4 or --ardupilot-lua")
    if args.out:
        raise OptionError("--out applies to --px4 and --ardupilot-lua; --c DIR names the folder")
    prefix = args.prefix or "hk"
    target = check_output_folder(args.c, c_file_names(prefix), "--c")  # before any work
    v = vehicle_from_args(args, apply_failed=False)
    files, summary = generate_c(
        v, float32=args.float32, tables=args.tables or "auto", prefix=prefix
    )
    summary = _write_export(target, files, summary, "--c")
    if args.json:
        print_json(summary.to_dict())
        return EXIT_OK
    print(
        f"{printable(v.name)}: {summary.rotors} rotors, {summary.strategy} strategy in "
        f"{summary.real}, {summary.table_bytes} bytes of constant data, at most "
        f"{summary.max_iterations} iterations ({summary.worst_case_flops} flops) per call; "
        f"{', '.join(summary.files)} in {printable(str(target))}"
    )
    return EXIT_OK


def run_export_px4_allocator(args: argparse.Namespace) -> int:
    """``export --px4-allocator DIR``: the PX4 class and its C allocator
    (export/px4_allocator.py); the files named on stderr."""
    for flag, given in (
        ("--c", args.c is not None),
        ("--px4", args.px4),
        ("--ardupilot-lua", args.ardupilot_lua),
        ("--out", bool(args.out)),
        ("--float32", args.float32),
    ):
        if given:
            raise OptionError(
                f"{flag} does not go with --px4-allocator DIR (a float32 PX4 class written into "
                "DIR); drop it"
            )
    prefix = args.prefix or "hk"
    target = check_output_folder(args.px4_allocator, px4_file_names(prefix), "--px4-allocator")
    v = vehicle_from_args(args, apply_failed=False)
    files, summary = generate_px4_allocator(v, tables=args.tables or "auto", prefix=prefix)
    summary = _write_export(target, files, summary, "--px4-allocator")
    if args.json:
        print_json(summary.to_dict())
        return EXIT_OK
    c = summary.c
    print(
        f"{printable(v.name)}: ControlAllocationHoverkit on {summary.rotors} rotors (CA_ROTORn_CT "
        f"{', '.join(f'{x:g}' for x in summary.thrust_coefficients)} N), {c.strategy} strategy "
        f"in float, {c.table_bytes} bytes of constant data; {', '.join(summary.files)} in "
        f"{printable(str(target))}"
    )
    return EXIT_OK


@quiet_command("export")
def run_export(args: argparse.Namespace) -> int:
    if args.px4_allocator is not None:
        return run_export_px4_allocator(args)
    if args.c is not None:
        return run_export_c(args)
    for flag, given in (
        ("--float32", args.float32),
        ("--tables", args.tables is not None),
        ("--prefix", args.prefix is not None),
    ):
        if given:
            targets = "--c DIR" if flag == "--float32" else "--c DIR or --px4-allocator DIR"
            raise OptionError(f"{flag} applies to {targets} (the C allocator); add it")
    if export_target(args) == "ardupilot-lua":
        return run_export_lua(args)
    file_format = export_format(args.out)
    if args.out:  # before any work: not a device, FIFO, directory or link
        check_output_path(args.out, "--out")
    v = vehicle_from_args(args, apply_failed=False)
    text = format_qgc_params(v) if file_format == "params" else format_px4_airframe(v)
    ordered, numbering = px4_ordered(v)
    if args.out:
        write_atomically(args.out, text, "--out")
        print(f"wrote {printable(args.out)}", file=sys.stderr)
        if numbering is not None:  # the file's header says it too
            mapping = ", ".join(f"Motor {n + 1} = rotor {i}" for n, i in enumerate(ordered.ids))
            print(f"motor order of PX4's {numbering}: {mapping}", file=sys.stderr)
    if args.json:  # the parameters as one object (and the file's text when not written out)
        print_json(
            {
                "vehicle": v.name,
                "format": "px4",
                "file_format": file_format,
                "ids": list(v.ids),
                "numbering": numbering,
                "motors": list(ordered.ids),
                "parameters": px4_parameters(v),
                "out": args.out,
                "text": None if args.out else text,
            }
        )
    elif not args.out:
        sys.stdout.write(text)
    return EXIT_OK
