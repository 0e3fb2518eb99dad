"""TOML parsing on every Python hoverkit runs on: the standard library's ``tomllib`` (3.11 and
later) or its backport ``tomli`` (3.10, a dependency there).  Every reader of a TOML file -- the
vehicle file, an ArduPilot side file, a sweep or optimize spec, a study's base document --
parses through here and catches :data:`TOMLDecodeError`."""

from __future__ import annotations

import sys
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: What :func:`parse_toml` raises for text that is not TOML (a ``ValueError``).
TOMLDecodeError = tomllib.TOMLDecodeError


def parse_toml(text: str) -> dict[str, Any]:
    """The document of the TOML ``text``; :data:`TOMLDecodeError` when it is not TOML,
    ``RecursionError`` when it nests arrays or tables too deeply for the parser."""
    return tomllib.loads(text)
