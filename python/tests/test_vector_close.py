"""BinPickingEnv in gymnasium.vector.AsyncVectorEnv (one process per env: ODE's random generator
is process-global) gives each sub-environment the episode a single env gives, and an env that is
closed and garbage-collected, alone or in a vector env, leaves no process, thread, open file or
temporary file behind."""

from __future__ import annotations

import gc
import os
import shutil
import tempfile
from pathlib import Path

import gymnasium
import numpy as np

import deepbin
from deepbin import policies
from deepbin.envs import BinPickingEnv


def make_env():
    return BinPickingEnv()


def child_pids() -> set[int]:
    pids = set()
    for task in Path(f"/proc/{os.getpid()}/task").iterdir():
        text = (task / "children").read_text().split()
        pids.update(int(p) for p in text)
    return pids


def open_fds() -> set[str]:
    fds = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            fds.add(os.readlink(fd))
        except OSError:
            pass
    return fds


def threads() -> int:
    return len(list(Path(f"/proc/{os.getpid()}/task").iterdir()))


def test_async_vector_env_matches_single_envs():
    vector = gymnasium.vector.AsyncVectorEnv([make_env, make_env])
    seeds = [3, 8]
    obs, infos = vector.reset(seed=seeds)
    single = [make_env() for _ in seeds]
    expected = [env.reset(seed=seed)[0] for env, seed in zip(single, seeds)]
    for step in range(3):
        for i in range(2):
            for key in expected[i]:
                assert np.array_equal(obs[key][i], expected[i][key]), (step, i, key)
        actions = np.array([policies.greedy_highest({k: v[i] for k, v in obs.items()}) for i in range(2)])
        obs, rewards, terminated, truncated, infos = vector.step(actions)
        for i, env in enumerate(single):
            expected[i], reward, term, trunc, _ = env.step(int(actions[i]))
            assert rewards[i] == reward and terminated[i] == term and truncated[i] == trunc
        if terminated.any() or truncated.any():
            break
    workers = [p.pid for p in vector.processes]
    assert all(Path(f"/proc/{pid}").exists() for pid in workers)
    vector.close()
    for env in single:
        env.close()
    assert not any(Path(f"/proc/{pid}").exists() and pid in child_pids() for pid in workers)
    assert vector.single_action_space == gymnasium.spaces.Discrete(30)


def test_closed_env_leaves_nothing_behind(tmp_path, monkeypatch):
    # A private build folder (its grasp database cache copied in) and temporary folder, so that
    # what other tests do meanwhile does not show up here.
    BinPickingEnv().close()  # the shared cache file exists after this (built if missing)
    build = tmp_path / "build"
    (build / "graspdb").mkdir(parents=True)
    shutil.copy(deepbin.paths.graspdb_cache_path(), build / "graspdb" / "builtin.bin")
    private_tmp = tmp_path / "tmp"
    private_tmp.mkdir()
    monkeypatch.setenv("DEEPBIN_BUILD_DIR", str(build))
    monkeypatch.setenv("TMPDIR", str(private_tmp))
    monkeypatch.setattr(tempfile, "tempdir", str(private_tmp))

    def use_once():
        env = gymnasium.make(deepbin.ENV_ID, obs_mode="state+depth", render_mode="rgb_array", depth_shape=(32, 32))
        obs, _ = env.reset(seed=1)
        env.render()
        env.step(int(np.flatnonzero(obs["action_mask"])[0]))
        env.close()

    use_once()  # the first one starts what the process keeps (Mesa's screen and its threads)
    gc.collect()
    fds_before, threads_before, children_before = open_fds(), threads(), child_pids()
    for _ in range(3):
        use_once()
        gc.collect()
    assert child_pids() == children_before
    assert threads() == threads_before
    assert open_fds() == fds_before
    assert os.listdir(private_tmp) == []
    assert os.listdir(build / "graspdb") == ["builtin.bin"]
