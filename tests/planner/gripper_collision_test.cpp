// Tests of the FCL gripper check on constructed scenes: a free item, an item lying across
// the target, a wall or the floor too close, an item in the way of the closing jaws, the
// fingers coming down through the target, the sweep's geometry, neighbours a hair's breadth
// away (the early outs in front of FCL), and answers independent of the order of checks.
#include "planner/gripper_collision.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <vector>

namespace deepbin {
namespace {

using test::boxItem;
using test::centredGrasp;
using test::degrees;
using test::pileOf;
using test::poseAt;

enum Item { kCube = 0, kPlank, kNarrow, kPlate, kWide, kFlat };

Catalog sceneCatalog() {
  Catalog c;
  c.items.push_back(boxItem("cube", {0.03, 0.03, 0.03}));
  c.items.push_back(boxItem("plank", {0.12, 0.03, 0.01}));
  c.items.push_back(boxItem("narrow", {0.02, 0.03, 0.03}));
  c.items.push_back(boxItem("plate", {0.004, 0.03, 0.025}));
  c.items.push_back(boxItem("wide", {0.06, 0.03, 0.03}));
  c.items.push_back(boxItem("flat", {0.03, 0.03, 0.008}));
  return c;
}

/// The hand alone (fingers and palm, no wrist stub): the scenes below test the jaws' geometry;
/// the wrist has tests of its own (tilted_approach_test.cpp).
ParallelJawGripper handOnly() {
  ParallelJawGripper hand;
  hand.wrist_length_m = 0.0;
  return hand;
}

class GripperCheck : public ::testing::Test {
 protected:
  GripperCheck() : checker_(sceneCatalog(), handOnly(), CrateConfig{}) {}

  /// The 4-DOF form of a centred grasp on the item in slot 0 of `state`.
  PlacedGrasp graspOnSlot0(const PileState& state, const Eigen::Vector3d& axis, double width_m) {
    const auto g = toTopDownGrasp(centredGrasp(axis, width_m, 0.5), state.items[0], degrees(15));
    EXPECT_TRUE(g.has_value());
    return g.value_or(PlacedGrasp{});
  }
  GraspBlock check(const PileState& state, const Eigen::Vector3d& axis, double width_m) {
    checker_.setState(state);
    return checker_.check(0, graspOnSlot0(state, axis, width_m));
  }

  GripperCollisionChecker checker_;
};

TEST_F(GripperCheck, FreeItemOnTheFloorIsGraspable) {
  const PileState s = pileOf({poseAt(kCube, {0, 0, 0.015})});
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitY(), 0.03), GraspBlock::Free);
  EXPECT_GT(checker_.graspChecks(), 0u);
}

TEST_F(GripperCheck, ItemLyingAcrossTheTargetBlocksTheApproach) {
  const PileState across = pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kPlank, {0, 0, 0.0351})});
  EXPECT_EQ(check(across, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsOther);
  // Closing along y the open fingers (y = +-25..31 mm) come down beside the 3 cm wide plank and
  // the palm (55 mm above the fingertips' 10 mm) stays above its top (40 mm), but the jaws
  // closing to 3 cm would clamp the plank as well.
  EXPECT_EQ(check(across, Eigen::Vector3d::UnitY(), 0.03), GraspBlock::ClosingHitsOther);
  // With 22 mm fingers the palm's underside (32 mm) would come down onto the plank.
  ParallelJawGripper short_fingers;
  short_fingers.finger_length_m = 0.022;
  GripperCollisionChecker short_checker(sceneCatalog(), short_fingers, CrateConfig{});
  short_checker.setState(across);
  EXPECT_EQ(short_checker.check(0, graspOnSlot0(across, Eigen::Vector3d::UnitY(), 0.03)),
            GraspBlock::ApproachHitsOther);
  // High above the target (but below the rim), the plank still blocks the vertical approach.
  const PileState hovering = pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kPlank, {0, 0, 0.14})});
  EXPECT_EQ(check(hovering, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsOther);
  // The same plank lying beside the target leaves the grasp free.
  const PileState beside = pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kPlank, {0, 0.05, 0.005})});
  EXPECT_EQ(check(beside, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
}

TEST_F(GripperCheck, WallTooCloseBlocksTheJaws) {
  const double inner_half = CrateConfig{}.inner_size_m / 2;
  // 3 mm from the +x wall: the finger (6 mm thick, outside the 5 cm opening) cannot pass.
  const PileState near_wall = pileOf({poseAt(kCube, {inner_half - 0.015 - 0.003, 0, 0.015})});
  EXPECT_EQ(check(near_wall, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsWall);
  // Closing along the wall instead (jaws along y) fits.
  EXPECT_EQ(check(near_wall, Eigen::Vector3d::UnitY(), 0.03), GraspBlock::Free);
  // 25 mm from the wall the 70 mm palm clears it as well.
  const PileState clear = pileOf({poseAt(kCube, {inner_half - 0.015 - 0.025, 0, 0.015})});
  EXPECT_EQ(check(clear, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
}

TEST(GripperCollisionChecker, WithoutTheCrateWallsAndFloorDoNotBlock) {
  // The seed's checker knew the items only: the same grasps are free with check_crate off.
  const double inner_half = CrateConfig{}.inner_size_m / 2;
  GripperCheckConfig seed_like;
  seed_like.check_crate = false;
  GripperCollisionChecker checker(sceneCatalog(), ParallelJawGripper{}, CrateConfig{}, seed_like);
  const PileState near_wall = pileOf({poseAt(kCube, {inner_half - 0.015 - 0.003, 0, 0.015})});
  checker.setState(near_wall);
  const auto g = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.03, 0.5), near_wall.items[0], degrees(15));
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(checker.check(0, *g), GraspBlock::Free);
  const PileState flat = pileOf({poseAt(kFlat, {0, 0, 0.004})});
  checker.setState(flat);
  const auto g_flat = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.03, 0.5), flat.items[0], degrees(15));
  ASSERT_TRUE(g_flat.has_value());
  EXPECT_EQ(checker.check(0, *g_flat), GraspBlock::Free);
  // Other items still block.
  const PileState across = pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kPlank, {0, 0, 0.0351})});
  checker.setState(across);
  const auto g_across = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.03, 0.5), across.items[0], degrees(15));
  ASSERT_TRUE(g_across.has_value());
  EXPECT_EQ(checker.check(0, *g_across), GraspBlock::ApproachHitsOther);
}

TEST_F(GripperCheck, FloorBlocksFingertipsBelowIt) {
  // A grasp centre 4 mm above the floor puts the fingertips (5 mm below the centre) in it.
  const PileState flat = pileOf({poseAt(kFlat, {0, 0, 0.004})});
  EXPECT_EQ(check(flat, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsWall);
  // Raised by 2 mm (resting on something not modelled), the fingertips clear the floor.
  const PileState raised = pileOf({poseAt(kFlat, {0, 0, 0.006})});
  EXPECT_EQ(check(raised, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
}

TEST_F(GripperCheck, ItemBetweenFingerAndTargetBlocksTheClosingJaws) {
  // A 25 mm high plate at x = 14..18 mm: outside the pre-opened finger (2 cm grasp + 2 x 10 mm:
  // x >= 20 mm), below the palm (from 55 mm up), but inside the closing sweep of the +x finger
  // (x = 10..26 mm, z = 10..55 mm).
  const PileState s = pileOf({poseAt(kNarrow, {0, 0, 0.015}), poseAt(kPlate, {0.016, 0, 0.0125})});
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitX(), 0.02), GraspBlock::ClosingHitsOther);
  // Closing along y (on the 30 mm sides) the fingers and the palm (x within +-10 mm) miss it.
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitY(), 0.03), GraspBlock::Free);
  // Moved to x = 45 mm, it is beyond the open finger and below the palm.
  const PileState away = pileOf({poseAt(kNarrow, {0, 0, 0.015}), poseAt(kPlate, {0.045, 0, 0.0125})});
  EXPECT_EQ(check(away, Eigen::Vector3d::UnitX(), 0.02), GraspBlock::Free);
}

TEST(GripperCollisionChecker, PregraspOpeningIsTheWidthPlusClearanceCappedAtTheMaximum) {
  const ParallelJawGripper gripper;  // 50 mm
  GripperCheckConfig config;
  config.pregrasp_clearance_m = 0.01;
  EXPECT_NEAR(GripperCollisionChecker::pregraspOpening(gripper, config, 0.02), 0.04, 1e-15);
  EXPECT_NEAR(GripperCollisionChecker::pregraspOpening(gripper, config, 0.035), 0.05, 1e-15);  // capped
  EXPECT_NEAR(GripperCollisionChecker::pregraspOpening(gripper, config, 0.07), 0.05, 1e-15);   // too wide
  config.pregrasp_clearance_m = 1.0;  // the always-fully-open check
  EXPECT_NEAR(GripperCollisionChecker::pregraspOpening(gripper, config, 0.0), gripper.max_opening_m, 1e-15);
  config.pregrasp_clearance_m = -0.001;
  EXPECT_THROW(config.validate(), std::invalid_argument);
}

TEST(GripperCollisionChecker, PreopenedFingersPassBetweenCloseNeighbours) {
  // A 20 mm wide target with a 20 mm item on each side, 17 mm gap between them: the fingers
  // opened to 20 + 2 x 10 mm (x = 20..26 mm) pass; opened fully (x = 25..31 mm) they hit.
  const PileState s = pileOf({poseAt(kNarrow, {0, 0, 0.015}), poseAt(kNarrow, {0.037, 0, 0.015}),
                              poseAt(kNarrow, {-0.037, 0, 0.015})});
  const auto grasp = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.02, 0.5), s.items[0], degrees(15));
  ASSERT_TRUE(grasp.has_value());
  GripperCheckConfig preopened;
  preopened.pregrasp_clearance_m = 0.01;
  GripperCollisionChecker checker(sceneCatalog(), ParallelJawGripper{}, CrateConfig{}, preopened);
  checker.setState(s);
  EXPECT_EQ(checker.check(0, *grasp), GraspBlock::Free);
  GripperCheckConfig fully_open;
  fully_open.pregrasp_clearance_m = 1.0;  // (the retry adds nothing: already fully open)
  GripperCollisionChecker wide_checker(sceneCatalog(), ParallelJawGripper{}, CrateConfig{}, fully_open);
  wide_checker.setState(s);
  EXPECT_EQ(wide_checker.check(0, *grasp), GraspBlock::ApproachHitsOther);
}

TEST(GripperCollisionChecker, FullyOpenRetryWhenTheTargetIsWiderThanThePreshapedOpening) {
  // A (synthetic) 8 mm grasp on the 30 mm cube, as on a part that widens above the contacts:
  // pre-shaped to 8 + 2 x 10 = 28 mm the fingers come down through the cube (+-14 mm < 15 mm);
  // fully open (+-25 mm) they pass beside it.
  const PileState s = pileOf({poseAt(kCube, {0, 0, 0.015})});
  const auto grasp = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.008, 0.5), s.items[0], degrees(15));
  ASSERT_TRUE(grasp.has_value());
  GripperCheckConfig preshaped_only;
  preshaped_only.retry_fully_open = false;
  GripperCollisionChecker strict(sceneCatalog(), ParallelJawGripper{}, CrateConfig{}, preshaped_only);
  strict.setState(s);
  EXPECT_EQ(strict.check(0, *grasp), GraspBlock::ApproachHitsTarget);
  GripperCollisionChecker with_retry(sceneCatalog(), ParallelJawGripper{}, CrateConfig{});
  with_retry.setState(s);
  EXPECT_EQ(with_retry.check(0, *grasp), GraspBlock::Free);
}

TEST_F(GripperCheck, FingersMustComeDownBesideTheTarget) {
  const PileState s = pileOf({poseAt(kWide, {0, 0, 0.015})});
  // A (synthetic) 3 cm grasp across the 6 cm side: the open fingers at +-25 mm hit the item.
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsTarget);
  // Wider than the opening is refused before any geometry.
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitX(), 0.06), GraspBlock::TooWide);
  // Across the 3 cm side it is free.
  EXPECT_EQ(check(s, Eigen::Vector3d::UnitY(), 0.03), GraspBlock::Free);
}

TEST_F(GripperCheck, SweepStartsAboveTheRimOrThePile) {
  checker_.setState(pileOf({poseAt(kCube, {0, 0, 0.015})}));
  EXPECT_NEAR(checker_.sweepTopTipZ(), 0.15 + 0.01, 1e-9);
  checker_.setState(pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kCube, {0.04, 0.04, 0.20})}));
  EXPECT_NEAR(checker_.sweepTopTipZ(), 0.215 + 0.01, 1e-6);
}

TEST(GripperCollisionChecker, ShortApproachDistanceIgnoresItemsHighAboveTheGrasp) {
  // The cube's centred grasp: fingertips at z = 10 mm. A plank hovering at z = 135..145 mm
  // above it blocks the full sweep (from above the rim). With approach_distance_m = 0.05 the
  // fingertips start at 60 mm, so the whole gripper (45 mm fingers + 15 mm palm) stays below
  // 120 mm at the start: the plank no longer blocks. Lower (z = 85..95 mm), within reach of
  // the short sweep, it still does; lying on the cube it blocks even a zero-length approach.
  const auto plank_at = [](double z_m) { return pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kPlank, {0, 0, z_m})}); };
  const auto verdict = [](const GripperCheckConfig& config, const PileState& s) {
    // Dex-Net's check, which approach_distance_m models, has no wrist either.
    GripperCollisionChecker checker(sceneCatalog(), handOnly(), CrateConfig{}, config);
    checker.setState(s);
    const auto grasp = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitX(), 0.03, 0.5), s.items[0], degrees(15));
    EXPECT_TRUE(grasp.has_value());
    return checker.check(0, grasp.value_or(PlacedGrasp{}));
  };
  const GripperCheckConfig full_sweep;  // the default
  EXPECT_TRUE(std::isinf(full_sweep.approach_distance_m));
  GripperCheckConfig short_approach;
  short_approach.approach_distance_m = 0.05;
  EXPECT_EQ(verdict(full_sweep, plank_at(0.14)), GraspBlock::ApproachHitsOther);
  EXPECT_EQ(verdict(short_approach, plank_at(0.14)), GraspBlock::Free);
  EXPECT_EQ(verdict(short_approach, plank_at(0.09)), GraspBlock::ApproachHitsOther);
  GripperCheckConfig no_approach;
  no_approach.approach_distance_m = 0.0;  // only the gripper at the grasp pose
  EXPECT_EQ(verdict(no_approach, plank_at(0.0351)), GraspBlock::ApproachHitsOther);
  EXPECT_EQ(verdict(no_approach, plank_at(0.09)), GraspBlock::Free);
  // A distance longer than the full sweep changes nothing.
  GripperCheckConfig long_approach;
  long_approach.approach_distance_m = 1.0;
  EXPECT_EQ(verdict(long_approach, plank_at(0.14)), GraspBlock::ApproachHitsOther);
}

TEST(GripperCollisionChecker, ApproachDistanceMustBeNonNegative) {
  GripperCheckConfig config;
  config.approach_distance_m = -0.01;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config.approach_distance_m = std::nan("");
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config.approach_distance_m = 0.1;
  EXPECT_NO_THROW(config.validate());
}

TEST(GripperSweepBoxes, SpanTheVerticalSweepAndTheClosing) {
  const ParallelJawGripper gripper;
  const GripperCheckConfig config;
  PlacedGrasp g;
  g.x_m = 0.01;
  g.y_m = -0.02;
  g.theta_rad = 0.5;
  g.depth_m = 0.03;
  g.closing_width_m = 0.02;
  g.rotation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const GripperSweepBoxes b = gripperSweepBoxes(gripper, config, g, 0.16);
  const double tip_z = 0.03 - config.fingertip_below_center_m;
  const double rise = 0.16 - tip_z;
  // Fingers: from the fingertips at the grasp up to their tops at the start.
  for (int f = 0; f < 2; ++f) {
    EXPECT_NEAR(b.approach_center_m[f].z() - 0.5 * b.approach_size_m[f].z(), 0.0, 1e-12);
    EXPECT_NEAR(b.approach_size_m[f].z(), gripper.finger_length_m + rise, 1e-12);
    // Pre-opened to the 20 mm closing width + 2 x 10 mm clearance = 40 mm, not the full 50 mm.
    EXPECT_NEAR(std::abs(b.approach_center_m[f].x()), 0.5 * (0.04 + gripper.finger_thickness_m), 1e-12);
    // Closing: from the contact (10 mm) to the pre-opened finger's outer face (26 mm), finger height.
    const double lo = std::abs(b.closing_center_m[f].x()) - 0.5 * b.closing_size_m[f].x();
    const double hi = std::abs(b.closing_center_m[f].x()) + 0.5 * b.closing_size_m[f].x();
    EXPECT_NEAR(lo, 0.01, 1e-12);
    EXPECT_NEAR(hi, 0.02 + gripper.finger_thickness_m, 1e-12);
    EXPECT_NEAR(b.closing_size_m[f].z(), gripper.finger_length_m, 1e-12);
  }
  EXPECT_LT(b.approach_center_m[0].x(), 0.0);
  EXPECT_NEAR(b.approach_size_m[2].z(), gripper.palm_height_m + rise, 1e-12);
  EXPECT_NEAR(b.approach_size_m[2].x(), gripper.palm_width_m, 1e-12);
  EXPECT_TRUE(b.gripper_to_crate.translation().isApprox(Eigen::Vector3d(0.01, -0.02, tip_z)));
  EXPECT_TRUE((b.gripper_to_crate.linear() * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d(std::cos(0.5), std::sin(0.5), 0.0)));
  // The wrist stub: on the axis above the palm, swept up by the same rise.
  EXPECT_NEAR(b.wrist_radius_m, 0.5 * gripper.wrist_diameter_m, 1e-12);
  EXPECT_NEAR(b.wrist_length_m, gripper.wrist_length_m + rise, 1e-12);
  EXPECT_NEAR(b.wrist_center_m.z() - 0.5 * b.wrist_length_m, gripper.finger_length_m + gripper.palm_height_m, 1e-12);
  EXPECT_THROW(gripperSweepBoxes(gripper, config, g, tip_z - 0.001), std::invalid_argument);
}

TEST(GripperCollisionChecker, RejectsBadStates) {
  GripperCollisionChecker checker(sceneCatalog(), ParallelJawGripper{}, CrateConfig{});
  EXPECT_THROW(checker.check(0, PlacedGrasp{}), std::logic_error);  // no state yet
  EXPECT_THROW(checker.setState(pileOf({poseAt(17, {0, 0, 0})})), std::invalid_argument);
  EXPECT_THROW(checker.setState(pileOf({poseAt(0, {0, 0, std::nan("")})})), std::invalid_argument);
  checker.setState(pileOf({poseAt(0, {0, 0, 0.015})}));
  EXPECT_THROW(checker.check(1, PlacedGrasp{}), std::invalid_argument);
}

TEST_F(GripperCheck, NeighboursAHairsBreadthAwayAreDecidedByTheNarrowphase) {
  // Pre-grasp opening of a 3 cm cube: 5 cm (3 cm + 2 x 10 mm); the fingers' outer faces at
  // x = +-(25 + 6) mm. A neighbour cube beside the +x finger, `gap` from it.
  auto with_gap = [&](double gap_m) {
    return pileOf({poseAt(kCube, {0, 0, 0.015}), poseAt(kCube, {0.031 + 0.015 + gap_m, 0, 0.015})});
  };
  EXPECT_EQ(check(with_gap(1e-4), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
  EXPECT_EQ(check(with_gap(-1e-4), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsOther);
  // Within the early outs' margin (1e-5 m) the pair goes to FCL, which decides alike.
  EXPECT_EQ(check(with_gap(3e-6), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
  EXPECT_EQ(check(with_gap(-3e-6), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsOther);
  // The same against the +x wall (its inner face at x = 75 mm) and the 70 mm palm, which
  // reaches 4 mm beyond the fingers.
  const double inner_half = CrateConfig{}.inner_size_m / 2;
  auto from_wall = [&](double gap_m) { return pileOf({poseAt(kCube, {inner_half - 0.035 - gap_m, 0, 0.015})}); };
  EXPECT_EQ(check(from_wall(1e-4), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
  EXPECT_EQ(check(from_wall(-1e-4), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsWall);
  EXPECT_EQ(check(from_wall(3e-6), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
  EXPECT_EQ(check(from_wall(-3e-6), Eigen::Vector3d::UnitX(), 0.03), GraspBlock::ApproachHitsWall);
}

// The checker tests the item that blocked its previous sweep first: the answers must not
// depend on what was checked before.
TEST(GripperCollisionChecker, AnswersDoNotDependOnTheOrderOfChecks) {
  const Catalog catalog = sceneCatalog();
  const PileState pile = pileOf({poseAt(kCube, {0.02, 0.0, 0.015}), poseAt(kPlank, {0.0, 0.03, 0.005}),
                                 poseAt(kWide, {-0.03, -0.035, 0.015}), poseAt(kNarrow, {0.06, 0.05, 0.015}),
                                 poseAt(kFlat, {-0.05, 0.05, 0.034})});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), offset(-0.01, 0.01);
  std::vector<std::pair<std::size_t, PlacedGrasp>> grasps;
  for (int n = 0; n < 300; ++n) {
    const std::size_t slot = static_cast<std::size_t>(n) % pile.items.size();
    const double a = angle(rng);
    Grasp g = centredGrasp(Eigen::Vector3d(std::cos(a), std::sin(a), 0.0), 0.02 + 0.0001 * (n % 50), 0.5,
                           Eigen::Vector3d(offset(rng), offset(rng), 0.0));
    if (auto placed = toTopDownGrasp(g, pile.items[slot], degrees(15))) grasps.emplace_back(slot, *placed);
  }
  GripperCollisionChecker forward(catalog, ParallelJawGripper{}, CrateConfig{});
  forward.setState(pile);
  std::vector<GraspBlock> answers;
  for (const auto& [slot, g] : grasps) answers.push_back(forward.check(slot, g));
  GripperCollisionChecker backward(catalog, ParallelJawGripper{}, CrateConfig{});
  backward.setState(pile);
  for (std::size_t k = grasps.size(); k-- > 0;) {
    EXPECT_EQ(backward.check(grasps[k].first, grasps[k].second), answers[k]) << k;
  }
  for (std::size_t k = 0; k < grasps.size(); k += 7) {  // each alone, right after placing the pile
    GripperCollisionChecker fresh(catalog, ParallelJawGripper{}, CrateConfig{});
    fresh.setState(pile);
    EXPECT_EQ(fresh.check(grasps[k].first, grasps[k].second), answers[k]) << k;
  }
  std::set<GraspBlock> kinds(answers.begin(), answers.end());
  EXPECT_TRUE(kinds.count(GraspBlock::ApproachHitsOther));  // the scene exercises several answers
  EXPECT_TRUE(kinds.count(GraspBlock::Free));
  EXPECT_GE(kinds.size(), 3u);
}

// Issue #27: one pile state with an item at x = 1e250 m (finite) crashed FCL's AABB tree
// build. The checker refuses a position outside the crate's workspace before FCL sees it,
// and a later state is checked as usual.
TEST_F(GripperCheck, StatesOutsideTheWorkspaceAreRefusedBeforeFclSeesThem) {
  const PileState far = pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), poseAt(kFlat, {1e250, 0.0, 0.004})});
  try {
    checker_.setState(far);
    FAIL() << "a state with an item at 1e250 m accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("items[1] (id 5)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the crate's workspace"), std::string::npos) << e.what();
  }
  EXPECT_THROW(checker_.check(0, PlacedGrasp{}), std::logic_error) << "a refused state must not be half-placed";
  const PileState near = pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), poseAt(kFlat, {0.05, 0.0, 0.004})});
  EXPECT_EQ(check(near, Eigen::Vector3d::UnitX(), 0.03), GraspBlock::Free);
}

}  // namespace
}  // namespace deepbin
