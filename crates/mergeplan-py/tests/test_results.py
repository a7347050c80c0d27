"""mergeplan.experiment and read_results: a study from Python, its results in pandas."""

import json
import os
import shutil
import subprocess

import numpy as np
import pandas as pd
import pytest

import mergeplan

from conftest import QUICK

SMALL = dict(trials=3, strategies=["fixed0", "learned"], threads=2)
# Wall-clock columns: the only ones two runs of the same study may differ in.
TIMING = ["plan_ms_median", "plan_ms_max"]


def mergeplan_command():
    return os.environ.get("MERGEPLAN_BIN") or shutil.which("mergeplan")


def test_a_study_writes_its_directory_and_reads_back_into_dataframes(tmp_path):
    r = mergeplan.experiment(set=QUICK, out=tmp_path / "s", **SMALL)
    assert r.run["planned"] == r.run["completed"] == 6 and r.run["failed"] == []
    t = r.trials
    assert isinstance(t, pd.DataFrame) and len(t) == 6
    assert sorted(t["strategy"].unique()) == ["fixed0", "learned"]
    # rates: the summary's rows, flat, one per strategy and true c.
    rates = r.rates
    rows = r.summary["strategies"]
    assert len(rates) == len(rows) == 4
    for i, row in enumerate(rows):
        assert rates.loc[i, "hard_brake_rate"] == row["hard_brake_rate"]
        assert [rates.loc[i, "hard_brake_ci95_lo"], rates.loc[i, "hard_brake_ci95_hi"]] == row["hard_brake_ci95"]
        assert rates.loc[i, "time_to_merge_median"] == row["time_to_merge"]["median"]
        # Each rate is its trials' mean.
        sel = t[(t["strategy"] == row["name"]) & (t["c_true"] == row["c_true"])]
        assert len(sel) == row["trials"]
        assert sel["hard_brake"].astype(bool).mean() == pytest.approx(row["hard_brake_rate"])
    assert r.failed.empty
    assert "[experiment]" in r.config_toml
    # The configuration it ran reads back.
    mergeplan.Config(path=r.path / "config.toml")
    same = mergeplan.read_results(tmp_path / "s")
    pd.testing.assert_frame_equal(same.trials, t)


def test_the_same_seed_gives_the_same_trials_whatever_the_threads(tmp_path):
    a = mergeplan.experiment(set=QUICK, out=tmp_path / "a", **{**SMALL, "threads": 1}).trials
    b = mergeplan.experiment(set=QUICK, out=tmp_path / "b", **SMALL).trials
    key = ["strategy", "trial_id"]
    a, b = (x.sort_values(key).reset_index(drop=True).drop(columns=TIMING) for x in (a, b))
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.skipif(mergeplan_command() is None, reason="no `mergeplan` command (set MERGEPLAN_BIN)")
def test_it_runs_what_the_command_runs(tmp_path):
    cli = tmp_path / "cli"
    subprocess.run(
        [mergeplan_command(), "experiment", "--set", "planner.max_queries=40", "--trials", "3",
         "--strategies", "fixed0,learned", "--no-plots", "--out", str(cli)],
        check=True, capture_output=True,
    )
    py = mergeplan.experiment(set=QUICK, out=tmp_path / "py", **SMALL)
    key = ["strategy", "trial_id"]
    a, b = (x.sort_values(key).reset_index(drop=True).drop(columns=TIMING)
            for x in (mergeplan.read_results(cli).trials, py.trials))
    pd.testing.assert_frame_equal(a, b)
    assert (cli / "config.toml").read_text() == (py.path / "config.toml").read_text()
    with open(cli / "summary.json") as f:
        s = json.load(f)
    for x, y in zip(s["strategies"], py.summary["strategies"]):
        for k in ("hard_brakes", "close_approaches", "merged", "mean_return"):
            assert x[k] == y[k], k


def test_bad_input_raises_before_anything_is_written(tmp_path):
    out = tmp_path / "bad"
    with pytest.raises(ValueError, match="experiment.trials"):
        mergeplan.experiment(out=out, trials=0)
    with pytest.raises(ValueError, match="nope"):
        mergeplan.experiment(out=out, strategies=["nope"])
    with pytest.raises(ValueError, match="filter.particles"):
        mergeplan.experiment(out=out, set={"filter.particles": 0})
    assert not out.exists()
    with pytest.raises(FileNotFoundError, match="no trials.csv"):
        mergeplan.read_results(tmp_path)
    # A second run into a full directory is refused, and the results stay.
    done = mergeplan.experiment(set=QUICK, out=tmp_path / "s", **SMALL)
    before = done.trials
    with pytest.raises(ValueError):
        mergeplan.experiment(set=QUICK, out=tmp_path / "s", **SMALL)
    pd.testing.assert_frame_equal(mergeplan.read_results(tmp_path / "s").trials, before)
    again = mergeplan.experiment(set=QUICK, out=tmp_path / "s", resume=True, **SMALL)
    assert again.run["completed"] == 0 and np.array_equal(again.trials.values.shape, before.values.shape)


def test_the_example_runs_the_commands_trials(tmp_path):
    """examples/planner_episodes.py: its episodes are `mergeplan run`'s trials."""
    import pathlib
    import re
    import sys

    example = pathlib.Path(__file__).parent.parent / "examples" / "planner_episodes.py"
    done = subprocess.run(
        [sys.executable, str(example), "--episodes", "4", "--set", "planner.max_queries=40"],
        check=True, capture_output=True, text=True,
    )
    m = re.search(r"hard brake: (\d+)/4 = .*interval \[([\d.]+)%, ([\d.]+)%\]", done.stdout)
    assert m, done.stdout
    cfg = mergeplan.Config(set=QUICK)
    trials = [mergeplan.run_trial(cfg, "learned", c=1.0 if k % 2 == 0 else 0.0, seed=k) for k in range(4)]
    mean = np.mean([t["time_to_merge"] for t in trials])
    assert f"time to merge: mean {mean:.2f} s" in done.stdout, done.stdout
