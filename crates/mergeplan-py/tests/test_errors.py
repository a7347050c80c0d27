"""Bad input is a Python exception naming what is wrong; nothing aborts the interpreter."""

import pathlib

import numpy as np
import pytest

import mergeplan
from mergeplan import MergeEnv


def test_a_value_out_of_range_names_the_field():
    with pytest.raises(ValueError, match=r"filter\.particles = 0 is out of range"):
        MergeEnv(set={"filter.particles": 0})
    with pytest.raises(ValueError, match=r"world\.max_time"):
        MergeEnv("[world]\nmax_time = -1\n")
    with pytest.raises(ValueError, match=r"^configuration with --set filter\.particles=0: filter\.particles"):
        MergeEnv(set=["filter.particles=0"])


def test_an_unknown_key_names_it_and_the_key_meant():
    with pytest.raises(ValueError, match=r"(?s)max_querys.*did you mean `max_queries`"):
        MergeEnv({"planner": {"max_querys": 5}})
    with pytest.raises(ValueError, match=r"^--set planner\.max_querys=5: "):
        MergeEnv(set={"planner.max_querys": 5})


def test_a_value_of_the_wrong_type_or_form_is_a_value_error():
    with pytest.raises(ValueError, match="max_queries"):
        MergeEnv(set={"planner.max_queries": "many"})
    with pytest.raises(ValueError, match="expected section.key=value"):
        MergeEnv(set=["planner.max_queries"])
    with pytest.raises(ValueError, match="not a configuration value"):
        MergeEnv(set={"planner.max_queries": object()})
    with pytest.raises(ValueError, match="TOML parse error"):
        MergeEnv("[planner\n")
    with pytest.raises(ValueError, match="built-in world only"):
        MergeEnv(set={"world.kind": "sumo"})


def test_a_file_is_read_as_the_commands_config(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[planner]\nmax_queries = 77\n")
    assert "max_queries = 77" in MergeEnv(pathlib.Path(p)).config.to_toml()
    p.write_text("[filter]\nparticles = 0\n")
    with pytest.raises(ValueError, match=f"^configuration {p}: filter.particles"):
        MergeEnv(p)
    with pytest.raises(OSError, match="reading configuration"):
        MergeEnv(tmp_path / "absent.toml")


def test_bad_c_seed_option_or_action_is_a_value_error():
    with pytest.raises(ValueError, match=r"c = 1.5 is out of range"):
        MergeEnv(c=1.5)
    env = MergeEnv()
    with pytest.raises(ValueError, match="c = -0.1"):
        env.reset(seed=1, options={"c": -0.1})
    with pytest.raises(ValueError, match="only option"):
        env.reset(seed=1, options={"speed": 3})
    for bad in (2**64, -1, 1.5):
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=bad)
    env.reset(seed=1)
    for bad in (5, -1, 1.5, "x"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    env = MergeEnv(continuous=True)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))


def test_a_step_before_reset_is_a_runtime_error():
    with pytest.raises(RuntimeError, match="before reset"):
        MergeEnv().step(0)


def test_a_bad_strategy_or_trial_is_a_value_error():
    cfg = mergeplan.Config()
    with pytest.raises(ValueError, match="fixed2"):
        mergeplan.run_trial(cfg, "fixed2", 0.0, 1)
    with pytest.raises(ValueError, match=r"--c = 2"):
        mergeplan.run_trial(cfg, "fixed0", 2.0, 1)
    with pytest.raises(ValueError, match="switch_rate"):
        mergeplan.Planner(cfg, "learned_switching")


def test_a_panic_is_an_exception_and_the_interpreter_goes_on():
    with pytest.raises(BaseException, match="a panic on purpose") as e:
        mergeplan._core._panic_for_test()
    assert type(e.value).__name__ == "PanicException"
    env = MergeEnv()
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
