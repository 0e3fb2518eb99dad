"""Flight requirements: what a hover must leave the controller to count as flyable.

A static hover (docs/design.md §3) says the vehicle can hold its weight with zero moment; it
does not say it can be flown.  :class:`FlightRequirements` states what flying needs, in the
units a control engineer specifies, and every verdict is graded against it
(:mod:`hoverkit.feasibility.authority.grading`):

- **angular acceleration** about each body axis, both signs, the other two axes held at zero
  [rad/s²] (``roll_accel``, ``pitch_accel``, ``yaw_accel``).  At hover the body does not turn
  (``ω = 0``, so the gyroscopic term ``ω × I ω`` vanishes) and ``I α = M``: a pure acceleration
  ``α e_k`` needs the moment ``α I e_k``.  The acceleration available is therefore the reach of
  the moment set ``M`` along the direction ``I e_k``,
  ``α_k± = max {t >= 0 : ±t I e_k ∈ M}`` — through the whole inertia matrix, not only its
  diagonal (for a diagonal inertia it is the axis reach ``axis_nm`` divided by ``I_kk``);
- **collective thrust headroom** above the weight along the hover direction, at zero moment, as
  a fraction of the weight (``thrust_headroom``: ``(max d . F1 u - m g) / m g``);
- **largest hover tilt** of the hover force from body z [deg] (``max_tilt``);
- optionally a **disturbance moment** the hover must reject in every direction at once [N m]
  (``disturbance_moment``: against the inscribed-ball radius, the moment authority).

Each is optional (``None``: not required).  :data:`DEFAULT_REQUIREMENTS` applies on the command
line when none is given anywhere (the vehicle file's ``[requirements]`` table, a
``--requirements`` file, a ``--require-...`` option); the values and why:

- roll and pitch 4 rad/s²: the bang-bang time to turn through 10° (0.175 rad) is
  ``2 sqrt(θ / α)`` = 0.42 s at 4 rad/s² — enough to hold attitude against a gust and
  re-level after a failure transient, and an order of magnitude below what intact multirotors
  of this size have (tens of rad/s², e.g. 150 rad/s² for the bundled octorotor-x);
- yaw 1 rad/s²: yaw needs less (heading is not what keeps the vehicle up), but a vehicle that
  cannot accelerate its heading at 1 rad/s² (30° in about 0.7 s) cannot stop a yaw spin-up
  after a failure; intact multirotors have a few rad/s² (4.3 for octorotor-x, 95 for the
  tilted hexarotor);
- thrust headroom 0.2 of the weight (a thrust-to-weight of 1.2 along the hover direction): the
  least commonly accepted to arrest a descent and climb out after a failure;
- no hover tilt limit by default: how far a hover may tilt depends on the mission and the
  airframe (the omnicopter flies at any attitude), not on the failure; ask for one with
  ``max_tilt``.  It is graded at the case's best hover where that is searched, which is level
  when a level hover meets the rest (the omnicopter's largest-bound-margin hover is tilted
  92.9° from body z); where no search runs (tiltable units, sweeps' unsearched cases) the
  tilt is the witness's and a miss says so;
- no disturbance moment by default (it depends on the airframe's area and the wind).

With them the tilted hexarotor (rotor 3 failed: 1.72 rad/s² of roll, 1.16 of yaw) misses the
requirements and the octorotor-x's single failures (72 rad/s² of roll, 2.0 of yaw, headroom
0.54) meet them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

from hoverkit.errors import OptionError, VehicleFileError

#: The body axes, in the order of the requirement fields.
ACCEL_AXES = ("roll", "pitch", "yaw")

#: key of the ``[requirements]`` table -> (field, low (excluded), high, unit).  The ranges
#: are far wider than any real need: they refuse typos (a sign, a unit), not designs.
REQUIREMENT_KEYS: dict[str, tuple[str, float, float, str]] = {
    "roll_accel": ("roll_accel_rad_s2", 0.0, 1e6, "rad/s^2"),
    "pitch_accel": ("pitch_accel_rad_s2", 0.0, 1e6, "rad/s^2"),
    "yaw_accel": ("yaw_accel_rad_s2", 0.0, 1e6, "rad/s^2"),
    "thrust_headroom": ("thrust_headroom", 0.0, 100.0, "fraction of the weight"),
    "max_tilt": ("max_tilt_deg", 0.0, 180.0, "deg"),
    "disturbance_moment": ("disturbance_moment_nm", 0.0, 1e9, "N m"),
}
#: An example value per key, for the fix of an error message.
_EXAMPLES = {
    "roll_accel": "4",
    "pitch_accel": "4",
    "yaw_accel": "1",
    "thrust_headroom": "0.2",
    "max_tilt": "30",
    "disturbance_moment": "0.1",
}


@dataclass(frozen=True, kw_only=True)
class FlightRequirements:
    """What a hover must leave the controller (see the module docstring for the definitions).

    Attributes
    ----------
    roll_accel_rad_s2, pitch_accel_rad_s2, yaw_accel_rad_s2 : float or None
        Angular acceleration about body x, y, z in both signs, the other axes at zero
        [rad/s², > 0]: ``max {t : ±t I e_k ∈ M} >= required``.
    thrust_headroom : float or None
        Collective thrust above the weight along the hover direction at zero moment, as a
        fraction of the weight [> 0].
    max_tilt_deg : float or None
        Largest angle of the hover force from body z [deg, 0 < x <= 180].
    disturbance_moment_nm : float or None
        A moment to reject in every direction at once: the moment authority (inscribed-ball
        radius) must reach it [N m, > 0].
    source : str
        Where the values come from (``"defaults"``, a file, options), for the reports.
    """

    roll_accel_rad_s2: float | None = None
    pitch_accel_rad_s2: float | None = None
    yaw_accel_rad_s2: float | None = None
    thrust_headroom: float | None = None
    max_tilt_deg: float | None = None
    disturbance_moment_nm: float | None = None
    source: str = "options"

    FIELDS: ClassVar[tuple[str, ...]] = tuple(v[0] for v in REQUIREMENT_KEYS.values())

    def __post_init__(self) -> None:
        for key, (name, *_) in REQUIREMENT_KEYS.items():
            value = getattr(self, name)
            if value is None:
                continue
            problem = requirement_problem(key, value)
            if problem:
                raise OptionError(f"requirement {name} {value!r}: {problem}")
            object.__setattr__(self, name, float(value))
        if not isinstance(self.source, str):
            raise OptionError(f"requirement source {self.source!r} must be a string")

    @property
    def accel_rad_s2(self) -> dict[str, float | None]:
        """``{"roll": ..., "pitch": ..., "yaw": ...}`` [rad/s²] (``None``: not required)."""
        return {a: getattr(self, f"{a}_accel_rad_s2") for a in ACCEL_AXES}

    @property
    def empty(self) -> bool:
        """Whether nothing is required."""
        return all(getattr(self, name) is None for name in self.FIELDS)

    @property
    def rotation_invariant(self) -> bool:
        """Whether the grade is the same for every failure set of a symmetry orbit: the thrust
        headroom and the moment authority (a ball) are carried by any rotor symmetry ``Q``;
        per-axis accelerations and the tilt from body z are not (``Q`` mixes the body axes and
        may move body z; the inertia need not be symmetric under ``Q`` either)."""
        return all(v is None for v in self.accel_rad_s2.values()) and self.max_tilt_deg is None

    def merged(self, other: FlightRequirements) -> FlightRequirements:
        """These requirements with every value ``other`` sets replacing this one's."""
        given = {n: getattr(other, n) for n in self.FIELDS if getattr(other, n) is not None}
        if not given:
            return self
        source = other.source if self.empty else f"{self.source}, {other.source}"
        return replace(self, **given, source=source)

    def to_dict(self) -> dict[str, Any]:
        """The requirements as JSON (``null``: not required)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def describe(self) -> str:
        """``roll, pitch ≥ 4 rad/s², yaw ≥ 1 rad/s², headroom ≥ 20 % of the weight``: the
        requirements in one phrase."""
        parts = []
        accel = self.accel_rad_s2
        groups: dict[float, list[str]] = {}
        for axis, value in accel.items():
            if value is not None:
                groups.setdefault(value, []).append(axis)
        for value, axes in groups.items():
            parts.append(f"{', '.join(axes)} acceleration ≥ {value:g} rad/s²")
        if self.thrust_headroom is not None:
            parts.append(f"thrust headroom ≥ {100 * self.thrust_headroom:g} % of the weight")
        if self.max_tilt_deg is not None:
            parts.append(f"hover tilt ≤ {self.max_tilt_deg:g}°")
        if self.disturbance_moment_nm is not None:
            parts.append(f"moment authority ≥ {self.disturbance_moment_nm:g} N m")
        return "; ".join(parts) if parts else "none"


def requirement_problem(key: str, value: Any) -> str | None:
    """Why ``value`` cannot be requirement ``key`` (``None`` when it can): a finite number in
    its range (:data:`REQUIREMENT_KEYS`), with the fix."""
    _, low, high, unit = REQUIREMENT_KEYS[key]
    example = f"e.g. {key} = {_EXAMPLES[key]}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return f"is not a number; give a number in {unit}, {example}"
    if not math.isfinite(value):
        return f"is not finite; give a finite number in {unit}, {example}"
    if not low < value <= high:
        return (
            f"must be > {low:g} and <= {high:g} {unit}; {example} (leave it out for no requirement)"
        )
    return None


def requirements_from_mapping(
    table: Mapping[str, Any], *, source: str, where: str = "requirements."
) -> FlightRequirements:
    """A ``[requirements]`` table (keys of :data:`REQUIREMENT_KEYS`) as
    :class:`FlightRequirements`; :class:`VehicleFileError` naming ``source``, the key, the
    value and the fix for an unknown key or a bad value."""
    if not isinstance(table, Mapping):
        raise VehicleFileError(
            "[requirements] must be a table, e.g. [requirements] then roll_accel = 4",
            source=source,
            field=where.rstrip("."),
        )
    values = {}
    for key, value in table.items():
        if key not in REQUIREMENT_KEYS:
            raise VehicleFileError(
                f"unknown key {key!r}; allowed: {', '.join(REQUIREMENT_KEYS)}",
                source=source,
                field=f"{where}{key}",
            )
        problem = requirement_problem(key, value)
        if problem:
            raise VehicleFileError(f"{value!r} {problem}", source=source, field=f"{where}{key}")
        values[REQUIREMENT_KEYS[key][0]] = float(value)
    return FlightRequirements(**values, source=source)


#: The requirements applied when none is given (the module docstring says why these values).
DEFAULT_REQUIREMENTS = FlightRequirements(
    roll_accel_rad_s2=4.0,
    pitch_accel_rad_s2=4.0,
    yaw_accel_rad_s2=1.0,
    thrust_headroom=0.2,
    source="defaults",
)


def layered_requirements(layers: list[FlightRequirements]) -> FlightRequirements:
    """The requirements of ``layers``, each later one's values over the earlier ones'
    (:meth:`FlightRequirements.merged`; the sources said in order);
    :data:`DEFAULT_REQUIREMENTS` when there are no layers."""
    if not layers:
        return DEFAULT_REQUIREMENTS
    out = FlightRequirements(source="")
    for layer in layers:
        out = out.merged(layer)
    return out
