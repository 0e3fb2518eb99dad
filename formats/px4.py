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
Rotor ``n`` gets id ``n + 1``.  ``CA_AIRFRAME``'s class rules (forced axes, zeroed ``KM`` or yaw
row, tilt servos) are :mod:`.px4_airframe`'s.  PX4 reads at most :data:`MAX_PX4_ROTORS` rotors
and ignores every instance at or beyond ``CA_ROTOR_COUNT`` (a QGroundControl export lists
them all); an airframe that includes another airframe (``. ${R}etc/init.d/airframes/NAME``)
takes its parameters from that file when it sits beside it.

Export writes what PX4 has no parameter for (mass, inertia, gravity, body drag, the
description, each rotor's id, spin, hover bounds, k_f, rotor inertia and thrust rate) as
``# hoverkit-vehicle: {json}`` and ``# hoverkit-rotor: {json}`` comment lines
(:mod:`.px4_extras`), which import reads back, so TOML -> PX4 -> import gives the same
vehicle; the name is the first comment line only, and import names the vehicle after the file
(``4001_quad_x`` -> ``quad_x``), as for any PX4 file, so a file named after the vehicle reads
back with its name.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from hoverkit.errors import VehicleFileError
from hoverkit.formats.px4_airframe import (
    AIRFRAMES,
    NO_PROPELLER_TORQUE_CUSTOM,
    WITH_TILTS,
    airframe_class,
    class_rule,
    rotor_tilt,
    tilt_servos,
    tilt_unit,
)
from hoverkit.formats.px4_extras import (
    axis_to_write,
    export_header,
    in_saved_order,
    px4_airframe_of,
    read_hoverkit_comments,
    tilt_servo_params,
    with_saved_rotors,
)
from hoverkit.formats.px4_settings import allocation_method, stack_assumptions, with_slew_rates
from hoverkit.formats.stack_numbering import px4_ordered
from hoverkit.formats.text_escaping import px4_comment
from hoverkit.formats.vehicle_file import checked_vehicle, escaped_text, unsafe_text
from hoverkit.model.assumptions import Assumption
from hoverkit.model.coaxial import stacked_assumption, stacked_pairs
from hoverkit.model.vehicle import MAX_ROTORS, Rotor, Vehicle, out_of_range
from hoverkit.numerics.tolerances import (
    POINT_MASS_INERTIA_FLOOR,
    PX4_HINGE_ATOL,
    ROUND_OFF_RTOL,
    ZERO_LENGTH_ATOL,
)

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
#: PX4's ``NUM_ROTORS_MAX``: ``CA_ROTOR_COUNT`` above it reads this many rotors
MAX_PX4_ROTORS = 12
#: PX4's tilt servos (``CA_SV_TL_COUNT`` at most 4)
MAX_PX4_TILTS = 4
#: the ranges PX4's parameter definitions (control_allocator ``module.yaml``) declare for the
#: rotor parameters; a value outside is written with a note (PX4 stores it, ground stations
#: flag it)
PX4_DECLARED_RANGES = {
    "PX": (-100.0, 100.0),
    "PY": (-100.0, 100.0),
    "PZ": (-100.0, 100.0),
    "AX": (-100.0, 100.0),
    "AY": (-100.0, 100.0),
    "AZ": (-100.0, 100.0),
    "CT": (0.0, 100.0),
    "KM": (-1.0, 1.0),
}
#: the ``CA_ROTORn_*`` parameters PX4 reads besides those of :data:`PX4_DEFAULTS`
ROTOR_EXTRAS = ("TILT",)
_SET_LINE = re.compile(r"^\s*param\s+set(?:-default)?\s+([A-Za-z0-9_]+)\s+(\S+)")
_SET_NO_VALUE = re.compile(r"^\s*param\s+set(?:-default)?\s+([A-Za-z0-9_]+)\s*$")
_SET_WORD = re.compile(r"\bparam\s+set")
_SET_LINE_ANYWHERE = re.compile(r"^\s*param\s+set(?:-default)?\s+[A-Za-z0-9_]+\s+\S", re.MULTILINE)
_DEFAULTS_INCLUDE = re.compile(r"^\s*(?:\.|source)\s+\S*?(rc\.\w+_defaults)\s*$", re.MULTILINE)
#: PX4's vehicle-type defaults scripts of a vehicle that flies on rotors (multirotor, VTOL,
#: fixed wing); a script that includes another (a rover's, a boat's, a helicopter's) and sets
#: no rotor is refused naming it
ROTORCRAFT_DEFAULTS = ("rc.mc_defaults", "rc.vtol_defaults", "rc.fw_defaults", "rc.uuv_defaults")
_INCLUDE = re.compile(r"^\s*(?:\.|source)\s+(\S+)\s*$")
_AIRFRAME_INCLUDE = re.compile(r"^\s*(?:\.|source)\s+\S*airframes/\S+", re.MULTILINE)
_ROTOR_KEY = re.compile(r"^CA_ROTOR(\d+)_(PX|PY|PZ|AX|AY|AZ|CT|KM)$")
_ANY_ROTOR_KEY = re.compile(r"^CA_ROTOR(\d+)_(\w+)$")
#: what PX4's vehicle-type defaults scripts set of the ``CA_*`` parameters (ROMFS
#: ``init.d/rc.fw_defaults``: the fixed-wing class); the other ``rc.*`` scripts set none
DEFAULTS_SCRIPTS = {"rc.fw_defaults": {"CA_AIRFRAME": 1.0}}
MAX_INCLUDE_DEPTH = 8  # an airframe including itself (directly or not) is an error, not a hang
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
    """Whether ``text`` is a PX4 airframe script or a QGroundControl ``.params`` file: a line
    ``param set[-default] NAME VALUE`` (never valid TOML: a helicopter's or a rover's script
    too, which import then refuses naming its class), or ``CA_`` parameters in tab-separated
    rows."""
    if _SET_LINE_ANYWHERE.search(text):
        return True
    if _AIRFRAME_INCLUDE.search(text) and _SET_WORD.search(text):
        return True
    return "CA_ROTOR" in text and (_SET_WORD.search(text) is not None or "\t" in text)


def read_px4_parameters(
    text: str, source: str = "<px4>", folder: Path | None = None, _depth: int = 0
) -> dict[str, float]:
    """Parameter name -> value from an airframe script (``param set[-default] N V``) or a
    QGroundControl ``.params`` file (tab-separated ``vehicle component name value type``).

    A line including another airframe (``. ${R}etc/init.d/airframes/NAME``) reads the file
    ``NAME`` (or ``NAME.params``) in ``folder`` at that point; PX4's own ``rc.*`` defaults
    scripts set no rotor geometry and are skipped, except for what :data:`DEFAULTS_SCRIPTS`
    says they set (``rc.fw_defaults``: ``CA_AIRFRAME 1``).  Without ``folder`` (text read from
    elsewhere), or when the file is not there, the include is an error naming the file."""
    params: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].rstrip()
        if not line.strip():
            continue
        include = _INCLUDE.match(line)
        if include:
            params.update(_included(include.group(1), lineno, source, folder, _depth))
            continue
        match = _SET_LINE.match(line)
        empty = None if match else _SET_NO_VALUE.match(line)
        if empty and empty.group(1).startswith("CA_"):
            raise VehicleFileError(
                f"line {lineno}: 'param set {empty.group(1)}' has no value; give one",
                source=source,
                field=empty.group(1),
            )
        pair = match.groups() if match else qgc_row(line)
        if pair is not None:
            store_number(params, *pair, lineno=lineno, source=source, checked="CA_")
    return params


def qgc_row(line: str) -> tuple[str, str] | None:
    """``(name, value)`` of a QGroundControl parameter row (tab-separated: vehicle id,
    component id, name, value, type), ``None`` for any other line."""
    cols = line.split("\t")
    if len(cols) < 4:
        return None
    return cols[2].strip(), cols[3].strip()


def store_number(
    params: dict[str, float], name: str, value: str, *, lineno: int, source: str, checked: str
) -> None:
    """``params[name] = float(value)``; a value that is not a number is refused for a name that
    starts with ``checked`` (the parameters the reader uses) and skipped for any other."""
    try:
        params[name] = float(value)
    except ValueError:
        if name.startswith(checked):
            raise VehicleFileError(
                f"line {lineno}: value {value!r} is not a number", source=source, field=name
            ) from None


def _included(target: str, lineno: int, source: str, folder: Path | None, depth: int) -> dict:
    """The parameters of the airframe a script includes (``{}`` for PX4's ``rc.*`` scripts)."""
    name = target.replace("\\", "/").rsplit("/", 1)[-1]
    if name in DEFAULTS_SCRIPTS:
        return dict(DEFAULTS_SCRIPTS[name])
    if name.startswith("rc.") or "airframes/" not in target:
        return {}
    if depth >= MAX_INCLUDE_DEPTH:
        raise VehicleFileError(
            f"line {lineno}: includes nest more than {MAX_INCLUDE_DEPTH} deep (an airframe "
            "that includes itself?); remove the loop",
            source=source,
        )
    found = None
    if folder is not None:
        found = next((folder / n for n in (name, name + ".params") if (folder / n).is_file()), None)
    if found is None:
        raise VehicleFileError(
            f"line {lineno} includes the airframe {name}, which holds this airframe's "
            f"parameters; put that file (PX4's ROMFS .../airframes/{name}) beside this one, "
            f"as {name} or {name}.params",
            source=source,
        )
    try:
        text = found.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(f"cannot read the file ({exc})", source=str(found)) from None
    return read_px4_parameters(text, str(found), found.parent, depth + 1)


def vehicle_from_px4(
    params: dict[str, float],
    *,
    mass: float | None,
    inertia=None,
    name: str = "px4-vehicle",
    source: str = "<px4>",
    extras: dict | None = None,
    px4_defaults: bool = False,
) -> Vehicle:
    """Build a vehicle from PX4 ``CA_*`` parameters (see the module docstring).

    ``name`` must be one printable line (no newline or other control character), as in a TOML
    vehicle file.  ``extras`` is :func:`read_hoverkit_comments`'s answer: what an export
    carried beside the parameters (``mass`` and ``inertia`` given here win).  Two or more
    rotors that all sit at one point (PX4's default position is the origin for every rotor:
    ``CA_ROTORn_PX/PY/PZ`` default 0 in the control allocator's ``module.yaml``) are refused
    as an incomplete file (:func:`_refuse_one_point`) unless ``px4_defaults`` asks to analyse
    PX4's defaults as they are.
    """
    extras = extras or {"vehicle": {}, "rotors": {}}
    saved = extras.get("vehicle", {})
    problem = unsafe_text(name, "name") if isinstance(name, str) else "name must be a string"
    if problem:
        raise VehicleFileError(problem, source=escaped_text(source), field="name")
    mass = saved.get("mass") if mass is None else mass
    if mass is None:
        raise VehicleFileError(
            "a PX4 parameter file has no vehicle mass; pass --mass KG (mass=... in Python)",
            source=source,
            field="mass",
        )
    airframe = airframe_class(params, source)
    count, warnings = _rotor_count(params, source)
    rev = _reversible_bits(params, source)
    warnings += _unread_parameters(params, count, rev, airframe)
    defaulted = _defaulted_parameters(params, count, airframe, source)
    warnings += defaulted
    assumptions = [Assumption(kind="px4_defaults", text=text) for text in defaulted]
    servos = tilt_servos(params, source) if airframe in WITH_TILTS else []
    rotors = [_px4_rotor(params, n, rev, airframe, count, servos, source) for n in range(count)]
    if not px4_defaults:
        _refuse_one_point(params, rotors, source)
    if _yaw_tilts_unmodelled(params, rotors, servos):  # keep the rotors' drag yaw (docstring)
        rotors = [
            _px4_rotor(params, n, rev, airframe, count, servos, source, yaw_by_tilt=False)
            for n in range(count)
        ]
        warnings.append(
            f"CA_AIRFRAME {airframe} ({AIRFRAMES[airframe]}) zeroes the rotors' yaw row because "
            "tilt servos steer yaw, but hoverkit cannot model those tilts (see the tilt notes): "
            "the rotors' drag yaw is kept instead, so yaw stays controllable"
        )
        assumptions.append(
            Assumption(
                kind="yaw_torque",
                text=f"the rotors' drag yaw kept (CA_AIRFRAME {airframe} steers yaw by tilts "
                "hoverkit cannot model)",
            )
        )
    warnings += _tilt_notes(params, rotors, count, servos, airframe)
    rotors = with_slew_rates(params, rotors, source)
    assumptions += stack_assumptions(params, airframe, count, source)
    rotors = with_saved_rotors(rotors, extras.get("rotors", {}), warnings)
    saved_hover = extras.get("rotors", {})
    unbounded = [  # H = U, and no hoverkit-rotor comment gave it
        n
        for n, r in enumerate(rotors)
        if r.hover == r.thrust and list(saved_hover.get(n, {}).get("hover", ())) != list(r.hover)
    ]
    rotors = in_saved_order(rotors, saved, warnings)  # an export in PX4's motor order
    pairs = stacked_pairs(rotors)
    if pairs and not extras.get("rotors"):  # a hoverkit export's thrusts are its model's
        assumptions.append(stacked_assumption(pairs))
    if unbounded:
        which = (
            "every rotor"
            if len(unbounded) == len(rotors)
            else ", ".join(f"CA_ROTOR{n}" for n in unbounded)
        )
        assumptions.insert(
            0,
            Assumption(
                kind="hover_bounds",
                text=f"hover bounds = thrust bounds for {which} (PX4 has no hover bounds)",
            ),
        )
    description = f"imported from PX4 CA_ROTOR parameters (CA_AIRFRAME {airframe}: " + (
        f"{AIRFRAMES[airframe]})"
    )
    inertia = saved.get("inertia") if inertia is None else inertia
    if inertia is None:
        inertia = _estimated_inertia(mass, rotors, source)
        description += "; inertia estimated as the mass spread over the rotor positions"
        diag = ", ".join(f"{inertia[k][k]:.4g}" for k in range(3))
        assumptions.insert(
            1 if unbounded else 0,
            Assumption(
                kind="inertia",
                text="inertia estimated as the mass spread over the rotor positions: diag "
                f"[{diag}] kg m^2",
            ),
        )
    fields = {k: saved[k] for k in ("gravity", "body_drag") if saved.get(k) is not None}
    try:
        vehicle = checked_vehicle(
            name=name,
            mass=mass,
            inertia=inertia,
            rotors=tuple(rotors),
            description=saved.get("description", description),
            source=source,
            load_warnings=tuple(warnings),
            assumptions=tuple(assumptions),
            **fields,
        )
    except VehicleFileError as exc:
        field = exc.field or ""
        rotor = re.match(r"rotor (\d+)\.(\w+)$", field)
        if rotor:  # name the PX4 parameters, not hoverkit's fields
            names = {"position": "PX/PY/PZ", "drag_to_thrust": "KM"}
            field = f"CA_ROTOR{int(rotor.group(1)) - 1}_{names.get(rotor.group(2), 'CT')}"
        raise VehicleFileError(exc.reason, source=source, field=field or None) from None
    return vehicle


def _rotor_count(params: dict[str, float], source: str) -> tuple[int, list[str]]:
    """``CA_ROTOR_COUNT``, an integer from 1 to :data:`MAX_ROTORS` (else the error), capped at
    :data:`MAX_PX4_ROTORS` as PX4 does (with a warning)."""
    if "CA_ROTOR_COUNT" not in params:
        given = any(_ANY_ROTOR_KEY.match(k) for k in params)
        why = (
            "the file sets CA_ROTORn parameters without it, a bug of the airframe file itself "
            "(PX4 would see 0 rotors); add 'param set-default CA_ROTOR_COUNT N'"
            if given
            else "the file must set the number of rotors"
        )
        raise VehicleFileError(f"no CA_ROTOR_COUNT; {why}", source=source, field="CA_ROTOR_COUNT")
    count = params["CA_ROTOR_COUNT"]
    if not math.isfinite(count) or count != int(count) or not 1 <= count <= MAX_ROTORS:
        raise VehicleFileError(
            f"CA_ROTOR_COUNT {count!r} must be an integer from 1 to {MAX_ROTORS}",
            source=source,
            field="CA_ROTOR_COUNT",
        )
    if count > MAX_PX4_ROTORS:
        return MAX_PX4_ROTORS, [
            f"CA_ROTOR_COUNT {int(count)} is above PX4's {MAX_PX4_ROTORS} rotors: "
            f"CA_ROTOR0 to CA_ROTOR{MAX_PX4_ROTORS - 1} read, as PX4 does"
        ]
    return int(count), []


def _refuse_one_point(params: dict[str, float], rotors: list[Rotor], source: str) -> None:
    """The error for two or more rotors that all sit at one point: no moment arm at all, which
    an airframe never has and a file that lists ``CA_ROTOR_COUNT`` without the rotors' positions
    (PX4 then puts every rotor at its default, the origin) always has.  Names ``CA_ROTOR0_PX``
    and the fix; ``--px4-defaults`` (``px4_defaults=True``) analyses the point as it is."""
    if len(rotors) < 2:
        return
    first = np.asarray(rotors[0].position)
    if any(np.max(np.abs(np.asarray(r.position) - first)) > 0.0 for r in rotors[1:]):
        return
    given = [k for k in params if re.fullmatch(r"CA_ROTOR\d+_P[XYZ]", k)]
    where = (
        "the file sets no CA_ROTORn_PX/PY/PZ, so PX4's defaults put every rotor at the origin"
        if not given
        else f"the file sets them all to ({', '.join(f'{x:g}' for x in first)}) m"
    )
    raise VehicleFileError(
        f"all {len(rotors)} rotors sit at one point ({where}): an incomplete file; give "
        "each rotor's CA_ROTORn_PX, CA_ROTORn_PY (and _PZ), or pass --px4-defaults "
        "(px4_defaults=True) to analyse PX4's defaults as they are",
        source=source,
        field="CA_ROTOR0_PX",
    )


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


def _read_keys(airframe: int, params: dict[str, float], n: int) -> tuple[str, ...]:
    """The ``CA_ROTORn_*`` keys PX4 reads for rotor ``n`` under the class (a forced or tilted
    axis reads no ``AX/AY/AZ``)."""
    tilted = airframe == 3 and params.get(f"CA_ROTOR{n}_TILT", 0.0) >= 1
    forced = airframe in (1, 8) or tilted
    return tuple(k for k in PX4_DEFAULTS if not (forced and k in ("AX", "AY", "AZ")))


def _defaulted_parameters(
    params: dict[str, float], count: int, airframe: int, source: str
) -> list[str]:
    """The warning naming each ``CA_ROTORn_*`` value PX4's default fills in (rotor by rotor); an
    error for a rotor below the count with no parameter at all (when the file describes any
    rotor; a parameter beyond the count then names the likely misnumbered rotor)."""
    given = {int(m.group(1)) for m in map(_ANY_ROTOR_KEY.match, params) if m}
    phantom = [n for n in range(count) if n not in given]
    beyond = [k for k in params if (m := _ANY_ROTOR_KEY.match(k)) and int(m[1]) >= count]
    if phantom and beyond:
        raise VehicleFileError(
            f"{beyond[0]} names a rotor at or beyond CA_ROTOR_COUNT {count} while CA_ROTOR"
            f"{phantom[0]} has no parameters: renumber the rotor (or raise the count)",
            source=source,
            field=beyond[0],
        )
    if phantom and given:
        listed = ", ".join(f"CA_ROTOR{n}" for n in phantom)
        raise VehicleFileError(
            f"CA_ROTOR_COUNT is {count} but {listed} {'has' if len(phantom) == 1 else 'have'} "
            "no parameters (PX4's defaults would put a rotor at the origin); set "
            "CA_ROTOR_COUNT to the rotors the file describes, or give their CA_ROTORn_* values",
            source=source,
            field="CA_ROTOR_COUNT",
        )
    total, per_rotor = 0, []
    for n in range(count):
        defaulted = [
            f"{k} = {PX4_DEFAULTS[k]:g}"
            for k in _read_keys(airframe, params, n)
            if f"CA_ROTOR{n}_{k}" not in params
        ]
        if defaulted:
            total += len(defaulted)
            per_rotor.append(f"CA_ROTOR{n} ({', '.join(defaulted)})")
    if not total:
        return []
    return [
        f"PX4's defaults used for {total} parameter(s) the file does not set: "
        + ", ".join(per_rotor)
    ]


def _px4_rotor(
    params: dict[str, float],
    n: int,
    rev: int,
    airframe: int,
    count: int,
    servos: list,
    source: str,
    *,
    yaw_by_tilt: bool = True,
) -> Rotor:
    """Rotor ``n`` (0-based; id ``n + 1``) from its ``CA_ROTORn_*`` values and the class rules,
    FRD -> FLU; an error names the PX4 parameter.  ``yaw_by_tilt=False`` skips the tilt
    classes' zeroing of the yaw row."""
    value = _rotor_values(params, n, source)
    axis_frd = np.array([value["AX"], value["AY"], value["AZ"]])
    if np.linalg.norm(axis_frd) < ZERO_LENGTH_ATOL and airframe not in (1, 8):
        raise VehicleFileError(
            "the thrust axis has zero length; give a direction",
            source=source,
            field=f"CA_ROTOR{n}_AX/AY/AZ",
        )
    norm = float(np.linalg.norm(axis_frd))
    if norm >= ZERO_LENGTH_ATOL and abs(norm - 1.0) > ROUND_OFF_RTOL:  # a unit axis is kept as
        axis_frd = axis_frd / norm  # written: Rotor normalises it, as it did before export
    ct = value["CT"]
    if ct <= 0:
        raise VehicleFileError(
            f"CT {ct!r} must be > 0 (thrust at full command, N)",
            source=source,
            field=f"CA_ROTOR{n}_CT",
        )
    tilt = rotor_tilt(params, n, servos)
    yaw_servos = servos if yaw_by_tilt else [s for s in servos if not s.controls_yaw]
    rule = class_rule(airframe, count, axis_frd, value["KM"], tilt, yaw_servos)
    axis = FRD_TO_FLU @ rule.axis_frd
    position = FRD_TO_FLU @ np.array([value["PX"], value["PY"], value["PZ"]])
    if rule.yaw_zeroed and abs(axis[2] - 1.0) > PX4_HINGE_ATOL:
        raise VehicleFileError(
            f"CA_AIRFRAME {airframe} ({AIRFRAMES[airframe]}) zeroes the yaw row, which "
            "hoverkit's rotor model can only do for an upward axis; this one is tilted",
            source=source,
            field=f"CA_ROTOR{n}_AX/AY/AZ",
        )
    unit = None
    if tilt is not None:
        hover_angle = tilt.min_angle if airframe == 3 else 0.0
        unit = tilt_unit(tilt, position, axis, hover_angle)
    reversible = bool(rev >> n & 1)
    bounds = (-ct, ct) if reversible else (0.0, ct)
    try:
        return Rotor(
            id=n + 1,
            position=tuple(position),
            axis=tuple(axis),
            spin=-1 if value["KM"] > 0 else 1,
            drag_to_thrust=0.0 if rule.yaw_zeroed else abs(rule.km),
            thrust=bounds,
            hover=bounds,
            reversible=reversible,
            tilt_axes=(unit[0],) if unit else (),
            tilt_range=(unit[1],) if unit else (),
        )
    except VehicleFileError as exc:  # name the PX4 parameters, not hoverkit's fields
        key = (exc.field or "").rpartition(".")[2]
        names = {"position": "PX/PY/PZ", "axis": "AX/AY/AZ", "drag_to_thrust": "KM"}
        raise VehicleFileError(
            exc.reason, source=source, field=f"CA_ROTOR{n}_{names.get(key, 'CT')}"
        ) from None


def _yaw_tilts_unmodelled(params: dict[str, float], rotors: list[Rotor], servos: list) -> bool:
    """Whether a yaw-steering tilt servo tilts a rotor that hoverkit keeps fixed: then zeroing
    the yaw row as PX4 does would leave hoverkit's vehicle no yaw control at all, which is not
    the vehicle (PX4 yaws it with that servo), so the rotors' drag yaw is kept."""
    for n, rotor in enumerate(rotors):
        tilt = rotor_tilt(params, n, servos)
        if tilt is not None and tilt.controls_yaw and not rotor.tiltable:
            return True
    return False


def _rotor_values(params: dict[str, float], n: int, source: str) -> dict[str, float]:
    """Rotor ``n``'s ``CA_ROTORn_*`` values with PX4's defaults, finite and in range (else the
    error naming the parameter; CT <= 0 has its own message later)."""
    value = {k: params.get(f"CA_ROTOR{n}_{k}", d) for k, d in PX4_DEFAULTS.items()}
    for k, v in value.items():
        if not math.isfinite(v):
            raise VehicleFileError(f"{v!r} is not finite", source=source, field=f"CA_ROTOR{n}_{k}")
    problem = out_of_range("thrust", value["CT"]) or out_of_range(
        "drag_to_thrust", abs(value["KM"])
    )
    if problem:
        k = "CT" if out_of_range("thrust", value["CT"]) else "KM"
        raise VehicleFileError(problem, source=source, field=f"CA_ROTOR{n}_{k}")
    return value


def _tilt_notes(params, rotors, count, servos, airframe) -> list[str]:
    """Warnings for tilt servos hoverkit holds at their hover angle, and for one servo that
    tilts several rotors (hoverkit tilts each unit on its own)."""
    notes, users = [], {}
    for n in range(count):
        tilt = rotor_tilt(params, n, servos)
        if tilt is None:
            continue
        users.setdefault(tilt.index, []).append(n)
        if tilt.control and not rotors[n].tiltable:
            notes.append(
                f"CA_ROTOR{n} is tilted by CA_SV_TL{tilt.index}, whose hinge is not the rotor's "
                "arm or the tangent to it (or whose hover angle is not upright): held at its "
                "hover angle (hoverkit's tiltable units turn about those two axes)"
            )
    for index, rotor_indices in users.items():
        if len(rotor_indices) > 1:
            listed = ", ".join(f"CA_ROTOR{n}" for n in rotor_indices)
            notes.append(f"CA_SV_TL{index} tilts {listed} together; hoverkit tilts each on its own")
    if airframe not in WITH_TILTS and any(k.startswith("CA_SV_TL") for k in params):
        notes.append(
            f"tilt servos (CA_SV_TL*) dropped: CA_AIRFRAME {airframe} ({AIRFRAMES[airframe]}) "
            "has none in PX4"
        )
    return notes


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


def _unread_parameters(params: dict[str, float], count: int, rev: int, airframe: int) -> list:
    """Warnings for the ``CA_ROTOR*`` parameters that the import drops, as PX4 does.

    A QGroundControl export lists ``CA_ROTOR0`` to ``CA_ROTOR11`` whatever the count: every
    instance at or above ``CA_ROTOR_COUNT`` is ignored (PX4 never reads it), with a note.
    Parameters of a rotor that hoverkit does not read (``CA_ROTORn_TILT`` outside the tilt
    classes) and ``CA_R_REV`` bits beyond the count are dropped with a warning.
    """
    warnings = []
    beyond, unknown = [], []
    known = (*PX4_DEFAULTS, *ROTOR_EXTRAS) if airframe in WITH_TILTS else tuple(PX4_DEFAULTS)
    for key in params:
        m = _ANY_ROTOR_KEY.match(key)
        if not m:
            continue
        index, what = int(m.group(1)), m.group(2)
        if index >= count:
            beyond.append(key)
        elif what not in known:
            unknown.append(key)
    if beyond:
        warnings.append(
            f"dropped {len(beyond)} parameter(s) of rotors at or beyond CA_ROTOR_COUNT {count} "
            "(PX4 reads only the first CA_ROTOR_COUNT; a QGroundControl export lists every "
            "instance): " + ", ".join(beyond[:4]) + (", ..." if len(beyond) > 4 else "")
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


def read_px4_file(
    path: str | Path, *, mass: float | None, inertia=None, px4_defaults: bool = False
) -> Vehicle:
    """Read a PX4 airframe or ``.params`` file into a vehicle (``mass`` is required unless the
    file is a hoverkit export, whose comments carry it; ``px4_defaults`` as for
    :func:`vehicle_from_px4`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a UTF-8 byte-order mark is allowed
    except (OSError, UnicodeDecodeError) as exc:
        raise VehicleFileError(f"cannot read the file ({exc})", source=str(path)) from None
    extras = read_hoverkit_comments(text, str(path))
    name = path.stem.split("_", 1)[-1] if path.stem[:1].isdigit() else path.stem
    if unsafe_text(name, "name"):  # the vehicle is named after the file
        raise VehicleFileError(
            "the file name, which names the vehicle, contains control characters; rename the "
            "file to one line of printable characters",
            source=escaped_text(str(path)),
            field="name",
        )
    params = read_px4_parameters(text, str(path), path.parent)
    _refuse_rotorless(text, params, str(path))
    try:
        return vehicle_from_px4(
            params,
            mass=mass,
            inertia=inertia,
            name=name,
            source=str(path),
            extras=extras,
            px4_defaults=px4_defaults,
        )
    except VehicleFileError as exc:
        if exc.source is None:
            raise VehicleFileError(exc.reason, source=str(path), field=exc.field) from None
        raise


def _refuse_rotorless(text: str, params: dict[str, float], source: str) -> None:
    """The error for an airframe script that describes no rotor (no ``CA_ROTOR*`` parameter)
    and is not a class hoverkit models: it names ``CA_AIRFRAME`` when set (the class check's
    message), else the defaults script it includes (``rc.rover_differential_defaults``: a
    rover, whose wheels are no rotors on a rigid body in the air)."""
    if any(_ANY_ROTOR_KEY.match(k) or k == "CA_ROTOR_COUNT" for k in params):
        return
    if "CA_AIRFRAME" in params:
        airframe_class(params, source)  # refuses helicopters and rovers by name
        return
    included = [m for m in _DEFAULTS_INCLUDE.findall(text) if m not in ROTORCRAFT_DEFAULTS]
    if included:
        raise VehicleFileError(
            f"the airframe includes {included[0]} and sets no CA_ROTOR parameters: not a "
            "vehicle of rotors on a rigid body, which hoverkit models (multirotors, VTOLs, "
            "fixed wings); describe such a vehicle in a TOML file",
            source=source,
            field="CA_ROTOR_COUNT",
        )


def px4_parameters(vehicle: Vehicle) -> dict[str, float]:
    """The vehicle as PX4 ``CA_*`` parameters (inverse of :func:`vehicle_from_px4`).

    A one-way rotor's thrust floor above 0 (the hummingbird's 0.2 N) has no PX4 parameter: PX4
    takes ``[0, CT]``, and the floor travels in the ``hoverkit-rotor`` comment that import reads
    back (:mod:`~hoverkit.formats.px4_extras`).  Raises :class:`VehicleFileError` for what neither
    can express: a reversible rotor's lower bound other than ``-CT``, and tiltable units -- except
    those of a vehicle imported as CA_AIRFRAME 8 (multirotor with tilt), whose servos are written
    back (:func:`~hoverkit.formats.px4_extras.tilt_servo_params`).
    """
    vehicle, _ = px4_ordered(vehicle)  # PX4's motor order of its airframe, when it is one
    if vehicle.n > MAX_PX4_ROTORS:
        raise VehicleFileError(
            f"{vehicle.n} rotors: PX4 has parameters for at most {MAX_PX4_ROTORS} "
            f"(CA_ROTOR0 to CA_ROTOR{MAX_PX4_ROTORS - 1}, CA_ROTOR_COUNT up to "
            f"{MAX_PX4_ROTORS}); a larger vehicle has no PX4 airframe",
            source=vehicle.source,
            field="rotors",
        )
    if px4_airframe_of(vehicle) == NO_PROPELLER_TORQUE_CUSTOM and any(
        r.drag_to_thrust for r in vehicle.rotors
    ):
        raise VehicleFileError(
            f"CA_AIRFRAME {NO_PROPELLER_TORQUE_CUSTOM} (custom) gives rotors no propeller "
            "torque in PX4, but this vehicle's rotors have drag_to_thrust: PX4 would fly "
            "another vehicle; set drag_to_thrust = 0 or remove '(CA_AIRFRAME 9: ...)' from "
            "the description",
            source=vehicle.source,
            field="description",
        )
    params: dict[str, float] = {"CA_ROTOR_COUNT": vehicle.n}
    rev = 0
    servos = []
    for n, rotor in enumerate(vehicle.rotors):
        lo, hi = rotor.thrust
        expected = -hi if rotor.reversible else 0.0
        if lo != expected and (rotor.reversible or not 0.0 <= lo < hi):
            raise VehicleFileError(
                f"thrust bounds {list(rotor.thrust)} N cannot be written to PX4, which assumes "
                f"[{expected}, CT]; set the lower bound to {expected}",
                source=vehicle.source,
                field=f"rotor {rotor.id}.thrust",
            )
        if rotor.tiltable:
            servos.append((n, tilt_servo_params(rotor, px4_airframe_of(vehicle), vehicle.source)))
        p = FRD_TO_FLU @ np.array(rotor.position)
        a = FRD_TO_FLU @ np.array(axis_to_write(rotor.axis))
        for key, v in zip(("PX", "PY", "PZ", "AX", "AY", "AZ"), (*p, *a), strict=True):
            params[f"CA_ROTOR{n}_{key}"] = float(v) + 0.0  # no "-0.0"
        params[f"CA_ROTOR{n}_CT"] = hi
        params[f"CA_ROTOR{n}_KM"] = -rotor.spin * rotor.drag_to_thrust + 0.0
        rev |= int(rotor.reversible) << n
    for n, rotor in enumerate(vehicle.rotors):  # the inverse of px4_settings.with_slew_rates
        if rotor.thrust_rate is not None:
            full_range = rotor.thrust[1] * (2.0 if rotor.reversible else 1.0)  # [-CT, CT] / [0, CT]
            params[f"CA_R{n}_SLEW"] = full_range / rotor.thrust_rate
    if rev:
        params["CA_R_REV"] = rev
    params["CA_FAILURE_MODE"] = 1  # PX4 drops a failed motor, as hoverkit's verdicts presume
    method = allocation_method(vehicle)
    if method is not None:  # what the vehicle's PX4 file set, written back
        params["CA_METHOD"] = method
    if len(servos) > MAX_PX4_TILTS:
        raise VehicleFileError(
            f"{len(servos)} tilt servos: PX4 has parameters for at most {MAX_PX4_TILTS} "
            "(CA_SV_TL0 to CA_SV_TL3)",
            source=vehicle.source,
            field="rotors",
        )
    if servos:  # yaw by tilt (the rotors' yaw row zeroed on import) or pitch only
        control = 1 if all(r.drag_to_thrust == 0 for r in vehicle.rotors) else 2
        params["CA_SV_TL_COUNT"] = len(servos)
        for k, (n, (direction, low, high)) in enumerate(servos):
            params[f"CA_ROTOR{n}_TILT"] = k + 1
            params[f"CA_SV_TL{k}_CT"] = control
            params[f"CA_SV_TL{k}_MINA"] = low
            params[f"CA_SV_TL{k}_MAXA"] = high
            params[f"CA_SV_TL{k}_TD"] = direction
    return params


#: ``@class`` tag and PX4 defaults script of an airframe script, by ``CA_AIRFRAME``
AIRFRAME_SCRIPT_CLASS = {
    0: ("Copter", "rc.mc_defaults"),
    1: ("Plane", "rc.fw_defaults"),
    2: ("VTOL", "rc.vtol_defaults"),
    3: ("VTOL", "rc.vtol_defaults"),
    4: ("VTOL", "rc.vtol_defaults"),
    7: ("Copter", "rc.mc_defaults"),
    8: ("Copter", "rc.mc_defaults"),
    9: ("Copter", "rc.mc_defaults"),
}
#: ``@type`` tag of a multirotor airframe script, by rotor count (PX4's own type names)
MULTIROTOR_TYPES = {
    3: "Tricopter Y+",
    4: "Quadrotor x",
    6: "Hexarotor x",
    8: "Octorotor x",
    12: "Dodecarotor cox",
}
_SCRIPT_TYPES = {1: "Plane", 2: "Standard VTOL", 3: "VTOL Tiltrotor", 4: "VTOL Tailsitter"}


def px4_export_notes(params: dict[str, float]) -> list[str]:
    """One sentence per rotor parameter outside the range PX4's parameter definition declares
    (:data:`PX4_DECLARED_RANGES`)."""
    notes = []
    for key, value in params.items():
        m = _ROTOR_KEY.match(key)
        if (
            m
            and not PX4_DECLARED_RANGES[m.group(2)][0]
            <= value
            <= PX4_DECLARED_RANGES[m.group(2)][1]
        ):
            lo, hi = PX4_DECLARED_RANGES[m.group(2)]
            notes.append(
                f"{key} {value!r} is outside the range {lo:g} to {hi:g} PX4's parameter "
                "definition declares: PX4 stores it, ground stations flag it"
            )
    return notes


def format_px4_airframe(vehicle: Vehicle) -> str:
    """A PX4 airframe script for the vehicle: ``#!/bin/sh``, the ``@name``, ``@type`` and
    ``@class`` tags PX4's airframe list reads, the include of PX4's defaults script for the
    class (``. ${R}etc/init.d/rc.mc_defaults`` for a multirotor: it starts the controllers),
    the hoverkit comments (module docstring), a ``# note:`` line per value outside PX4's
    declared ranges, then ``param set-default`` lines.  Placed in PX4's ``airframes`` folder
    under a name ``NNNNN_name`` it is an airframe like PX4's own.

    The vehicle's name appears in the ``@name`` line with any control character escaped
    (``\\n`` stays two characters), so no name can add a line to the script.
    """
    airframe = px4_airframe_of(vehicle)
    params = {"CA_AIRFRAME": airframe, **px4_parameters(vehicle)}
    ordered, numbering = px4_ordered(vehicle)
    tag_class, defaults = AIRFRAME_SCRIPT_CLASS.get(airframe, ("Copter", "rc.mc_defaults"))
    parallel = all(r.axis == vehicle.rotors[0].axis for r in vehicle.rotors)
    kind = _SCRIPT_TYPES.get(airframe) or (
        MULTIROTOR_TYPES.get(vehicle.n, "Multirotor")
        if parallel and airframe == 0
        else "Multirotor"
    )
    lines = [
        "#!/bin/sh",
        "#",
        f"# @name {px4_comment(vehicle.name)}",
        "#",
        f"# @type {kind}",
        f"# @class {tag_class}",
        "#",
        *export_header(ordered, named=False, numbering=numbering, order=vehicle.ids),
        *(f"# note: {note}" for note in px4_export_notes(params)),
        "",
        f". ${{R}}etc/init.d/{defaults}",
        "",
    ]
    for key, value in params.items():
        lines.append(f"param set-default {key} {_value_text(key, value)}")
    return "\n".join(lines) + "\n"


_INTEGER_PARAMS = re.compile(
    r"^(CA_AIRFRAME|CA_ROTOR_COUNT|CA_R_REV|CA_FAILURE_MODE|CA_METHOD|CA_SV_TL_COUNT|CA_ROTOR\d+_TILT|CA_SV_TL\d+_(CT|TD))$"
)


def _value_text(key: str, value: float) -> str:
    """An integer parameter as an integer, a float as its shortest exact repr."""
    return str(int(value)) if _INTEGER_PARAMS.match(key) else repr(float(value))


def format_qgc_params(vehicle: Vehicle) -> str:
    """The parameters as a QGroundControl ``.params`` file: ``#`` comment lines (as in
    :func:`format_px4_airframe`), then one tab-separated ``vehicle-id component-id name value
    type`` line each (type 6: INT32, 9: REAL32; floats as their exact repr).  It reads back
    with :func:`read_px4_file` to the same vehicle.
    """
    params = {"CA_AIRFRAME": px4_airframe_of(vehicle), **px4_parameters(vehicle)}
    ordered, numbering = px4_ordered(vehicle)
    lines = export_header(ordered, numbering=numbering, order=vehicle.ids)
    lines += [f"# note: {note}" for note in px4_export_notes(params)]
    lines.append("# Vehicle-Id\tComponent-Id\tName\tValue\tType")
    for key, value in params.items():
        kind = 6 if _INTEGER_PARAMS.match(key) else 9
        lines.append(f"1\t1\t{key}\t{_value_text(key, value)}\t{kind}")
    return "\n".join(lines) + "\n"
