"""docs/design.md §8: every command takes ``--json`` and then prints exactly one JSON object."""

from __future__ import annotations

import json

import pytest

COMMANDS = [
    ("list",),
    ("show", "tilted-hexarotor"),
    ("matrix", "tilted-hexarotor", "--failed", "3"),
    ("export", "tilted-hexarotor", "--px4"),
    ("check", "tilted-hexarotor", "--failed", "3"),
    ("audit", "quadrotor-x", "--no-relaxed"),
    ("allocate", "tilted-hexarotor", "--wrench", "hover"),
    ("relaxed", "hummingbird", "--failed", "4"),
    ("odl", "omnicopter"),
    ("plot", "omnicopter", "--out", "{tmp}/f.png"),
    ("simulate", "tilted-hexarotor", "--fail", "3@1", "--duration", "2", "--ideal"),
]


@pytest.mark.parametrize("argv", COMMANDS, ids=lambda a: a[0])
def test_json_is_one_object(cli, tmp_path, argv):
    code, out, _ = cli(*(a.format(tmp=tmp_path) for a in argv), "--json")
    assert code == 0
    obj = json.loads(out)  # the whole of stdout, nothing before or after
    assert isinstance(obj, dict) and obj


def test_export_json_carries_the_parameters(cli):
    d = json.loads(cli("export", "omnicopter", "--px4", "--json")[1])
    assert d["parameters"]["CA_ROTOR_COUNT"] == 8 and d["parameters"]["CA_R_REV"] == 255
    assert d["text"].startswith("# omnicopter")
