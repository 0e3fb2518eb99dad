"""ArduPilot parameter files (``FRAME_CLASS`` / ``FRAME_TYPE``) to :class:`Vehicle`.

ArduPilot stores which of its motor tables a copter flies (:mod:`.ardupilot_frames`), not the
vehicle's size: the arm length, the rotors' thrust, the drag ratio, the mass and the inertia
come from the caller (``load_vehicle`` keywords, the command line's ``--arm-length``,
``--thrust-max``, ``--drag-to-thrust``, ``--mass``, ``--inertia``) or from a side file next to
the parameter file, ``<stem>.frame.toml`` (:data:`SIDE_KEYS`); the caller's values win.

Motor ``k`` of ArduPilot's table (``AP_MOTORS_MOT_{k+1}``, "motor k+1" in its docs) becomes the
rotor with id ``k + 1``.  Its roll and pitch factors are its position (FRD: roll ``= -y``,
pitch ``= x``), so in FLU ``p = L (aspect * pitch, roll, 0)`` with ``L`` the arm length [m]:
a motor of an angle table (``add_motor(angle)``) sits at ``L (cos a, -sin a, 0)``.  A raw-factor
table (hexa H, octa V/H/I, Y6, Y4, the V-tail quads) gives the positions only up to the ratio of
its longitudinal to its lateral scale, which ArduPilot normalises away: ``aspect`` (side file,
default 1) is that ratio, ``L`` the lateral distance of a roll factor of 1.  Every thrust axis is
``+z``.  Yaw factor ``+1`` (``AP_MOTORS_MATRIX_YAW_FACTOR_CCW``) is a counter-clockwise
propeller, hoverkit's ``spin = -1``; a factor of other magnitude scales that rotor's drag ratio
(``c_i = C |yaw_i| / max_j |yaw_j|``), so hoverkit's yaw row is proportional to ArduPilot's.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hoverkit.errors import VehicleFileError
from hoverkit.formats.ardupilot_frames import FRAME_CLASSES, FRAME_TYPES, MotorDef, frame_table
from hoverkit.formats.ardupilot_motors import hover_upper_fraction, motor_parameters
from hoverkit.formats.ardupilot_tri import (
    TRI_FRAME_CLASS,
    tri_description,
    tri_rotors,
    yaw_servo_angle,
)
from hoverkit.formats.px4 import point_mass_inertia, qgc_row, store_number
from hoverkit.formats.toml_parsing import TOMLDecodeError, parse_toml
from hoverkit.formats.vehicle_file import checked_vehicle, escaped_text, unsafe_text
from hoverkit.model.assumptions import Assumption
from hoverkit.model.vehicle import Rotor, Vehicle, out_of_range

#: the values ArduPilot does not store, as ``load_vehicle`` keywords and side-file keys
SIDE_KEYS = (
    "arm_length",
    "thrust_max",
    "drag_to_thrust",
    "mass",
    "inertia",
    "aspect",
    "name",
)
#: the side file of ``copter.param`` is ``copter.frame.toml``
SIDE_SUFFIX = ".frame.toml"
#: drag-to-thrust ratio [m] used (with a warning) when none is given: the bundled vehicles'
#: value, a typical 10-inch propeller's torque-to-thrust ratio
DEFAULT_DRAG_TO_THRUST_M = 0.016
#: ArduPilot's FRAME_TYPE when a file does not set it (the parameter's default, X)
DEFAULT_FRAME_TYPE = 1
_LINE = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_]*)\s*(?:,|\s)\s*([-+0-9.eEinfaINFA]+)\s*$")
_FRAME_LINE = re.compile(r"^\s*(?:\S+\t\S+\t)?(?:Q_)?FRAME_CLASS[\s,]", re.MULTILINE)
#: the parameters whose value must be a number (the reader uses them)
CHECKED = ("FRAME_", "Q_FRAME_", "MOT_", "Q_M_")
_OPTIONS = {
    "arm_length": "--arm-length M",
    "thrust_max": "--thrust-max N",
    "mass": "--mass KG",
}


def looks_like_ardupilot(text: str) -> bool:
    """Whether ``text`` sets ArduPilot's ``FRAME_CLASS`` (``NAME,VALUE``, ``NAME VALUE`` or a
    QGroundControl tab-separated line) and no PX4 ``CA_ROTOR`` parameter."""
    return _FRAME_LINE.search(text) is not None and "CA_ROTOR" not in text


def read_ardupilot_parameters(text: str, source: str = "<ardupilot>") -> dict[str, float]:
    """Parameter name -> value of an ArduPilot parameter file: Mission Planner's ``NAME,VALUE``,
    MAVProxy's ``NAME VALUE`` or QGroundControl's tab-separated ``vehicle component name value
    type`` lines; ``#`` starts a comment.  ``FRAME_*`` values that are not numbers are errors,
    and so is a ``FRAME_*`` parameter set twice (naming both lines): ArduPilot loads such a file
    line by line and keeps the last value, so which frame was meant is not known."""
    params: dict[str, float] = {}
    first_line: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        pair = qgc_row(line)
        if pair is not None:
            name, value = pair
        else:
            match = _LINE.match(line)
            if not match:
                word = line.replace(",", " ").split()[0]
                if word.startswith(CHECKED):
                    raise VehicleFileError(
                        f"line {lineno}: {line.strip()!r} is not 'NAME,VALUE'; give e.g. "
                        "'FRAME_CLASS,2'",
                        source=source,
                        field=word,
                    )
                continue
            name, value = match.groups()
        if name.startswith(("FRAME_", "Q_FRAME_")) and name in first_line:
            raise VehicleFileError(
                f"line {lineno} sets {name} again (line {first_line[name]} set it first); "
                "ArduPilot would take the last value without a word -- keep one of the two lines",
                source=source,
                field=name,
            )
        first_line[name] = lineno
        store_number(params, name, value, lineno=lineno, source=source, checked=CHECKED)
    return params


def read_side_file(path: Path) -> dict[str, Any]:
    """The side file of the parameter file at ``path`` (``<stem>.frame.toml``; ``{}`` when there
    is none): keys :data:`SIDE_KEYS`, numbers (``inertia`` 3 numbers or a 3x3 list, ``name`` a
    string); anything else is an error naming the side file, the key and the fix."""
    side = path.with_name(path.stem + SIDE_SUFFIX)
    if not side.is_file():
        return {}
    try:
        data = parse_toml(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, TOMLDecodeError) as exc:
        raise VehicleFileError(f"cannot read the side file ({exc})", source=str(side)) from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise VehicleFileError(
            "the side file nests arrays or tables too deeply to read; it holds only numbers "
            f"({', '.join(k for k in SIDE_KEYS if k != 'name')}) and a name",
            source=str(side),
        ) from None
    for key, value in data.items():
        if key not in SIDE_KEYS:
            raise VehicleFileError(
                f"unknown key {key!r}; allowed: {', '.join(SIDE_KEYS)}", source=str(side), field=key
            )
        problem = _side_value_problem(key, value)
        if problem:
            raise VehicleFileError(problem, source=str(side), field=key)
    return data


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _side_value_problem(key: str, value: Any) -> str | None:
    """What is wrong with a side file's ``key = value`` (its type only: the ranges are the
    vehicle's checks), ``None`` when nothing."""
    shown = repr(value) if len(repr(value)) <= 40 else f"a {type(value).__name__}"
    if key == "name":
        return None if isinstance(value, str) else f'{shown} is not a string; give name = "..."'
    if key == "inertia":
        rows = value if isinstance(value, list) else None
        if rows is not None and len(rows) == 3 and all(_is_number(x) for x in rows):
            return None
        if (
            rows is not None
            and len(rows) == 3
            and all(isinstance(r, list) and len(r) == 3 and all(map(_is_number, r)) for r in rows)
        ):
            return None
        return (
            f"{shown} is not 3 numbers (the diagonal, kg m^2) or a 3x3 list of numbers; give "
            "e.g. inertia = [0.01, 0.01, 0.02]"
        )
    if not _is_number(value):
        return f"{shown} is not a number; give e.g. {key} = {_SIDE_EXAMPLES[key]}"
    return None


#: an example value of each numeric side-file key, for the messages
_SIDE_EXAMPLES = {
    "arm_length": 0.25,
    "thrust_max": 10.0,
    "drag_to_thrust": DEFAULT_DRAG_TO_THRUST_M,
    "mass": 2.0,
    "aspect": 1.0,
}


def vehicle_from_ardupilot(
    params: dict[str, float],
    *,
    arm_length: float | None = None,
    thrust_max: float | None = None,
    mass: float | None = None,
    drag_to_thrust: float | None = None,
    inertia=None,
    aspect: float | None = None,
    name: str = "ardupilot-vehicle",
    source: str = "<ardupilot>",
) -> Vehicle:
    """Build a vehicle from ArduPilot's ``FRAME_CLASS`` and ``FRAME_TYPE`` (see the module
    docstring): ``arm_length`` [m], ``thrust_max`` [N per rotor] and ``mass`` [kg] are needed;
    ``drag_to_thrust`` [m] defaults to :data:`DEFAULT_DRAG_TO_THRUST_M` and ``inertia`` to the
    mass spread over the rotor positions, each with a warning."""
    problem = unsafe_text(name, "name") if isinstance(name, str) else "name must be a string"
    if problem:
        raise VehicleFileError(problem, source=escaped_text(source), field="name")
    params, quadplane = quadplane_parameters(params)
    given = {"arm_length": arm_length, "thrust_max": thrust_max, "mass": mass}
    for key, value in given.items():
        if value is None:
            raise VehicleFileError(
                f"an ArduPilot parameter file has no {key.replace('_', ' ')}; pass "
                f"{_OPTIONS[key]} ({key}=... in Python, or {key} in the side file "
                f"<stem>{SIDE_SUFFIX})",
                source=source,
                field=key,
            )
    frame_name, motors = _frame(params, source)
    warnings = []
    if "FRAME_TYPE" not in params and int(params["FRAME_CLASS"]) != TRI_FRAME_CLASS:
        warnings.append(f"FRAME_TYPE not set: ArduPilot's default {DEFAULT_FRAME_TYPE} (X) used")
    if drag_to_thrust is None:
        drag_to_thrust = DEFAULT_DRAG_TO_THRUST_M
        warnings.append(
            f"drag-to-thrust ratio not given: {DEFAULT_DRAG_TO_THRUST_M} m assumed "
            "(--drag-to-thrust C sets it)"
        )
    scale = _scale(arm_length, thrust_max, drag_to_thrust, aspect, motors, source)
    tri = int(params["FRAME_CLASS"]) == TRI_FRAME_CLASS
    if tri:  # AP_MotorsTri: the tail rotor tilts on its servo (formats/ardupilot_tri.py)
        if quadplane and params.get("Q_TILT_MASK", 0.0):
            raise VehicleFileError(
                "a tilt-rotor QuadPlane tricopter (Q_TILT_MASK set) steers by tilting its "
                "motors (Q_TILT_*), which hoverkit does not read; describe it in a TOML file",
                source=source,
                field="Q_TILT_MASK",
            )
        servo_deg, servo_given = yaw_servo_angle(params, source)
        frame_type = int(params.get("FRAME_TYPE", DEFAULT_FRAME_TYPE))
        rotors = tri_rotors(frame_type, servo_deg, *scale[:3])
    else:
        rotors = _rotors(motors, *scale, source)
    mot = motor_parameters(params, source)
    if mot.compensated:  # the thrust left at MOT_BAT_VOLT_MIN (formats/ardupilot_motors.py)
        top = hover_upper_fraction(mot) * scale[1]
        rotors = [replace(r, hover=(0.0, top)) for r in rotors]
    if tri:
        description = tri_description(frame_type, servo_deg)
    else:
        description = f"ArduPilot {frame_name} (AP_MotorsMatrix); test order " + " ".join(
            f"{k + 1}:{chr(ord('A') + m.order - 1)}" for k, m in enumerate(motors)
        )
    if mot.compensated:
        description += (
            f"; hover bounds up to {hover_upper_fraction(mot):.4g} x the thrust: what is left at "
            f"MOT_BAT_VOLT_MIN {mot.volt_min:g} V of MOT_BAT_VOLT_MAX {mot.volt_max:g} V "
            f"(MOT_THST_EXPO {mot.expo:g})"
        )
    assumptions = (
        []
        if mot.compensated
        else [
            Assumption(
                kind="hover_bounds",
                text="hover bounds = thrust bounds for every rotor (MOT_BAT_VOLT_MAX/MIN off: no "
                "battery range to take them from)",
            ),
        ]
    )
    assumptions += [
        Assumption(
            kind="thrust",
            text=f"thrust bounds [0, {float(thrust_max):g}] N per rotor: the given maximum read "
            "as the thrust at MOT_SPIN_MAX on a full battery, 0 N at MOT_SPIN_MIN (ArduPilot's "
            "thrust curve)",
        ),
    ]
    if "FRAME_TYPE" not in params and not tri:  # AP_MotorsTri reads only PLUSREV
        assumptions.append(
            Assumption(
                kind="frame_type", text=f"FRAME_TYPE {DEFAULT_FRAME_TYPE} (X), ArduPilot's default"
            )
        )
    if tri:
        assumptions.append(
            Assumption(
                kind="spin_directions",
                text="propeller spins of ArduPilot's SITL tricopter (motor 1 counter-clockwise, "
                "2 clockwise, 4 counter-clockwise): AP_MotorsTri steers yaw by the tail servo "
                "and sets none",
            )
        )
        if not servo_given:
            assumptions.append(
                Assumption(
                    kind="yaw_servo",
                    text=f"tail servo lean +-{servo_deg:g} deg: MOT_YAW_SV_ANGLE not set, "
                    "ArduPilot's default",
                )
            )
    if any("drag-to-thrust ratio not given" in w for w in warnings):
        assumptions.append(
            Assumption(
                kind="drag_to_thrust",
                text=f"drag-to-thrust ratio {DEFAULT_DRAG_TO_THRUST_M} m for every rotor",
            )
        )
    if quadplane:
        description = "QuadPlane VTOL motors (Q_FRAME_CLASS): " + description
        assumptions.append(
            Assumption(
                kind="control_surfaces",
                text="a QuadPlane's forward motor, wing and control surfaces left out: the "
                "verdicts are for its VTOL motors in hover",
            )
        )
    if inertia is None:
        inertia = point_mass_inertia(float(mass), np.array([r.position for r in rotors]))
        description += "; inertia estimated as the mass spread over the rotor positions"
        warnings.append("inertia not given: estimated as the mass spread over the rotors")
        diag = ", ".join(f"{inertia[k][k]:.4g}" for k in range(3))
        assumptions.insert(
            1,
            Assumption(
                kind="inertia",
                text="inertia estimated as the mass spread over the rotor positions: diag "
                f"[{diag}] kg m^2",
            ),
        )
    return checked_vehicle(
        name=name,
        mass=mass,
        inertia=inertia,
        rotors=tuple(rotors),
        description=description,
        source=source,
        load_warnings=tuple(warnings),
        assumptions=tuple(assumptions),
    )


#: ArduPlane's QuadPlane parameters and the copter ones they stand for (ArduPlane's
#: ``QuadPlane`` holds an ``AP_MotorsMulticopter`` under the ``Q_M_`` prefix, its frame under
#: ``Q_FRAME_CLASS`` / ``Q_FRAME_TYPE``; the same AP_MotorsMatrix tables)
QUADPLANE_PREFIXES = (("Q_FRAME_", "FRAME_"), ("Q_M_", "MOT_"))


def quadplane_parameters(params: dict[str, float]) -> tuple[dict[str, float], bool]:
    """A QuadPlane's ``Q_FRAME_*`` / ``Q_M_*`` parameters as the copter's ``FRAME_*`` /
    ``MOT_*`` (``True`` with them), when the file sets ``Q_FRAME_CLASS`` and no
    ``FRAME_CLASS``; else ``(params, False)``."""
    if "FRAME_CLASS" in params or "Q_FRAME_CLASS" not in params:
        return params, False
    out = dict(params)
    for key, value in params.items():
        for theirs, ours in QUADPLANE_PREFIXES:
            if key.startswith(theirs):
                out[ours + key[len(theirs) :]] = value
    return out, True


def _frame(params: dict[str, float], source: str) -> tuple[str, tuple[MotorDef, ...]]:
    """``("CLASS TYPE", motors)`` for the file's frame, or the error naming what is missing or
    what hoverkit does not model."""
    if "FRAME_CLASS" not in params:
        raise VehicleFileError(
            "no FRAME_CLASS; an ArduPilot copter's parameter file sets it (e.g. FRAME_CLASS,2)",
            source=source,
            field="FRAME_CLASS",
        )
    values = {}
    for key, default in (("FRAME_CLASS", None), ("FRAME_TYPE", DEFAULT_FRAME_TYPE)):
        value = params.get(key, default)
        if not math.isfinite(value) or value != int(value):
            raise VehicleFileError(f"{key} {value!r} must be an integer", source=source, field=key)
        values[key] = int(value)
    frame_class, frame_type = values["FRAME_CLASS"], values["FRAME_TYPE"]
    if frame_class == TRI_FRAME_CLASS:  # not a matrix: formats/ardupilot_tri.py builds it
        return FRAME_CLASSES[frame_class], ()
    class_name = FRAME_CLASSES.get(frame_class)
    if class_name is None:
        raise VehicleFileError(
            f"FRAME_CLASS {frame_class} is not one of ArduPilot's frame classes (0 to "
            f"{max(FRAME_CLASSES)})",
            source=source,
            field="FRAME_CLASS",
        )
    table = frame_table(frame_class, frame_type)
    if table is None and frame_class in (1, 2, 3, 4, 12, 14):
        raise VehicleFileError(
            f"FRAME_TYPE {frame_type} ({FRAME_TYPES.get(frame_type, 'unknown')}) is not a "
            f"{class_name} frame ArduPilot builds; give one of its frame types",
            source=source,
            field="FRAME_TYPE",
        )
    if table is None:
        where = (
            "its motor matrix is in a Lua script, not in the parameters"
            if class_name.endswith(("SCRIPTING_MATRIX", "SCRIPTING"))
            else "only AP_MotorsMatrix's quad, hexa, octa, octaquad, Y6, dodecahexa and deca "
            "tables and AP_MotorsTri's tricopter are"
        )
        raise VehicleFileError(
            f"FRAME_CLASS {frame_class} ({class_name}) is not a motor-matrix frame hoverkit "
            f"models ({where}); describe the vehicle in a TOML file",
            source=source,
            field="FRAME_CLASS",
        )
    type_name, motors = table
    return f"{class_name} {type_name}", motors


def _scale(arm_length, thrust_max, drag_to_thrust, aspect, motors, source) -> tuple:
    """The checked ``(arm length [m], thrust [N], drag ratio [m], aspect)``."""
    checks = (
        ("arm_length", arm_length, "position"),
        ("thrust_max", thrust_max, "thrust"),
        ("drag_to_thrust", drag_to_thrust, "drag_to_thrust"),
    )
    for key, value, limit in checks:
        if isinstance(value, bool) or not isinstance(value, int | float | np.number):
            raise VehicleFileError(f"{value!r} is not a number", source=source, field=key)
        problem = None if math.isfinite(value) else f"{value!r} is not finite"
        problem = problem or out_of_range(limit, float(value))
        if not problem and key != "drag_to_thrust" and value <= 0:
            problem = f"{value!r} must be > 0"
        if problem:
            raise VehicleFileError(problem, source=source, field=key)
    if aspect is None:
        aspect = 1.0
    elif all(m.angle is not None for m in motors) and aspect != 1.0:
        raise VehicleFileError(
            f"aspect {aspect!r}: this frame's motors are given by their arm angles, whose "
            "positions are fixed; aspect applies to the raw-factor frames (H, V, I, Y6, Y4)",
            source=source,
            field="aspect",
        )
    if not isinstance(aspect, int | float) or not math.isfinite(aspect) or aspect <= 0:
        raise VehicleFileError(
            f"aspect {aspect!r} must be a number > 0 (longitudinal over lateral scale)",
            source=source,
            field="aspect",
        )
    return float(arm_length), float(thrust_max), float(drag_to_thrust), float(aspect)


def _rotors(motors, arm_length, thrust_max, drag_to_thrust, aspect, source) -> list[Rotor]:
    """The rotors of a table (module docstring): FLU position ``L (aspect pitch, roll, 0)``,
    axis ``+z``, spin ``-sign(yaw)``, drag ratio ``C |yaw| / max |yaw|``."""
    largest_yaw = max(abs(m.yaw) for m in motors)
    rotors = []
    for k, m in enumerate(motors):
        position = (arm_length * aspect * m.pitch + 0.0, arm_length * m.roll + 0.0, 0.0)
        ratio = abs(m.yaw) / largest_yaw if largest_yaw else 0.0
        rotors.append(
            Rotor(
                id=k + 1,
                position=position,
                axis=(0.0, 0.0, 1.0),
                spin=-1 if m.yaw > 0 else 1,
                drag_to_thrust=drag_to_thrust * ratio,
                thrust=(0.0, thrust_max),
                hover=(0.0, thrust_max),
            )
        )
    return rotors


def read_ardupilot_file(path: str | Path, **values: Any) -> Vehicle:
    """Read an ArduPilot parameter file into a vehicle: ``values`` (:data:`SIDE_KEYS`; ``None``
    is not given) over the side file's, the vehicle named after the file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(f"cannot read the file ({exc})", source=str(path)) from None
    side = read_side_file(path)
    given = {**side, **{k: v for k, v in values.items() if v is not None}}
    if "name" not in given:
        given["name"] = path.stem
    params = read_ardupilot_parameters(text, str(path))
    return vehicle_from_ardupilot(params, source=str(path), **given)


def ardupilot_factors(vehicle: Vehicle) -> dict[str, np.ndarray]:
    """The vehicle's roll, pitch and yaw factors as ArduPilot's motor matrix holds them: the
    FRD moment per rotor at full thrust (``F2`` in FLU with the y and z rows negated, times
    ``u_max``), each axis scaled to a largest magnitude of 0.5 (``normalise_rpy_factors``; an
    all-zero axis stays zero), and the throttle factor, the upward force at full thrust over
    the largest one (``F1``'s z row)."""
    upper = vehicle.upper
    moment_frd = np.diag([1.0, -1.0, -1.0]) @ vehicle.moment_matrix * upper
    out = {}
    for axis, row in zip(("roll", "pitch", "yaw"), moment_frd, strict=True):
        largest = np.max(np.abs(row))
        out[axis] = 0.5 * row / largest if largest > 0 else np.zeros_like(row)
    up = vehicle.force_matrix[2] * upper
    out["throttle"] = up / np.max(np.abs(up)) if np.max(np.abs(up)) > 0 else up
    return out
