"""``hoverkit report``: the design-review report, one self-contained HTML file (and its PDF).

The page comes from :mod:`hoverkit.report`: the audit's result objects (the same as ``audit
--json``), the input's path and sha256, hoverkit's version and the time, the figures as inline
SVG and the report's JSON embedded in it; ``--pdf`` prints that page in headless Chromium.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from hoverkit.arguments import in_range
from hoverkit.errors import OptionError
from hoverkit.report.browser import CHROMIUM_NAMES, BrowserError, find_chromium, render
from hoverkit.report.html import render_html
from hoverkit.report.model import build_report

from .exit_codes import EXIT_OK, EXIT_UNANSWERED
from .options import (
    jobs_from_args,
    marginal_below,
    parse_ids,
    require_extra,
    vehicle_from_args,
)
from .render import (
    check_output_path,
    print_json,
    printable,
    quiet_command,
    report_written,
    write_atomically,
)
from .requirement_options import requirement_option_names, requirements_from_args
from .sim_commands import closed_loop_for


def _check_folder(path: str, option: str) -> None:
    """:class:`OptionError` unless ``path``'s folder exists (checked before any work)."""
    folder = Path(path).parent
    if not (folder if str(folder) else Path(".")).is_dir():
        raise OptionError(
            f"{option} {printable(path)}: cannot write there: folder {printable(folder)} does not "
            "exist; give a path in an existing, writable folder"
        )


def _check_paths(args: argparse.Namespace) -> None:
    """``--out`` an ``.html``/``.htm`` name and ``--pdf`` a ``.pdf`` one, both in existing
    folders and not devices or links (before any work)."""
    if Path(args.out).suffix.lower() not in (".html", ".htm"):
        raise OptionError(
            f"--out {printable(args.out)}: the report is HTML; give a name ending in .html, "
            "e.g. --out report.html"
        )
    check_output_path(args.out, "--out")
    _check_folder(args.out, "--out")
    if args.pdf is not None:
        if Path(args.pdf).suffix.lower() != ".pdf":
            raise OptionError(
                f"--pdf {printable(args.pdf)}: give a name ending in .pdf, e.g. --pdf report.pdf"
            )
        check_output_path(args.pdf, "--pdf")
        _check_folder(args.pdf, "--pdf")
        if find_chromium() is None:
            raise BrowserError(
                f"--pdf {printable(args.pdf)}: printing needs Chromium, which is not installed "
                f"(looked for $HOVERKIT_CHROMIUM and {', '.join(CHROMIUM_NAMES)} on the PATH); "
                "on Debian: apt-get install chromium, or leave out --pdf"
            )


#: The options of :func:`.options.add_vehicle_arguments` that change the vehicle read.
VEHICLE_OPTIONS = ("mass", "inertia", "arm_length", "thrust_max", "drag_to_thrust")


def _vehicle_options(args: argparse.Namespace) -> tuple[str, ...]:
    """The options that changed the vehicle, for the commands that reproduce the report."""
    out: list[str] = []
    for dest in VEHICLE_OPTIONS:
        value = getattr(args, dest, None)
        if value is not None:
            text = value if isinstance(value, str) else f"{value:g}"
            out += ["--" + dest.replace("_", "-"), text]
    if getattr(args, "px4_defaults", False):
        out.append("--px4-defaults")
    return tuple(out)


def _requirement_options(args: argparse.Namespace) -> tuple[str, ...]:
    """The requirement options given (``--requirements FILE``, ``--require-...``,
    ``--no-requirements``) and the closed-loop ones (``--closed-loop``, ``--runs``, ``--wind``,
    ``--turbulence``, ``--mismatch``), for the commands that reproduce the report."""
    out: list[str] = []
    if args.no_requirements:
        return ("--no-requirements",)
    if args.requirements is not None:
        out += ["--requirements", args.requirements]
    for option, value in requirement_option_names(args):
        out += [option, value if isinstance(value, str) else f"{value:g}"]
    if getattr(args, "closed_loop", False):
        out.append("--closed-loop")
        if getattr(args, "runs", None) is not None:
            out += ["--runs", str(args.runs)]
        if getattr(args, "wind", 0.0):
            out += ["--wind", f"{args.wind:g}"]
        if getattr(args, "turbulence", "none") != "none":
            out += ["--turbulence", args.turbulence]
        if getattr(args, "mismatch", ""):
            out += ["--mismatch", args.mismatch]
    return tuple(out)


@quiet_command("report")
def run_report(args: argparse.Namespace) -> int:
    """``hoverkit report``: exit 0 when every case was answered, 3 when some was not (the page
    is written whole all the same), 2 on bad input."""
    require_extra("report", "jinja2")  # the page's template, before any work
    _check_paths(args)
    jobs = jobs_from_args(args, "report")
    if args.max_failures is not None:
        in_range("--max-failures", args.max_failures, 0, None, hint="e.g. 1")
    pct = marginal_below(args)
    requirements = requirements_from_args(args)
    vehicle = vehicle_from_args(args, apply_failed=False)
    failed = tuple(parse_ids(args.failed)) if args.failed else ()
    if args.max_failures is not None and args.max_failures >= vehicle.n:
        raise OptionError(
            f"--max-failures {args.max_failures}: {vehicle.name} has only {vehicle.n} rotors; "
            f"give at most {vehicle.n - 1}"
        )
    unknown = [i for i in failed if i not in vehicle.ids]
    if unknown or len(failed) >= vehicle.n:
        raise OptionError(
            f"--failed {args.failed}: "
            + (f"{vehicle.name} has no rotor {unknown[0]}" if unknown else "that is every rotor")
            + f"; give some of the ids {','.join(map(str, vehicle.ids))}"
        )
    report = build_report(
        vehicle,
        args.vehicle,
        failed=failed,
        max_failures=args.max_failures,
        simulate=args.simulate,
        jobs=jobs,
        marginal_below_pct=pct,
        vehicle_options=_vehicle_options(args),
        requirements=requirements,
        requirement_options=_requirement_options(args),
    )
    closed = closed_loop_for(args, vehicle, jobs)
    if closed is not None:
        report = replace(report, closed_loop=closed)
    write_atomically(args.out, render_html(report), "--out")
    if args.pdf is not None:
        write_atomically(args.pdf, _printed(args.out), "--pdf")
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.verdict)
    report_written(args.out, *([args.pdf] if args.pdf is not None else []))
    if report.audit.unanswered:
        print(
            f"hoverkit report: {len(report.audit.unanswered)} of {len(report.audit.cases)} cases "
            "could not be answered (see the report)",
            file=sys.stderr,
        )
        return EXIT_UNANSWERED
    return EXIT_OK


def _printed(html_path: str) -> bytes:
    """The page at ``html_path`` printed to PDF by headless Chromium."""
    rendered = render(html_path, pdf=True)
    if rendered.pdf is None:  # pragma: no cover - render(pdf=True) always prints
        raise OptionError("--pdf: Chromium printed nothing")
    return rendered.pdf
