"""``scalf sweep``: the sweep file is checked key by key, the grid is expanded or sampled as
documented, and a small real sweep writes its rows, run folders and plots and skips on re-run."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from scalf_casadi import cli
from scalf_casadi.config import ConfigError
from scalf_casadi.report.sweep import (
    FIXED_COLUMNS,
    SweepSpec,
    flatten_metrics,
    load_sweep,
    points,
    sweep,
    sweep_from_dict,
    toml_value,
)

GOOD = {"scenario": "trot-in-place", "set": {"duration": 2.0},
        "grid": {"controller.mpc.horizon": [8, 10], "payload.mass": [0.0, 20.0, 40.0]}}


def test_the_grid_is_the_product_in_file_order():
    spec = sweep_from_dict(GOOD)
    assert spec.keys == ("controller.mpc.horizon", "payload.mass") and spec.size == 6
    pts = points(spec)
    assert [p.index for p in pts] == list(range(6))
    assert [dict(p.values) for p in pts[:3]] == [
        {"controller.mpc.horizon": 8, "payload.mass": m} for m in (0.0, 20.0, 40.0)]


def test_nested_tables_are_dotted_keys():
    spec = sweep_from_dict({"scenario": "turn", "grid": {"controller": {"mpc": {"horizon": [8]}}},
                            "set": {"plant": {"friction": 0.6}}})
    assert spec.grid == (("controller.mpc.horizon", (8,)),)
    assert spec.fixed == (("plant.friction", 0.6),)


def test_a_sample_is_seeded_without_replacement_in_product_order():
    a = points(sweep_from_dict({**GOOD, "samples": 4, "seed": 3}))
    b = points(sweep_from_dict({**GOOD, "samples": 4, "seed": 3}))
    c = points(sweep_from_dict({**GOOD, "samples": 4, "seed": 4}))
    assert a == b and len(a) == 4 and len({p.index for p in a}) == 4
    assert [p.index for p in a] == sorted(p.index for p in a)
    assert [p.index for p in a] != [p.index for p in c]  # seeds 3 and 4 differ (checked once)


@pytest.mark.parametrize("change, words", [
    ({"scenaro": "x"}, "scenaro: unknown key"),
    ({"scenario": 3}, "scenario: needs a scenario name"),
    ({"scenario": "no-such"}, "no-such"),
    ({"grid": {}}, "grid: needs a table"),
    ({"grid": {"controller.mpc.horizn": [8]}}, "[grid] controller.mpc.horizn: no such config "
     "key (did you mean controller.mpc.horizon"),
    ({"grid": {"payload.mass": 20.0}}, "[grid] payload.mass: needs a non-empty list"),
    ({"grid": {"payload.mass": []}}, "[grid] payload.mass: needs a non-empty list"),
    ({"set": {"duraton": 2.0}}, "[set] duraton: no such config key"),
    ({"set": {"payload.mass": 1.0}}, "[set] payload.mass: is also a [grid] key"),
    ({"set": {"duration": "long"}}, "duration"),
    ({"samples": 2.5}, "samples: needs a whole number"),
    ({"samples": True}, "samples: needs a whole number"),
    ({"samples": 7}, "samples: 7 is more than the grid's 6 points"),
    ({"seed": "a"}, "seed: needs a whole number"),
    ({"keep_logs": "yes"}, "keep_logs: needs true or false"),
    ({"plots": "roll"}, "plots: needs a list"),
])
def test_a_bad_sweep_file_names_its_key(change, words):
    with pytest.raises(ConfigError, match=None) as e:
        sweep_from_dict({**GOOD, **change}, source="GRID.toml")
    assert words in str(e.value) and str(e.value).startswith("GRID.toml")


def test_the_cli_reports_a_bad_sweep_file_on_one_line_with_exit_2(tmp_path, capsys):
    grid = tmp_path / "grid.toml"
    grid.write_text('scenario = "trot-in-place"\n[grid]\n"controller.mpc.horizn" = [8, 10]\n')
    assert cli.main(["sweep", str(grid), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("scalf: error:") and "controller.mpc.horizn" in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    grid.write_text("scenario = [")
    assert cli.main(["sweep", str(grid)]) == 2
    assert "malformed TOML" in capsys.readouterr().err
    assert cli.main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()  # nothing ran


def test_the_example_sweep_file_is_valid():
    import scalf_casadi

    spec = load_sweep(Path(scalf_casadi.__file__).resolve().parent.parent / "examples" /
                      "grid.toml")
    assert spec.keys == ("controller.mpc.horizon", "plant.friction") and spec.size == 6


def test_a_relative_scenario_path_is_read_beside_the_sweep_file(tmp_path):
    (tmp_path / "mine.toml").write_text('name = "mine"\nduration = 2.0\n')
    grid = tmp_path / "grid.toml"
    grid.write_text('scenario = "mine.toml"\n[grid]\n"payload.mass" = [0.0]\n')
    spec = load_sweep(grid)
    assert spec.scenario == str(tmp_path / "mine.toml")


def test_flatten_metrics_uses_dotted_names_and_indices():
    m = {"fell": False, "roll_deg": {"rms": 0.1}, "velocity_mps": {"mean": [0.5, None]},
         "events": [{"kind": "load"}], "com": {"method": "wrench"}}
    assert flatten_metrics(m) == {"fell": False, "roll_deg.rms": 0.1,
                                  "velocity_mps.mean[0]": 0.5, "velocity_mps.mean[1]": None,
                                  "com.method": "wrench"}


def test_toml_values_are_inline_toml():
    import tomllib

    for v in (1, 2.5, True, "a \"b\"", [0.1, 0, -2], [{"time": 1.0, "velocity": [0, 0, 0]}]):
        assert tomllib.loads(f"v = {toml_value(v)}")["v"] == v


@pytest.mark.slow
def test_a_small_sweep_writes_rows_folders_plots_and_skips_on_rerun(tmp_path):
    # Two 2.5 s trots that differ in their payload, and one point whose config does not
    # validate (unload 0.1 s after the load: the ramp is 0.2 s): an error row, not a lost sweep.
    spec = SweepSpec(scenario="trot-in-place",
                     grid=(("payload.unload_time", (-1.0, 1.1)),
                           ("payload.mass", (0.0, 30.0))),
                     fixed=(("duration", 2.5), ("payload.load_time", 1.0)),
                     samples=3, seed=1, keep_logs=True, plots=("roll_deg.rms", "nope"))
    pts = points(spec)
    bad = [p for p in pts if dict(p.values)["payload.unload_time"] == 1.1]
    assert len(pts) == 3 and len(bad) >= 1  # seed 1 picks a bad point (asserted here)
    res = sweep(spec, tmp_path, workers=1, progress=False, log=None)
    assert res.n_simulated == 3 - len(bad) and res.n_skipped == 0
    assert res.n_ok == 3 - len(bad) and res.n_error == len(bad) and res.n_fell == 0
    with open(res.csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3
    assert list(rows[0])[:6] == [*FIXED_COLUMNS, "payload.unload_time", "payload.mass"]
    for row in rows:
        folder = tmp_path / "runs" / row["run"]
        if dict(zip(spec.keys, (float(row[k]) for k in spec.keys)))["payload.unload_time"] == 1.1:
            assert row["status"] == "error" and "payload.unload_time" in row["error"]
            assert "payload.unload_time" in (folder / "error.txt").read_text()
            continue
        assert row["status"] == "ok" and row["error"] == ""
        assert_allclose(float(row["sim_time_s"]), 2.5, atol=2e-3)
        m = json.loads((folder / "metrics.json").read_text())
        assert_allclose(float(row["roll_deg.rms"]), m["roll_deg"]["rms"], rtol=1e-12)
        assert (folder / "config.toml").is_file() and (folder / "log.npz").is_file()
    assert [p.name for p in res.plots] == ["roll_deg.rms.png"]  # "nope" is no metric
    again = sweep(spec, tmp_path, workers=1, progress=False, log=None)
    assert again.n_simulated == 0 and again.n_skipped == 3 - len(bad) and again.where is None
    assert [r["run"] for r in again.rows] == [r["run"] for r in rows]


def test_a_sweep_built_in_python_is_checked_like_a_file(tmp_path):
    spec = SweepSpec(scenario="trot-in-place", grid=(("payload.mas", (0.0,)),), source="mine")
    with pytest.raises(ConfigError, match=r"mine: \[grid\] payload.mas: no such config key"):
        sweep(spec, tmp_path, progress=False, log=None)
    assert not (tmp_path / "results.csv").exists()
