"""deepbin.policies: the baseline policies of seed §3.5 on BinPickingEnv observations, making
exactly the choices of the C++ ones (src/policy/baseline_policies.cpp, oracle_policies.cpp),
so that episodes driven from Python match ``./deepbin bench episodes`` bit for bit.

Each takes an observation (and ``random`` a NumPy generator) and returns an action index. With
no candidate (an all-zero action mask) they return 0: the environment's no-candidate step.
``greedy``, ``greedy_highest`` and ``random`` need ``action_set="planner"``, ``lowest`` and
``highest`` ``action_set="oracle"`` (``ACTION_SET[name]`` says which)."""

from __future__ import annotations

import numpy as np

from deepbin.envs import CANDIDATE_FEATURES, KIND_PUSH, KIND_REMOVE

_P_GRASP = CANDIDATE_FEATURES.index("p_grasp")
_ITEM_Z = CANDIDATE_FEATURES.index("item_z_m")


def _valid(obs) -> np.ndarray:
    return np.flatnonzero(np.asarray(obs["action_mask"]))


def _best(indices, obs, key_better) -> int:
    best = int(indices[0])
    for i in indices[1:]:
        if key_better(int(i), best):
            best = int(i)
    return best


def _greedy_better(obs):
    p = obs["candidates"][:, _P_GRASP]
    item = obs["candidate_item_ids"]
    return lambda i, b: p[i] > p[b] or (p[i] == p[b] and item[i] < item[b])


def _highest_better(obs):
    z = obs["candidates"][:, _ITEM_Z]
    p = obs["candidates"][:, _P_GRASP]
    item = obs["candidate_item_ids"]
    return lambda i, b: z[i] > z[b] or (z[i] == z[b] and (p[i] > p[b] or (p[i] == p[b] and item[i] < item[b])))


def _planner_choice(obs, better_of) -> int:
    valid = _valid(obs)
    if valid.size == 0:
        return 0
    kinds = np.asarray(obs["candidate_kinds"])
    if np.any(kinds[valid] == KIND_REMOVE):
        raise ValueError("these candidates are oracle removals (action_set='oracle'): use lowest or highest")
    grasps = valid[kinds[valid] != KIND_PUSH]
    if grasps.size == 0:  # pushes only: push the highest item, its first push
        return _best(valid, obs, _highest_better(obs))
    return _best(grasps, obs, better_of(obs))


def greedy(obs) -> int:
    """The grasp of largest p_grasp (ties: smaller item id, then the earlier candidate)."""
    return _planner_choice(obs, _greedy_better)


def greedy_highest(obs) -> int:
    """The grasp of the highest item (ties: larger p_grasp, then smaller item id)."""
    return _planner_choice(obs, _highest_better)


def random(obs, rng: np.random.Generator) -> int:
    """Uniform over the candidates (grasps and pushes), one draw from ``rng``."""
    valid = _valid(obs)
    if valid.size == 0:
        return 0
    return int(valid[rng.integers(valid.size)])


def _oracle(obs, lowest: bool) -> int:
    valid = _valid(obs)
    if valid.size == 0:
        return 0
    kinds = np.asarray(obs["candidate_kinds"])
    if np.any(kinds[valid] != KIND_REMOVE):
        raise ValueError("the oracles choose among oracle removals: make the env with action_set='oracle'")
    z = obs["candidates"][:, _ITEM_Z]
    item = obs["candidate_item_ids"]
    if lowest:
        return _best(valid, obs, lambda i, b: z[i] < z[b] or (z[i] == z[b] and item[i] < item[b]))
    return _best(valid, obs, lambda i, b: z[i] > z[b] or (z[i] == z[b] and item[i] < item[b]))


def lowest(obs) -> int:
    """Remove the lowest item (smallest centre-of-mass z; ties: smaller item id)."""
    return _oracle(obs, lowest=True)


def highest(obs) -> int:
    """Remove the highest item (largest centre-of-mass z; ties: smaller item id)."""
    return _oracle(obs, lowest=False)


DETERMINISTIC = {"greedy": greedy, "greedy_highest": greedy_highest, "lowest": lowest, "highest": highest}
ACTION_SET = {"greedy": "planner", "greedy_highest": "planner", "random": "planner",
              "lowest": "oracle", "highest": "oracle"}
