#!/usr/bin/env python3
"""``./deepbin bench python``: the Python environment's speed, printed as one JSON object.

- ``python_vs_cpp``: env steps per second driving BinPickingEnv from Python against the C++
  rollouts (EpisodeRunner, as ``bench episodes``) of the same episodes in the same process,
  for greedy_highest (planner candidates) and highest (oracle removals, the cheapest steps);
  the ratio's target is >= 0.8. The returns are compared too (they must be equal).
- ``vector``: sub-env steps per second of gymnasium.vector.AsyncVectorEnv with 2 (and 4) envs,
  one process each, against one env in this process doing the same episodes; the 2-env
  speed-up's target is >= 1.6 on two free cores. Beside it: the CPU seconds of every process,
  the load average (a machine shared while it runs gives less), and the most that lockstep
  stepping allows with this env's step times on two free cores (``lockstep_bound_2_envs``,
  ``lockstep_bound_4_envs_2_cores``), and what two env processes running on their own get from
  this machine (``independent_2_processes_speedup``: its ceiling for any vector env).
- ``depth``: milliseconds per depth image (OSMesa) by size, and steps per second with
  obs_mode "state+depth" against "state" on the same episodes.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import time

import gymnasium
import numpy as np

import deepbin
from deepbin import policies
from deepbin.envs import BinPickingEnv


def python_episodes(env, policy: str, seed: int, episode_ids) -> tuple[int, list[float], float]:
    """Steps (counted as the C++ records count them), discounted returns and wall time."""
    choose = policies.DETERMINISTIC[policy]
    steps, returns = 0, []
    start = time.perf_counter()
    for episode_id in episode_ids:
        obs, _ = env.reset(seed=seed, options={"episode_id": episode_id})
        total, weight = 0.0, 1.0
        while True:
            obs, reward, terminated, truncated, info = env.step(choose(obs))
            total += weight * reward
            weight *= env.gamma
            steps += 2 if info["no_candidate_step"] else 1
            if terminated or truncated:
                break
        returns.append(total)
    return steps, returns, time.perf_counter() - start


def cpp_episodes(env, policy: str, seed: int, episode_ids) -> tuple[int, list[float], float]:
    start = time.perf_counter()
    records = env.simulator.run_episodes(policy, seed, episode_ids[0], len(episode_ids), 1)
    wall = time.perf_counter() - start
    return sum(r["steps"] for r in records), [r["discounted_return"] for r in records], wall


def bench_python_vs_cpp(policy: str, episodes: int, seed: int) -> dict:
    env = BinPickingEnv(action_set=policies.ACTION_SET[policy])
    ids = list(range(1, episodes + 1))
    # Alternate the two, twice, and keep each one's faster round (the machine is shared).
    best = {"python": None, "cpp": None}
    returns = {}
    for _ in range(2):
        for kind, run in (("cpp", cpp_episodes), ("python", python_episodes)):
            steps, rets, wall = run(env, policy, seed, ids)
            returns[kind] = rets
            if best[kind] is None or wall < best[kind][1]:
                best[kind] = (steps, wall)
    env.close()
    py_rate = best["python"][0] / best["python"][1]
    cpp_rate = best["cpp"][0] / best["cpp"][1]
    return {"policy": policy, "episodes": episodes, "steps": best["cpp"][0],
            "python_steps_per_s": py_rate, "cpp_steps_per_s": cpp_rate, "ratio": py_rate / cpp_rate,
            "same_steps": best["python"][0] == best["cpp"][0], "same_returns": returns["python"] == returns["cpp"]}


def make_env():
    return BinPickingEnv()


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process so far (/proc/PID/stat)."""
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def vector_run(num_envs: int, vector_steps: int, seed: int, streams: int) -> dict:
    """``vector_steps`` calls per sub-env stream i (seed + i, i < streams) in Gymnasium's
    next-step autoreset way (the call after an episode's end resets it), in one AsyncVectorEnv
    of ``streams`` envs, or (num_envs = 1) all streams one after the other in one env in this
    process: the same work either way. Returns the steps taken (resets not counted), the wall
    time, the CPU seconds of this process and of each worker, and (one env) each step's wall time."""
    if num_envs == 1:
        env = make_env()
        start, cpu0, steps, step_s = time.perf_counter(), time.process_time(), 0, []
        for i in range(streams):
            obs, _ = env.reset(seed=seed + i)
            resetting = False
            for _ in range(vector_steps):
                if resetting:
                    obs, _ = env.reset()
                    resetting = False
                    continue
                t0 = time.perf_counter()
                obs, _, terminated, truncated, _ = env.step(policies.greedy_highest(obs))
                step_s.append(time.perf_counter() - t0)
                steps += 1
                resetting = terminated or truncated
        out = {"steps": steps, "wall_s": time.perf_counter() - start, "main_cpu_s": time.process_time() - cpu0,
               "worker_cpu_s": [], "step_s": step_s}
        env.close()
        return out
    assert num_envs == streams
    vector = gymnasium.vector.AsyncVectorEnv([make_env] * num_envs)
    obs, _ = vector.reset(seed=[seed + i for i in range(num_envs)])
    workers = [p.pid for p in vector.processes]
    resetting = np.zeros(num_envs, dtype=bool)
    start, cpu0, steps = time.perf_counter(), time.process_time(), 0
    workers_cpu0 = [process_cpu_s(pid) for pid in workers]
    for _ in range(vector_steps):
        actions = np.array([policies.greedy_highest({k: v[i] for k, v in obs.items()}) for i in range(num_envs)])
        obs, _, terminated, truncated, _ = vector.step(actions)
        steps += int((~resetting).sum())  # a resetting sub-env took no action
        resetting = terminated | truncated
    out = {"steps": steps, "wall_s": time.perf_counter() - start, "main_cpu_s": time.process_time() - cpu0,
           "worker_cpu_s": [process_cpu_s(pid) - c0 for pid, c0 in zip(workers, workers_cpu0)]}
    vector.close()
    return out


def lockstep_bound(step_s: list[float]) -> float:
    """The speed-up 2 envs stepped in lockstep (each vector step waits for the slower one) can
    reach on 2 free cores with no overhead at all: 2 mean(t) / E[max(t, t')] over pairs of this
    env's step times (failed grasps take ~2 ms, lifts and pushes ~10-15 ms)."""
    t = np.sort(np.asarray(step_s))
    n = t.size
    expected_max = float(np.sum(t * (2 * np.arange(1, n + 1) - 1)) / n**2)  # over all ordered pairs
    return 2.0 * float(t.mean()) / expected_max


def lockstep_bound_on_cores(step_s: list[float], envs: int, cores: int, draws: int = 20000) -> float:
    """The same for ``envs`` envs on ``cores`` cores: a vector step takes at least
    max(longest step, sum of the steps / cores); sampled from this env's step times with an
    owned, seeded generator."""
    t = np.asarray(step_s)
    rng = np.random.default_rng(12345)
    batches = t[rng.integers(0, t.size, size=(draws, envs))]
    makespan = np.maximum(batches.max(axis=1), batches.sum(axis=1) / cores)
    return envs * float(t.mean()) / float(makespan.mean())


def _independent_worker(seed: int, episodes: int) -> None:
    env = make_env()
    for episode_id in range(1, episodes + 1):
        obs, _ = env.reset(seed=seed, options={"episode_id": episode_id})
        while True:
            obs, _, terminated, truncated, _ = env.step(policies.greedy_highest(obs))
            if terminated or truncated:
                break
    env.close()


def independent_processes_speedup(seed: int, episodes: int) -> float:
    """The machine's own ceiling for two envs: two processes each running the same episodes on
    their own (no lockstep, no pipes), against one: 2 x wall(one) / wall(two)."""
    context = multiprocessing.get_context("fork")

    def wall(count: int) -> float:
        processes = [context.Process(target=_independent_worker, args=(seed, episodes)) for _ in range(count)]
        start = time.perf_counter()
        for p in processes:
            p.start()
        for p in processes:
            p.join()
            if p.exitcode != 0:
                raise RuntimeError(f"benchmark worker exited with {p.exitcode}")
        return time.perf_counter() - start

    return 2.0 * wall(1) / wall(2)


def bench_vector(vector_steps: int, seed: int) -> dict:
    out = {"calls_per_env": vector_steps, "cores": os.cpu_count()}
    for n in (2, 4):
        one = vector_run(1, vector_steps, seed, n)
        many = vector_run(n, vector_steps, seed, n)
        rate_one, rate_many = one["steps"] / one["wall_s"], many["steps"] / many["wall_s"]
        out[f"async_{n}_envs"] = {
            "steps": one["steps"], "same_steps": one["steps"] == many["steps"],
            "one_env_steps_per_s": rate_one, "async_steps_per_s": rate_many, "speedup": rate_many / rate_one,
            "one_env_cpu_s": one["main_cpu_s"], "async_main_cpu_s": many["main_cpu_s"],
            "async_worker_cpu_s": many["worker_cpu_s"]}
        if n == 2:
            out["lockstep_bound_2_envs"] = lockstep_bound(one["step_s"])
        else:
            out[f"lockstep_bound_{n}_envs_2_cores"] = lockstep_bound_on_cores(one["step_s"], n, 2)
    out["independent_2_processes_speedup"] = independent_processes_speedup(seed, 6)
    out["load_average_1min"] = os.getloadavg()[0]
    return out


def bench_depth(depth_steps: int, episodes: int, seed: int) -> dict:
    env = BinPickingEnv()
    env.reset(seed=seed, options={"episode_id": 1})
    sizes = {}
    for height, width in [(64, 64), (128, 128), (224, 224), (480, 640)]:
        env.simulator.render_depth(width, height, 0.5)  # the context for this size
        start = time.perf_counter()
        for _ in range(depth_steps):
            env.simulator.render_depth(width, height, 0.5)
        sizes[f"{height}x{width}"] = 1000.0 * (time.perf_counter() - start) / depth_steps
    env.close()
    # The same episodes with and without the depth image, interleaved episode by episode so
    # that a change of load on a shared machine hits both alike.
    envs = {mode: BinPickingEnv(obs_mode=mode, depth_shape=(128, 128)) for mode in ("state", "state+depth")}
    totals = {mode: [0, 0.0] for mode in envs}
    for episode_id in range(1, episodes + 1):
        for mode, env in envs.items():
            steps, _, wall = python_episodes(env, "greedy_highest", seed, [episode_id])
            totals[mode][0] += steps
            totals[mode][1] += wall
    rates = {mode: steps / wall for mode, (steps, wall) in totals.items()}
    for env in envs.values():
        env.close()
    return {"ms_per_depth_image": sizes, "state_steps_per_s": rates["state"],
            "state_depth_128_steps_per_s": rates["state+depth"],
            "depth_slowdown": rates["state"] / rates["state+depth"]}


def main() -> None:
    parser = argparse.ArgumentParser(description="deepbin's Python environment benchmarks (one JSON object)")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per measurement (default 20)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the piles (default 1)")
    parser.add_argument("--vector-steps", type=int, default=150, help="calls per sub-env in the vector bench (150)")
    parser.add_argument("--depth-steps", type=int, default=200, help="timed depth images per size (200)")
    args = parser.parse_args()
    for name in ("episodes", "vector_steps", "depth_steps"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    out = {"benchmark": "python", "seed": args.seed, "deepbin_version": deepbin.__version__,
           "gymnasium_version": gymnasium.__version__,
           "python_vs_cpp": [bench_python_vs_cpp(p, args.episodes, args.seed) for p in ("greedy_highest", "highest")],
           "vector": bench_vector(args.vector_steps, args.seed),
           "depth": bench_depth(args.depth_steps, max(2, args.episodes // 2), args.seed)}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
