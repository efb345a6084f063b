// Tests of tilted approaches, the wrist stub and push candidates on constructed scenes: the
// tilted poses' geometry, a cube against a wall that only a tilted approach can grasp, a
// tilted approach whose wrist (not its fingers) hits the crate, tilt 0 giving the top-down
// candidates, pushes proposed, checked and refused, the guarded descent of a push onto a
// lower neighbour, and which items the crate alone blocks.
#include "planner/candidate_planner.hpp"
#include "planner/gripper_collision.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace deepbin {
namespace {

using test::boxItem;
using test::centredGrasp;
using test::degrees;
using test::pileOf;
using test::poseAt;

enum Item { kCube = 0, kTall, kCube2 };

Catalog sceneCatalog() {
  Catalog c;
  c.items.push_back(boxItem("cube", {0.03, 0.03, 0.03}));
  c.items.push_back(boxItem("tall", {0.03, 0.03, 0.06}));
  c.items.push_back(boxItem("cube2", {0.03, 0.03, 0.03}));
  return c;
}

/// One grasp per item: through the centre along y (item frame), 3 cm wide, p 0.8.
GraspDatabase sceneDatabase() {
  GraspDatabase db;
  for (int i = 0; i < 3; ++i) {
    ItemGrasps item;
    item.grasps.push_back(centredGrasp(Eigen::Vector3d::UnitY(), 0.03, 0.8));
    db.items.push_back(item);
  }
  return db;
}

double inner_half() { return CrateConfig{}.inner_size_m / 2; }

TEST(TiltedGrasps, ApproachAxesArePerpendicularToTheJawsWithinTheCone) {
  const ItemPose pose = poseAt(kCube, {0.01, 0.02, 0.015});
  const Grasp grasp = centredGrasp(Eigen::Vector3d::UnitY(), 0.03, 0.8);
  const std::vector<PlacedGrasp> tilted = tiltedGrasps(grasp, pose, degrees(30), 2, degrees(15));
  // A horizontal axis has a top-down form: the levels 15 and 30 deg, each to both sides.
  ASSERT_EQ(tilted.size(), 4u);
  const double expected_tilts[] = {15, 15, 30, 30};
  for (std::size_t i = 0; i < tilted.size(); ++i) {
    const PlacedGrasp& g = tilted[i];
    EXPECT_NEAR(g.approach_tilt_rad, degrees(expected_tilts[i]), 1e-9);
    EXPECT_NEAR(g.rotation.col(2).z(), std::cos(degrees(expected_tilts[i])), 1e-9);
    EXPECT_NEAR(std::abs(g.rotation.col(0).dot(Eigen::Vector3d::UnitY())), 1.0, 1e-12);  // jaws along the grasp axis
    EXPECT_NEAR(g.rotation.col(0).dot(g.rotation.col(2)), 0.0, 1e-12);
    EXPECT_NEAR(g.rotation.determinant(), 1.0, 1e-12);
    EXPECT_NEAR(g.closing_width_m, 0.03, 1e-12);
    EXPECT_NEAR(g.depth_m, 0.015, 1e-12);
  }
  // The two sides lean opposite ways (about the jaw axis y: towards +x and -x).
  EXPECT_LT(tilted[0].rotation.col(2).x() * tilted[1].rotation.col(2).x(), 0.0);
  EXPECT_TRUE(tiltedGrasps(grasp, pose, 0.0, 2, degrees(15)).empty());

  // An axis 40 deg from horizontal: no top-down form; within a 45 deg cone it is grasped
  // exactly perpendicular (tilt 40) and, at the 45 deg level, to both sides of that.
  const Grasp steep = centredGrasp(Eigen::Vector3d(std::cos(degrees(40)), 0.0, std::sin(degrees(40))), 0.03, 0.8);
  EXPECT_FALSE(toTopDownGrasp(steep, pose, degrees(15)).has_value());
  const std::vector<PlacedGrasp> steep_tilted = tiltedGrasps(steep, pose, degrees(45), 1, degrees(15));
  ASSERT_EQ(steep_tilted.size(), 3u);
  EXPECT_NEAR(steep_tilted[0].approach_tilt_rad, degrees(40), 1e-9);
  EXPECT_NEAR(steep_tilted[1].approach_tilt_rad, degrees(45), 1e-9);
  EXPECT_TRUE(tiltedGrasps(steep, pose, degrees(30), 2, degrees(15)).empty());
}

class TiltedScene : public ::testing::Test {
 protected:
  GripperCollisionChecker checker_{sceneCatalog(), ParallelJawGripper{}, CrateConfig{}};
  GraspBlock topDown(const PileState& s) {
    checker_.setState(s);
    const auto g = toTopDownGrasp(centredGrasp(Eigen::Vector3d::UnitY(), 0.03, 0.8), s.items[0], degrees(15));
    EXPECT_TRUE(g.has_value());
    return checker_.check(0, g.value_or(PlacedGrasp{}));
  }
  /// The tilted poses of the centred y grasp, 30 deg: [0], [1] at 15 deg, [2], [3] at 30 deg.
  std::vector<PlacedGrasp> tilted(const PileState& s) {
    return tiltedGrasps(centredGrasp(Eigen::Vector3d::UnitY(), 0.03, 0.8), s.items[0], degrees(30), 2, degrees(15));
  }
};

TEST_F(TiltedScene, CubeAgainstAWallIsGraspableOnlyTilted) {
  // A cube 2 mm from the +x wall, jaws along the wall (y): the fingers fit, but the 40 mm
  // wrist above the palm, centred 17 mm from the wall, cannot come down inside the crate.
  const PileState s = pileOf({poseAt(kCube, {inner_half() - 0.015 - 0.002, 0, 0.015})});
  EXPECT_EQ(topDown(s), GraspBlock::WristHitsWall);
  int free_away = 0, blocked_towards = 0;
  for (const PlacedGrasp& g : tilted(s)) {
    const GraspBlock block = checker_.check(0, g);
    if (g.rotation.col(2).x() < 0.0) free_away += block == GraspBlock::Free ? 1 : 0;  // leaning away from the wall
    if (g.rotation.col(2).x() > 0.0) blocked_towards += block != GraspBlock::Free ? 1 : 0;
  }
  EXPECT_EQ(free_away, 2);        // 15 and 30 deg away from the wall are free
  EXPECT_EQ(blocked_towards, 2);  // leaning into the wall is not

  // The planner finds it only with tilted approaches.
  PlannerConfig top_down_only;
  top_down_only.max_approach_tilt_deg = 0.0;
  top_down_only.pushes = false;
  CandidatePlanner flat(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, top_down_only);
  EXPECT_TRUE(flat.plan(s, SearchMode::Heuristic).empty());
  PlannerConfig with_tilt = top_down_only;
  with_tilt.max_approach_tilt_deg = 30;
  with_tilt.approach_tilt_levels = 2;  // 15 and 30 deg
  CandidatePlanner tilting(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, with_tilt);
  const std::vector<Candidate> found = tilting.plan(s, SearchMode::Heuristic);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(approachTiltRad(found[0].action), degrees(15), 1e-9);  // the least tilted free pose
  const Eigen::Vector3d approach_up = found[0].action.gripper_orientation * Eigen::Vector3d::UnitZ();
  EXPECT_LT(approach_up.x(), 0.0);
  EXPECT_NEAR(found[0].action.opening_m, 0.03, 1e-12);
}

TEST_F(TiltedScene, TheWristNotTheFingersHitsTheCrate) {
  // The cube at x = -23 mm, approached 30 deg leaning towards +x: the approach axis passes
  // the +x rim (98 mm away horizontally, 140 mm up from the fingertips) at 15 mm, so the
  // fingers and the palm (10 mm behind the axis on that side) go over it, and the 40 mm wrist
  // (20 mm) does not.
  const PileState s = pileOf({poseAt(kCube, {-0.023, 0, 0.015})});
  EXPECT_EQ(topDown(s), GraspBlock::Free);
  const std::vector<PlacedGrasp> poses = tilted(s);
  const PlacedGrasp& towards_wall = poses[2].rotation.col(2).x() > 0.0 ? poses[2] : poses[3];
  ASSERT_NEAR(towards_wall.approach_tilt_rad, degrees(30), 1e-9);
  ASSERT_GT(towards_wall.rotation.col(2).x(), 0.0);
  EXPECT_EQ(checker_.check(0, towards_wall), GraspBlock::WristHitsWall);
  ParallelJawGripper hand_only;
  hand_only.wrist_length_m = 0.0;
  GripperCollisionChecker without_wrist(sceneCatalog(), hand_only, CrateConfig{});
  without_wrist.setState(s);
  EXPECT_EQ(without_wrist.check(0, towards_wall), GraspBlock::Free);
  // 20 mm further from the wall, the wrist clears the rim too.
  const PileState further = pileOf({poseAt(kCube, {-0.043, 0, 0.015})});
  checker_.setState(further);
  const std::vector<PlacedGrasp> further_poses = tilted(further);
  const PlacedGrasp& clear = further_poses[2].rotation.col(2).x() > 0.0 ? further_poses[2] : further_poses[3];
  EXPECT_EQ(checker_.check(0, clear), GraspBlock::Free);
}

TEST(TiltZero, GivesTheTopDownCandidatesAndPosesExactly) {
  // Three items in a row, each free top-down: with a tilt cone, wherever a top-down pose is
  // free the candidate is that top-down pose, bit for bit; with tilt 0 no tilted pose exists.
  const PileState s = pileOf({poseAt(kCube, {-0.045, 0, 0.015}), poseAt(kTall, {0.0, 0.0, 0.03}),
                              poseAt(kCube2, {0.045, 0.0, 0.015})});
  PlannerConfig flat_config;
  flat_config.max_approach_tilt_deg = 0.0;
  flat_config.pushes = false;
  PlannerConfig tilt_config = flat_config;
  tilt_config.max_approach_tilt_deg = 45;
  CandidatePlanner flat(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, flat_config);
  CandidatePlanner tilting(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, tilt_config);
  for (const ItemPose& pose : s.items) {
    const auto usable = flat.usableGrasps(pose);
    ASSERT_EQ(usable.size(), 1u);
    EXPECT_EQ(usable[0].second.approach_tilt_rad, 0.0);
    EXPECT_GT(tilting.usableGrasps(pose).size(), usable.size());
  }
  const std::vector<Candidate> a = flat.plan(s, SearchMode::Heuristic);
  const std::vector<Candidate> b = tilting.plan(s, SearchMode::Heuristic);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].action.item_id, b[i].action.item_id);
    EXPECT_EQ(a[i].action.x_m, b[i].action.x_m);
    EXPECT_EQ(a[i].action.y_m, b[i].action.y_m);
    EXPECT_EQ(a[i].action.theta_rad, b[i].action.theta_rad);
    EXPECT_EQ(a[i].action.depth_m, b[i].action.depth_m);
    EXPECT_EQ(a[i].action.gripper_orientation.coeffs(), b[i].action.gripper_orientation.coeffs());
    // Top-down: a rotation about z by theta.
    const Eigen::Quaterniond about_z(Eigen::AngleAxisd(a[i].action.theta_rad, Eigen::Vector3d::UnitZ()));
    EXPECT_NEAR(a[i].action.gripper_orientation.angularDistance(about_z), 0.0, 1e-9);
    EXPECT_EQ(approachTiltRad(a[i].action), 0.0);
  }
}

TEST(PushCandidates, ProposedFromTheWallSideAndAwayFromTheNeighbourAndChecked) {
  // A cube 40 mm from the +x wall touching another cube on its -y side.
  const ItemPose near_wall = poseAt(kCube, {0.02, 0.0, 0.015});
  const ItemPose neighbour = poseAt(kCube2, {0.02, -0.031, 0.015});
  const PileState s = pileOf({near_wall, neighbour});
  PlannerConfig config;
  config.pushes = true;
  config.push_items = 1;
  config.pushes_per_item = 2;
  CandidatePlanner planner(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, config);
  planner.checker().setState(s);
  const std::vector<PushPose> proposed = planner.proposedPushes(s, 0);
  // 8 directions (towards the centre, away from the neighbour, 6 of the 8 compass ones: two
  // repeat those), each with the jaws across and along the push.
  ASSERT_EQ(proposed.size(), 16u);
  // Towards the centre (-x), starting beside the cube's +x face: 15 mm + 5 mm gap + 6 mm half finger.
  EXPECT_TRUE(proposed[0].direction.isApprox(Eigen::Vector3d(-1, 0, 0)));
  EXPECT_FALSE(proposed[0].jaws_along_push);
  EXPECT_NEAR(proposed[0].tip_start_m.x(), 0.02 + 0.015 + 0.005 + 0.006, 1e-9);
  EXPECT_NEAR(proposed[0].tip_start_m.z(), 0.3 * 0.03, 1e-9);
  EXPECT_NEAR(proposed[0].length_m, 0.05, 1e-12);
  // The same with the jaws along the push: the 6 mm finger thickness leads.
  EXPECT_TRUE(proposed[1].jaws_along_push);
  EXPECT_NEAR(proposed[1].tip_start_m.x(), 0.02 + 0.015 + 0.005 + 0.006, 1e-9);
  EXPECT_TRUE((proposed[1].rotation() * Eigen::Vector3d::UnitX()).isApprox(proposed[1].direction));
  // Away from the neighbour (+y), from the cube's -y side, where the neighbour stands.
  EXPECT_TRUE(proposed[2].direction.isApprox(Eigen::Vector3d(0, 1, 0)));
  for (const PushPose& p : proposed) EXPECT_NEAR(p.rotation().determinant(), 1.0, 1e-12);
  // The first comes down between the cube and the wall, its wrist (20 mm behind the axis)
  // 9 mm from the wall: free; the third would come down onto the neighbour.
  EXPECT_EQ(planner.checker().checkPush(proposed[0]), GraspBlock::Free);
  EXPECT_EQ(planner.checker().checkPush(proposed[2]), GraspBlock::ApproachHitsOther);
  // A push whose path runs into the wall is refused.
  PushPose into_wall = proposed[0];
  into_wall.tip_start_m = Eigen::Vector3d(0.0, 0.03, 0.01);
  into_wall.direction = Eigen::Vector3d::UnitX();
  into_wall.length_m = 0.08;
  EXPECT_EQ(planner.checker().checkPush(into_wall), GraspBlock::PushPathHitsWall);
  into_wall.length_m = 0.02;
  EXPECT_EQ(planner.checker().checkPush(into_wall), GraspBlock::Free);

  const std::vector<Candidate> candidates = planner.plan(s, SearchMode::Heuristic);
  int pushes = 0;
  for (const Candidate& c : candidates) {
    if (c.action.kind != GraspAction::Kind::Push) continue;
    ++pushes;
    EXPECT_EQ(c.action.item_id, kCube);
    EXPECT_EQ(c.grasp_index, -1);
    EXPECT_EQ(c.action.p_grasp, 0.0);
    EXPECT_NEAR(c.action.push_direction.norm(), 1.0, 1e-12);
    EXPECT_EQ(c.action.push_direction.z(), 0.0);
  }
  EXPECT_EQ(pushes, config.pushes_per_item);  // the first two free ones
  // What a learner's replay must hold per state: one grasp per item plus the pushes.
  EXPECT_LE(static_cast<int>(candidates.size()), config.maxCandidates(2));
  EXPECT_EQ(config.maxCandidates(2), 2 + 1 * 2);
  EXPECT_EQ(PlannerConfig{}.maxCandidates(10), 10 + 10 * 2);  // the defaults: 30, more than the old 16
  // Without pushes in the config there are none.
  PlannerConfig without_pushes = config;
  without_pushes.pushes = false;
  CandidatePlanner no_push(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, without_pushes);
  for (const Candidate& c : no_push.plan(s, SearchMode::Heuristic)) EXPECT_NE(c.action.kind, GraspAction::Kind::Push);
}

TEST(PushCandidates, GuardedDescentStopsOnALowerNeighbourButNotOnAsHighAOne) {
  // The tall item (60 mm) with a 30 mm cube against its -y side: pushing it away from the cube
  // (+y) starts above the cube, where the gripper cannot come down to 0.3 of the tall item's
  // height (18 mm). The guarded descent stops on the cube's top (30 mm), below 0.6 of 60 mm.
  const ItemPose tall = poseAt(kTall, {0.0, 0.0, 0.03});
  const ItemPose cube = poseAt(kCube2, {0.0, -0.031, 0.015});
  const PileState s = pileOf({tall, cube});
  PlannerConfig config;
  config.push_items = 1;
  config.pushes_per_item = 1;
  ASSERT_DOUBLE_EQ(config.push_max_height_fraction, 0.6);
  CandidatePlanner planner(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, config);
  const std::vector<PushPose> proposed = planner.proposedPushes(s, 0);
  ASSERT_FALSE(proposed.empty());
  ASSERT_TRUE(proposed[0].direction.isApprox(Eigen::Vector3d::UnitY()));  // the crate centre gives none
  planner.checker().setState(s);
  EXPECT_EQ(planner.checker().checkPush(proposed[0]), GraspBlock::ApproachHitsOther);
  auto only_push = [&](CandidatePlanner& p) {
    std::vector<Candidate> pushes;
    for (const Candidate& c : p.plan(s, SearchMode::Heuristic)) {
      if (c.action.kind == GraspAction::Kind::Push) pushes.push_back(c);
    }
    return pushes;
  };
  const std::vector<Candidate> guarded = only_push(planner);
  ASSERT_EQ(guarded.size(), 1u);
  EXPECT_EQ(guarded[0].action.item_id, kTall);
  EXPECT_TRUE(guarded[0].action.push_direction.isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(guarded[0].action.y_m, proposed[0].tip_start_m.y(), 1e-12);
  EXPECT_GT(guarded[0].action.depth_m, 0.030);                                  // above the cube
  EXPECT_LE(guarded[0].action.depth_m, 0.030 + config.push_descent_clearance_m);  // within the resolution
  // Pushing from there is free; a millimetre lower the fingertips would be in the cube.
  PushPose lower = proposed[0];
  lower.tip_start_m.z() = 0.029;
  EXPECT_EQ(planner.checker().checkPush(lower), GraspBlock::ApproachHitsOther);
  // Without the guarded descent (max fraction = fixed fraction) the first push is another direction.
  PlannerConfig fixed = config;
  fixed.push_max_height_fraction = fixed.push_height_fraction;
  CandidatePlanner fixed_planner(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, fixed);
  const std::vector<Candidate> fixed_pushes = only_push(fixed_planner);
  ASSERT_EQ(fixed_pushes.size(), 1u);
  EXPECT_FALSE(fixed_pushes[0].action.push_direction.isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(fixed_pushes[0].action.depth_m, 0.3 * 0.06, 1e-9);
  // A neighbour as high as the item: the descent would stop above 0.6 of it; no push from there.
  const PileState cubes = pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), cube});
  for (const Candidate& c : planner.plan(cubes, SearchMode::Heuristic)) {
    if (c.action.kind != GraspAction::Kind::Push || c.action.item_id != kCube) continue;
    EXPECT_FALSE(c.action.push_direction.isApprox(Eigen::Vector3d::UnitY()));
    EXPECT_NEAR(c.action.depth_m, 0.3 * 0.03, 1e-9);
  }
  PlannerConfig bad;
  bad.push_max_height_fraction = 0.2;  // below push_height_fraction
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(GraspableAlone, TheCrateAloneBlocksACubeInItsCornerButNotOneHemmedInByItems) {
  PlannerConfig config;
  config.pushes = false;
  CandidatePlanner planner(sceneCatalog(), sceneDatabase(), ParallelJawGripper{}, CrateConfig{}, config);
  // A cube hemmed in on both jaw sides (its grasp is along y) by two cubes: no grasp in the
  // pile, but alone in the crate it is graspable.
  const ItemPose middle = poseAt(kCube, {0.0, 0.0, 0.015});
  const PileState hemmed = pileOf({middle, poseAt(kCube2, {0.0, 0.031, 0.015}), poseAt(kCube2, {0.0, -0.031, 0.015})});
  for (const Candidate& c : planner.plan(hemmed, SearchMode::Exhaustive)) EXPECT_NE(c.action.item_id, kCube);
  EXPECT_TRUE(planner.graspableAlone(middle));
  // In the corner, flat against the +x and +y walls: no finger fits between it and the wall.
  const ItemPose cornered = poseAt(kCube, {inner_half() - 0.0151, inner_half() - 0.0151, 0.015});
  EXPECT_FALSE(planner.graspableAlone(cornered));
  // 30 mm from each wall it is graspable again.
  EXPECT_TRUE(planner.graspableAlone(poseAt(kCube, {inner_half() - 0.045, inner_half() - 0.045, 0.015})));
}

TEST(PushCandidates, BadPushesAndConfigsAreRefused) {
  GripperCollisionChecker checker(sceneCatalog(), ParallelJawGripper{}, CrateConfig{});
  checker.setState(pileOf({poseAt(kCube, {0, 0, 0.015})}));
  PushPose bad;
  bad.direction = Eigen::Vector3d(std::nan(""), 0, 0);
  EXPECT_THROW(checker.checkPush(bad), std::invalid_argument);
  bad.direction = Eigen::Vector3d(0, 0, 1);
  EXPECT_THROW(checker.checkPush(bad), std::invalid_argument);
  bad.direction = Eigen::Vector3d::UnitX();
  bad.length_m = 0.0;
  EXPECT_THROW(checker.checkPush(bad), std::invalid_argument);
  PlannerConfig config;
  config.max_approach_tilt_deg = 90;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config = PlannerConfig{};
  config.push_length_m = 0.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config = PlannerConfig{};
  config.approach_tilt_levels = 0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
