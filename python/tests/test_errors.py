"""Bad input raises a clear Python exception, never a crash: masked and out-of-range actions
(naming the action and the mask), steps outside an episode, bad config paths and contents,
missing or empty catalogs, bad constructor options and reset options."""

from __future__ import annotations

import numpy as np
import pytest

import deepbin
from deepbin.envs import BinPickingEnv, InvalidActionError


@pytest.fixture(scope="module")
def env():
    e = BinPickingEnv()
    yield e
    e.close()


def test_masked_action_names_the_action_and_the_mask(env):
    obs, _ = env.reset(seed=4)
    masked = int(np.flatnonzero(obs["action_mask"] == 0)[0])
    with pytest.raises(InvalidActionError) as error:
        env.step(masked)
    text = str(error.value)
    assert f"action {masked} is masked" in text
    assert str(obs["action_mask"].tolist()) in text
    assert str(np.flatnonzero(obs["action_mask"]).tolist()) in text  # what it allows
    # Nothing happened: the episode goes on from the same state.
    _, _, _, _, info = env.step(int(np.flatnonzero(obs["action_mask"])[0]))
    assert info["step_index"] >= 1


@pytest.mark.parametrize("action", [-1, 30, 1000])
def test_out_of_range_action_names_the_action_and_the_mask(env, action):
    obs, _ = env.reset(seed=4)
    with pytest.raises(InvalidActionError, match=rf"action {action} is outside Discrete\(30\).*action mask \[") as error:
        env.step(action)
    assert str(obs["action_mask"].tolist()) in str(error.value)


@pytest.mark.parametrize("action", [1.5, "0", None, True, np.array([0, 1])])
def test_non_integer_action_is_refused(env, action):
    env.reset(seed=4)
    with pytest.raises(InvalidActionError, match="is not an integer index"):
        env.step(action)


def test_numpy_integers_are_actions(env):
    obs, _ = env.reset(seed=4)
    first = np.flatnonzero(obs["action_mask"])[0]
    env.step(np.int64(first))
    obs, _ = env.reset(seed=4)
    env.step(np.array(first))  # a 0-d array, as vector envs hand out


def test_steps_outside_an_episode_are_refused():
    env = BinPickingEnv(action_set="oracle")
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)  # before any reset
    env.reset(seed=1)
    while True:
        _, _, terminated, truncated, _ = env.step(0)
        if terminated or truncated:
            break
    with pytest.raises(RuntimeError, match="episode is over"):
        env.step(0)
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=1)
    env.close()  # again: fine


def test_bad_config_path_is_a_clear_exception(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError, match=str(missing)):
        BinPickingEnv(config=str(missing))
    with pytest.raises(FileNotFoundError, match="seed_cod"):
        BinPickingEnv(config="seed_cod")


def test_bad_config_content_names_file_line_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sim]\nitems_per_episode = 10\nno_such_key = 3\n")
    with pytest.raises(deepbin.ConfigError, match=r"bad\.toml:3:.*no_such_key") as error:
        BinPickingEnv(config=str(bad))
    assert isinstance(error.value, ValueError)
    syntax = tmp_path / "syntax.toml"
    syntax.write_text("[sim\n")
    with pytest.raises(deepbin.ConfigError, match="syntax.toml"):
        BinPickingEnv(config=str(syntax))


def test_missing_and_empty_catalogs_are_clear_exceptions(tmp_path):
    with pytest.raises(NotADirectoryError, match="no_such_folder"):
        BinPickingEnv(catalog=str(tmp_path / "no_such_folder"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(deepbin.CatalogError, match="holds no mesh file"):
        BinPickingEnv(catalog=str(empty), graspdb_cache=str(tmp_path / "db.bin"))
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "broken.obj").write_text("this is not a mesh\n")
    with pytest.raises(ValueError):  # no usable item: every object rejected
        BinPickingEnv(catalog=str(junk), graspdb_cache=str(tmp_path / "db2.bin"))


def test_too_few_items_in_the_catalog(tmp_path, box_catalog):
    with pytest.raises(ValueError, match="3 usable items, fewer than the 10 items per episode"):
        BinPickingEnv(catalog=str(box_catalog), graspdb_cache=str(tmp_path / "db.bin"))


@pytest.mark.parametrize("kwargs, match", [
    ({"obs_mode": "rgb"}, "obs_mode 'rgb'"),
    ({"action_set": "lowest"}, "action_set 'lowest'"),
    ({"render_mode": "human"}, "render_mode 'human'"),
    ({"items": 0}, "items must be a positive integer"),
    ({"max_candidates": -3}, "max_candidates must be a positive integer"),
    ({"depth_shape": (0, 10)}, "depth_shape entries"),
    ({"depth_noise_m": -0.1}, "depth_noise_m"),
    ({"camera_height_m": 0.1}, "height 0.1 m"),
])
def test_bad_constructor_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BinPickingEnv(**kwargs)


def test_bad_reset_options(env):
    env.reset(seed=1)
    with pytest.raises(ValueError, match="not in the catalog"):
        env.reset(seed=1, options={"pile": [(10_000, (0, 0, 0.02), (1, 0, 0, 0))]})
    with pytest.raises(RuntimeError, match="call reset"):  # the failed reset started no episode
        env.step(0)
    with pytest.raises(ValueError, match="unknown options"):
        env.reset(seed=1, options={"episode": 3})
    with pytest.raises(ValueError, match="episode_id"):
        env.reset(seed=1, options={"episode_id": -2})
    with pytest.raises(ValueError, match="seed must be an integer"):
        env.reset(seed=-5)
    with pytest.raises(ValueError, match="not in the catalog"):
        env.reset(seed=1, options={"pile": [(10_000, (0, 0, 0.02), (1, 0, 0, 0))]})
    with pytest.raises(ValueError, match="norm"):
        env.reset(seed=1, options={"pile": [(0, (0, 0, 0.02), (2, 0, 0, 0))]})
    with pytest.raises(ValueError, match="expected \\(item_id"):
        env.reset(seed=1, options={"pile": [(0, (0, 0, 0.02))]})
    obs, _ = env.reset(seed=1)  # still usable
    assert obs["item_mask"].sum() > 0


def test_policies_refuse_the_other_action_set(env):
    from deepbin import policies
    obs, _ = env.reset(seed=4)  # planner candidates
    with pytest.raises(ValueError, match="action_set='oracle'"):
        policies.lowest(obs)
    oracle = BinPickingEnv(action_set="oracle")
    obs, _ = oracle.reset(seed=4)
    with pytest.raises(ValueError, match="oracle removals"):
        policies.greedy(obs)
    # No candidate at all: the no-candidate step's index.
    empty = {key: np.zeros_like(value) for key, value in obs.items()}
    assert policies.greedy(empty) == policies.highest(empty) == policies.random(empty, np.random.default_rng(0)) == 0
    oracle.close()
