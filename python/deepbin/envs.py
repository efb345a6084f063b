"""deepbin.envs: the Gymnasium environment ``BinPickingEnv`` (registered as
``deepbin/BinPicking-v0``) over the C++ simulator and planner, in process.

One step: the agent picks a candidate index; the simulator executes that grasp or push,
settles the pile, pays the MDP's reward (+1 per item removed, -10 per item out of the crate),
and the planner proposes the next state's candidates. Observations are fixed-size arrays
(``docs/python.md`` lists every key, shape and column)."""

from __future__ import annotations

import math
import numbers
import os
import weakref
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from deepbin import _core, paths

OBS_MODES = ("state", "depth", "state+depth")
ACTION_SETS = ("planner", "oracle")
CANDIDATE_FEATURES = tuple(_core.CANDIDATE_FEATURES)
ITEM_POSE_FIELDS = tuple(_core.ITEM_POSE_FIELDS)
# candidate_kinds values
KIND_NONE, KIND_GRASP, KIND_PUSH, KIND_REMOVE = 0, 1, 2, 3

# Bounds of the float columns: positions within a metre of the crate (items outside the crate
# leave the state), unit quaternions and directions, angles, probabilities, lengths.
_UNIT = 1.0 + 1e-6
_CANDIDATE_BOUNDS = {
    "x_m": (-1, 1), "y_m": (-1, 1), "z_m": (-1, 1), "theta_rad": (-math.pi, math.pi), "p_grasp": (0, 1),
    "tilt_rad": (0, math.pi), "opening_m": (0, 1), "push_dx": (-_UNIT, _UNIT), "push_dy": (-_UNIT, _UNIT),
    "push_length_m": (0, 1), "qw": (-_UNIT, _UNIT), "qx": (-_UNIT, _UNIT), "qy": (-_UNIT, _UNIT),
    "qz": (-_UNIT, _UNIT), "item_z_m": (-1, 1),
}
_ITEM_POSE_BOUNDS = {"x_m": (-1, 1), "y_m": (-1, 1), "z_m": (-1, 1), "qw": (-_UNIT, _UNIT), "qx": (-_UNIT, _UNIT),
                     "qy": (-_UNIT, _UNIT), "qz": (-_UNIT, _UNIT)}


def _column_box(rows: int, columns: tuple, bounds: dict) -> spaces.Box:
    low = np.array([bounds[c][0] for c in columns], dtype=np.float64)
    high = np.array([bounds[c][1] for c in columns], dtype=np.float64)
    return spaces.Box(np.tile(low, (rows, 1)), np.tile(high, (rows, 1)), dtype=np.float64)


class InvalidActionError(ValueError):
    """An action that is not an integer in range, or that the action mask forbids."""


class CandidateSpace(spaces.Discrete):
    """``Discrete(max_candidates)`` whose ``sample()`` without a mask draws among the actions
    the environment's current ``action_mask`` allows (any action when it allows none), so a
    random agent written for plain Gymnasium spaces takes legal actions."""

    def __init__(self, n: int, env: "BinPickingEnv", seed: int | None = None):
        super().__init__(n, seed=seed)
        self._env = weakref.ref(env)

    def sample(self, mask: np.ndarray | None = None, probability: np.ndarray | None = None) -> np.int64:
        env = self._env() if self._env is not None else None
        if mask is None and probability is None and env is not None and env._action_mask is not None:
            mask = env._action_mask
        return super().sample(mask=mask, probability=probability)

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_env"] = None  # pickled alone (AsyncVectorEnv): a plain Discrete
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, spaces.Discrete) and self.n == other.n and self.start == other.start

    __hash__ = spaces.Discrete.__hash__


def _positive_int(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class BinPickingEnv(gymnasium.Env):
    """Clearing a deep bin of piled items with a parallel-jaw gripper (deepbin's MDP).

    Args:
        config: a run config (TOML) path, or a shipped config's name (``"seed_honest"``,
            ``"seed_code"``, ``"default"``); None: every default.
        catalog: a folder of meshes / URDFs (see docs/catalog_import.md); None: the built-in
            catalog of 96 items.
        items: items dropped per episode (None: the config's, 10 by default).
        max_candidates: size of the action space and the candidate arrays; None: the most
            candidates a state can have under the config (items + pushes). Candidates beyond it
            are dropped (``info["candidates_dropped"]``).
        obs_mode: ``"state"`` (item ids and poses), ``"depth"`` (a depth image instead of the
            items) or ``"state+depth"``; the candidates and the action mask are always there.
        action_set: ``"planner"`` (the planner's collision-free grasps and pushes) or
            ``"oracle"`` (one unconditional removal per item: the lowest/highest bounds).
        render_mode: None or ``"rgb_array"`` (OSMesa snapshot, ``render_shape`` pixels).
        depth_shape: (height, width) of the depth image in pixels.
        depth_noise_m: standard deviation of Gaussian noise added to the depth [m] (0: none),
            drawn from a generator seeded by (seed, episode id).
        camera_height_m: height of the depth camera above the crate floor [m].
        graspdb_cache: the grasp database cache file; None: the one the C++ tools use
            (``deepbin.paths.graspdb_cache_path``), built there when missing or stale.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, config: str | None = None, catalog: str | None = None, items: int | None = None,
                 max_candidates: int | None = None, obs_mode: str = "state", action_set: str = "planner",
                 render_mode: str | None = None, depth_shape: tuple[int, int] = (128, 128),
                 depth_noise_m: float = 0.0, camera_height_m: float = 0.5,
                 render_shape: tuple[int, int] = (480, 640), graspdb_cache: str | None = None):
        self._core = None
        self._action_mask = None
        if obs_mode not in OBS_MODES:
            raise ValueError(f"obs_mode {obs_mode!r} is not one of {', '.join(OBS_MODES)}")
        if action_set not in ACTION_SETS:
            raise ValueError(f"action_set {action_set!r} is not one of {', '.join(ACTION_SETS)}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is not one of None, 'rgb_array'")
        if items is not None:
            items = _positive_int(items, "items")
        self.depth_shape = tuple(_positive_int(v, "depth_shape entries") for v in depth_shape)
        self.render_shape = tuple(_positive_int(v, "render_shape entries") for v in render_shape)
        if len(self.depth_shape) != 2 or len(self.render_shape) != 2:
            raise ValueError(f"depth_shape {depth_shape!r} and render_shape {render_shape!r} must be (height, width)")
        if not (isinstance(depth_noise_m, numbers.Real) and math.isfinite(depth_noise_m) and depth_noise_m >= 0):
            raise ValueError(f"depth_noise_m must be a finite number >= 0, got {depth_noise_m!r}")
        config_path = paths.resolve_config(config)
        if catalog is not None and not os.path.isdir(catalog):
            raise NotADirectoryError(f"catalog folder '{catalog}' does not exist or is not a folder")
        if graspdb_cache is None:
            graspdb_cache = paths.graspdb_cache_path(catalog, config_path)
            graspdb_cache.parent.mkdir(parents=True, exist_ok=True)
        self.config_path = None if config_path is None else str(config_path)
        self.catalog = catalog
        self.graspdb_cache = str(graspdb_cache)
        self._core = _core.Simulator(config=self.config_path or "", catalog=catalog or "", items=items or 0,
                                     graspdb_cache=self.graspdb_cache)
        self.obs_mode = obs_mode
        self.action_set = action_set
        self.render_mode = render_mode
        self.depth_noise_m = float(depth_noise_m)
        self.camera_height_m = float(camera_height_m)
        self.depth_camera = self._core.depth_camera(self.camera_height_m)  # checks the height
        self.max_items = self._core.items_per_episode
        bound = self._core.candidate_bound if action_set == "planner" else self.max_items
        self.max_candidates = bound if max_candidates is None else _positive_int(max_candidates, "max_candidates")
        self.item_names = list(self._core.item_names)
        self.gamma = self._core.gamma

        n_items, m = len(self.item_names), self.max_candidates
        obs = {}
        if obs_mode in ("state", "state+depth"):
            obs["item_ids"] = spaces.Box(-1, n_items - 1, (self.max_items,), np.int64)
            obs["item_mask"] = spaces.MultiBinary(self.max_items)
            obs["item_poses"] = _column_box(self.max_items, ITEM_POSE_FIELDS, _ITEM_POSE_BOUNDS)
        if obs_mode in ("depth", "state+depth"):
            far = float(self.depth_camera["far_m"])
            obs["depth"] = spaces.Box(0.0, far, self.depth_shape, np.float32)
        obs["candidates"] = _column_box(m, CANDIDATE_FEATURES, _CANDIDATE_BOUNDS)
        obs["candidate_kinds"] = spaces.Box(0, 3, (m,), np.int8)
        obs["candidate_item_ids"] = spaces.Box(-1, n_items - 1, (m,), np.int64)
        obs["candidate_slots"] = spaces.Box(-1, self.max_items - 1, (m,), np.int64)
        obs["action_mask"] = spaces.MultiBinary(m)
        self.observation_space = spaces.Dict(obs)
        self.action_space = CandidateSpace(m, self)

        self._seed = None
        self._next_episode = 0
        self._episode_over = True
        self._depth_rng = None
        self._pending_no_candidate = False
        self._empty_at_reset = False

    # ----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Starts an episode. ``seed`` (an int >= 0) starts episode 0 of that seed; without one,
        the next episode of the last seed (a seed drawn from ``np_random`` the first time).
        ``options``: ``episode_id`` (int >= 0: that episode of the seed, as ``bench episodes``'
        episode ids), ``pile`` (a list of ``(item_id, (x, y, z), (qw, qx, qy, qz))``: exactly
        that pile, no drop)."""
        self._require_open()
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0 or seed >= 2**64:
                raise ValueError(f"reset: seed must be an integer in [0, 2^64), got {seed!r}")
            seed = int(seed)
        options = dict(options or {})
        unknown = set(options) - {"episode_id", "pile"}
        if unknown:
            raise ValueError(f"reset: unknown options {sorted(unknown)} (known: episode_id, pile)")
        super().reset(seed=seed)
        if seed is not None:
            self._seed = seed
            self._next_episode = 0
        elif self._seed is None:
            self._seed = int(self.np_random.integers(0, 2**63 - 1))
            self._next_episode = 0
        episode_id = options.get("episode_id", self._next_episode)
        if isinstance(episode_id, bool) or not isinstance(episode_id, numbers.Integral) or episode_id < 0:
            raise ValueError(f"reset: options['episode_id'] must be an integer >= 0, got {episode_id!r}")
        episode_id = int(episode_id)
        oracle = self.action_set == "oracle"
        self._episode_over = True  # until the new episode has started (a reset that raises starts none)
        if "pile" in options:
            self._core.place_pile(options["pile"], episode_id, oracle)
        else:
            self._core.reset(self._seed, episode_id, oracle)
        self._next_episode = episode_id + 1
        self._episode_over = False
        self._depth_rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([self._seed, episode_id, 0xDE97])))
        # Over before it began (no item in the crate): the next step only reports the end. A
        # state with items but no candidate: the next step is the MDP's no-candidate step.
        self._empty_at_reset = self._core.done
        self._pending_no_candidate = self._core.num_candidates == 0
        obs = self._observation()
        info = self._info(None, False)
        return obs, info

    def step(self, action):
        self._require_open()
        if self._episode_over:
            raise RuntimeError("step: the episode is over (terminated or truncated); call reset() first")
        index = self._check_action(action)
        if self._empty_at_reset:
            self._episode_over = True
            self._pending_no_candidate = False
            result = {"reward": 0.0, "done": True, "termination": "crate_empty", "action_kind": "no_candidate",
                      "target_item_id": -1, "p_grasp": 0.0, "grasp_succeeded": False, "removed_ids": [],
                      "fell_out_ids": []}
            return self._observation(), 0.0, True, False, self._info(result, False)
        # A state without candidates (only at a reset: after a step it ends the episode at once)
        # takes any action as the MDP's no-candidate step.
        result = self._core.step(-1 if self._pending_no_candidate else index)
        reward = float(result["reward"])
        auto_no_candidate = False
        if not result["done"] and self._core.num_candidates == 0:
            # Nothing left to grasp or push: the MDP ends the episode here (seed §3.1).
            end = self._core.step(-1)
            reward += float(end["reward"])
            result = {**result, "done": True, "termination": end["termination"]}
            auto_no_candidate = True
        termination = result["termination"]
        truncated = termination == "step_limit"
        terminated = bool(result["done"]) and not truncated
        self._episode_over = terminated or truncated
        self._pending_no_candidate = False
        obs = self._observation()
        info = self._info(result, auto_no_candidate)
        return obs, reward, terminated, truncated, info

    def render(self):
        """The OSMesa snapshot of the current pile, uint8 (height, width, 3), oblique view; None
        without render_mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() without render_mode: pass render_mode='rgb_array'")
            return None
        self._require_open()
        height, width = self.render_shape
        return self._core.render_rgb(width, height, "oblique")

    def close(self):
        """Frees the simulator, planner and renderers (OSMesa contexts); calling it again is fine."""
        self._core = None
        self._action_mask = None
        super().close()

    # ----------------------------------------------------------------------------------
    def action_masks(self) -> np.ndarray:
        """The current action mask as bools (sb3-contrib's MaskablePPO calls this)."""
        if self._action_mask is None:
            return np.zeros(self.max_candidates, dtype=bool)
        return self._action_mask.astype(bool)

    def render_camera(self, view: str = "oblique") -> dict:
        """The camera of render() (eye_m, target_m, up, vertical_fov_rad, near_m, far_m)."""
        self._require_open()
        return self._core.render_camera(view)

    def episode_record(self) -> dict:
        """The C++ record of the episode so far (the fields of bench episodes' episodes)."""
        self._require_open()
        record = dict(self._core.record())
        record.pop("wall_s", None)
        return record

    @property
    def simulator(self):
        """The underlying deepbin._core.Simulator (C++ rollouts, config, catalog hash)."""
        self._require_open()
        return self._core

    # ----------------------------------------------------------------------------------
    def _require_open(self):
        if self._core is None:
            raise RuntimeError("BinPickingEnv is closed")

    def _check_action(self, action) -> int:
        mask = self._action_mask
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, numbers.Integral):
            raise InvalidActionError(f"action {action!r} is not an integer index into the candidates "
                                     f"(Discrete({self.max_candidates}))")
        index = int(action)
        allowed = np.flatnonzero(mask).tolist()
        if not 0 <= index < self.max_candidates:
            raise InvalidActionError(f"action {index} is outside Discrete({self.max_candidates}); the action mask "
                                     f"{mask.tolist()} allows {allowed}")
        if self._pending_no_candidate:
            return index
        if not mask[index]:
            raise InvalidActionError(f"action {index} is masked: this state has {len(allowed)} candidates, the action "
                                     f"mask {mask.tolist()} allows {allowed}")
        return index

    def _observation(self) -> dict:
        core = self._core.observation(self.max_items, self.max_candidates)
        self._action_mask = core["action_mask"].copy()
        obs = {}
        if self.obs_mode in ("state", "state+depth"):
            obs["item_ids"] = core["item_ids"]
            obs["item_mask"] = core["item_mask"]
            obs["item_poses"] = core["item_poses"]
        if self.obs_mode in ("depth", "state+depth"):
            obs["depth"] = self._depth()
        for key in ("candidates", "candidate_kinds", "candidate_item_ids", "candidate_slots", "action_mask"):
            obs[key] = core[key]
        return obs

    def _depth(self) -> np.ndarray:
        height, width = self.depth_shape
        depth = self._core.render_depth(width, height, self.camera_height_m)
        if self.depth_noise_m > 0:
            seen = depth > 0
            noisy = depth + self._depth_rng.normal(0.0, self.depth_noise_m, depth.shape).astype(np.float32)
            far = np.float32(self.depth_camera["far_m"])
            depth = np.where(seen, np.clip(noisy, np.float32(0), far), np.float32(0)).astype(np.float32)
        return depth

    def _info(self, result: dict | None, auto_no_candidate: bool) -> dict:
        record = self._core.record()
        info = {
            "seed": self._seed,
            "episode_id": int(self._core.episode_id),
            "step_index": int(self._core.step_index),
            "termination": "not_done" if result is None else result["termination"],
            "action_kind": None if result is None else result["action_kind"],
            "item_id": -1 if result is None else int(result["target_item_id"]),
            "p_grasp": 0.0 if result is None else float(result["p_grasp"]),
            "grasp_succeeded": False if result is None else bool(result["grasp_succeeded"]),
            "removed": 0 if result is None else len(result["removed_ids"]),
            "fell_out": 0 if result is None else len(result["fell_out_ids"]),
            "removed_total": int(record["removed"]),
            "fell_out_total": int(record["fell_out"]),
            "items_at_start": int(record["items_at_start"]),
            "items_in_crate": int(self._core.items_in_crate),
            "clearance": float(record["clearance"]),
            "num_candidates": int(self._core.num_candidates),
            "candidates_dropped": max(0, int(self._core.num_candidates) - self.max_candidates),
            "no_candidate_step": auto_no_candidate,
            "action_mask": self._action_mask.copy(),
        }
        if self._episode_over and result is not None:
            record = dict(record)
            record.pop("wall_s", None)
            info["episode_record"] = record
        return info

    def __del__(self):
        self._core = None
