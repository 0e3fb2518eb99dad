"""``simulate --series FILE.csv|.parquet``: the run's time series as a table, and the spinning
hover's panel of the recovery plot."""

from __future__ import annotations

import builtins
import csv
import json
import math

import numpy as np
import pytest

from hoverkit.alloc import OptionError, load_vehicle
from hoverkit.cli.main import main
from hoverkit.sim.plant import NonIdealities, rotor_thrust_coefficients
from hoverkit.sim.scenario import simulate
from hoverkit.sim.series import encode_series, series_format, series_table

TILTED = load_vehicle("tilted-hexarotor")


@pytest.fixture(scope="module")
def run():
    return simulate(TILTED, [(3, 0.5)], duration=1.0, nonideal=NonIdealities.ideal())


def test_columns_carry_units_and_rotor_ids(run):
    cols = series_table(run)
    names = list(cols)
    assert names[:5] == ["t_s", "phase", "x_m", "y_m", "z_m"]
    for rid in TILTED.ids:
        assert {f"command_{rid}_n", f"thrust_{rid}_n", f"speed_{rid}_rad_s"} <= set(names)
    assert not any(n.startswith("alpha_") for n in names)  # no tiltable units
    assert all(len(c) == len(run.series.t) == 500 for c in cols.values())
    k = list(TILTED.ids).index(3)
    assert cols["thrust_3_n"][-1] == 0.0 and cols["speed_3_rad_s"][-1] == 0.0  # failed
    w = cols["speed_1_rad_s"]
    assert cols["thrust_1_n"] == pytest.approx(rotor_thrust_coefficients(TILTED)[0] * w * w)
    assert set(np.unique(cols["phase"])) <= {1, 2}
    assert cols["command_3_n"] == pytest.approx(run.series.command[:, k])


def test_csv_round_trips_the_numbers(run, tmp_path):
    path = tmp_path / "run.csv"
    path.write_bytes(encode_series(run, ".csv"))
    rows = list(csv.reader(path.read_text().splitlines()))
    assert rows[0] == list(series_table(run))
    assert len(rows) == 501
    last = dict(zip(rows[0], map(float, rows[-1]), strict=True))
    assert last["t_s"] == pytest.approx(0.998)
    assert last["z_m"] == pytest.approx(run.series.position[-1, 2], rel=1e-9, abs=1e-15)


def test_parquet_has_the_same_columns(run, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    path = tmp_path / "run.parquet"
    path.write_bytes(encode_series(run, ".parquet"))
    table = pq.read_table(path)
    assert table.column_names == list(series_table(run))
    assert table.column("x_m").to_numpy() == pytest.approx(run.series.position[:, 0])
    assert str(table.schema.field("phase").type) == "int64"


def test_parquet_without_pyarrow_is_one_line_naming_the_extra(monkeypatch):
    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name == "pyarrow" or name.startswith("pyarrow."):
            raise ImportError("No module named 'pyarrow'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(OptionError, match=r"needs pyarrow.*cluster extra") as err:
        series_format("run.parquet")
    assert "\n" not in str(err.value)
    assert series_format("run.CSV") == ".csv"


def test_cli_writes_the_series_and_refuses_other_extensions(tmp_path, capsys):
    path = tmp_path / "run.csv"
    argv = ["simulate", "dual-tilt-trirotor", "--duration", "0.5", "--ideal", "--stuck", "1@0.2"]
    assert main([*argv, "--series", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)["series"]
    assert info["rows"] == 250 and info["format"] == "csv"
    header = path.read_text().splitlines()[0].split(",")
    assert header == info["columns"] and "alpha_1_deg" in header and "beta_3_deg" in header
    bad = tmp_path / "run.txt"
    assert main(["simulate", "tilted-hexarotor", "--series", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--series" in err[0] and "FILE.csv or FILE.parquet" in err[0]
    assert not bad.exists()


def test_spinning_hover_plot_has_a_spin_rate_panel(tmp_path, capsys):
    path = tmp_path / "spin.svg"
    argv = ["simulate", "hummingbird", "--failed", "4@0.5", "--duration", "3", "--ideal"]
    assert main([*argv, "--plot", str(path), "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert record["hover"]["source"] == "relaxed_hover"
    assert record["plot"]["panels"] == [
        "position",
        "attitude",
        "errors",
        "spin_rate",
        "speeds",
        "bounds",
    ]
    svg = path.read_text()
    assert "relaxed hover |omega| 19.9 rad/s" in svg
    assert math.isclose(record["hover"]["rotation_rate_rad_s"], 19.862, rel_tol=1e-3)
