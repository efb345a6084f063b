# Type stub of deepbin._core, the pybind11 module of python/src/core_module.cpp: its functions,
# constants, exceptions and the Simulator class as they are bound there (keep the two equal).
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

class ConfigError(ValueError):
    """A run config file (TOML) that cannot be read or validated."""

class CatalogError(ValueError):
    """A catalog folder or mesh that cannot be imported."""

class InvalidAction(ValueError):
    """A candidate index the current state does not have, or a step when no episode runs."""

class RenderError(RuntimeError):
    """The OSMesa renderer failed."""

CANDIDATE_FEATURES: list[str]
"""Columns of the candidate descriptor array, in order (float64)."""
ITEM_POSE_FIELDS: list[str]
"""Columns of the item pose array: x_m, y_m, z_m, qw, qx, qy, qz."""
FLOOR_RGB: list[float]
WALL_RGB: list[float]
BACKGROUND_RGB: list[float]

def set_log_level(level: str) -> None:
    """spdlog level of the C++ side: trace, debug, info, warn, err, critical, off."""

def graspdb_cache_file_name(catalog: str, config: str, default_config: str) -> str:
    """The grasp database cache file's name for a catalog folder ('': built-in) and a config file."""

def project_to_pixel(camera: dict[str, Any], width: int, height: int, point_m: Sequence[float]) -> list[float]:
    """Pixel (x right, y down from the top-left corner) of a crate-frame point in an image of the camera."""

def lit_color(rgb: Sequence[float], normal: Sequence[float]) -> list[float]:
    """The colour (0..1) render() gives a face of colour rgb with this normal."""

class Simulator:
    """A run's catalog, grasp database and one bin-picking session (deepbin.envs.BinPickingEnv wraps it)."""

    def __init__(
        self, config: str = "", catalog: str = "", items: int = 0, graspdb_cache: str = "", build_threads: int = 0
    ) -> None: ...
    def reset(self, seed: int, episode_id: int, oracle: bool = False) -> None: ...
    def place_pile(
        self,
        items: Sequence[tuple[int, Sequence[float], Sequence[float]]],
        episode_id: int = 0,
        oracle: bool = False,
    ) -> None:
        """items: (item_id, (x, y, z), (qw, qx, qy, qz)) each."""
    def step(self, index: int) -> dict[str, Any]:
        """reward, p_grasp, done, termination, action_kind, target_item_id, grasp_succeeded,
        removed_ids, fell_out_ids, target_was_stuck."""
    def observation(self, max_items: int, max_candidates: int) -> dict[str, npt.NDArray[Any]]:
        """item_ids (max_items,) int64, item_mask (max_items,) int8, item_poses (max_items x 7) float64,
        candidates (max_candidates x len(CANDIDATE_FEATURES)) float64, candidate_kinds (max_candidates,)
        int8, candidate_item_ids and candidate_slots (max_candidates,) int64, action_mask (max_candidates,)
        int8."""
    def render_rgb(self, width: int = 640, height: int = 480, view: str = "oblique") -> npt.NDArray[np.uint8]:
        """(height x width x 3) RGB."""
    def render_depth(self, width: int, height: int, camera_height_m: float = 0.5) -> npt.NDArray[np.float32]:
        """(height x width) depth in metres from the overhead camera."""
    def depth_camera(self, camera_height_m: float = 0.5) -> dict[str, Any]: ...
    def render_camera(self, view: str = "oblique") -> dict[str, Any]:
        """eye_m, target_m, up, vertical_fov_rad, near_m, far_m."""
    def run_episodes(
        self, policy: str, seed: int, first_episode: int, count: int, workers: int = 1, checkpoint: str = ""
    ) -> list[dict[str, Any]]:
        """The episode records of record() plus candidates_per_step and items_left."""
    def record(self) -> dict[str, Any]:
        """The episode so far: seed and worker_id (None when unknown), episode_id, steps,
        discounted_return, undiscounted_return, removed, fell_out, grasp_attempts, grasp_successes,
        pushes, actions, items_at_start, clearance, robot_time_s, termination, wall_s."""
    @property
    def num_candidates(self) -> int: ...
    @property
    def done(self) -> bool: ...
    @property
    def running(self) -> bool: ...
    @property
    def step_index(self) -> int: ...
    @property
    def episode_id(self) -> int: ...
    @property
    def items_at_start(self) -> int: ...
    @property
    def items_in_crate(self) -> int: ...
    @property
    def items_per_episode(self) -> int: ...
    @property
    def gamma(self) -> float: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def candidate_bound(self) -> int: ...
    @property
    def item_names(self) -> list[str]: ...
    @property
    def config_toml(self) -> str: ...
    @property
    def catalog_hash(self) -> str: ...
    @property
    def graspdb_rebuilt(self) -> bool: ...
    @property
    def graspdb_reason(self) -> str: ...
    @property
    def crate_inner_size_m(self) -> float: ...
    @property
    def crate_wall_m(self) -> float: ...
