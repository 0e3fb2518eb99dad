"""A vehicle document (the parsed TOML of a vehicle file, as :mod:`hoverkit.study.design`
changes it) written back as TOML text: the optimiser's chosen design as a vehicle file.

Only what vehicle files hold is written: strings, booleans, integers, floats (``repr``: the
shortest text that reads back as the same number), lists of them, tables and arrays of tables.
Strings are basic strings with every control character escaped, so a name from a file is
text, never TOML.  :func:`document_toml` reads its own output back and refuses (``ValueError``)
anything that does not give the same document.
"""

from __future__ import annotations

import math
import re
from typing import Any

from hoverkit.formats.toml_parsing import parse_toml

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _string(text: str) -> str:
    out = ['"']
    for ch in text:
        code = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _key(key: str) -> str:
    return key if _BARE.match(key) else _string(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"{type(value).__name__} {value!r} has no TOML form here")


def _is_table_list(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _table(lines: list[str], path: list[str], table: dict[str, Any]) -> None:
    simple = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_list(v)}
    for key, value in simple.items():
        lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in table.items():
        if isinstance(value, dict):
            lines.append("")
            lines.append("[" + ".".join(_key(k) for k in [*path, key]) + "]")
            _table(lines, [*path, key], value)
        elif _is_table_list(value):
            for item in value:
                lines.append("")
                lines.append("[[" + ".".join(_key(k) for k in [*path, key]) + "]]")
                _table(lines, [*path, key], item)


def document_toml(document: dict[str, Any], header: str = "") -> str:
    """``document`` as TOML text, ``header`` as leading ``#`` comment lines."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    _table(lines, [], document)
    text = "\n".join(lines).strip("\n") + "\n"
    if parse_toml(text) != document:
        raise ValueError("the document does not read back the same as TOML")
    return text
