"""A design: a vehicle built from a base vehicle file with some of its keys overridden.

A key names a vehicle-file entry by its path (README, "Vehicle files"): ``mass``,
``ring.alpha``, ``rotor_defaults.hover_margin``, an element of a list by index
(``rotor_defaults.thrust[1]``: the upper thrust bound) and a rotor's field by its id
(``rotor.3.alpha``: a ``[[rotor]]`` table with ``id = 3`` is changed, or added, so that it
starts from ring rotor 3; as in a file, such a table that gives ``beta`` and not ``alpha`` has
``alpha = 0``).  The overridden document goes through
:func:`hoverkit.formats.vehicle_file.parse_vehicle`, so every check of a vehicle file applies to
every design and its errors name the key.
"""

from __future__ import annotations

import copy
import re
from pathlib import Path
from typing import Any

from hoverkit.errors import OptionError, VehicleFileError
from hoverkit.formats.loading import input_format, vehicle_path
from hoverkit.formats.toml_parsing import TOMLDecodeError, parse_toml
from hoverkit.formats.vehicle_file import parse_vehicle
from hoverkit.model.requirements import (
    FlightRequirements,
    layered_requirements,
    requirements_from_mapping,
)
from hoverkit.model.vehicle import Vehicle

#: one step of a key: a name, optionally followed by a list index (``thrust[1]``)
_STEP = re.compile(r"^(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:\[(?P<index>\d+)\])?$")


def base_document(path_or_name: str | Path) -> tuple[dict[str, Any], Path]:
    """The parsed TOML document of a vehicle file or bundled name, and the file read.

    Raises :class:`VehicleFileError` for a missing or malformed file and for a PX4 file (its
    parameters are not vehicle-file keys: export it to TOML first, ``hoverkit export``).
    """
    path = vehicle_path(path_or_name)
    if input_format(path) != "toml":
        raise VehicleFileError(
            "a design study needs a TOML vehicle file (its keys are what the axes change); "
            "convert the PX4 file with 'hoverkit export' first",
            source=str(path),
        )
    try:
        text = path.read_text(encoding="utf-8-sig")
        return parse_toml(text), path
    except (OSError, UnicodeDecodeError, TOMLDecodeError) as exc:
        raise VehicleFileError(f"cannot read the file ({exc})", source=str(path)) from None


def parse_key(key: str) -> list[tuple[str, int | None]]:
    """``"rotor_defaults.thrust[1]"`` -> ``[("rotor_defaults", None), ("thrust", 1)]``;
    a rotor id step (``rotor.3``) is ``("3", None)``.  :class:`OptionError` for a malformed
    key."""
    steps: list[tuple[str, int | None]] = []
    parts = key.split(".") if isinstance(key, str) else []
    for k, part in enumerate(parts):
        if k == 1 and parts[0] == "rotor" and part.isdigit():
            steps.append((part, None))
            continue
        match = _STEP.match(part)
        if not match:
            break
        index = match.group("index")
        steps.append((match.group("name"), None if index is None else int(index)))
    if not parts or len(steps) != len(parts) or (parts[0] == "rotor" and len(parts) < 3):
        raise OptionError(
            f"axis key {key!r} is not a vehicle-file key; give e.g. 'ring.alpha', 'mass', "
            "'rotor_defaults.thrust[1]' or 'rotor.3.beta' (a rotor's field by its id)"
        )
    return steps


def _rotor_table(document: dict[str, Any], rotor_id: int) -> dict[str, Any]:
    """The ``[[rotor]]`` table with ``id = rotor_id``, added when there is none."""
    rotors = document.setdefault("rotor", [])
    if not isinstance(rotors, list):
        raise VehicleFileError("rotors are given as [[rotor]] tables", field="rotor")
    for table in rotors:
        if isinstance(table, dict) and table.get("id") == rotor_id:
            return table
    table = {"id": rotor_id}
    rotors.append(table)
    return table


def set_key(document: dict[str, Any], key: str, value: Any) -> None:
    """Set ``key`` (see the module docstring) in ``document`` (changed in place)."""
    steps = parse_key(key)
    node: Any = document
    if steps[0][0] == "rotor":
        node = _rotor_table(document, int(steps[1][0]))
        steps = steps[2:]
    for k, (name, index) in enumerate(steps):
        last = k == len(steps) - 1
        if not isinstance(node, dict):
            raise OptionError(f"axis key {key!r}: {name!r} is not inside a table of the file")
        if last and index is None:
            node[name] = value
            return
        if index is None:
            node = node.setdefault(name, {})
            continue
        items = node.get(name)
        if not isinstance(items, list) or index >= len(items):
            raise OptionError(
                f"axis key {key!r}: the file has no list {name!r} with an element {index}; "
                f"give {name} in the base file first"
            )
        if last:
            node[name] = [*items[:index], value, *items[index + 1 :]]
            return
        node = items[index]


def check_axis_keys(base: dict[str, Any], keys: tuple[str, ...], source: str, spec: str) -> None:
    """Refuse (:class:`OptionError`, naming the spec file) an axis key the vehicle file does not
    have: the base with that key set to its own value, or to 1.0, read as a vehicle file, must
    not say "unknown key" there.  A key that is known but whose swept values a design cannot
    take is not refused here: that design is an ``invalid_input`` row."""
    for key in keys:
        document = copy.deepcopy(base)
        current = get_key(base, key)
        try:
            set_key(document, key, current if isinstance(current, int | float) else 1.0)
        except OptionError as exc:
            raise OptionError(f"{spec}: axis {key!r}: {exc}") from None
        try:
            parse_vehicle(document, source)
        except VehicleFileError as exc:
            if "unknown key" in exc.reason:
                raise OptionError(
                    f"{spec}: axis {key!r} is not a key of the vehicle file {source}: {exc.reason}"
                ) from None


#: how many of an axis's distinct values :func:`check_axis_values` reads on the base (all of
#: them up to this, else this many spread over the sorted values, both ends included)
PROBES_PER_AXIS = 256


def check_axis_values(
    base: dict[str, Any], values: dict[str, tuple[Any, ...]], source: str, spec: str
) -> None:
    """Refuse, before a sweep starts (:class:`VehicleFileError` naming the spec file and the
    key), what would make designs unreadable whatever the other axes say:

    * a base that does not read as a vehicle file (every design starts from it);
    * an axis over ``rotor.N.*`` where the base has no rotor ``N`` (nor a swept ``ring.count``
      that reaches it);
    * an axis value that the reader refuses for that key on its own: set alone in the base,
      the reader's error names exactly that key (its type, a NaN, a plausible range, an
      integer count).  Up to :data:`PROBES_PER_AXIS` distinct values per axis are read.

    A value that is wrong only with another key's value (a lower thrust bound above the upper
    one) names the other key and is left to its design: an ``invalid_input`` row."""
    try:
        vehicle = parse_vehicle(copy.deepcopy(base), source)
    except VehicleFileError as exc:
        raise VehicleFileError(
            f"the base vehicle does not read ({exc}); fix the base file", source=spec, field="base"
        ) from None
    ids = set(vehicle.ids)
    counts = [c for c in values.get("ring.count", ()) if isinstance(c, int | float)]
    if counts and max(counts) >= 1:
        ids |= set(range(1, min(int(max(counts)), 10_000) + 1))
    for key, axis in values.items():
        steps = parse_key(key)
        field = key
        if steps[0][0] == "rotor":
            rotor_id = int(steps[1][0])
            if rotor_id not in ids:
                raise VehicleFileError(
                    f"the base {source} has no rotor {rotor_id} (its ids: "
                    f"{_id_list(vehicle.ids)}); give the id of one of its rotors",
                    source=spec,
                    field=f"axes.{key}",
                )
            field = f"rotor {rotor_id}." + key.split(".", 2)[2]
        for value in _probes(axis):
            document = copy.deepcopy(base)
            try:
                set_key(document, key, value)
                parse_vehicle(document, source)
            except OptionError:
                break  # the key itself: check_axis_keys says what is wrong with it
            except VehicleFileError as exc:
                if exc.field == field:
                    raise VehicleFileError(
                        f"{value!r} cannot be {key} ({exc.reason})",
                        source=spec,
                        field=f"axes.{key}",
                    ) from None


def _probes(axis: tuple[Any, ...]) -> list[Any]:
    """The values of one axis that :func:`check_axis_values` reads (module docstring there)."""
    distinct = list(dict.fromkeys(axis))
    if len(distinct) <= PROBES_PER_AXIS:
        return distinct
    try:
        distinct.sort()
    except TypeError:  # pragma: no cover - one kind per axis (spec.py)
        pass
    last = len(distinct) - 1
    return [distinct[round(k * last / (PROBES_PER_AXIS - 1))] for k in range(PROBES_PER_AXIS)]


def _id_list(ids: tuple[int, ...]) -> str:
    """``1..6`` for consecutive ids, else the ids with commas."""
    ordered = sorted(ids)
    if ordered == list(range(ordered[0], ordered[-1] + 1)) and len(ordered) > 2:
        return f"{ordered[0]}..{ordered[-1]}"
    return ", ".join(str(i) for i in ordered)


def design_document(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """A copy of ``base`` with every ``key: value`` of ``overrides`` set (in their order)."""
    document = copy.deepcopy(base)
    for key, value in overrides.items():
        set_key(document, key, value)
    return document


def build_design(base: dict[str, Any], overrides: dict[str, Any], source: str) -> Vehicle:
    """The vehicle of ``base`` with ``overrides``, read as a vehicle file (``source`` names it
    in errors); :class:`VehicleFileError` names the offending key."""
    return parse_vehicle(design_document(base, overrides), source)


def design_requirements(
    document: dict[str, Any], spec: bool | FlightRequirements, source: str
) -> FlightRequirements | None:
    """The flight requirements a design is graded against, as ``check`` and ``audit`` take
    them: the design document's ``[requirements]`` table (an axis may set its keys), then the
    spec's table over it; :data:`~hoverkit.model.requirements.DEFAULT_REQUIREMENTS` when
    neither gives any; ``None`` (static hover alone) when the spec says
    ``requirements = false``.  :class:`VehicleFileError` names a bad key or value."""
    if spec is False:
        return None
    layers = []
    if "requirements" in document:
        layers.append(
            requirements_from_mapping(document["requirements"], source=f"{source} [requirements]")
        )
    if isinstance(spec, FlightRequirements) and not spec.empty:
        layers.append(spec)
    return layered_requirements(layers)


def scaled_thrust_document(base: dict[str, Any], scale: float) -> dict[str, Any]:
    """``base`` with every rotor's upper thrust bound multiplied by ``scale`` (lower bounds
    kept; a speed bound by ``sqrt(scale)``, thrust being ``k_f w^2``; explicit ``hover`` bounds
    by ``scale``).  A hover range from ``hover_margin`` follows the new width, so a higher
    maximum raises the hover range's lower end too."""
    document = copy.deepcopy(base)
    tables = [document.get("rotor_defaults", {})]
    tables += [t for t in document.get("rotor", []) if isinstance(t, dict)]
    for table in tables:
        if isinstance(table.get("thrust"), list) and len(table["thrust"]) == 2:
            table["thrust"] = [table["thrust"][0], table["thrust"][1] * scale]
        if isinstance(table.get("speed"), list) and len(table["speed"]) == 2:
            table["speed"] = [table["speed"][0], table["speed"][1] * scale**0.5]
        if isinstance(table.get("hover"), list) and len(table["hover"]) == 2:
            table["hover"] = [v * scale for v in table["hover"]]
    return document


def get_key(document: dict[str, Any], key: str) -> Any:
    """The value of ``key`` in ``document`` (``None`` when the file does not give it: the
    reader's default applies then)."""
    steps = parse_key(key)
    node: Any = document
    if steps[0][0] == "rotor":
        rotor_id = int(steps[1][0])
        tables = [t for t in document.get("rotor", []) if isinstance(t, dict)]
        node = next((t for t in tables if t.get("id") == rotor_id), None)
        steps = steps[2:]
    for name, index in steps:
        if not isinstance(node, dict) or name not in node:
            return None
        node = node[name]
        if index is not None:
            if not isinstance(node, list) or index >= len(node):
                return None
            node = node[index]
    return node
