"""render() and the depth observation on constructed piles of boxes of known size: the crate's
floor, wall tops and the background are where the camera puts them, box tops read their known
heights within a millimetre, the depth noise is seeded and Gaussian; and a constructed pile with
no candidate (or no item) ends at the first step, whatever its action."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import BOXES
from deepbin import _core
from deepbin.envs import BinPickingEnv

CAMERA_HEIGHT_M = 0.5

# The boxes resting on the crate floor (centre of mass at half their height), one turned 90
# degrees about z, one standing on another: (name, x, y, z of the centre, yaw).
def pile_layout():
    a, b, c = BOXES["box_a"], BOXES["box_b"], BOXES["box_c"]
    return [("box_a", -0.035, 0.035, a[2] / 2, 0.0),
            ("box_b", 0.04, 0.03, b[2] / 2, np.pi / 2),
            ("box_c", 0.0, -0.04, c[2] / 2, 0.0)]


def pile_for(env, layout):
    ids = {name: env.item_names.index(f"boxes/{name}") for name in BOXES}  # named after the folder
    return [(ids[name], (x, y, z), (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))) for name, x, y, z, yaw in layout]


def pixel(camera, shape, point):
    height, width = shape
    px, py = _core.project_to_pixel(camera, width, height, point)
    return int(py), int(px)


@pytest.fixture(scope="module")
def box_env(box_catalog, tmp_path_factory):
    env = BinPickingEnv(catalog=str(box_catalog), items=3, obs_mode="state+depth", depth_shape=(120, 160),
                        render_mode="rgb_array", camera_height_m=CAMERA_HEIGHT_M,
                        graspdb_cache=str(tmp_path_factory.mktemp("db") / "boxes.bin"))
    yield env
    env.close()


def test_depth_of_a_constructed_pile_matches_the_box_heights(box_env):
    obs, _ = box_env.reset(seed=1, options={"pile": pile_for(box_env, pile_layout())})
    depth = obs["depth"]
    assert depth.dtype == np.float32 and depth.shape == (120, 160)
    camera = box_env.depth_camera
    for name, x, y, z, _ in pile_layout():
        top = z + BOXES[name][2] / 2
        row, col = pixel(camera, depth.shape, (x, y, top))
        assert abs(depth[row, col] - (CAMERA_HEIGHT_M - top)) < 1e-3, (name, depth[row, col], CAMERA_HEIGHT_M - top)
    # Bare floor reads the camera height; beyond the rim (image corner) nothing is seen (0).
    row, col = pixel(camera, depth.shape, (-0.04, -0.04, 0.0))
    assert abs(depth[row, col] - CAMERA_HEIGHT_M) < 1e-3
    assert depth[0, 0] == 0.0
    # A box stacked on another reads the upper one's top.
    a, b = BOXES["box_a"], BOXES["box_b"]
    stacked = [("box_b", 0.0, 0.0, b[2] / 2, 0.0), ("box_a", 0.0, 0.0, b[2] + a[2] / 2, 0.0)]
    obs, _ = box_env.reset(seed=1, options={"pile": pile_for(box_env, stacked)})
    row, col = pixel(camera, obs["depth"].shape, (0.0, 0.0, b[2] + a[2]))
    assert abs(obs["depth"][row, col] - (CAMERA_HEIGHT_M - b[2] - a[2])) < 1e-3


def test_render_shows_the_crate_where_it_must_be(box_env):
    box_env.reset(seed=1, options={"pile": pile_for(box_env, pile_layout()[:1])})  # box_a in the -x +y corner
    image = box_env.render()
    assert image.dtype == np.uint8 and image.shape == (480, 640, 3)
    camera = box_env.render_camera()

    def color_at(point):
        return image[pixel(camera, image.shape[:2], point)].astype(int)

    def expected(rgb, normal):
        return np.round(np.array(_core.lit_color(rgb, normal)) * 255).astype(int)

    floor = expected(_core.FLOOR_RGB, (0, 0, 1))
    for point in [(0.0, 0.0, 0.0), (-0.045, 0.0, 0.0), (0.02, 0.045, 0.0)]:  # bare floor, in view over the walls
        assert np.abs(color_at(point) - floor).max() <= 2, point
    wall_top = expected(_core.WALL_RGB, (0, 0, 1))
    rim = box_env.simulator.crate_inner_size_m / 2 + box_env.simulator.crate_wall_m / 2
    height = box_env.simulator.crate_inner_size_m
    for point in [(rim, 0.0, height), (0.0, -rim, height), (-rim, -0.03, height)]:
        assert np.abs(color_at(point) - wall_top).max() <= 2, point
    background = np.round(np.array(_core.BACKGROUND_RGB) * 255).astype(int)
    assert np.abs(image[0, 0].astype(int) - background).max() <= 1  # top-left corner: beyond the crate
    # The box is drawn in its own colour, not the floor's, where it stands.
    assert np.abs(color_at((-0.035, 0.035, BOXES["box_a"][2])) - floor).max() > 10


def test_depth_noise_is_seeded_and_gaussian(box_catalog, tmp_path):
    kwargs = dict(catalog=str(box_catalog), items=3, obs_mode="depth", depth_shape=(96, 96),
                  graspdb_cache=str(tmp_path / "boxes.bin"), camera_height_m=CAMERA_HEIGHT_M)
    clean, noisy, again = BinPickingEnv(**kwargs), BinPickingEnv(depth_noise_m=0.002, **kwargs), \
        BinPickingEnv(depth_noise_m=0.002, **kwargs)
    pile = pile_for(clean, pile_layout())
    d0 = clean.reset(seed=3, options={"pile": pile})[0]["depth"]
    d1 = noisy.reset(seed=3, options={"pile": pile})[0]["depth"]
    d2 = again.reset(seed=3, options={"pile": pile})[0]["depth"]
    d3 = again.reset(seed=4, options={"pile": pile})[0]["depth"]
    assert set(clean.observation_space.keys()) == {"depth", "candidates", "candidate_kinds", "candidate_item_ids",
                                                   "candidate_slots", "action_mask"}
    assert np.array_equal(d1, d2)  # same seed and episode: same noise
    assert not np.array_equal(d1, d3)
    seen = d0 > 0
    assert np.array_equal(d1 > 0, seen)  # no noise where nothing is seen
    diff = (d1 - d0)[seen].astype(np.float64)
    assert abs(diff.mean()) < 3 * 0.002 / np.sqrt(diff.size) + 1e-6
    assert 0.0018 < diff.std() < 0.0022
    for env in (clean, noisy, again):
        env.close()


def test_piles_without_candidates_and_without_items_end_at_the_first_step(box_catalog, tmp_path):
    config = tmp_path / "no_pushes.toml"
    config.write_text("[planner]\npushes = false\n")
    env = BinPickingEnv(catalog=str(box_catalog), items=3, config=str(config), graspdb_cache=str(tmp_path / "b.bin"))
    # box_a pressed into a corner of the crate: the fingers fit beside it along neither axis.
    half_x, half_y, half_z = (v / 2 for v in BOXES["box_a"])
    inner = env.simulator.crate_inner_size_m / 2
    corner = [("box_a", -(inner - half_x), -(inner - half_y), half_z, 0.0)]
    obs, info = env.reset(seed=1, options={"pile": pile_for(env, corner)})
    assert info["num_candidates"] == 0 and obs["action_mask"].sum() == 0 and obs["item_mask"].sum() == 1
    assert env.action_space.sample() == 0  # nothing legal: Gymnasium's sample gives the start
    _, reward, terminated, truncated, info = env.step(2)  # any action in range: the no-candidate step
    assert (reward, terminated, truncated, info["termination"]) == (0.0, True, False, "no_candidate")
    assert info["episode_record"]["steps"] == 1
    obs, info = env.reset(seed=1, options={"pile": []})
    assert obs["item_mask"].sum() == 0 and info["items_at_start"] == 0
    _, reward, terminated, truncated, info = env.step(0)
    assert (reward, terminated, truncated, info["termination"]) == (0.0, True, False, "crate_empty")
    assert info["clearance"] == 1.0  # as the C++ record has it for an empty crate
    env.close()
