"""BinPickingEnv against Gymnasium's API: check_env on the default config and on the seed modes,
registration, spaces, same seed => identical observations and rewards, other seeds other
piles, episode ids as bench episodes numbers them, the legal random sample of the action space."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import deepbin
from deepbin import policies
from deepbin.envs import BinPickingEnv


@pytest.mark.parametrize("config", [None, "seed_honest", "seed_code"])
def test_check_env_passes(config):
    env = gymnasium.make(deepbin.ENV_ID, config=config, obs_mode="state+depth", render_mode="rgb_array",
                         depth_shape=(48, 64))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings too
        check_env(env.unwrapped)
    env.close()


def test_spaces_and_first_observation():
    env = BinPickingEnv()
    assert isinstance(env.action_space, gymnasium.spaces.Discrete)
    assert env.action_space.n == env.max_candidates == 10 + 10 * 2  # default: 10 items, 2 pushes each
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert obs["item_mask"].sum() == info["items_in_crate"] == info["items_at_start"] == 10
    ids = obs["item_ids"][obs["item_mask"] == 1]
    assert len(set(ids.tolist())) == 10  # unique items
    valid = np.flatnonzero(obs["action_mask"])
    assert valid.tolist() == list(range(info["num_candidates"]))  # the candidates come first
    assert np.all(obs["candidate_kinds"][valid] > 0) and np.all(obs["candidate_kinds"][len(valid):] == 0)
    slots = obs["candidate_slots"][valid]
    assert np.array_equal(obs["candidate_item_ids"][valid], obs["item_ids"][slots])
    z_col = deepbin.envs.CANDIDATE_FEATURES.index("item_z_m")
    assert np.array_equal(obs["candidates"][valid, z_col], obs["item_poses"][slots, 2])
    env.close()


def run_episode(env, seed, choose, episode_id=None):
    options = None if episode_id is None else {"episode_id": episode_id}
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards, infos = [obs], [], [info]
    while True:
        obs, reward, terminated, truncated, info = env.step(choose(obs))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            return observations, rewards, infos


def assert_same_observations(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.keys() == y.keys()
        for key in x:
            assert x[key].dtype == y[key].dtype and np.array_equal(x[key], y[key]), key


def test_same_seed_same_observations_and_rewards():
    one, two = BinPickingEnv(obs_mode="state+depth", depth_shape=(32, 32), depth_noise_m=0.002), \
        BinPickingEnv(obs_mode="state+depth", depth_shape=(32, 32), depth_noise_m=0.002)
    for seed in (5, 6):
        rng_a, rng_b = np.random.default_rng(seed), np.random.default_rng(seed)
        obs_a, rewards_a, _ = run_episode(one, seed, lambda o: policies.random(o, rng_a))
        obs_b, rewards_b, _ = run_episode(two, seed, lambda o: policies.random(o, rng_b))
        assert_same_observations(obs_a, obs_b)
        assert rewards_a == rewards_b
        assert len(rewards_a) >= 2
    # After other episodes, the same seed again: the same first observation.
    first_again, _ = one.reset(seed=5)
    rng_c = np.random.default_rng(5)
    assert_same_observations([first_again], [run_episode(two, 5, lambda o: policies.random(o, rng_c))[0][0]])
    other, _ = one.reset(seed=7)
    assert not np.array_equal(other["item_poses"], first_again["item_poses"])
    one.close()
    two.close()


def test_unseeded_resets_continue_the_episodes_of_the_seed():
    env = BinPickingEnv()
    _, info = env.reset(seed=11)
    assert (info["seed"], info["episode_id"]) == (11, 0)
    _, info = env.reset()
    assert (info["seed"], info["episode_id"]) == (11, 1)
    obs_4, info = env.reset(options={"episode_id": 4})
    assert info["episode_id"] == 4
    _, info = env.reset()
    assert info["episode_id"] == 5
    again, _ = env.reset(seed=11, options={"episode_id": 4})
    assert_same_observations([obs_4], [again])
    fresh = BinPickingEnv()
    _, info = fresh.reset()  # never seeded: a seed from np_random
    assert isinstance(info["seed"], int) and info["episode_id"] == 0
    env.close()
    fresh.close()


def test_action_space_sample_takes_legal_actions():
    env = BinPickingEnv()
    obs, _ = env.reset(seed=2)
    env.action_space.seed(0)
    for _ in range(50):
        assert obs["action_mask"][env.action_space.sample()] == 1
    explicit = np.zeros(env.max_candidates, dtype=np.int8)
    explicit[env.max_candidates - 1] = 1
    assert env.action_space.sample(mask=explicit) == env.max_candidates - 1  # a given mask wins
    assert np.array_equal(env.action_masks(), obs["action_mask"].astype(bool))
    env.close()


def test_info_and_reward_follow_the_step():
    env = BinPickingEnv()
    obs, _ = env.reset(seed=1, options={"episode_id": 2})
    action = policies.greedy(obs)
    p_col = deepbin.envs.CANDIDATE_FEATURES.index("p_grasp")
    _, reward, terminated, truncated, info = env.step(action)
    assert info["p_grasp"] == obs["candidates"][action, p_col]
    assert info["item_id"] == obs["candidate_item_ids"][action]
    assert reward == info["removed"] * 1.0 - 10.0 * info["fell_out"]
    assert info["clearance"] == info["removed_total"] / info["items_at_start"]
    assert info["termination"] in ("not_done", "crate_empty", "no_candidate", "no_removal_streak")
    assert not truncated
    env.close()
