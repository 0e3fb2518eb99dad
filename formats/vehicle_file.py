"""Reading vehicle files (TOML) into :class:`~hoverkit.model.vehicle.Vehicle`.

The keys are a contract that other programs write (README, "Vehicle files"); unknown keys are
errors.  Angles in files are degrees, everything else SI; the returned vehicle is all SI/radians.
"""

from __future__ import annotations

import math
import re
import unicodedata
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hoverkit.errors import VehicleFileError
from hoverkit.formats.toml_parsing import TOMLDecodeError, parse_toml
from hoverkit.model.coaxial import (
    COAXIAL_KEYS,
    DEFAULT_LOWER_THRUST_FACTOR,
    CoaxialPair,
    coaxial_assumption,
    coaxial_note,
    pair_problem,
    with_lower_thrust,
)
from hoverkit.model.limits import LIMITS
from hoverkit.model.requirements import FlightRequirements, requirements_from_mapping
from hoverkit.model.vehicle import (
    MAX_ROTORS,
    Rotor,
    Vehicle,
    check_limits,
    out_of_range,
    tilted_axis,
)
from hoverkit.numerics.tolerances import ON_AXIS_ATOL, ZERO_LENGTH_ATOL

TOP_KEYS = {
    "name",
    "mass",
    "gravity",
    "inertia",
    "body_drag",
    "description",
    "rotor_defaults",
    "ring",
    "rotor",
    "coaxial",
    "requirements",
}
DEFAULT_KEYS = {
    "thrust",
    "speed",
    "hover",
    "hover_margin",
    "drag_to_thrust",
    "k_f",
    "rotor_inertia",
    "reversible",
    "thrust_rate",
    "tilt_axes",
    "tilt_range",
    "tilt_rate",
    "spin",
}
RING_KEYS = {
    "count",
    "radius",
    "phase",
    "height",
    "alpha",
    "alpha_alternates",
    "beta",
    "spin",
    "coaxial",
    "coaxial_spacing",
    "lower_thrust_factor",
}
ROTOR_KEYS = DEFAULT_KEYS | {"id", "position", "axis", "alpha", "beta"}
SPIN_WORDS = {"cw": 1, "ccw": -1, 1: 1, -1: -1}


# Characters refused in names and descriptions: controls (C0, DEL, C1: newline, tab, ESC ...),
# format characters (bidirectional overrides, BOM, soft hyphen) and line/paragraph separators.
# A name reaches PX4 scripts, report headers and terminals, where any of these could start a new
# line or an escape sequence.  Zero-width (non-)joiners are kept: some scripts need them.
_UNSAFE_CATEGORIES = {"Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"}
_ALLOWED_FORMAT = {"\u200c", "\u200d"}


def _is_unsafe(ch: str) -> bool:
    return unicodedata.category(ch) in _UNSAFE_CATEGORIES and ch not in _ALLOWED_FORMAT


def escaped_text(text: str) -> str:
    """``text`` with every unsafe character written as a Python escape (``\\n``, ``\\x1b``).

    Letters of any script pass unchanged; the result is one printable line.
    """
    out = []
    for ch in text:
        if _is_unsafe(ch):
            code = ord(ch)
            out.append(
                repr(ch)[1:-1]
                if code < 0x100
                else f"\\u{code:04x}"
                if code < 0x10000
                else f"\\U{code:08x}"
            )
        else:
            out.append(ch)
    return "".join(out)


def unsafe_text(text: str, fieldname: str) -> str | None:
    """Why ``text`` cannot be a vehicle's ``fieldname`` (None when it can).

    Names and descriptions are one printable line: no newline, tab, escape or other control
    character, no bidirectional override; letters of any script are fine.
    """
    bad = sorted({ch for ch in text if _is_unsafe(ch)})
    if not bad:
        return None
    shown = ", ".join(escaped_text(ch) for ch in bad)
    return (
        f"{fieldname} '{escaped_text(text)}' contains control characters ({shown}); "
        f"give a {fieldname} on one line of printable characters"
    )


class _Reader:
    """Typed access to one TOML table, with errors that name the file and the field."""

    def __init__(self, source: str):
        self.source = source

    def error(self, fieldname: str, message: str) -> VehicleFileError:
        return VehicleFileError(message, source=self.source, field=fieldname)

    def check_keys(self, table: dict, allowed: set[str], where: str) -> None:
        for key in table:
            if key not in allowed:
                hint = _closest(key, allowed)
                fix = (
                    f"did you mean {hint!r}?" if hint else f"allowed: {', '.join(sorted(allowed))}"
                )
                raise self.error(f"{where}{key}", f"unknown key {key!r}; {fix}")

    def number(
        self,
        value: Any,
        fieldname: str,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        limit: str | None = None,
    ) -> float:
        """A finite float (numpy scalars too); ``limit`` names its range in ``LIMITS``."""
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise self.error(fieldname, f"{value!r} is not a number")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(fieldname, f"{value!r} is not finite; give a finite number")
        sign = (positive and value <= 0 and "> 0") or (nonnegative and value < 0 and ">= 0")
        if sign:
            low, high, unit = LIMITS[limit] if limit else (None, None, "")
            plausible = f"; give a value in [{low:g}, {high:g}] {unit}".rstrip() if limit else ""
            raise self.error(fieldname, f"{value!r} must be {sign}{plausible}")
        problem = out_of_range(limit, value) if limit else None
        if problem:
            raise self.error(fieldname, problem)
        return value

    def integer(self, value: Any, fieldname: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(fieldname, f"{value!r} is not an integer")
        return value

    def vector(
        self, value: Any, fieldname: str, length: int, limit: str | None = None
    ) -> tuple[float, ...]:
        if isinstance(value, np.ndarray | tuple):  # from Python: arrays and tuples are lists
            value = value.tolist() if isinstance(value, np.ndarray) else list(value)
        if not isinstance(value, list) or len(value) != length:
            raise self.error(fieldname, f"{value!r} is not a list of {length} numbers")
        return tuple(self.number(v, f"{fieldname}[{k}]", limit=limit) for k, v in enumerate(value))

    def pair(self, value: Any, fieldname: str, limit: str | None = None) -> tuple[float, float]:
        lo, hi = self.vector(value, fieldname, 2, limit)
        if lo > hi:
            raise self.error(fieldname, f"lower bound {lo} is above upper bound {hi}; swap them")
        return lo, hi

    def boolean(self, value: Any, fieldname: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(fieldname, f"{value!r} is not true or false")
        return value

    def spin(self, value: Any, fieldname: str) -> int:
        key = value.lower() if isinstance(value, str) else value
        if isinstance(key, bool) or not isinstance(key, str | int | float) or key not in SPIN_WORDS:
            raise self.error(fieldname, f"spin {value!r} is unknown; use 'cw', 'ccw', 1 or -1")
        return SPIN_WORDS[key]

    def matrix3(self, value: Any, fieldname: str) -> Any:
        if isinstance(value, np.ndarray | tuple):  # from Python: arrays and tuples are lists
            value = value.tolist() if isinstance(value, np.ndarray) else list(value)
            value = [list(v) if isinstance(v, tuple) else v for v in value]
        if isinstance(value, list) and len(value) == 3 and all(isinstance(v, list) for v in value):
            return [list(self.vector(row, f"{fieldname}[{k}]", 3)) for k, row in enumerate(value)]
        return list(self.vector(value, fieldname, 3))


def _closest(key: str, allowed: set[str]) -> str | None:
    import difflib

    found = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.6)
    return found[0] if found else None


def _rotor_properties(rd: _Reader, table: dict, where: str) -> dict[str, Any]:
    """Parse the rotor keys shared by ``[rotor_defaults]`` and ``[[rotor]]`` (SI units out)."""
    out: dict[str, Any] = {}
    if "thrust" in table and "speed" in table:
        raise rd.error(f"{where}speed", "give either thrust (N) or speed (rad/s), not both")
    if "thrust" in table:
        out["thrust"] = rd.pair(table["thrust"], f"{where}thrust", "thrust")
    if "speed" in table:
        out["speed"] = rd.pair(table["speed"], f"{where}speed", "speed")
    if "hover" in table and "hover_margin" in table:
        raise rd.error(f"{where}hover_margin", "give either hover or hover_margin, not both")
    if "hover" in table:
        out["hover"] = rd.pair(table["hover"], f"{where}hover", "thrust")
    if "hover_margin" in table:
        margin = rd.number(table["hover_margin"], f"{where}hover_margin", nonnegative=True)
        if margin >= 0.5:
            raise rd.error(
                f"{where}hover_margin",
                f"{margin} leaves no hover range; give a fraction in [0, 0.5), e.g. 0.05",
            )
        out["hover_margin"] = margin
    if "drag_to_thrust" in table:
        out["drag_to_thrust"] = rd.number(
            table["drag_to_thrust"],
            f"{where}drag_to_thrust",
            nonnegative=True,
            limit="drag_to_thrust",
        )
    for key in ("k_f", "rotor_inertia", "thrust_rate"):
        if key in table:
            out[key] = rd.number(table[key], f"{where}{key}", positive=True, limit=key)
    if "reversible" in table:
        out["reversible"] = rd.boolean(table["reversible"], f"{where}reversible")
    if "spin" in table:
        out["spin"] = rd.spin(table["spin"], f"{where}spin")
    if "tilt_axes" in table:
        axes = table["tilt_axes"]
        if isinstance(axes, str):
            axes = [axes]
        if not isinstance(axes, list) or not all(isinstance(a, str) for a in axes):
            raise rd.error(f"{where}tilt_axes", f"{axes!r} is not a list of 'radial'/'tangential'")
        for a in axes:
            if a not in ("radial", "tangential"):
                raise rd.error(
                    f"{where}tilt_axes", f"tilt axis {a!r} is unknown; use 'radial' or 'tangential'"
                )
        out["tilt_axes"] = tuple(axes)
    if "tilt_range" in table:
        value = table["tilt_range"]
        if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
            ranges = [rd.pair(v, f"{where}tilt_range[{k}]", "angle") for k, v in enumerate(value)]
        else:
            ranges = [rd.pair(value, f"{where}tilt_range", "angle")]
        out["tilt_range"] = [(math.radians(a), math.radians(b)) for a, b in ranges]
    if "tilt_rate" in table:
        value = table["tilt_rate"]
        rates = value if isinstance(value, list) else [value]
        out["tilt_rate"] = [
            math.radians(rd.number(v, f"{where}tilt_rate", positive=True, limit="tilt_rate"))
            for v in rates
        ]
    return out


def _make_rotor(
    rd: _Reader, rotor_id: int, position, axis, props: dict[str, Any], where: str
) -> Rotor:
    """Resolve thrust/speed, hover margin and tilt defaults into a :class:`Rotor`."""
    k_f = props.get("k_f")
    if "thrust" in props:
        thrust = props["thrust"]
    elif "speed" in props:
        if k_f is None:
            raise rd.error(f"{where}k_f", "speed bounds need k_f (N s^2/rad^2) to give thrust")
        thrust = tuple(k_f * w * abs(w) for w in props["speed"])
    else:
        raise rd.error(
            f"{where}thrust",
            "no thrust bounds; give thrust = [min, max] in N (here or in [rotor_defaults])",
        )
    if "hover" in props:
        hover = props["hover"]
    else:
        margin = props.get("hover_margin", 0.0)
        width = thrust[1] - thrust[0]
        hover = (thrust[0] + margin * width, thrust[1] - margin * width)
    if "drag_to_thrust" not in props:
        raise rd.error(
            f"{where}drag_to_thrust",
            "no drag_to_thrust (m); give it here or in "
            "[rotor_defaults], e.g. drag_to_thrust = 0.016",
        )
    if "spin" not in props:
        raise rd.error(f"{where}spin", "no spin; give spin = 'cw' or 'ccw' (or 1 / -1)")
    axes = props.get("tilt_axes", ())
    ranges = props.get("tilt_range", ())
    rates = props.get("tilt_rate", ())
    if axes:
        if len(ranges) == 1:
            ranges = ranges * len(axes)
        if len(rates) == 1:
            rates = rates * len(axes)
        if ranges and len(ranges) != len(axes):
            raise rd.error(
                f"{where}tilt_range",
                f"{len(ranges)} ranges for {len(axes)} tilt axes; give one range, or one per axis",
            )
        if rates and len(rates) != len(axes):
            raise rd.error(
                f"{where}tilt_rate",
                f"{len(rates)} rates for {len(axes)} tilt axes; give one rate, or one per axis",
            )
    elif ranges or rates:
        raise rd.error(
            f"{where}tilt_range",
            "tilt_range/tilt_rate given without tilt_axes; add "
            "tilt_axes = ['radial'] (or 'tangential')",
        )
    try:
        return Rotor(
            id=rotor_id,
            position=position,
            axis=axis,
            spin=props["spin"],
            drag_to_thrust=props["drag_to_thrust"],
            thrust=thrust,
            hover=hover,
            k_f=k_f,
            rotor_inertia=props.get("rotor_inertia"),
            reversible=props.get("reversible", False),
            tilt_axes=tuple(axes),
            tilt_range=tuple(ranges),
            tilt_rate=tuple(rates),
            thrust_rate=props.get("thrust_rate"),
        )
    except VehicleFileError as exc:
        # Rotor names its fields "rotor <id>.<key>"; say where in the file the rotor comes from
        key = (exc.field or "").rpartition(".")[2]
        raise VehicleFileError(exc.reason, source=rd.source, field=f"{where}{key}") from None


def _ring_rotors(rd: _Reader, ring: dict, defaults: dict[str, Any]) -> list[Rotor]:
    """Rotors 1..n on a circle, counter-clockwise from +x (Michieletto et al. Sec. V-B)."""
    rd.check_keys(ring, RING_KEYS, "ring.")
    if "count" not in ring:
        raise rd.error("ring.count", "a ring needs count = number of rotors (>= 1)")
    count = rd.integer(ring["count"], "ring.count")
    if count < 1:
        raise rd.error("ring.count", f"count {count} leaves the ring empty; give count >= 1")
    if count > MAX_ROTORS:
        raise rd.error(
            "ring.count", f"count {count} is more than {MAX_ROTORS} rotors; give a real count"
        )
    if "radius" not in ring:
        raise rd.error("ring.radius", "a ring needs radius = arm length in m")
    radius = rd.number(ring["radius"], "ring.radius", positive=True, limit="position")
    phase = math.radians(rd.number(ring.get("phase", 0.0), "ring.phase", limit="angle"))
    height = rd.number(ring.get("height", 0.0), "ring.height", limit="position")
    alpha = math.radians(rd.number(ring.get("alpha", 0.0), "ring.alpha", limit="angle"))
    beta = math.radians(rd.number(ring.get("beta", 0.0), "ring.beta", limit="angle"))
    alternates = rd.boolean(ring.get("alpha_alternates", True), "ring.alpha_alternates")
    if "spin" in ring:
        spin = ring["spin"]
    elif "spin" in defaults:  # [rotor_defaults] spin applies to the ring unless it says otherwise
        spin = defaults["spin"]
    else:
        spin = "alternate"
    if spin == "alternate":
        spins = [1 if k % 2 == 0 else -1 for k in range(count)]
    elif isinstance(spin, list):
        if len(spin) != count:
            raise rd.error("ring.spin", f"{len(spin)} spins for {count} rotors; give one per rotor")
        spins = [rd.spin(s, f"ring.spin[{k}]") for k, s in enumerate(spin)]
    else:
        spins = [rd.spin(spin, "ring.spin")] * count
    rotors = []
    for k in range(count):
        gamma = phase + 2 * math.pi * k / count
        a = alpha * (-1) ** k if alternates else alpha
        position = (radius * math.cos(gamma), radius * math.sin(gamma), height)
        axis = tuple(tilted_axis(gamma, a, beta))
        props = {**defaults, "spin": spins[k]}
        rotors.append(_make_rotor(rd, k + 1, position, axis, props, f"ring rotor {k + 1}."))
    return rotors


def _lower_factor(rd: _Reader, table: dict, fieldname: str) -> tuple[float, bool]:
    """``(factor, given)`` of a table's ``lower_thrust_factor`` (0 < factor <= 1)."""
    if "lower_thrust_factor" not in table:
        return DEFAULT_LOWER_THRUST_FACTOR, False
    value = rd.number(table["lower_thrust_factor"], fieldname, positive=True)
    if value > 1:
        raise rd.error(
            fieldname,
            f"{value!r} is above 1; the lower rotor's thrust is a fraction (0, 1] of its stated "
            "thrust",
        )
    return value, True


def _ring_lower_rotors(
    rd: _Reader, ring: dict, uppers: list[Rotor]
) -> tuple[list[Rotor], list[CoaxialPair]]:
    """``[ring] coaxial = true``: under each ring rotor ``k`` a lower rotor ``count + k``,
    ``coaxial_spacing`` [m] below it along its axis, spinning the other way (model/coaxial.py)."""
    coaxial = rd.boolean(ring.get("coaxial", False), "ring.coaxial")
    for key in ("coaxial_spacing", "lower_thrust_factor"):
        if key in ring and not coaxial:
            raise rd.error(f"ring.{key}", f"{key} applies to a coaxial ring; add coaxial = true")
    if not coaxial:
        return [], []
    spacing = rd.number(
        ring.get("coaxial_spacing", 0.0), "ring.coaxial_spacing", nonnegative=True, limit="position"
    )
    factor, given = _lower_factor(rd, ring, "ring.lower_thrust_factor")
    lower, pairs = [], []
    n = len(uppers)
    for r in uppers:
        p = np.array(r.position) - spacing * np.array(r.axis)
        lower.append(replace(r, id=n + r.id, position=tuple(float(x) for x in p), spin=-r.spin))
        pairs.append(CoaxialPair(upper=r.id, lower=n + r.id, factor=factor, given=given))
    return lower, pairs


def _coaxial_pairs(
    rd: _Reader, tables: Any, rotors: list[Rotor], pairs: list[CoaxialPair]
) -> list[CoaxialPair]:
    """The ring's pairs and the ``[[coaxial]]`` tables', checked: ids of rotors, no rotor in
    two pairs, the two on one axis (:func:`~hoverkit.model.coaxial.pair_problem`)."""
    if tables is None:
        tables = []
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise rd.error(
            "coaxial", "coaxial pairs are given as [[coaxial]] tables (upper = ID, lower = ID)"
        )
    by_id = {r.id: r for r in rotors}
    ring_pairs = len(pairs)
    pairs = list(pairs)
    for k, table in enumerate(tables):
        where = f"coaxial[{k}]."
        rd.check_keys(table, COAXIAL_KEYS, where)
        ids = {}
        for key in ("upper", "lower"):
            if key not in table:
                raise rd.error(f"{where}{key}", f"a [[coaxial]] table needs {key} = rotor id")
            value = rd.integer(table[key], f"{where}{key}")
            if value not in by_id:
                raise rd.error(
                    f"{where}{key}",
                    f"no rotor {value}; the rotors are {', '.join(map(str, sorted(by_id)))}",
                )
            ids[key] = value
        if ids["upper"] == ids["lower"]:
            raise rd.error(f"{where}lower", f"rotor {ids['lower']} cannot be its own lower rotor")
        factor, given = _lower_factor(rd, table, f"{where}lower_thrust_factor")
        pairs.append(CoaxialPair(**ids, factor=factor, given=given))
    seen: set[int] = set()
    for k, pair in enumerate(pairs):
        where = "ring.coaxial" if k < ring_pairs else f"coaxial[{k - ring_pairs}]"
        for rid in (pair.upper, pair.lower):
            if rid in seen:
                raise rd.error(
                    where, f"rotor {rid} is in two coaxial pairs; a rotor has one partner"
                )
            seen.add(rid)
        problem = pair_problem(by_id[pair.upper], by_id[pair.lower])
        if problem:
            raise rd.error(where, problem)
    return pairs


def _explicit_rotor(
    rd: _Reader, table: Any, k: int, defaults: dict[str, Any], ring: dict[int, Rotor]
) -> Rotor:
    """The ``k``-th ``[[rotor]]`` table; one whose ``id`` names a ring rotor starts from it.

    Without ``id`` a rotor is numbered by its position among all rotors (ring rotors first), so
    it never silently replaces a ring rotor.
    """
    where = f"rotor[{k}]."
    if not isinstance(table, dict):
        raise rd.error(f"rotor[{k}]", "each [[rotor]] must be a table")
    rd.check_keys(table, ROTOR_KEYS, where)
    rotor_id = rd.integer(table["id"], f"{where}id") if "id" in table else None
    base = ring.get(rotor_id) if rotor_id is not None else None
    if rotor_id is None:
        rotor_id = len(ring) + k + 1
    where = f"rotor {rotor_id}."
    if "position" in table:
        # (range checked with the built rotor: a moment column that overflows says so first)
        position = rd.vector(table["position"], f"{where}position", 3)
    elif base is not None:
        position = base.position
    else:
        raise rd.error(f"{where}position", "no position; give position = [x, y, z] in m (FLU)")
    if "axis" in table and ("alpha" in table or "beta" in table):
        raise rd.error(f"{where}axis", "give either axis or alpha/beta, not both")
    if "axis" in table:
        axis = rd.vector(table["axis"], f"{where}axis", 3)
        if math.hypot(*axis) < ZERO_LENGTH_ATOL:
            raise rd.error(f"{where}axis", f"axis {list(axis)} has zero length; give a direction")
    elif "alpha" in table or "beta" in table:
        on_axis = math.hypot(*position[:2]) <= ON_AXIS_ATOL
        gamma = 0.0 if on_axis else math.atan2(position[1], position[0])
        alpha = math.radians(rd.number(table.get("alpha", 0.0), f"{where}alpha", limit="angle"))
        beta = math.radians(rd.number(table.get("beta", 0.0), f"{where}beta", limit="angle"))
        axis = tuple(tilted_axis(gamma, alpha, beta))
    elif base is not None:
        axis = base.axis
    else:
        axis = (0.0, 0.0, 1.0)
    props = dict(defaults)
    if base is not None:
        props.update(spin=base.spin)
    props.update(_rotor_properties(rd, table, where))
    if "thrust" in props and "speed" in props:  # one from defaults, one from the rotor
        props.pop("speed" if "thrust" in table else "thrust")
    if "hover" in table:
        props.pop("hover_margin", None)
    elif "hover_margin" in table:
        props.pop("hover", None)
    return _make_rotor(rd, rotor_id, position, axis, props, where)


def parse_vehicle(
    data: dict[str, Any], source: str = "<vehicle>", overrides: dict[str, Any] | None = None
) -> Vehicle:
    """Build a vehicle from a parsed TOML document ``data`` (the keys: README, "Vehicle files")."""
    rd = _Reader(source)
    rd.check_keys(data, TOP_KEYS, "")
    data = {**data, **(overrides or {})}
    if "requirements" in data:  # checked with the vehicle; read by vehicle_requirements
        requirements_from_mapping(data["requirements"], source=source)
    if "mass" not in data:
        raise rd.error("mass", "no mass; give mass = total mass in kg (e.g. mass = 2.0)")
    mass = rd.number(data["mass"], "mass", positive=True, limit="mass")
    gravity = rd.number(data.get("gravity", 9.81), "gravity", positive=True, limit="gravity")
    if "inertia" not in data:
        raise rd.error(
            "inertia", "no inertia; give inertia = [Jxx, Jyy, Jzz] in kg m^2 or a 3x3 list"
        )
    inertia = rd.matrix3(data["inertia"], "inertia")
    body_drag = rd.matrix3(data["body_drag"], "body_drag") if "body_drag" in data else None
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        raise rd.error("name", f"name {name!r} is not a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise rd.error("description", "description must be a string")
    for fieldname, text in (("name", name), ("description", description)):
        problem = unsafe_text(text, fieldname)
        if problem:
            raise rd.error(fieldname, problem)
    defaults_table = data.get("rotor_defaults", {})
    if not isinstance(defaults_table, dict):
        raise rd.error("rotor_defaults", "[rotor_defaults] must be a table")
    rd.check_keys(defaults_table, DEFAULT_KEYS, "rotor_defaults.")
    defaults = _rotor_properties(rd, defaults_table, "rotor_defaults.")

    rotors: list[Rotor] = []
    pairs: list[CoaxialPair] = []
    if "ring" in data:
        if not isinstance(data["ring"], dict):
            raise rd.error("ring", "[ring] must be a table")
        rotors = _ring_rotors(rd, data["ring"], defaults)
        lower, pairs = _ring_lower_rotors(rd, data["ring"], rotors)
        rotors += lower
    explicit = data.get("rotor", [])
    if not isinstance(explicit, list):
        raise rd.error("rotor", "rotors are given as [[rotor]] tables")
    ring_by_id = {r.id: r for r in rotors}
    seen: set[int] = set()
    for k, table in enumerate(explicit):
        rotor = _explicit_rotor(rd, table, k, defaults, ring_by_id)
        if rotor.id in seen:
            raise rd.error(
                f"rotor {rotor.id}.id",
                f"rotor id {rotor.id} appears twice; give each [[rotor]] its own id",
            )
        seen.add(rotor.id)
        if rotor.id in ring_by_id:
            rotors[[r.id for r in rotors].index(rotor.id)] = rotor
        else:
            rotors.append(rotor)
    if not rotors:
        raise rd.error("ring", "the vehicle has no rotors; add a [ring] or [[rotor]] tables")
    pairs = _coaxial_pairs(rd, data.get("coaxial"), rotors, pairs)
    assumptions = []
    if pairs:  # the lower rotors at their thrust factor (model/coaxial.py)
        rotors, problem = with_lower_thrust(rotors, pairs)
        if problem:
            raise rd.error("coaxial", f"{problem}; give a larger lower_thrust_factor")
        note = coaxial_note(pairs)
        description = f"{description}; {note}" if description else note
        said = coaxial_assumption(pairs)
        assumptions = [said] if said else []
    return checked_vehicle(
        name=name,
        mass=mass,
        inertia=inertia,
        rotors=tuple(rotors),
        gravity=gravity,
        body_drag=body_drag,
        description=description,
        source=source,
        assumptions=tuple(assumptions),
    )


def checked_vehicle(**fields: Any) -> Vehicle:
    """The :class:`~hoverkit.model.vehicle.Vehicle` of ``fields`` as a file reader builds it,
    checked against what the keys do not bound alone (``check_limits``: speed * k_f, inertia);
    a :class:`VehicleFileError` names the file (``fields["source"]``) and the field."""
    try:
        vehicle = Vehicle(**fields)
        check_limits(vehicle)
    except VehicleFileError as exc:
        raise VehicleFileError(exc.reason, source=fields["source"], field=exc.field) from None
    return vehicle


def read_vehicle_file(path: str | Path, overrides: dict[str, Any] | None = None) -> Vehicle:
    """Read a TOML vehicle file; raises :class:`VehicleFileError` naming file and field."""
    return parse_vehicle(read_toml(path), str(path), overrides)


def vehicle_requirements(path: str | Path) -> FlightRequirements | None:
    """The ``[requirements]`` table of a TOML vehicle file (``None`` when it has none), checked
    (:func:`~hoverkit.model.requirements.requirements_from_mapping`)."""
    data = read_toml(path)
    if "requirements" not in data:
        return None
    return requirements_from_mapping(data["requirements"], source=f"{path} [requirements]")


def read_requirements_file(path: str | Path) -> FlightRequirements:
    """A requirements file (``--requirements FILE.toml``): one ``[requirements]`` table, the
    keys of a vehicle file's; anything else is refused naming the key."""
    data = read_toml(path)
    for key in data:
        if key != "requirements":
            raise VehicleFileError(
                f"unknown key {key!r}; a requirements file holds one [requirements] table "
                "(e.g. [requirements] then roll_accel = 4)",
                source=str(path),
                field=key,
            )
    if "requirements" not in data:
        raise VehicleFileError(
            "no [requirements] table; give e.g. [requirements] then roll_accel = 4",
            source=str(path),
        )
    return requirements_from_mapping(data["requirements"], source=str(path))


def read_toml(path: str | Path) -> dict[str, Any]:
    """A TOML file's document; :class:`VehicleFileError` naming the file for what cannot be
    read or parsed."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a UTF-8 byte-order mark is allowed
    except UnicodeDecodeError as exc:
        raise VehicleFileError(
            f"cannot read the file (UnicodeDecodeError: byte {exc.start}: {exc.reason}); "
            "save it as UTF-8 text",
            source=str(path),
        ) from None
    except OSError as exc:
        raise VehicleFileError(
            f"cannot read the file ({exc.__class__.__name__}: {exc})", source=str(path)
        ) from None
    try:
        data = parse_toml(text)
    except RecursionError:
        raise VehicleFileError(
            "the TOML nests arrays or tables too deeply to read; no vehicle key needs more "
            "than two levels (a 3x3 inertia)",
            source=str(path),
        ) from None
    except TOMLDecodeError as exc:
        at = re.search(r"at line (\d+)", str(exc))
        raise VehicleFileError(
            f"TOML syntax error: {exc}; fix the file's syntax",
            source=str(path),
            field=f"line {at.group(1)}" if at else None,
        ) from None
    return data
