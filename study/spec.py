"""The sweep spec: a base vehicle, axes over vehicle-file keys and what to compute per design.

A spec is a TOML file::

    base = "tilted-hexarotor"        # a vehicle file (relative to the spec) or a bundled name
    max_failures = 1                 # audit depth: every failure set of up to this many rotors
    force_sets = false               # ODL, hover class, CSH, LHI per case (costs ~2x)
    relaxed = false                  # look for a spinning hover where static hover fails
    authority = true                 # control authority of every hovering case (false:
                                     # the authority columns stay empty, ~40 % cheaper)
    requirements = true              # grade every case against the flight requirements:
                                     # each design's [requirements] table, else the defaults;
                                     # false: static hover alone; or a table (below)
    [requirements]                   # optional, instead of true/false: these values over
    roll_accel = 4.0                 # each design's own table (keys of the vehicle file's)
    [axes]                           # grid axes: their product is the design grid
    "ring.alpha" = [0.0, 35.0]                         # a list of values
    "ring.beta" = { start = 0.0, stop = 10.0, num = 3 } # evenly spaced, both ends included
    "rotor_defaults.thrust[1]" = { start = 8, stop = 14, step = 2 }
    [sample]                         # optional: random designs in a box, crossed with the grid
    method = "lhs"                   # "lhs" (Latin hypercube) or "random" (uniform)
    n = 64
    seed = 1
    [sample.ranges]
    mass = [1.5, 2.5]

Designs are numbered ``0 .. N-1`` in a fixed order (the grid in row-major order of the axes as
written, the first axis slowest; each grid point crossed with the sample points): the number
is the ``design`` column and what a resumed sweep uses to tell which are done.  The spec's hash
(:func:`spec_hash`) covers its canonical content and the base file's bytes.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import stat
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from hoverkit.arguments import count
from hoverkit.errors import OptionError, VehicleFileError
from hoverkit.formats.toml_parsing import TOMLDecodeError, parse_toml
from hoverkit.formats.vehicle_file import escaped_text
from hoverkit.model.requirements import FlightRequirements, requirements_from_mapping
from hoverkit.numerics.tolerances import ROUND_OFF_RTOL

from .design import parse_key

SPEC_KEYS = {
    "base",
    "max_failures",
    "force_sets",
    "relaxed",
    "authority",
    "requirements",
    "axes",
    "sample",
}
SAMPLE_KEYS = {"method", "n", "seed", "ranges"}
SAMPLE_METHODS = ("lhs", "random")
#: the most designs one spec may name, the memory budget of a sweep checked before any work:
#: every design's overrides are held as a dict while the sweep runs (about 300-400 bytes each,
#: measured: 365 MB for 10^6 designs of one axis, 291 MB of three) and the finished table is
#: read back whole, so 10^6 designs stay within about 1 GB (10^7 took 3.9 GB and a 298 MB
#: sweep.json); a larger study is several specs, or a [sample] instead of a fine grid
MAX_DESIGNS = 1_000_000
#: the largest integer an axis value may be: the results table stores axis values as float64
MAX_EXACT_INT = 2**53


@dataclass(frozen=True, kw_only=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring); ``source`` is the spec file."""

    base: str
    max_failures: int = 1
    force_sets: bool = False
    relaxed: bool = False
    authority: bool = True
    #: ``True``: each design's ``[requirements]`` table, else the defaults; ``False``: static
    #: hover alone; a :class:`FlightRequirements`: these values over each design's table
    requirements: bool | FlightRequirements = True
    axes: tuple[tuple[str, tuple[Any, ...]], ...] = ()
    sample_method: str | None = None
    sample_n: int = 0
    sample_seed: int = 0
    sample_ranges: tuple[tuple[str, float, float], ...] = ()
    base_sha256: str = ""
    source: str = "<spec>"

    @property
    def keys(self) -> tuple[str, ...]:
        """The axis keys, grid axes first, then the sampled ones (the table's columns)."""
        return tuple(k for k, _ in self.axes) + tuple(k for k, _, _ in self.sample_ranges)

    @property
    def size(self) -> int:
        """How many designs the spec names."""
        grid = math.prod(len(values) for _, values in self.axes)
        return grid * (self.sample_n if self.sample_method else 1)

    def canonical(self) -> dict[str, Any]:
        """The spec's content as plain JSON-ready data (what the hash covers)."""
        return {
            "base": self.base,
            "base_sha256": self.base_sha256,
            "max_failures": self.max_failures,
            "force_sets": self.force_sets,
            "relaxed": self.relaxed,
            "authority": self.authority,
            "requirements": self.requirements
            if isinstance(self.requirements, bool)
            else {k: v for k, v in self.requirements.to_dict().items() if k != "source"},
            "axes": [[k, list(v)] for k, v in self.axes],
            "sample": None
            if self.sample_method is None
            else {
                "method": self.sample_method,
                "n": self.sample_n,
                "seed": self.sample_seed,
                "ranges": [list(r) for r in self.sample_ranges],
            },
        }

    def designs(self) -> list[dict[str, Any]]:
        """Every design's overrides ``{key: value}``, in design-number order."""
        grid = list(itertools.product(*(values for _, values in self.axes)))
        grid_keys = [k for k, _ in self.axes]
        samples = sample_points(self) if self.sample_method else [()]
        sample_keys = [k for k, _, _ in self.sample_ranges]
        return [
            {**dict(zip(grid_keys, g, strict=True)), **dict(zip(sample_keys, s, strict=True))}
            for g in grid
            for s in samples
        ]


def spec_hash(spec: SweepSpec) -> str:
    """SHA-256 (hex) of the spec's canonical JSON: two specs with the same hash name the same
    designs with the same options on the same base file."""
    text = json.dumps(spec.canonical(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def axis_probes(spec: SweepSpec) -> dict[str, tuple[Any, ...]]:
    """Each key's values for :func:`~hoverkit.study.design.check_axis_values`: a grid axis's
    values, a sampled range's two ends."""
    probes = {key: values for key, values in spec.axes}
    return probes | {key: (lo, hi) for key, lo, hi in spec.sample_ranges}


def sample_points(spec: SweepSpec) -> list[tuple[float, ...]]:
    """The spec's ``n`` seeded sample points in its ranges: uniform (``"random"``) or a Latin
    hypercube (``"lhs"``: each range cut into ``n`` equal strata, one point in each, the strata
    permuted independently per key; McKay, Beckman & Conover 1979).  numpy's PCG64 with the
    spec's seed: the same points on every machine."""
    rng = np.random.default_rng(spec.sample_seed)
    n, d = spec.sample_n, len(spec.sample_ranges)
    if spec.sample_method == "random":
        unit = rng.random((n, d))
    else:
        unit = np.empty((n, d))
        for j in range(d):
            unit[:, j] = (rng.permutation(n) + rng.random(n)) / n
    lows = np.array([lo for _, lo, _ in spec.sample_ranges])
    highs = np.array([hi for _, _, hi in spec.sample_ranges])
    points = lows + unit * (highs - lows)
    return [tuple(float(x) for x in row) for row in points]


def _error(source: str, key: str, message: str) -> VehicleFileError:
    return VehicleFileError(message, source=source, field=key)


def _parse_key(source: str, table: str, key: str) -> None:
    """:func:`parse_key`, its error naming the spec file and the table."""
    try:
        parse_key(key)
    except OptionError as exc:
        raise _error(source, table, str(exc)) from None


def _axis_values(source: str, key: str, value: Any) -> tuple[Any, ...]:
    """A grid axis: a non-empty list, or ``{start, stop, num}`` / ``{start, stop, step}``."""
    if isinstance(value, list):
        if not value:
            raise _error(source, f"axes.{key}", "an empty list; give at least one value")
        kinds = {_value_kind(source, f"axes.{key}[{k}]", v) for k, v in enumerate(value)}
        if len(kinds) > 1:
            raise _error(
                source,
                f"axes.{key}",
                f"mixes {' and '.join(sorted(kinds))}; give values of one kind (a column of "
                "the results holds one type)",
            )
        return tuple(value)
    if not isinstance(value, dict) or not {"start", "stop"} <= set(value) or len(value) != 3:
        raise _error(
            source,
            f"axes.{key}",
            f"{value!r} is not a list of values nor {{ start, stop, num }} / "
            "{ start, stop, step }",
        )
    start, stop = value["start"], value["stop"]
    numbers = (start, stop, value.get("num", value.get("step")))
    if any(isinstance(v, bool) or not isinstance(v, int | float) for v in numbers):
        raise _error(source, f"axes.{key}", f"{value!r}: start, stop, num/step must be numbers")
    for name in ("start", "stop", "step"):
        if name in value:
            _value_kind(source, f"axes.{key}.{name}", value[name])  # finite, not huge
    if "num" in value:
        num = value["num"]
        if not isinstance(num, int) or not 1 <= num <= MAX_DESIGNS:
            raise _error(
                source, f"axes.{key}.num", f"{num!r} must be an integer from 1 to {MAX_DESIGNS}"
            )
        return tuple(float(x) for x in np.linspace(start, stop, num))
    if "step" not in value:
        raise _error(source, f"axes.{key}", "give num (how many values) or step")
    step = value["step"]
    if step <= 0 or (stop - start) / step > MAX_DESIGNS:
        raise _error(source, f"axes.{key}.step", f"{step!r} must be > 0 (and not tiny)")
    # the stop value itself is included when round-off puts it a hair beyond the last step
    count = math.floor((stop - start) / step * (1 + ROUND_OFF_RTOL)) + 1
    if count < 1:
        raise _error(
            source,
            f"axes.{key}",
            f"start {start!r} is above stop {stop!r}: the range has no value; swap them",
        )
    return tuple(float(start + k * step) for k in range(count))


def _value_kind(source: str, where: str, value: Any) -> str:
    """``"numbers"``, ``"booleans"`` or ``"strings"``: what one axis value is; anything else
    (a date, a time, a list, a table, NaN, inf, an integer beyond 2^53, a float beyond 1e300)
    is refused naming ``where``."""
    if isinstance(value, bool):
        return "booleans"
    if isinstance(value, str):
        return "strings"
    if isinstance(value, int):
        if abs(value) > MAX_EXACT_INT:
            raise _error(source, where, f"{value} is too large; give an integer of at most 2^53")
        return "numbers"
    if isinstance(value, float):
        if not math.isfinite(value) or abs(value) > 1e300:
            raise _error(
                source, where, f"{value!r} is not a finite number within 1e300; give a number"
            )
        return "numbers"
    what = {list: "a list", dict: "a table"}.get(type(value), f"a {type(value).__name__}")
    raise _error(
        source,
        where,
        f"{escaped_text(repr(value))} is {what}; give a number, true/false or a string (a list "
        "key is swept by element, e.g. 'rotor_defaults.thrust[1]')",
    )


def _requirements(source: str, value: Any) -> bool | FlightRequirements:
    """``requirements = true | false`` or a ``[requirements]`` table of the vehicle file's
    keys (:func:`~hoverkit.model.requirements.requirements_from_mapping` checks it)."""
    if isinstance(value, bool):
        return value
    if not isinstance(value, dict):
        raise _error(
            source,
            "requirements",
            f"{value!r}; give true (each design's, else the defaults), false (static hover "
            "alone) or a [requirements] table, e.g. roll_accel = 4",
        )
    table = requirements_from_mapping(value, source=source)
    return replace(table, source=f"{source} [requirements]")


def _sample(source: str, table: Any) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _error(source, "sample", "[sample] must be a table")
    for key in table:
        if key not in SAMPLE_KEYS:
            raise _error(source, f"sample.{key}", f"unknown key; allowed: {sorted(SAMPLE_KEYS)}")
    method = table.get("method", "lhs")
    if method not in SAMPLE_METHODS:
        raise _error(source, "sample.method", f"{method!r}; use one of {SAMPLE_METHODS}")
    n, seed = table.get("n"), table.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DESIGNS:
        raise _error(source, "sample.n", f"{n!r}; give how many sample points (an integer >= 1)")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _error(source, "sample.seed", f"{seed!r}; give an integer >= 0")
    ranges = table.get("ranges")
    if not isinstance(ranges, dict) or not ranges:
        raise _error(source, "sample.ranges", "give [sample.ranges] with key = [low, high]")
    out = []
    for key, pair in ranges.items():
        _parse_key(source, "sample.ranges", key)
        ok = isinstance(pair, list) and len(pair) == 2
        if not ok or any(isinstance(v, bool) or not isinstance(v, int | float) for v in pair):
            raise _error(source, f"sample.ranges.{key}", f"{pair!r} is not [low, high]")
        for k, v in enumerate(pair):
            _value_kind(source, f"sample.ranges.{key}[{k}]", v)  # finite, not huge
        if pair[0] > pair[1]:
            raise _error(source, f"sample.ranges.{key}", f"{pair!r}: low above high; swap them")
        out.append((key, float(pair[0]), float(pair[1])))
    return {"sample_method": method, "sample_n": n, "sample_seed": seed, "sample_ranges": out}


def parse_spec(data: dict[str, Any], source: str = "<spec>", base_sha256: str = "") -> SweepSpec:
    """A :class:`SweepSpec` from a parsed TOML document; :class:`VehicleFileError` names the
    spec file and the key for anything malformed."""
    base = spec_base(data, source, SPEC_KEYS)
    fields: dict[str, Any] = {"base": base, "source": source, "base_sha256": base_sha256}
    depth = data.get("max_failures", 1)
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
        raise _error(source, "max_failures", f"{depth!r}; give an integer >= 0")
    fields["max_failures"] = depth
    for key in ("force_sets", "relaxed", "authority"):
        if key in data:
            if not isinstance(data[key], bool):
                raise _error(source, key, f"{data[key]!r} is not true or false")
            fields[key] = data[key]
    if "requirements" in data:
        fields["requirements"] = _requirements(source, data["requirements"])
    axes = data.get("axes", {})
    if not isinstance(axes, dict):
        raise _error(source, "axes", "[axes] must be a table of key = values")
    for key in axes:
        _parse_key(source, "axes", key)
    fields["axes"] = tuple((key, _axis_values(source, key, v)) for key, v in axes.items())
    if "sample" in data:
        sample = _sample(source, data["sample"])
        clash = set(axes) & {k for k, _, _ in sample["sample_ranges"]}
        if clash:
            raise _error(source, "sample.ranges", f"{sorted(clash)} are grid axes already")
        sample["sample_ranges"] = tuple(sample["sample_ranges"])
        fields |= sample
    spec = SweepSpec(**fields)
    if not spec.authority and spec.requirements is not False:
        raise _error(
            source,
            "authority",
            "false leaves the control authority uncomputed, and the flight requirements are "
            "graded on it; add requirements = false (static hover alone) or drop authority = false",
        )
    if not spec.keys:
        raise _error(source, "axes", "no axis; give [axes] or [sample] with at least one key")
    if spec.size > MAX_DESIGNS:
        raise _error(
            source,
            "axes",
            f"{spec.size} designs is more than {MAX_DESIGNS}, the most one sweep holds in "
            "about 1 GB of memory; split the spec, or sample the box ([sample])",
        )
    return spec


def read_spec_document(path: Path) -> dict[str, Any]:
    """The TOML document of a spec file (a sweep's or an optimisation's), a relative ``base``
    path made relative to the spec's folder; :class:`VehicleFileError` naming the file for one
    that is missing, not a regular file (a FIFO would block and ``/dev/zero`` never ends:
    never opened) or not TOML."""
    try:
        regular = stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):
        regular = True  # opening it says what is wrong
    if not regular:
        raise VehicleFileError(
            f"{'a folder' if path.is_dir() else 'not a regular file'}; give a spec file (TOML)",
            source=str(path),
        )
    try:
        data = parse_toml(path.read_text(encoding="utf-8-sig"))
    except FileNotFoundError:
        raise VehicleFileError("no such spec file; check the path", source=str(path)) from None
    except (OSError, ValueError, UnicodeDecodeError, TOMLDecodeError) as exc:
        raise VehicleFileError(f"cannot read the spec ({exc})", source=str(path)) from None
    base = data.get("base")
    if isinstance(base, str) and not Path(base).is_absolute() and (path.parent / base).is_file():
        data = {**data, "base": str((path.parent / base).resolve())}
    return data


def spec_base(data: dict[str, Any], source: str, allowed: set[str]) -> str:
    """A spec document's ``base`` (a vehicle file or a bundled vehicle name), after refusing any
    key not in ``allowed``; :class:`VehicleFileError` naming the spec file and the key."""
    for key in data:
        if key not in allowed:
            raise _error(source, key, f"unknown key; allowed: {', '.join(sorted(allowed))}")
    base = data.get("base")
    if not isinstance(base, str) or not base:
        raise _error(source, "base", "give base = a vehicle file or a bundled vehicle name")
    return base


def read_spec(path: str | Path) -> SweepSpec:
    """Read a spec file; a relative ``base`` path is relative to the spec's folder.  The base
    file's SHA-256 goes into the spec (and so into its hash)."""
    from hoverkit.formats.loading import describe_input

    path = Path(path)
    spec = parse_spec(read_spec_document(path), str(path))
    try:
        digest = describe_input(spec.base)["sha256"]
    except VehicleFileError as exc:
        raise VehicleFileError(exc.reason, source=str(path), field="base") from None
    return replace(spec, base_sha256=digest)


def check_option(value: Any, name: str) -> None:
    """:class:`OptionError` unless ``value`` is an integer >= 1 (a count option)."""
    count(name, value, low=1)
