"""``hoverkit plot`` (cli/plot_commands.py): PNG files for the three kinds, and bad input."""

from __future__ import annotations

import json

import pytest

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("vehicle", "extra", "expect"),
    [
        ("omnicopter", [], {"class": "OD", "drawn": "solid"}),
        ("dual-tilt-trirotor", ["--failed", "3"], {"class": "FA", "drawn": "solid"}),
        ("dual-tilt-trirotor", ["--kind", "lhi", "--step", "45"], {"kind": "lhi"}),
        (
            "tilted-hexarotor",
            ["--kind", "lhi", "--step", "45", "--thrust-rate", "200"],
            {"kind": "lhi", "constant": True},
        ),
        (
            "tilted-hexarotor",
            ["--kind", "tilt-sweep", "--failed", "2", "--alphas", "0,35"],
            {"off": 5, "rank_deficient_at_beta0": True},
        ),
    ],
)
def test_plot_writes_a_png(cli, tmp_path, vehicle, extra, expect):
    out = tmp_path / "figure.png"
    code, stdout, stderr = cli("plot", vehicle, *extra, "--out", out, "--json")
    assert code == 0, stderr
    info = json.loads(stdout)
    assert info["out"] == str(out)
    assert {k: info[k] for k in expect} == expect
    data = out.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000
    assert not list(tmp_path.glob(".figure.png.*"))  # the temporary file is gone
    if info["kind"] == "force-set" and info["class"] == "OD":
        assert info["odl_n"] > info["weight_n"]
    if info["kind"] == "lhi" and info["constant"]:  # fixed rotors: one value wherever it hovers
        assert 0 < info["min"]["lhi_nm_s"] == pytest.approx(info["max"]["lhi_nm_s"])
    elif info["kind"] == "lhi":
        assert 0 < info["min"]["lhi_nm_s"] < info["max"]["lhi_nm_s"]
    if info["kind"] == "tilt-sweep":
        c0, c35 = info["condition_at_45deg"]
        assert c35 < c0  # a radial tilt improves the conditioning (Michieletto Fig. 4)


def test_text_output_and_a_flat_set(cli, tmp_path):
    """quadrotor-x: the force set is a segment along body z; without --json one line."""
    out = tmp_path / "q.png"
    code, stdout, stderr = cli("plot", "quadrotor-x", "--out", out)
    assert code == 0 and stdout == "" and stderr.strip() == f"wrote {out}"
    assert out.read_bytes().startswith(PNG)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["omnicopter", "--out", "f.jpg"], ".png"),
        (["omnicopter", "--kind", "tilt-sweep", "--failed", "1,2", "--out", "f.png"], "one failed"),
        (["dual-tilt-trirotor", "--kind", "tilt-sweep", "--out", "f.png"], "at least 5 rotors"),
        (
            ["tilted-hexarotor", "--kind", "lhi", "--out", "f.png"],
            "under [rotor_defaults] in the vehicle file, or give --thrust-rate 200",
        ),
        (["tilted-hexarotor", "--kind", "lhi", "--thrust-rate", "-1", "--out", "f.png"], "> 0"),
        (["dual-tilt-trirotor", "--kind", "lhi", "--step", "0.1", "--out", "f.png"], "--step"),
        (["omnicopter", "--failed", "9", "--out", "f.png"], "9"),
    ],
)
def test_bad_input_exits_2_and_writes_nothing(cli, tmp_path, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = cli("plot", *args)
    assert code == 2
    assert match in stderr and stdout == ""
    assert not list(tmp_path.iterdir())


def test_unknown_kind_is_an_argparse_error(cli, tmp_path):
    code, _, stderr = cli("plot", "omnicopter", "--kind", "pie", "--out", tmp_path / "f.png")
    assert code == 2 and "invalid choice" in stderr
