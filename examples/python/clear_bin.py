#!/usr/bin/env python3
"""Runs the greedy_highest and random baselines for N episodes through Gymnasium
(deepbin/BinPicking-v0) and prints each one's mean discounted return (gamma = 0.9) and mean
clearance (items removed / items at reset), then the same as one JSON line.

    python examples/python/clear_bin.py --episodes 20 --seed 1
"""

from __future__ import annotations

import argparse
import json

import gymnasium
import numpy as np

import deepbin  # registers deepbin/BinPicking-v0
from deepbin import policies


def run(policy: str, episodes: int, seed: int, config: str | None) -> dict:
    env = gymnasium.make(deepbin.ENV_ID, config=config)
    rng = np.random.default_rng(seed)  # the random policy's own generator
    choose = (lambda obs: policies.random(obs, rng)) if policy == "random" else policies.DETERMINISTIC[policy]
    returns, clearances = [], []
    obs, info = env.reset(seed=seed)
    for _ in range(episodes):
        total, discount = 0.0, 1.0
        while True:
            obs, reward, terminated, truncated, info = env.step(choose(obs))
            total += discount * reward
            discount *= env.unwrapped.gamma
            if terminated or truncated:
                break
        returns.append(total)
        clearances.append(info["clearance"])
        obs, info = env.reset()  # the next episode of the same seed
    env.close()
    return {"episodes": episodes, "mean_return": float(np.mean(returns)), "mean_clearance": float(np.mean(clearances))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="episodes per policy (default 20)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the piles (default 1)")
    parser.add_argument("--config", default=None, help="run config: a TOML file or seed_honest / seed_code")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    results = {}
    for policy in ("greedy_highest", "random"):
        results[policy] = run(policy, args.episodes, args.seed, args.config)
        r = results[policy]
        print(f"{policy:15s} mean return {r['mean_return']:7.3f}  mean clearance {r['mean_clearance']:.3f}"
              f"  ({r['episodes']} episodes)")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
