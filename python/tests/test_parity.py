"""Exact parity with ``deepbin_bench episodes``: for greedy, greedy_highest, lowest and highest,
50 episodes driven from Python through BinPickingEnv give the same discounted returns (to the
last bit), steps, terminations, removals and clearances as the C++ rollouts on the same seed and
episode ids, and every observation lies in the observation space."""

from __future__ import annotations

import csv
import subprocess

import pytest

from deepbin import policies
from deepbin.envs import BinPickingEnv

SEED = 1
EPISODES = 50
POLICIES = ["greedy", "greedy_highest", "lowest", "highest"]


@pytest.fixture(scope="module")
def bench_episodes(apps_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    env = BinPickingEnv()  # the cache file the bench should share
    cache = env.graspdb_cache
    env.close()
    subprocess.run([str(apps_dir / "deepbin_bench"), "episodes", "--episodes", str(EPISODES), "--seed", str(SEED),
                    "--threads", "2", "--graspdb-cache", cache, "--episodes-out", str(out), "--policies", *POLICIES],
                   check=True, stdout=subprocess.DEVNULL)
    rows = {}
    for name in POLICIES:
        with open(out / f"{name}.csv", newline="") as f:
            rows[name] = list(csv.DictReader(f))
    return rows


@pytest.mark.parametrize("name", POLICIES)
def test_episodes_match_bench_episodes_bit_for_bit(name, bench_episodes):
    expected = bench_episodes[name]
    assert len(expected) == EPISODES
    choose = policies.DETERMINISTIC[name]
    env = BinPickingEnv(action_set=policies.ACTION_SET[name])
    gamma = env.gamma
    for row in expected:
        episode_id = int(row["episode_id"])  # bench episodes numbers them from 1
        obs, info = env.reset(seed=SEED, options={"episode_id": episode_id})
        assert env.observation_space.contains(obs)
        total, weight, steps = 0.0, 1.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(choose(obs))
            assert env.observation_space.contains(obs)
            # The C++ accumulation (discountedReturn): total += weight * r, weight *= gamma.
            total += weight * reward
            weight *= gamma
            steps += 1
            if info["no_candidate_step"]:  # the NoCandidate step the env took in the same call
                weight *= gamma
                steps += 1
            if terminated or truncated:
                break
        where = f"{name}, episode {episode_id}"
        assert total == float(row["discounted_return"]), where  # float() of the shortest round-trip decimal
        assert steps == int(row["steps"]), where
        assert info["termination"] == row["termination"], where
        assert truncated == (row["termination"] == "step_limit"), where
        assert info["removed_total"] == int(row["removed"]), where
        assert info["fell_out_total"] == int(row["fell_out"]), where
        assert info["clearance"] == float(row["clearance"]), where
        assert info["episode_record"]["discounted_return"] == float(row["discounted_return"]), where
        # The pile's keys: in-process episodes have no simulator worker, their seed is the pile seed.
        assert int(row["seed"]) == SEED and row["worker_id"] == "", where
        assert info["episode_record"]["seed"] == SEED and info["episode_record"]["worker_id"] is None, where
    env.close()
