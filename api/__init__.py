"""hoverkit: static and relaxed hover of multirotor aerial vehicles, with every set of failed
rotors, and the rotor commands that produce a wanted wrench.

The public API, importable from here (each name is loaded on first use, so ``import hoverkit``
stays cheap)::

    import hoverkit as hk

    v = hk.load_vehicle("tilted-hexarotor")
    hk.static_hover(v.without({3}))          # verdict, witness, margin, evidence
    hk.audit(v, max_failures=2)              # every failure set; robustness class
    hk.rotor_symmetries(v)                   # relabellings of the rotors that leave v as it is
    hk.force_set(v)                          # zero-moment force set and ODL
    hk.allocate(v, [0, 0, 25, 0, 0, 0.5])    # saturated wrench allocation
    hk.RealtimeAllocator(v)                  # the compiled real-time allocator
    hk.relaxed_hover(hk.load_vehicle("hummingbird").without({4}))  # spinning hover
    hk.simulate(v, {3: 5.0}, duration=8.0)   # closed-loop failure recovery
    hk.closed_loop_audit(v, rotors=(3,))     # rotor 3 failed in closed loop: detection delay
    hk.export_c(v, "out")                    # the allocator as C99 for a flight controller
    hk.render_html(hk.build_report(v, "tilted-hexarotor"))  # the design-review page

The layers and what each may import are in ``docs/design.md`` §1.
"""

from __future__ import annotations

from importlib import import_module

from hoverkit.lazy_exports import lazy_exports

#: public name -> the module that defines it
_API = {
    "load_vehicle": "hoverkit.formats.loading",
    "bundled_vehicles": "hoverkit.formats.loading",
    "Vehicle": "hoverkit.model.vehicle",
    "Rotor": "hoverkit.model.vehicle",
    "rotor_symmetries": "hoverkit.model.symmetry",
    "RotorSymmetry": "hoverkit.model.symmetry",
    "HoverkitError": "hoverkit.errors",
    "VehicleFileError": "hoverkit.errors",
    "OptionError": "hoverkit.errors",
    "RotorIdError": "hoverkit.errors",
    "SolverError": "hoverkit.errors",
    "allocate": "hoverkit.alloc.allocation",
    "AllocationResult": "hoverkit.alloc.allocation_result",
    "RealtimeAllocator": "hoverkit.alloc.realtime",
    "static_hover": "hoverkit.feasibility.static.verdict",
    "StaticHoverResult": "hoverkit.feasibility.static.verdict",
    "audit": "hoverkit.feasibility.audit",
    "AuditResult": "hoverkit.feasibility.audit",
    "AuditCase": "hoverkit.feasibility.audit",
    "force_set": "hoverkit.feasibility.force_sets.zero_moment",
    "ForceSet": "hoverkit.feasibility.force_sets.zero_moment",
    "force_set_summary": "hoverkit.feasibility.authority.classes",
    "ForceSetSummary": "hoverkit.feasibility.authority.classes",
    "tiltable_static_hover": "hoverkit.feasibility.tiltable.hover",
    "TiltableHoverResult": "hoverkit.feasibility.tiltable.hover",
    "relaxed_hover": "hoverkit.feasibility.relaxed.hover",
    "RelaxedHoverResult": "hoverkit.feasibility.relaxed.results",
    "simulate": "hoverkit.sim.scenario",
    "SimulationResult": "hoverkit.sim.result",
    "AuditInterrupted": "hoverkit.feasibility.audit",
    "control_authority": "hoverkit.feasibility.authority.moment_set",
    "ControlAuthority": "hoverkit.feasibility.authority.moment_set",
    "closed_loop_audit": "hoverkit.sim.closed_loop_audit",
    "ClosedLoopAudit": "hoverkit.sim.closed_loop_audit",
    "ClosedLoopOptions": "hoverkit.sim.closed_loop_audit",
    "export_c": "hoverkit.export.c_export",
    "CExport": "hoverkit.export.c_export",
    "build_report": "hoverkit.report.model",
    "DesignReport": "hoverkit.report.model",
    "render_html": "hoverkit.report.html",
}

__all__ = ["__version__", *sorted(_API)]

#: public function -> its first argument, the module and name of the type it must be, the fix;
#: checked once here, at the public boundary, by ``hoverkit.arguments.require_instance``
_VEHICLE = ("vehicle", "hoverkit.model.vehicle", "Vehicle", None)
_CHECKED = {
    **dict.fromkeys(
        (
            "allocate",
            "audit",
            "build_report",
            "closed_loop_audit",
            "control_authority",
            "export_c",
            "force_set",
            "force_set_summary",
            "relaxed_hover",
            "rotor_symmetries",
            "simulate",
            "static_hover",
            "tiltable_static_hover",
        ),
        _VEHICLE,
    ),
    "render_html": (
        "report",
        "hoverkit.report.model",
        "DesignReport",
        "pass a DesignReport: hoverkit.build_report(hoverkit.load_vehicle('quadrotor-x'), "
        "'quadrotor-x')",
    ),
}


def _installed_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hoverkit")
    except PackageNotFoundError:  # pragma: no cover (running from a source tree)
        return "0+unknown"


def _checked(name: str, function):
    """``function`` with its first argument checked by the one rule of the public API (when
    ``name`` is one of ``_CHECKED``, else ``function`` itself): an ``OptionError`` naming the
    function, the argument, the value's type and the fix (the module's own function is
    ``__wrapped__``)."""
    if name not in _CHECKED:
        return function
    from functools import wraps

    from hoverkit.arguments import require_instance, vehicle_fix

    argument, module, type_name, fix = _CHECKED[name]
    expected = getattr(import_module(module), type_name)

    @wraps(function)
    def checked(*args, **kwargs):
        if args or argument in kwargs:
            value = args[0] if args else kwargs[argument]
            if not isinstance(value, expected):
                require_instance(
                    value,
                    expected,
                    function=name,
                    argument=argument,
                    fix=fix or vehicle_fix(value),
                )
        return function(*args, **kwargs)

    return checked


#: ``__version__`` is read from the installed metadata on first use (a ~20 ms scan)
__getattr__, __dir__ = lazy_exports(
    globals(), _API, computed={"__version__": _installed_version}, adapt=_checked
)
