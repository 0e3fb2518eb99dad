"""PX4 control-allocation parameters (``CA_ROTOR*``) to and from :class:`Vehicle`.

PX4 describes rotor ``n`` (0-based) in its FRD body frame by position ``CA_ROTORn_P{X,Y,Z}`` [m],
thrust axis ``CA_ROTORn_A{X,Y,Z}`` (normalised by PX4), thrust coefficient ``CA_ROTORn_CT`` [N at
full command] and moment ratio ``CA_ROTORn_KM`` [m]; bit ``n`` of ``CA_R_REV`` marks a reversible
rotor.  PX4's effectiveness column (``ActuatorEffectivenessRotors``) is::

    force  = CT * a
    moment = CT * (p x a) - CT * KM * a

hoverkit's is ``u (p x z + s c z)`` with ``u`` in N, so ``U = [0, CT]`` (``[-CT, CT]`` when
reversible), ``c = |KM|`` and ``s = -sign(KM)`` (PX4: ``KM > 0`` is a counter-clockwise rotor).
FRD -> FLU is ``diag(1, -1, -1)``, a proper rotation, so cross products carry over unchanged.
Rotor ``n`` gets id ``n + 1``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .errors import VehicleFileError
from .tolerances import POINT_MASS_INERTIA_FLOOR, ZERO_LENGTH_ATOL
from .vehicle import MAX_ROTORS, Rotor, Vehicle, check_limits, out_of_range
from .vehicle_file import escaped_text, unsafe_text

FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])
PX4_DEFAULTS = {
    "PX": 0.0,
    "PY": 0.0,
    "PZ": 0.0,
    "AX": 0.0,
    "AY": 0.0,
    "AZ": -1.0,
    "CT": 6.5,
    "KM": 0.05,
}
_SET_LINE = re.compile(r"^\s*param\s+set(?:-default)?\s+([A-Za-z0-9_]+)\s+(\S+)")
_SET_NO_VALUE = re.compile(r"^\s*param\s+set(?:-default)?\s+([A-Za-z0-9_]+)\s*$")
_SET_WORD = re.compile(r"\bparam\s+set")
_ROTOR_KEY = re.compile(r"^CA_ROTOR(\d+)_(PX|PY|PZ|AX|AY|AZ|CT|KM)$")
_ANY_ROTOR_KEY = re.compile(r"^CA_ROTOR(\d+)_(\w+)$")
REV_BITS = 32  # CA_R_REV is a 32-bit integer parameter in PX4
#: PX4 parameter -> the range (``LIMITS`` key) it is held to on import
PX4_LIMITS = {
    "PX": "position",
    "PY": "position",
    "PZ": "position",
    "CT": "thrust",
    "KM": "drag_to_thrust",
}


def looks_like_px4(text: str) -> bool:
    """Whether ``text`` is a PX4 airframe script or a QGroundControl ``.params`` file."""
    return "CA_ROTOR" in text and (_SET_WORD.search(text) is not None or "\t" in text)


def read_px4_parameters(text: str, source: str = "<px4>") -> dict[str, float]:
    """Parameter name -> value from an airframe script (``param set[-default] N V``) or a
    QGroundControl ``.params`` file (tab-separated ``vehicle component name value type``)."""
    params: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        match = _SET_LINE.match(line)
        empty = None if match else _SET_NO_VALUE.match(line)
        if empty and empty.group(1).startswith("CA_"):
            raise VehicleFileError(
                f"line {lineno}: 'param set {empty.group(1)}' has no value; give one",
                source=source,
                field=empty.group(1),
            )
        if match:
            name, value = match.groups()
        elif "\t" in line:
            cols = line.split("\t")
            if len(cols) < 4:
                continue
            name, value = cols[2].strip(), cols[3].strip()
        else:
            continue
        try:
            params[name] = float(value)
        except ValueError:
            if name.startswith("CA_"):
                raise VehicleFileError(
                    f"line {lineno}: value {value!r} is not a number", source=source, field=name
                ) from None
    return params


def vehicle_from_px4(
    params: dict[str, float],
    *,
    mass: float | None,
    inertia=None,
    name: str = "px4-vehicle",
    source: str = "<px4>",
) -> Vehicle:
    """Build a vehicle from PX4 ``CA_*`` parameters (see the module docstring).

    ``name`` must be one printable line (no newline or other control character), as in a TOML
    vehicle file.
    """
    problem = unsafe_text(name, "name") if isinstance(name, str) else "name must be a string"
    if problem:
        raise VehicleFileError(problem, source=escaped_text(source), field="name")
    if mass is None:
        raise VehicleFileError(
            "a PX4 parameter file has no vehicle mass; pass --mass KG (mass=... in Python)",
            source=source,
            field="mass",
        )
    count = _rotor_count(params, source)
    rev = _reversible_bits(params, source)
    warnings = _unread_parameters(params, count, rev, source)
    warnings += _defaulted_parameters(params, count, source)
    rotors = [_px4_rotor(params, n, rev, source) for n in range(count)]
    description = "imported from PX4 CA_ROTOR parameters"
    if inertia is None:
        inertia = _estimated_inertia(mass, rotors, source)
        description += "; inertia estimated as the mass spread over the rotor positions"
    try:
        vehicle = Vehicle(
            name=name,
            mass=mass,
            inertia=inertia,
            rotors=tuple(rotors),
            description=description,
            source=source,
            load_warnings=tuple(warnings),
        )
        check_limits(vehicle)
    except VehicleFileError as exc:
        field = exc.field or ""
        rotor = re.match(r"rotor (\d+)\.(\w+)$", field)
        if rotor:  # name the PX4 parameters, not hoverkit's fields
            names = {"position": "PX/PY/PZ", "drag_to_thrust": "KM"}
            field = f"CA_ROTOR{int(rotor.group(1)) - 1}_{names.get(rotor.group(2), 'CT')}"
        raise VehicleFileError(exc.reason, source=source, field=field or None) from None
    return vehicle


def _rotor_count(params: dict[str, float], source: str) -> int:
    """``CA_ROTOR_COUNT``, an integer from 1 to :data:`MAX_ROTORS` (else the error)."""
    if "CA_ROTOR_COUNT" not in params:
        raise VehicleFileError(
            "no CA_ROTOR_COUNT; the file must set the number of rotors",
            source=source,
            field="CA_ROTOR_COUNT",
        )
    count = params["CA_ROTOR_COUNT"]
    if not math.isfinite(count) or count != int(count) or not 1 <= count <= MAX_ROTORS:
        raise VehicleFileError(
            f"CA_ROTOR_COUNT {count!r} must be an integer from 1 to {MAX_ROTORS}",
            source=source,
            field="CA_ROTOR_COUNT",
        )
    return int(count)


def _reversible_bits(params: dict[str, float], source: str) -> int:
    """``CA_R_REV`` (default 0), a bitmask below ``2**REV_BITS`` (else the error)."""
    rev = params.get("CA_R_REV", 0.0)
    if not math.isfinite(rev) or rev != int(rev) or not 0 <= rev < 2**REV_BITS:
        raise VehicleFileError(
            f"CA_R_REV {rev!r} must be a non-negative integer bitmask below 2^{REV_BITS} "
            "(bit n set: rotor n is reversible)",
            source=source,
            field="CA_R_REV",
        )
    return int(rev)


def _defaulted_parameters(params: dict[str, float], count: int, source: str) -> list[str]:
    """The warning for the ``CA_ROTORn_*`` values PX4's defaults fill in; an error for a rotor
    below the count with no parameter at all (when the file describes any rotor)."""
    given = {int(m.group(1)) for m in map(_ANY_ROTOR_KEY.match, params) if m}
    phantom = [n for n in range(count) if n not in given]
    if phantom and given:
        listed = ", ".join(f"CA_ROTOR{n}" for n in phantom)
        raise VehicleFileError(
            f"CA_ROTOR_COUNT is {count} but {listed} {'has' if len(phantom) == 1 else 'have'} "
            "no parameters (PX4's defaults would put a rotor at the origin); set "
            "CA_ROTOR_COUNT to the rotors the file describes, or give their CA_ROTORn_* values",
            source=source,
            field="CA_ROTOR_COUNT",
        )
    defaulted = [
        f"CA_ROTOR{n}_{k} = {d:g}"
        for n in range(count)
        for k, d in PX4_DEFAULTS.items()
        if f"CA_ROTOR{n}_{k}" not in params
    ]
    if not defaulted:
        return []
    shown = ", ".join(defaulted[:6]) + (", ..." if len(defaulted) > 6 else "")
    return [f"PX4's defaults used for {len(defaulted)} parameter(s) the file does not set: {shown}"]


def _px4_rotor(params: dict[str, float], n: int, rev: int, source: str) -> Rotor:
    """Rotor ``n`` (0-based; id ``n + 1``) from its ``CA_ROTORn_*`` values, FRD -> FLU; an
    error names the PX4 parameter."""
    value = {k: params.get(f"CA_ROTOR{n}_{k}", d) for k, d in PX4_DEFAULTS.items()}
    for k, v in value.items():
        if not math.isfinite(v):
            raise VehicleFileError(f"{v!r} is not finite", source=source, field=f"CA_ROTOR{n}_{k}")
    # CT <= 0 has its own message below; the ranges bound it above and |KM|
    problem = out_of_range("thrust", value["CT"]) or out_of_range(
        "drag_to_thrust", abs(value["KM"])
    )
    if problem:
        k = "CT" if out_of_range("thrust", value["CT"]) else "KM"
        raise VehicleFileError(problem, source=source, field=f"CA_ROTOR{n}_{k}")
    axis_frd = np.array([value["AX"], value["AY"], value["AZ"]])
    if np.linalg.norm(axis_frd) < ZERO_LENGTH_ATOL:
        raise VehicleFileError(
            "the thrust axis has zero length; give a direction",
            source=source,
            field=f"CA_ROTOR{n}_AX/AY/AZ",
        )
    axis_frd = axis_frd / np.linalg.norm(axis_frd)
    ct, km = value["CT"], value["KM"]
    if ct <= 0:
        raise VehicleFileError(
            f"CT {ct!r} must be > 0 (thrust at full command, N)",
            source=source,
            field=f"CA_ROTOR{n}_CT",
        )
    reversible = bool(rev >> n & 1)
    bounds = (-ct, ct) if reversible else (0.0, ct)
    position = FRD_TO_FLU @ np.array([value["PX"], value["PY"], value["PZ"]])
    try:
        return Rotor(
            id=n + 1,
            position=tuple(position),
            axis=tuple(FRD_TO_FLU @ axis_frd),
            spin=-1 if km > 0 else 1,
            drag_to_thrust=abs(km),
            thrust=bounds,
            hover=bounds,
            reversible=reversible,
        )
    except VehicleFileError as exc:  # name the PX4 parameters, not hoverkit's fields
        key = (exc.field or "").rpartition(".")[2]
        names = {"position": "PX/PY/PZ", "axis": "AX/AY/AZ", "drag_to_thrust": "KM"}
        raise VehicleFileError(
            exc.reason, source=source, field=f"CA_ROTOR{n}_{names.get(key, 'CT')}"
        ) from None


def _estimated_inertia(mass: float, rotors: list[Rotor], source: str) -> np.ndarray:
    """:func:`point_mass_inertia` over the rotor positions (an error when they are too large
    to give a finite one; a bad mass is reported by :class:`Vehicle`)."""
    positions = np.array([r.position for r in rotors])
    inertia = point_mass_inertia(mass, positions)
    with np.errstate(over="ignore"):
        too_large = not np.isfinite(np.sum(positions * positions))
    if too_large:
        raise VehicleFileError(
            "the rotor positions are too large to estimate an inertia from; give the "
            "inertia (--inertia JXX,JYY,JZZ) or realistic CA_ROTORn_P* values",
            source=source,
            field="inertia",
        )
    return inertia


def _unread_parameters(params: dict[str, float], count: int, rev: int, source: str) -> list[str]:
    """Warnings for the ``CA_ROTOR*`` parameters that the import drops, or raise for one that
    cannot be dropped.

    A QGroundControl export lists ``CA_ROTOR0`` to ``CA_ROTOR11`` whatever the count: a rotor
    index at or above ``CA_ROTOR_COUNT`` whose values all equal PX4's defaults is dropped with a
    warning, one with any other value is an error (the count is probably wrong).  Parameters of
    a rotor that hoverkit does not model (e.g. ``CA_ROTORn_TILT``) and ``CA_R_REV`` bits beyond
    the count are dropped with a warning.
    """
    warnings = []
    beyond, unknown = [], []
    for key, value in params.items():
        m = _ANY_ROTOR_KEY.match(key)
        if not m:
            continue
        index, what = int(m.group(1)), m.group(2)
        if what not in PX4_DEFAULTS:
            unknown.append(key)
        elif index >= count:
            if value != PX4_DEFAULTS[what]:
                raise VehicleFileError(
                    f"{key} names rotor {index} but CA_ROTOR_COUNT is {count};"
                    " raise the count or remove the parameter",
                    source=source,
                    field=key,
                )
            beyond.append(key)
    if beyond:
        warnings.append(
            f"dropped {len(beyond)} parameter(s) of rotors at or beyond CA_ROTOR_COUNT {count} "
            f"(all at PX4's defaults, as a QGroundControl export lists them): "
            + ", ".join(beyond[:4])
            + (", ..." if len(beyond) > 4 else "")
        )
    if unknown:
        warnings.append("dropped parameter(s) hoverkit does not read: " + ", ".join(unknown[:6]))
    if rev >> count:
        warnings.append(
            f"CA_R_REV {rev} sets bits beyond the {count} rotors; they are ignored (as in PX4)"
        )
    return warnings


def point_mass_inertia(mass: float, positions) -> np.ndarray:
    """Inertia [kg m^2] of ``mass`` split evenly over point masses at ``positions`` [m],
    ``J = sum m_i (|p_i|^2 I - p_i p_i^T)``, raised by :data:`POINT_MASS_INERTIA_FLOOR` per axis
    to stay positive definite."""
    p = np.asarray(positions, dtype=float)
    m = mass / len(p)
    with np.errstate(over="ignore", invalid="ignore"):  # absurd positions: caught by the caller
        inertia = m * (np.sum(p * p) * np.eye(3) - p.T @ p)
    return inertia + POINT_MASS_INERTIA_FLOOR * np.eye(3)


def read_px4_file(path: str | Path, *, mass: float | None, inertia=None) -> Vehicle:
    """Read a PX4 airframe or ``.params`` file into a vehicle (``mass`` is required)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a UTF-8 byte-order mark is allowed
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(f"cannot read the file ({exc})", source=str(path)) from None
    name = path.stem.split("_", 1)[-1] if path.stem[:1].isdigit() else path.stem
    if unsafe_text(name, "name"):  # the vehicle is named after the file
        raise VehicleFileError(
            "the file name, which names the vehicle, contains control characters; rename the "
            "file to one line of printable characters",
            source=escaped_text(str(path)),
            field="name",
        )
    params = read_px4_parameters(text, str(path))
    return vehicle_from_px4(params, mass=mass, inertia=inertia, name=name, source=str(path))


def px4_parameters(vehicle: Vehicle) -> dict[str, float]:
    """The vehicle as PX4 ``CA_*`` parameters (inverse of :func:`vehicle_from_px4`).

    Raises :class:`VehicleFileError` for what PX4 cannot express: a lower thrust bound other
    than 0 (or ``-CT`` when reversible) and tiltable units.
    """
    params: dict[str, float] = {"CA_ROTOR_COUNT": vehicle.n}
    rev = 0
    for n, rotor in enumerate(vehicle.rotors):
        lo, hi = rotor.thrust
        expected = -hi if rotor.reversible else 0.0
        if lo != expected:
            raise VehicleFileError(
                f"thrust bounds {list(rotor.thrust)} N cannot be written to PX4, which assumes "
                f"[{expected}, CT]; set the lower bound to {expected}",
                source=vehicle.source,
                field=f"rotor {rotor.id}.thrust",
            )
        if rotor.tiltable:
            raise VehicleFileError(
                "tiltable units have no CA_ROTOR equivalent",
                source=vehicle.source,
                field=f"rotor {rotor.id}.tilt_axes",
            )
        p = FRD_TO_FLU @ np.array(rotor.position)
        a = FRD_TO_FLU @ np.array(rotor.axis)
        for key, v in zip(("PX", "PY", "PZ", "AX", "AY", "AZ"), (*p, *a), strict=True):
            params[f"CA_ROTOR{n}_{key}"] = float(v) + 0.0  # no "-0.0"
        params[f"CA_ROTOR{n}_CT"] = hi
        params[f"CA_ROTOR{n}_KM"] = -rotor.spin * rotor.drag_to_thrust + 0.0
        rev |= int(rotor.reversible) << n
    if rev:
        params["CA_R_REV"] = rev
    return params


def format_px4_airframe(vehicle: Vehicle) -> str:
    """PX4 airframe-script lines (``param set-default``) for the vehicle, with a header.

    The vehicle's name appears only in the first comment line, with any control character
    escaped (``\\n`` stays two characters), so no name can add a line to the script; names
    loaded from files never hold one.  Importing the script names the vehicle after the file.
    """
    params = px4_parameters(vehicle)
    lines = _header(vehicle)
    lines.append("param set-default CA_AIRFRAME 0")
    for key, value in params.items():
        lines.append(f"param set-default {key} {_value_text(key, value)}")
    return "\n".join(lines) + "\n"


_INTEGER_PARAMS = ("CA_AIRFRAME", "CA_ROTOR_COUNT", "CA_R_REV")


def _value_text(key: str, value: float) -> str:
    """An integer parameter as an integer, a float as its shortest exact repr."""
    return str(int(value)) if key in _INTEGER_PARAMS else repr(float(value))


def _header(vehicle: Vehicle) -> list[str]:
    """Comment lines: the name (control characters escaped), the mass, the id mapping."""
    lines = [
        f"# {escaped_text(vehicle.name)}: CA_ROTOR parameters written by hoverkit (FRD body frame)",
        f"# mass {vehicle.mass!r} kg is not a PX4 parameter: "
        f"pass --mass {vehicle.mass!r} on import",
    ]
    if vehicle.ids != tuple(range(1, vehicle.n + 1)):
        mapping = ", ".join(f"CA_ROTOR{n} = id {i}" for n, i in enumerate(vehicle.ids))
        lines.append(f"# rotor ids: {mapping}")
    return lines


def format_qgc_params(vehicle: Vehicle) -> str:
    """The parameters as a QGroundControl ``.params`` file: ``#`` comment lines (as in
    :func:`format_px4_airframe`), then one tab-separated ``vehicle-id component-id name value
    type`` line each (type 6: INT32, 9: REAL32; floats as their exact repr).  It reads back
    with :func:`read_px4_file` to the same vehicle.
    """
    params = {"CA_AIRFRAME": 0, **px4_parameters(vehicle)}
    lines = _header(vehicle) + ["# Vehicle-Id\tComponent-Id\tName\tValue\tType"]
    for key, value in params.items():
        kind = 6 if key in _INTEGER_PARAMS else 9
        lines.append(f"1\t1\t{key}\t{_value_text(key, value)}\t{kind}")
    return "\n".join(lines) + "\n"
