// Tests of the ODE pile simulation on small inline scenes of boxes: settling, removal and
// extraneous accounting, termination, determinism, bad actions and physics failures.
#include "catalog/primitive_parts.hpp"
#include "sim/pile_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace deepbin {
namespace {

ItemModel boxItem(const std::string& name, const Eigen::Vector3d& size_m, double friction = 0.6) {
  ItemModel item = assembleItem(name, "box", {makeBoxPart(size_m)}, 600.0, {0.8f, 0.3f, 0.2f});
  item.friction = friction;
  return item;
}

/// slab (12 x 4 x 2 cm), cube (4 cm) and ten more boxes of assorted sizes.
Catalog boxCatalog() {
  Catalog catalog;
  catalog.items.push_back(boxItem("slab", {0.12, 0.04, 0.02}));
  catalog.items.push_back(boxItem("cube", {0.04, 0.04, 0.04}));
  for (int i = 0; i < 10; ++i) {
    catalog.items.push_back(boxItem("box_" + std::to_string(i),
                                    {0.03 + 0.006 * i, 0.025 + 0.002 * (i % 4), 0.02 + 0.003 * (i % 3)}));
  }
  return catalog;
}

ItemPose pose(int id, double x, double y, double z) {
  return ItemPose{id, Eigen::Vector3d(x, y, z), Eigen::Quaterniond::Identity()};
}

GraspAction oracleRemove(int item_id) {
  GraspAction a;
  a.kind = GraspAction::Kind::OracleRemove;
  a.item_id = item_id;
  return a;
}

TEST(PileSim, BoxDroppedIntoTheCrateComesToRestOnTheFloor) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0.01, -0.02, 0.08)});
  const SettleStats stats = sim.settle();
  EXPECT_FALSE(stats.hit_cap);
  EXPECT_FALSE(stats.exploded);
  EXPECT_LE(sim.currentMaxPenetration(), 0.002);
  ASSERT_EQ(sim.state().items.size(), 1u);
  const ItemPose& cube = sim.state().items[0];
  EXPECT_NEAR(cube.position_m.z(), 0.02, 0.0015);
  EXPECT_NEAR(cube.position_m.x(), 0.01, 0.002);
  EXPECT_NEAR(cube.position_m.y(), -0.02, 0.002);
}

TEST(PileSim, LiftingTheBottomItemTakesTheItemOnTopOutOfTheCrate) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(0, 0, 0, 0.0101), pose(1, 0.02, 0, 0.0403)});
  ASSERT_FALSE(sim.settle().hit_cap);
  const StepResult r = sim.step(oracleRemove(0));
  EXPECT_TRUE(r.grasp_succeeded);
  EXPECT_FALSE(r.target_was_stuck);
  EXPECT_EQ(r.removed_ids, std::vector<int>{0});
  EXPECT_EQ(r.fell_out_ids, std::vector<int>{1});
  EXPECT_DOUBLE_EQ(r.reward, 1.0 - 10.0);
  EXPECT_TRUE(r.done);
  EXPECT_EQ(r.termination, Termination::CrateEmpty);
  EXPECT_TRUE(sim.state().items.empty());
  EXPECT_THROW(sim.step(oracleRemove(1)), InvalidAction);
}

TEST(PileSim, LiftingTheTopItemLeavesTheItemBelowInPlace) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(0, 0, 0, 0.0101), pose(1, 0.02, 0, 0.0403)});
  ASSERT_FALSE(sim.settle().hit_cap);
  const StepResult r = sim.step(oracleRemove(1));
  EXPECT_EQ(r.removed_ids, std::vector<int>{1});
  EXPECT_TRUE(r.fell_out_ids.empty());
  EXPECT_DOUBLE_EQ(r.reward, 1.0);
  EXPECT_FALSE(r.done);
  ASSERT_EQ(sim.state().items.size(), 1u);
  EXPECT_EQ(sim.state().items[0].item_id, 0);
  EXPECT_NEAR(sim.state().items[0].position_m.z(), 0.01, 0.0015);
  EXPECT_EQ(sim.state().step_index, 1);
}

TEST(PileSim, TenFailedGraspsInARowEndTheEpisodeWithNothingMoved) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0, 0, 0.0201)});
  sim.settle();
  GraspAction never;
  never.item_id = 1;
  never.p_grasp = 0.0;
  StepResult r;
  for (int i = 0; i < 10; ++i) {
    ASSERT_FALSE(sim.done());
    r = sim.step(never);
    EXPECT_FALSE(r.grasp_succeeded);
    EXPECT_DOUBLE_EQ(r.reward, 0.0);
  }
  EXPECT_TRUE(r.done);
  EXPECT_EQ(r.termination, Termination::NoRemovalStreak);
  EXPECT_EQ(sim.state().items.size(), 1u);
}

TEST(PileSim, NoCandidateEndsTheEpisode) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0, 0, 0.0201)});
  GraspAction none;
  none.kind = GraspAction::Kind::NoCandidate;
  const StepResult r = sim.step(none);
  EXPECT_TRUE(r.done);
  EXPECT_EQ(r.termination, Termination::NoCandidate);
}

TEST(PileSim, GraspSucceedsWithItsProbability) {
  const Catalog catalog = boxCatalog();
  SimConfig config;
  config.max_actions_without_removal = 1000;
  PileSim sim(catalog, config);
  int successes = 0;
  const int trials = 400;
  for (int t = 0; t < trials; ++t) {
    sim.placeItems({pose(1, 0, 0, 0.0201)}, t);
    GraspAction a;
    a.item_id = 1;
    a.p_grasp = 0.3;
    successes += sim.step(a).grasp_succeeded ? 1 : 0;
  }
  // Binomial(400, 0.3): mean 120, sd 9.2; 5 sd either side.
  EXPECT_GT(successes, 74);
  EXPECT_LT(successes, 166);
}

TEST(PileSim, StuckItemIsDeletedInsteadOfLifted) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0, 0, 0.014)});  // 6 mm into the floor
  const StepResult r = sim.step(oracleRemove(1));
  EXPECT_TRUE(r.target_was_stuck);
  EXPECT_EQ(r.removed_ids, std::vector<int>{1});
  EXPECT_DOUBLE_EQ(r.reward, 1.0);
}

TEST(PileSim, InvalidActionsAreRejectedWithAReasonAndChangeNothing) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0, 0, 0.0201)});
  GraspAction nan_action;
  nan_action.item_id = 1;
  nan_action.x_m = std::nan("");
  try {
    sim.step(nan_action);
    FAIL() << "NaN action accepted";
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
  GraspAction absent = oracleRemove(7);
  try {
    sim.step(absent);
    FAIL() << "action on an absent item accepted";
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find("item 7"), std::string::npos) << e.what();
  }
  GraspAction bad_p;
  bad_p.item_id = 1;
  bad_p.p_grasp = 1.5;
  EXPECT_THROW(sim.step(bad_p), InvalidAction);
  EXPECT_EQ(sim.state().step_index, 0);
  EXPECT_FALSE(sim.done());
}

// Issue #27, defence in depth: what transport's validation refuses, the simulator refuses too
// (in-process callers: Python, rollouts), and a placed pile must lie in the crate's workspace.
TEST(PileSim, ActionsAndPlacedPilesOutsideTheWorkspaceAreRefused) {
  const Catalog catalog = boxCatalog();
  PileSim sim(catalog, SimConfig{});
  sim.placeItems({pose(1, 0, 0, 0.0201)});
  GraspAction push;
  push.kind = GraspAction::Kind::Push;
  push.item_id = 1;
  push.x_m = 1e250;
  push.depth_m = 0.01;
  push.push_direction = Eigen::Vector3d::UnitX();
  push.push_length_m = 0.05;
  try {
    sim.step(push);
    FAIL() << "a push from 1e250 m accepted";
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find("outside the crate's workspace"), std::string::npos) << e.what();
  }
  push.x_m = -0.06;  // the same push beside the item is executed
  EXPECT_NO_THROW(sim.step(push));
  EXPECT_EQ(sim.state().step_index, 1);

  try {
    sim.placeItems({pose(1, 0, 0, 1e250)});
    FAIL() << "an item placed at 1e250 m accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("inside the crate's workspace"), std::string::npos) << e.what();
  }
}

TEST(PileSim, ResetDropsTheItemsIntoTheCrateAndEachComesToRest) {
  const Catalog catalog = boxCatalog();
  SimConfig config;
  PileSim sim(catalog, config);
  const PileState& s = sim.reset(11, 0);
  EXPECT_EQ(s.episode_id, 0);
  EXPECT_EQ(s.step_index, 0);
  EXPECT_GE(static_cast<int>(s.items.size()), config.items_per_episode - 1);
  const double half = config.crate.inner_size_m / 2;
  for (const ItemPose& item : s.items) {
    EXPECT_LT(std::abs(item.position_m.x()), half);
    EXPECT_LT(std::abs(item.position_m.y()), half);
    EXPECT_GT(item.position_m.z(), 0.0);
    EXPECT_LT(item.position_m.z(), config.crate.inner_size_m + 0.05);
    EXPECT_NEAR(item.orientation.norm(), 1.0, 1e-9);
  }
  int capped = 0;
  for (const SettleStats& d : sim.lastResetStats().drops) {
    capped += d.hit_cap ? 1 : 0;
    EXPECT_FALSE(d.exploded);
  }
  EXPECT_LE(capped, 1);
  EXPECT_LE(sim.currentMaxPenetration(), 0.002);
  // Unique items.
  std::vector<int> ids;
  for (const ItemPose& item : s.items) ids.push_back(item.item_id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(std::adjacent_find(ids.begin(), ids.end()), ids.end());
}

std::vector<double> flatten(const PileState& s) {
  std::vector<double> out;
  for (const ItemPose& item : s.items) {
    out.push_back(item.item_id);
    for (int k = 0; k < 3; ++k) out.push_back(item.position_m[k]);
    out.insert(out.end(), {item.orientation.w(), item.orientation.x(), item.orientation.y(), item.orientation.z()});
  }
  return out;
}

std::vector<std::vector<double>> runEpisode(const Catalog& catalog, std::uint64_t seed, std::int64_t episode) {
  PileSim sim(catalog, SimConfig{});
  std::vector<std::vector<double>> trajectory{flatten(sim.reset(seed, episode))};
  while (!sim.done()) {
    // Always take the highest item: the same actions for the same states.
    const PileState& s = sim.state();
    auto top = std::max_element(s.items.begin(), s.items.end(), [](const ItemPose& a, const ItemPose& b) {
      return a.position_m.z() < b.position_m.z();
    });
    sim.step(oracleRemove(top->item_id));
    trajectory.push_back(flatten(sim.state()));
  }
  return trajectory;
}

TEST(PileSim, SameSeedAndActionsGiveBitIdenticalPileStates) {
  const Catalog catalog = boxCatalog();
  const auto a = runEpisode(catalog, 5, 2);
  const auto b = runEpisode(catalog, 5, 2);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i], b[i]) << "state " << i;
  const auto c = runEpisode(catalog, 5, 3);
  EXPECT_NE(a.front(), c.front()) << "another episode must give another pile";
}

TEST(PileSim, AnExplodingBodyEndsTheEpisodeCleanly) {
  const Catalog catalog = boxCatalog();
  SimConfig config;
  config.explosion_speed_m_s = 1.01;  // any real fall from 0.2 m exceeds this: forced explosion
  PileSim sim(catalog, config);
  sim.reset(3, 0);
  EXPECT_TRUE(sim.lastResetStats().exploded);
  EXPECT_TRUE(sim.done());
  EXPECT_THROW(sim.step(oracleRemove(0)), InvalidAction);
}

TEST(PileSim, EulerAnglesFollowPybulletsGetQuaternionFromEuler) {
  // getQuaternionFromEuler([pi/2, 0, 0]) = (x, y, z, w) = (sqrt(1/2), 0, 0, sqrt(1/2)).
  const Eigen::Quaterniond roll = eulerXyzQuaternion(M_PI / 2, 0, 0);
  EXPECT_NEAR(roll.x(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(roll.w(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(roll.y(), 0.0, 1e-12);
  EXPECT_NEAR(roll.z(), 0.0, 1e-12);
  // Roll first, then yaw (Rz Ry Rx): z -> -y (roll) -> x (yaw); x -> x -> y.
  const Eigen::Quaterniond both = eulerXyzQuaternion(M_PI / 2, 0, M_PI / 2);
  EXPECT_LT((both * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  EXPECT_LT((both * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  // Pitch alone: x -> -z.
  EXPECT_LT((eulerXyzQuaternion(0, M_PI / 2, 0) * Eigen::Vector3d::UnitX() + Eigen::Vector3d::UnitZ()).norm(), 1e-12);
}

TEST(PileSim, EulerDropOrientationsGiveAnotherDeterministicPile) {
  const Catalog catalog = boxCatalog();
  SimConfig euler;
  euler.drop_euler_angles = true;
  PileSim a(catalog, euler), b(catalog, euler), uniform(catalog, SimConfig{});
  const std::vector<double> first = flatten(a.reset(21, 4));
  EXPECT_EQ(first, flatten(b.reset(21, 4)));
  EXPECT_NE(first, flatten(uniform.reset(21, 4)));
  const double half = euler.crate.inner_size_m / 2;
  EXPECT_GE(static_cast<int>(a.state().items.size()), euler.items_per_episode - 2);
  for (const ItemPose& item : a.state().items) {
    EXPECT_LT(std::abs(item.position_m.x()), half);
    EXPECT_LT(std::abs(item.position_m.y()), half);
  }
}

TEST(PileSim, QuaternionComponentSettleTestReplacesTheAngleTest) {
  const Catalog catalog = boxCatalog();
  // A slab (12 x 4 x 2 cm) tilted 0.6 rad about x, standing on its lowest edge (centre
  // 2.0 cm up, the edge 1.95 cm below it): it tips over at once. The position test is made
  // to pass always, so only the rotation test can hold the settle beyond settle_min_s.
  ItemPose tilted = pose(0, 0.0, 0.0, 0.0200);
  tilted.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()));
  auto settle_s = [&](double angle_tolerance_rad, double component_tolerance) {
    SimConfig config;
    config.settle_position_tolerance_m = 1.0;
    config.settle_angle_tolerance_rad = angle_tolerance_rad;
    config.settle_quaternion_component_tolerance = component_tolerance;
    PileSim sim(catalog, config);
    sim.placeItems({tilted});
    return sim.settle().sim_s;
  };
  const double position_only = settle_s(3.2, 0.0);  // the angle test passes whatever the rotation
  // A near-zero angle tolerance waits for the rotation to stop (else the next line proves nothing) ...
  EXPECT_GT(settle_s(1e-9, 0.0), position_only);
  // ... and is not used once the component test is on: one that passes any rotation
  // settles as fast as no rotation test at all, a near-zero one waits again.
  EXPECT_EQ(settle_s(1e-9, 2.0), position_only);
  EXPECT_GT(settle_s(3.2, 1e-9), position_only);
  SimConfig bad;
  bad.settle_quaternion_component_tolerance = -0.1;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(SimConfig, OutOfRangeValuesAreNamed) {
  SimConfig config;
  config.step_s = -1;
  try {
    config.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("step_s"), std::string::npos) << e.what();
  }
  SimConfig tiny;
  tiny.items_per_episode = 20;
  EXPECT_THROW(PileSim(boxCatalog(), tiny), std::invalid_argument);
  // What the simulator keeps must lie in the crate's workspace, and a step's reward in the
  // range that messages carry.
  SimConfig high;
  high.gone_z_max_m = 0.61;
  EXPECT_THROW(high.validate(), std::invalid_argument);
  high.gone_z_max_m = 0.6;
  EXPECT_NO_THROW(high.validate());
  SimConfig rich;
  rich.reward_fell_out = -1e6;
  EXPECT_THROW(rich.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
