// Tests of push actions in the ODE pile: the closed gripper, a kinematic body, moves a cube
// about the commanded distance, knocks the top of a stack off, counts towards
// max_actions_without_removal, is deterministic, malformed pushes are refused; and a plate
// driven out through the seam of a wall and the floor comes back in (the walls' backing).
#include "catalog/primitive_parts.hpp"
#include "sim/pile_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace deepbin {
namespace {

ItemModel boxItem(const std::string& name, const Eigen::Vector3d& size_m) {
  ItemModel item = assembleItem(name, "box", {makeBoxPart(size_m)}, 600.0, {0.8f, 0.3f, 0.2f});
  item.friction = 0.5;
  return item;
}

enum Item { kCube = 0, kTopCube };

Catalog cubes() {
  Catalog catalog;
  catalog.items.push_back(boxItem("cube", {0.04, 0.04, 0.04}));
  catalog.items.push_back(boxItem("top cube", {0.04, 0.04, 0.04}));
  return catalog;
}

/// The default config for a two-item catalog.
SimConfig twoItems() {
  SimConfig config;
  config.items_per_episode = 2;
  return config;
}

ItemPose pose(int id, double x, double y, double z) {
  return ItemPose{id, Eigen::Vector3d(x, y, z), Eigen::Quaterniond::Identity()};
}

/// A push of `item` with the fingertips starting at `tip` along the horizontal `direction`.
GraspAction pushOf(int item, const Eigen::Vector3d& tip, const Eigen::Vector3d& direction, double length_m) {
  GraspAction a;
  a.kind = GraspAction::Kind::Push;
  a.item_id = item;
  a.x_m = tip.x();
  a.y_m = tip.y();
  a.depth_m = tip.z();
  const Eigen::Vector3d d = direction.normalized();
  Eigen::Matrix3d r;
  r.col(0) = Eigen::Vector3d(-d.y(), d.x(), 0.0);
  r.col(1) = -d;
  r.col(2) = Eigen::Vector3d::UnitZ();
  a.gripper_orientation = Eigen::Quaterniond(r);
  a.push_direction = d;
  a.push_length_m = length_m;
  return a;
}

TEST(Push, MovesACubeAboutTheCommandedDistance) {
  const Catalog catalog = cubes();
  PileSim sim(catalog, twoItems());
  sim.placeItems({pose(kCube, -0.03, 0.0, 0.0201)});
  sim.settle();
  const Eigen::Vector3d before = sim.state().items[0].position_m;
  // The fingers' front face starts 5 mm from the cube's -x face (6 mm half finger width).
  const double start_x = before.x() - 0.02 - 0.005 - 0.006;
  const StepResult r = sim.step(pushOf(kCube, {start_x, 0.0, 0.008}, Eigen::Vector3d::UnitX(), 0.05));
  EXPECT_EQ(r.action_kind, GraspAction::Kind::Push);
  EXPECT_FALSE(r.grasp_succeeded);
  EXPECT_TRUE(r.removed_ids.empty());
  EXPECT_TRUE(r.fell_out_ids.empty());
  EXPECT_DOUBLE_EQ(r.reward, 0.0);
  EXPECT_FALSE(r.done);
  EXPECT_FALSE(r.settle.exploded);
  EXPECT_LE(r.settle.max_penetration_m, 0.002);
  ASSERT_EQ(sim.state().items.size(), 1u);
  const ItemPose after = sim.state().items[0];
  // 50 mm of gripper travel, 5 mm of it before contact: the cube moves ~45 mm (it may slide on
  // a little when the gripper stops), straight along x, still upright on the floor.
  EXPECT_NEAR(after.position_m.x() - before.x(), 0.045, 0.008);
  EXPECT_NEAR(after.position_m.y(), before.y(), 0.004);
  EXPECT_NEAR(after.position_m.z(), before.z(), 0.002);
  EXPECT_LT(after.orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.15);
  // A push into the cube's other side moves it back.
  const double back_x = after.position_m.x() + 0.02 + 0.005 + 0.006;
  sim.step(pushOf(kCube, {back_x, 0.0, 0.008}, -Eigen::Vector3d::UnitX(), 0.03));
  EXPECT_NEAR(sim.state().items[0].position_m.x() - after.position_m.x(), -0.025, 0.008);
}

TEST(CrateWalls, APlateThroughTheSeamOfWallAndFloorComesBackIn) {
  // What bench physics found after pushes: a plate's end driven out through the seam of a 2 mm
  // wall and the floor, 6 mm beyond the wall's inner face and below the floor top. A wall's
  // own slab pushes back at most half its thickness; with nothing outside the seam the end
  // stayed out (4.4 mm deep at rest). The backing behind the wall brings it back inside.
  Catalog catalog;
  catalog.items.push_back(boxItem("plate", {0.10, 0.02, 0.006}));
  SimConfig config;
  config.items_per_episode = 1;
  PileSim sim(catalog, config);
  const double wall_x = config.crate.inner_size_m / 2;
  const Eigen::Quaterniond down(Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitY()));  // the +x end lower
  const Eigen::Vector3d end(wall_x + 0.006, 0.0, -0.006);
  sim.placeItems({ItemPose{0, end - down * Eigen::Vector3d(0.05, 0.0, 0.0), down}});
  sim.settle();
  ASSERT_EQ(sim.state().items.size(), 1u);
  const ItemPose& after = sim.state().items[0];
  const Eigen::Vector3d end_after = after.position_m + after.orientation * Eigen::Vector3d(0.05, 0.0, 0.0);
  EXPECT_LT(end_after.x(), wall_x);
  EXPECT_LE(sim.currentMaxPenetration(), 0.002);
}

TEST(Push, KnocksTheTopCubeOffAStack) {
  const Catalog catalog = cubes();
  PileSim sim(catalog, twoItems());
  sim.placeItems({pose(kCube, 0.0, 0.0, 0.0201), pose(kTopCube, 0.0, 0.0, 0.0603)});
  sim.settle();
  ASSERT_EQ(sim.state().items.size(), 2u);
  ASSERT_GT(sim.state().items[1].position_m.z(), 0.055);
  // Fingertips at 45 mm: the fingers (45 mm long) sweep only the top cube (40 .. 80 mm).
  const StepResult r = sim.step(pushOf(kTopCube, {-0.031, 0.0, 0.045}, Eigen::Vector3d::UnitX(), 0.06));
  EXPECT_FALSE(r.settle.exploded);
  ASSERT_EQ(sim.state().items.size(), 2u);
  const ItemPose& bottom = sim.state().items[0];
  const ItemPose& top = sim.state().items[1];
  EXPECT_NEAR(bottom.position_m.x(), 0.0, 0.01);  // the bottom cube stays about where it was
  EXPECT_LT(top.position_m.z(), 0.045);           // the top cube fell to the floor
  EXPECT_GT(top.position_m.x(), 0.02);            // on the side it was pushed to
}

TEST(Push, CountsAsAnActionWithoutRemoval) {
  const Catalog catalog = cubes();
  SimConfig config = twoItems();
  config.max_actions_without_removal = 3;
  PileSim sim(catalog, config);
  sim.placeItems({pose(kCube, 0.0, 0.0, 0.0201)});
  sim.settle();
  GraspAction never;
  never.item_id = kCube;
  never.p_grasp = 0.0;
  EXPECT_FALSE(sim.step(never).done);  // a failed grasp
  const double x = sim.state().items[0].position_m.x();
  EXPECT_FALSE(sim.step(pushOf(kCube, {x - 0.031, 0.0, 0.008}, Eigen::Vector3d::UnitX(), 0.01)).done);
  const double x2 = sim.state().items[0].position_m.x();
  const StepResult third = sim.step(pushOf(kCube, {x2 - 0.031, 0.0, 0.008}, Eigen::Vector3d::UnitX(), 0.01));
  EXPECT_TRUE(third.done);
  EXPECT_EQ(third.termination, Termination::NoRemovalStreak);
  EXPECT_STREQ(toString(third.termination), "no_removal_streak");

  // A removal resets the count.
  PileSim sim2(catalog, config);
  sim2.placeItems({pose(kCube, -0.04, 0.0, 0.0201), pose(kTopCube, 0.04, 0.0, 0.0201)});
  sim2.settle();
  sim2.step(never);
  sim2.step(never);
  GraspAction sure;
  sure.item_id = kTopCube;
  sure.p_grasp = 1.0;
  EXPECT_TRUE(sim2.step(sure).grasp_succeeded);
  EXPECT_FALSE(sim2.step(never).done);
  EXPECT_FALSE(sim2.step(never).done);
  EXPECT_TRUE(sim2.step(never).done);
}

TEST(Push, SameEpisodeAndPushGiveBitIdenticalPiles) {
  const Catalog catalog = cubes();
  auto run = [&] {
    PileSim sim(catalog, twoItems());
    const PileState start = sim.reset(5, 3);
    const ItemPose& top = start.items[1].position_m.z() > start.items[0].position_m.z() ? start.items[1] : start.items[0];
    sim.step(pushOf(top.item_id, top.position_m - Eigen::Vector3d(0.035, 0.0, 0.0), Eigen::Vector3d(1.0, 0.3, 0.0), 0.05));
    return sim.state();
  };
  const PileState a = run(), b = run();
  ASSERT_EQ(a.items.size(), b.items.size());
  for (std::size_t i = 0; i < a.items.size(); ++i) {
    EXPECT_EQ(a.items[i].position_m, b.items[i].position_m);
    EXPECT_EQ(a.items[i].orientation.coeffs(), b.items[i].orientation.coeffs());
  }
}

TEST(Push, MalformedPushesAreRefusedAndChangeNothing) {
  const Catalog catalog = cubes();
  PileSim sim(catalog, twoItems());
  sim.placeItems({pose(kCube, 0.0, 0.0, 0.0201)});
  sim.settle();
  const PileState before = sim.state();
  GraspAction nan_direction = pushOf(kCube, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.05);
  nan_direction.push_direction.x() = std::nan("");
  GraspAction vertical = pushOf(kCube, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.05);
  vertical.push_direction = Eigen::Vector3d::UnitZ();
  GraspAction zero_length = pushOf(kCube, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.0);
  GraspAction too_long = pushOf(kCube, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.6);
  GraspAction bad_orientation = pushOf(kCube, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.05);
  bad_orientation.gripper_orientation.coeffs() *= 2.0;
  GraspAction unknown_item = pushOf(7, {-0.031, 0, 0.008}, Eigen::Vector3d::UnitX(), 0.05);
  for (const GraspAction& bad : {nan_direction, vertical, zero_length, too_long, bad_orientation, unknown_item}) {
    EXPECT_THROW(sim.step(bad), InvalidAction);
  }
  try {
    sim.step(zero_length);
  } catch (const InvalidAction& e) {
    EXPECT_NE(std::string(e.what()).find("push length"), std::string::npos) << e.what();
  }
  EXPECT_EQ(sim.state().step_index, before.step_index);
  EXPECT_EQ(sim.state().items[0].position_m, before.items[0].position_m);
}

}  // namespace
}  // namespace deepbin
