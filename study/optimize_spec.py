"""The spec of ``hoverkit design optimize``: a base vehicle, variables with bounds, the failures
to tolerate, the flight requirements and the objectives.

A spec is a TOML file::

    base = "tilted-hexarotor"     # a vehicle file (relative to the spec) or a bundled name
    tolerate = 1                  # every failure set of up to this many rotors must hover
                                  # statically and meet the requirements (the audit depth)
    objectives = ["worst_authority"]   # one: a single optimum; several: the Pareto front
    seed = 1                      # the optimiser's random numbers: a run is reproducible
    budget = 160                  # optimiser evaluations at most (sensitivities add 2 per
                                  # variable at most)
    relaxed = false               # as in a sweep spec
    force_sets = false            # as in a sweep spec
    requirements = false          # grade by static hover alone; or a [requirements] table
    [variables]                   # vehicle-file keys the sweep accepts, with [low, high]
    "ring.alpha" = [0.0, 60.0]
    "ring.beta" = [0.0, 60.0]
    [fixed]                       # optional: keys set on every design
    "rotor_defaults.thrust[1]" = 12.0
    [[start]]                     # optional: designs in the first generation (a known good
    "ring.alpha" = 35.0           # design: the search starts from it); every variable, in
    "ring.beta" = 10.0            # its bounds

Without ``requirements`` the base file's ``[requirements]`` table applies, else the defaults
(:data:`hoverkit.model.requirements.DEFAULT_REQUIREMENTS`), as for ``check`` and ``audit``; a
``[requirements]`` table here overrides the base file's values key by key; ``requirements =
false`` grades by static hover alone.  The objectives are :data:`OBJECTIVES`; the spec's hash
(:func:`optimize_hash`) covers its canonical content and the base file's bytes, so a results
folder is never resumed with another spec.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from hoverkit.errors import VehicleFileError
from hoverkit.model.requirements import (
    DEFAULT_REQUIREMENTS,
    FlightRequirements,
    requirements_from_mapping,
)

from .design import parse_key
from .spec import read_spec_document, spec_base


@dataclass(frozen=True, kw_only=True)
class Objective:
    """One objective: the row column it reads, whether it is maximised, its unit."""

    name: str
    column: str
    maximize: bool
    unit: str
    meaning: str


#: name -> objective (each with a fixed sense: a spec cannot get a sign wrong)
OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective(
            name="worst_authority",
            column="worst_moment_authority_nm",
            maximize=True,
            unit="N m",
            meaning="the least moment authority over the failure sets (maximised)",
        ),
        Objective(
            name="worst_authority_pct",
            column="worst_moment_authority_pct",
            maximize=True,
            unit="%",
            meaning="the same, % of the intact vehicle's (maximised)",
        ),
        Objective(
            name="requirement_margin",
            column="worst_requirement_margin",
            maximize=True,
            unit="-",
            meaning="the least relative margin to the binding requirement over the failure "
            "sets (maximised)",
        ),
        Objective(
            name="max_thrust",
            column="max_thrust_n",
            maximize=False,
            unit="N",
            meaning="the largest rotor upper thrust bound (minimised)",
        ),
        Objective(
            name="thrust_to_weight",
            column="rated_thrust_to_weight",
            maximize=False,
            unit="-",
            meaning="the sum of the rotors' maximum thrusts over m g (minimised)",
        ),
        Objective(
            name="hover_power",
            column="hover_power_w",
            maximize=False,
            unit="W",
            meaning="the intact vehicle's mechanical power at its reported hover (minimised)",
        ),
    )
}

SPEC_KEYS = {
    "base",
    "tolerate",
    "objectives",
    "seed",
    "budget",
    "population",
    "relaxed",
    "force_sets",
    "requirements",
    "variables",
    "fixed",
    "start",
}
#: the most optimiser evaluations one spec may ask for (a typo is refused, not started)
MAX_BUDGET = 1_000_000


@dataclass(frozen=True, kw_only=True)
class OptimizeSpec:
    """A parsed optimisation spec (see the module docstring); ``source`` is the spec file.

    ``variables``: ``(key, low, high)`` in the spec's order; ``fixed``: ``(key, value)``;
    ``requirements``: what every failure case is graded against (``None``: static hover
    alone); ``population``: designs per generation (default :func:`default_population`)."""

    base: str
    variables: tuple[tuple[str, float, float], ...]
    objectives: tuple[str, ...]
    tolerate: int = 1
    seed: int = 0
    budget: int = 0
    population: int = 0
    relaxed: bool = False
    force_sets: bool = False
    requirements: FlightRequirements | None = None
    fixed: tuple[tuple[str, Any], ...] = ()
    start: tuple[tuple[float, ...], ...] = ()
    base_sha256: str = ""
    source: str = "<spec>"

    @property
    def keys(self) -> tuple[str, ...]:
        """The variable keys (the table's axis columns)."""
        return tuple(k for k, _, _ in self.variables)

    @property
    def lows(self) -> tuple[float, ...]:
        return tuple(lo for _, lo, _ in self.variables)

    @property
    def highs(self) -> tuple[float, ...]:
        return tuple(hi for _, _, hi in self.variables)

    def canonical(self) -> dict[str, Any]:
        """The spec's content as plain JSON-ready data (what the hash covers)."""
        return {
            "kind": "optimize",
            "base": self.base,
            "base_sha256": self.base_sha256,
            "tolerate": self.tolerate,
            "objectives": list(self.objectives),
            "seed": self.seed,
            "budget": self.budget,
            "population": self.population,
            "relaxed": self.relaxed,
            "force_sets": self.force_sets,
            "requirements": None if self.requirements is None else self.requirements.to_dict(),
            "variables": [list(v) for v in self.variables],
            "fixed": [list(f) for f in self.fixed],
            **({"start": [list(p) for p in self.start]} if self.start else {}),
        }


def optimize_hash(spec: OptimizeSpec) -> str:
    """SHA-256 (hex) of the spec's canonical JSON."""
    text = json.dumps(spec.canonical(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def default_population(dimensions: int) -> int:
    """Designs per generation: 8 per variable, at least 12 and at most 60."""
    return max(12, min(60, 8 * dimensions))


def default_budget(dimensions: int) -> int:
    """Optimiser evaluations by default: 12 generations of :func:`default_population`."""
    return 12 * default_population(dimensions)


def _error(source: str, key: str, message: str) -> VehicleFileError:
    return VehicleFileError(message, source=source, field=key)


def _number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float) and math.isfinite(value)


def _integer(source: str, data: dict[str, Any], key: str, default: int, low: int, high: int):
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise _error(source, key, f"{value!r}; give an integer in {low}..{high}")
    return value


def _variables(source: str, table: Any) -> tuple[tuple[str, float, float], ...]:
    if not isinstance(table, dict) or not table:
        example = '"ring.alpha" = [0, 60]'
        raise _error(
            source, "variables", f"give [variables] with key = [low, high], e.g. {example}"
        )
    out = []
    for key, pair in table.items():
        _key(source, f"variables.{key}", key)
        if not isinstance(pair, list) or len(pair) != 2 or not all(map(_number, pair)):
            raise _error(source, f"variables.{key}", f"{pair!r} is not [low, high] (two numbers)")
        low, high = float(pair[0]), float(pair[1])
        if not low < high:
            raise _error(source, f"variables.{key}", f"{pair!r}: give low < high")
        out.append((key, low, high))
    return tuple(out)


def _key(source: str, field: str, key: str) -> None:
    from hoverkit.errors import OptionError

    try:
        parse_key(key)
    except OptionError as exc:
        raise _error(source, field, str(exc)) from None


def _fixed(source: str, table: Any, variables: tuple[str, ...]) -> tuple[tuple[str, Any], ...]:
    if not isinstance(table, dict):
        raise _error(source, "fixed", "[fixed] must be a table of key = value")
    out = []
    for key, value in table.items():
        _key(source, f"fixed.{key}", key)
        if key in variables:
            raise _error(source, f"fixed.{key}", "is a variable too; give it in one table")
        out.append((key, value))
    return tuple(out)


def _starts(
    source: str, value: Any, variables: tuple[tuple[str, float, float], ...], population: int
) -> tuple[tuple[float, ...], ...]:
    """The ``[[start]]`` designs: each a table giving every variable a number in its bounds."""
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise _error(source, "start", "give [[start]] tables of variable = value")
    if len(value) > population:
        raise _error(source, "start", f"{len(value)} designs exceed the population {population}")
    keys = [k for k, _, _ in variables]
    out = []
    for k, table in enumerate(value, 1):
        where = f"start[{k}]"
        extra = sorted(set(table) - set(keys))
        missing = [key for key in keys if key not in table]
        if extra or missing:
            what = f"{extra} are not variables" if extra else f"gives no value for {missing}"
            raise _error(source, where, f"{what}; give every variable, none else")
        point = []
        for key, low, high in variables:
            number = table[key]
            if not _number(number) or not low <= number <= high:
                raise _error(
                    source, f"{where}.{key}", f"{number!r}: give a number in [{low:g}, {high:g}]"
                )
            point.append(float(number))
        out.append(tuple(point))
    return tuple(out)


def _objectives(source: str, value: Any) -> tuple[str, ...]:
    names = ", ".join(OBJECTIVES)
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value:
        raise _error(source, "objectives", f"give a list of objectives, some of: {names}")
    for name in value:
        if name not in OBJECTIVES:
            raise _error(source, "objectives", f"{name!r} is not an objective; use some of {names}")
    if len(set(value)) != len(value):
        raise _error(source, "objectives", f"{value!r} names an objective twice")
    return tuple(value)


def spec_requirements(
    value: Any, base: dict[str, Any], source: str, base_source: str
) -> FlightRequirements | None:
    """The requirements of the spec's ``requirements`` entry over the base file's table."""
    if value is False:
        return None
    if value is not None and not isinstance(value, dict):
        raise _error(
            source, "requirements", "give false (static hover alone) or a [requirements] table"
        )
    own = None
    if "requirements" in base:
        own = requirements_from_mapping(base["requirements"], source=base_source)
    given = None if value is None else requirements_from_mapping(value, source=source)
    if own is None and given is None:
        return DEFAULT_REQUIREMENTS
    if own is None:
        return given
    return own if given is None else own.merged(given)


def parse_optimize_spec(
    data: dict[str, Any],
    source: str = "<spec>",
    *,
    base_document: dict[str, Any] | None = None,
    base_source: str = "<base>",
    base_sha256: str = "",
) -> OptimizeSpec:
    """An :class:`OptimizeSpec` from a parsed TOML document; :class:`VehicleFileError` names
    the spec file and the key for anything malformed."""
    base = spec_base(data, source, SPEC_KEYS)
    variables = _variables(source, data.get("variables"))
    d = len(variables)
    fields: dict[str, Any] = {
        "base": base,
        "source": source,
        "base_sha256": base_sha256,
        "variables": variables,
        "objectives": _objectives(source, data.get("objectives")),
        "tolerate": _integer(source, data, "tolerate", 1, 0, 16),
        "seed": _integer(source, data, "seed", 0, 0, 2**32 - 1),
        "budget": _integer(source, data, "budget", default_budget(d), 4, MAX_BUDGET),
        "population": _integer(source, data, "population", default_population(d), 4, 10_000),
        "fixed": _fixed(source, data.get("fixed", {}), tuple(k for k, _, _ in variables)),
        "requirements": spec_requirements(
            data.get("requirements"), base_document or {}, source, base_source
        ),
    }
    for key in ("relaxed", "force_sets"):
        if key in data:
            if not isinstance(data[key], bool):
                raise _error(source, key, f"{data[key]!r} is not true or false")
            fields[key] = data[key]
    fields["start"] = _starts(source, data.get("start", []), variables, fields["population"])
    if fields["population"] > fields["budget"]:
        raise _error(
            source,
            "population",
            f"{fields['population']} designs per generation exceed the budget "
            f"{fields['budget']}; lower population or raise budget",
        )
    return OptimizeSpec(**fields)


def read_optimize_spec(path: str | Path) -> OptimizeSpec:
    """Read a spec file; a relative ``base`` path is relative to the spec's folder.  The base
    file's SHA-256 goes into the spec (and so into its hash)."""
    from hoverkit.formats.loading import describe_input

    from .design import base_document

    path = Path(path)
    data = read_spec_document(path)
    if not isinstance(data.get("base"), str) or not data.get("base"):
        raise _error(str(path), "base", "give base = a vehicle file or a bundled vehicle name")
    try:
        document, base_path = base_document(data["base"])
        digest = describe_input(data["base"])["sha256"]
    except VehicleFileError as exc:
        raise VehicleFileError(
            f"{data['base']!r}: {exc.reason}", source=str(path), field="base"
        ) from None
    spec = parse_optimize_spec(
        data, str(path), base_document=document, base_source=str(base_path), base_sha256=digest
    )
    return replace(spec, base_sha256=digest)
