"""Closed-loop flights against the CLI's (same seed: the same exit times), and the solution
folder both ways: saved by Python and flown by the CLI, written by the CLI and loaded here."""

import csv
import json

import numpy as np
import pytest

import suav
from conftest import SMALL, bits, run_cli


def cli_runs(folder):
    with open(folder / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r["exit_s"]) for r in rows]), [r["cause"] for r in rows]


def test_simulate_equals_the_cli_for_the_same_seed(py_solution, cli_solution, tmp_path):
    out = tmp_path / "sim"
    run_cli("simulate", "--solution", cli_solution, "--soc0", 0.6, "--runs", 12, "--seed", 7, "--out", out)
    exit_s, causes = cli_runs(out)
    sim = suav.simulate(py_solution, 0.6, runs=12, seed=7)
    assert np.array_equal(sim.exit_s, exit_s)
    assert sim.exit_cause == causes
    doc = json.loads((out / "simulation.json").read_text())
    assert sim.mean_exit_s == doc["mean_exit_s"]
    assert list(sim.ci95_s) == doc["ci95_s"]
    assert sim.predicted_value_s == doc["predicted_value_s"]


def test_simulation_converts_to_dicts_and_arrays(py_solution):
    sim = suav.simulate(py_solution, 0.8, runs=5, seed=3)
    assert len(sim) == 5 and sim.exit_s.dtype == np.float64
    recs = sim.records()
    assert [r["run"] for r in recs] == list(range(5))
    assert [r["exit_s"] for r in recs] == sim.exit_s.tolist()
    d = sim.to_dict()
    assert d["runs"] == 5 and d["seed"] == 3 and sum(d["exit_causes"].values()) == 5
    tr = sim.trajectory
    assert set(tr) >= {"t_s", "soc", "m_fr_g", "p_fc_w", "u"}
    n = len(tr["t_s"])
    assert n > 1 and all(len(v) == n for v in tr.values())
    assert tr["u"].dtype == np.int64


def test_saved_in_python_simulated_by_the_cli(py_solution, tmp_path):
    folder = tmp_path / "py_solve"
    py_solution.save(folder)
    out = tmp_path / "sim"
    run_cli("simulate", "--solution", folder, "--soc0", 0.7, "--runs", 6, "--seed", 11, "--out", out)
    exit_s, _ = cli_runs(out)
    assert np.array_equal(exit_s, suav.simulate(py_solution, 0.7, runs=6, seed=11).exit_s)
    # The folder holds what `suav solve` writes, and the same value to the bit.
    assert np.array_equal(bits(np.load(folder / "value.npy")), bits(py_solution.value))
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["command"] == "solve" and manifest["folder_format"] == suav.SOLUTION_FOLDER_FORMAT


def test_written_by_the_cli_loaded_and_flown_in_python(cli_solution, py_solution):
    s = suav.Solution.load(cli_solution)
    assert np.array_equal(bits(s.value), bits(py_solution.value))
    assert s.report["iterations"] == py_solution.report["iterations"]
    a = suav.simulate(s, 0.6, runs=4, seed=5)
    b = suav.simulate(py_solution, 0.6, runs=4, seed=5)
    assert np.array_equal(a.exit_s, b.exit_s)


def test_save_refuses_a_folder_of_other_files(py_solution, tmp_path):
    (tmp_path / "value.npy").write_text("mine")
    with pytest.raises(ValueError, match="not written by an earlier run of suav"):
        py_solution.save(tmp_path)
    py_solution.save(tmp_path, force=True)
    assert suav.Solution.load(tmp_path).report["iterations"] == py_solution.report["iterations"]


def test_replay_flies_one_deterministic_run(py_solution):
    sim = suav.simulate(py_solution, 0.8, replay=True)
    assert len(sim) == 1 and sim.predicted_value_s is None


def test_compare_and_reproduce(small_config, py_solution):
    rows = suav.compare([py_solution], runs=3)
    assert [r["name"] for r in rows] == ["I", "II+", "III"]
    assert rows[0]["strategies"][0]["name"] == "sdcoc_delta_0_95"
    out = suav.reproduce(small_config, deltas=[0.95])
    names = [e["name"] for e in out["scenarios"]]
    assert names == ["I", "II", "II+", "III"]
    # The reproduction's solve is the solve of the same configuration.
    assert np.array_equal(bits(out["solutions"][0.95].value), bits(py_solution.value))
    # Scenario I of the reproduction is `simulate` from SOC 0.8 with the configuration's runs.
    sim = suav.simulate(py_solution, 0.8)
    assert out["scenarios"][0]["mean_exit_s"] == sim.mean_exit_s


def test_reproduce_table2_is_the_cli_solve_and_simulate_in_level_flight(small_config, tmp_path):
    out = suav.reproduce(small_config, deltas=[], table2=True)
    rows = out["table2"]
    assert [r["delta"] for r in rows] == [0.99, 0.97, 0.95, 0.93, 0.91, 1.0]
    for r in rows:
        assert r["converged"] and r["iterations"] > 0
        # SOC_0 = 0.2 as printed sits on the bound: no control flies it beyond its first second.
        assert r["mean_exit_soc0_0_2_as_printed_s"] == 1.0
        assert r["mean_exit_soc0_0_8_s"] > r["mean_exit_soc0_0_2_s"] > 1.0
    # The row of delta = 0.95 is the CLI's solve of the level-flight configuration by plain
    # value iteration (Table 2's method below delta = 1), flown from SOC_0 = 0.8 with the
    # configuration's runs and seed.
    level = small_config.copy()
    level.set("mission.gamma_zero", True)
    path = tmp_path / "level.toml"
    level.save(path)
    run_cli("solve", "--config", path, "--delta", 0.95, "--method", "fast", "--quiet", "--out", tmp_path / "sol")
    run_cli("simulate", "--solution", tmp_path / "sol", "--soc0", 0.8, "--out", tmp_path / "sim")
    doc = json.loads((tmp_path / "sim" / "simulation.json").read_text())
    row = next(r for r in rows if r["delta"] == 0.95)
    assert row["mean_exit_soc0_0_8_s"] == doc["mean_exit_s"]
    assert row["iterations"] == json.loads((tmp_path / "sol" / "solve.json").read_text())["iterations"]
