// Tests of the seed_code check mode (the seed's own checker, a bug reproduced on purpose) on
// box scenes whose outcome can be worked out by hand. Default gripper: fully open fingers
// 6 mm thick at x = +-(25 .. 31) mm, 12 mm wide, 45 mm long; palm 70 x 20 x 15 mm above them.
// A grasp along the item's x axis has Dex-Net's approach axis (0, -1, 0): the gripper comes
// from +y, so at back-off d its fingers span y in [d - 5 mm, d + 40 mm] and its palm
// [d + 40, d + 55] mm of the target's frame, z within +-6 mm (fingers) and +-10 mm (palm).
#include "planner/candidate_planner.hpp"
#include "planner/seed_code_check.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

namespace deepbin {
namespace {

using test::boxItem;
using test::centredGrasp;
using test::degrees;
using test::pileOf;
using test::poseAt;

constexpr int kCube = 0;  // 3 x 3 x 3 cm
constexpr int kSlab = 1;  // 6 x 6 x 2 cm
constexpr int kBar = 2;   // 6 x 3 x 2 cm (x, y, z)

Catalog seedCatalog() {
  Catalog c;
  c.items.push_back(boxItem("cube", {0.03, 0.03, 0.03}));
  c.items.push_back(boxItem("slab", {0.06, 0.06, 0.02}));
  c.items.push_back(boxItem("bar", {0.06, 0.03, 0.02}));
  return c;
}

/// Fits the open gripper: centred on the cube along x, 3 cm.
Grasp freeGrasp(double p) { return centredGrasp(Eigen::Vector3d::UnitX(), 0.03, p); }
/// Blocked by its own item: centred 2 cm off along x, so one finger (x in [-11, -5] mm) is
/// inside the cube.
Grasp selfBlockedGrasp(double p) { return centredGrasp(Eigen::Vector3d::UnitX(), 0.01, p, {0.02, 0.0, 0.0}); }

/// Every item gets `grasps` for the cube; the slab and the bar one grasp along x each.
GraspDatabase seedDatabase(const std::vector<Grasp>& cube_grasps) {
  GraspDatabase db;
  db.fc90 = 0.01;
  db.items.resize(3);
  db.items[kCube].grasps = cube_grasps;
  db.items[kSlab].grasps = {centredGrasp(Eigen::Vector3d::UnitX(), 0.06, 0.5)};
  db.items[kBar].grasps = {centredGrasp(Eigen::Vector3d::UnitX(), 0.06, 0.5)};
  return db;
}

PlannerConfig seedCodeConfig() {
  PlannerConfig config;
  config.check.mode = CheckMode::SeedCode;
  config.max_approach_tilt_deg = 0.0;  // the seed's action space: grasps only, as seed_code.toml
  config.pushes = false;
  config.sampled_ranks = {0, 11, 22};
  config.unlikely_rounds = 0;
  config.min_candidates = 3;
  return config;
}
PlannerConfig sweepConfig() {
  PlannerConfig config = seedCodeConfig();
  config.check.mode = CheckMode::Sweep;
  return config;
}

CandidatePlanner makePlanner(const PlannerConfig& config, const std::vector<Grasp>& cube_grasps = {freeGrasp(0.9)}) {
  return CandidatePlanner(seedCatalog(), seedDatabase(cube_grasps), ParallelJawGripper{}, CrateConfig{}, config);
}

std::vector<int> slotsOf(const std::vector<Candidate>& candidates) {
  std::vector<int> slots;
  for (const Candidate& c : candidates) slots.push_back(c.slot);
  return slots;
}

void expectNear(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12) << "\n" << a << "\nvs\n" << b;
}

TEST(SeedCodeCheck, ApproachAxisIsDexNetsGraspFrameX) {
  EXPECT_LT((seedApproachAxis({1, 0, 0}) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((seedApproachAxis({0, 2, 0}) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((seedApproachAxis({0.6, 0.8, 0}) - Eigen::Vector3d(0.8, -0.6, 0)).norm(), 1e-12);
  // Tilted axis: the horizontal part only, normalised; a vertical axis gives (1, 0, 0).
  EXPECT_LT((seedApproachAxis({0.6, 0.0, 0.8}) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((seedApproachAxis({0, 0, -1}) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_THROW(seedApproachAxis(Eigen::Vector3d::Zero()), std::invalid_argument);
}

TEST(SeedCodeCheck, FakePoseIsTheInverseOfTheMisreadQuaternion) {
  // Identity (x, y, z, w) = (0, 0, 0, 1) read as (w, x, y, z): a half turn about z.
  const Eigen::Isometry3d a = seedFakeItemPose(poseAt(kCube, {0.01, 0.02, 0.03}));
  expectNear(a.linear(), Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix());
  EXPECT_LT((a.translation() - Eigen::Vector3d(0.01, 0.02, -0.03)).norm(), 1e-12);
  // A quarter turn about x, (w, x, y, z) = (c, c, 0, 0), is read as (c, 0, 0, c): a quarter
  // turn about z, whose inverse turns back by -90 deg about z.
  const Eigen::Vector3d p(0.04, -0.01, 0.05);
  const Eigen::Quaterniond about_x(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  const Eigen::Isometry3d b = seedFakeItemPose(poseAt(kCube, p, about_x));
  const Eigen::Matrix3d rz_minus = Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  expectNear(b.linear(), rz_minus);
  EXPECT_LT((b.translation() - (-(rz_minus * p))).norm(), 1e-12);
  EXPECT_NEAR(b.translation().norm(), p.norm(), 1e-12);  // |p| kept, relation to the pile lost
}

TEST(SeedCodeCheck, GripperSitsOnTheGraspAndBacksOffAlongTheApproach) {
  const Grasp g = freeGrasp(0.9);
  const Eigen::Isometry3d at_grasp = seedGripperInItem(g, 0.0, 0.005);
  EXPECT_LT((at_grasp.linear().col(0) - Eigen::Vector3d::UnitX()).norm(), 1e-12);  // jaws along the grasp axis
  EXPECT_LT((at_grasp.linear().col(2) - Eigen::Vector3d::UnitY()).norm(), 1e-12);  // z points back, away from the item
  EXPECT_NEAR(at_grasp.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT((at_grasp.translation() - Eigen::Vector3d(0, -0.005, 0)).norm(), 1e-12);  // tips 5 mm past the centre
  const Eigen::Isometry3d backed = seedGripperInItem(g, 0.7, 0.005);
  EXPECT_LT((backed.translation() - Eigen::Vector3d(0, 0.695, 0)).norm(), 1e-12);
}

TEST(SeedCodeCheck, NeighbourOnTopBlocksTheSweepButLandsFarAwayInTheFakeWorld) {
  // The cube under an identical cube: the sweep's palm comes down through the top one.
  const PileState state = pileOf({poseAt(kCube, {0.03, 0.03, 0.015}), poseAt(kCube, {0.03, 0.03, 0.045})});
  CandidatePlanner sweep = makePlanner(sweepConfig());
  EXPECT_EQ(slotsOf(sweep.plan(state, SearchMode::Heuristic)), std::vector<int>({1}));
  EXPECT_EQ(sweep.checker().check(0, *toTopDownGrasp(freeGrasp(0.9), state.items[0], 0.1)),
            GraspBlock::ApproachHitsOther);

  // Fake world: the top cube at (0.03, 0.03, -0.045), spanning z in [-60, -30] mm, below the
  // gripper's +-10 mm; the bottom one at the origin is grasped cleanly.
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  SeedCodeChecker& checker = *seed.seedCodeChecker();
  checker.setState(state);
  EXPECT_LT((checker.placement(1).translation() - Eigen::Vector3d(0.03, 0.03, -0.045)).norm(), 1e-12);
  EXPECT_FALSE(checker.atOrigin(0));
  const SeedCodeCheckResult r = checker.check(0, freeGrasp(0.9));
  EXPECT_TRUE(r.free);
  EXPECT_EQ(r.hit_slot, -1);
  EXPECT_TRUE(checker.atOrigin(0));
  EXPECT_TRUE(checker.placement(0).isApprox(Eigen::Isometry3d::Identity()));
  // In plan() the top cube is checked first, and the bottom one, still at its fake pose
  // (0.03, 0.03, -0.015), z in [-30, 0] mm, x and y in [15, 45] mm, is in its finger's way
  // (x in [25, 31], y in [-5, 40], z within +-6 mm). Then the bottom one goes to the origin,
  // where the top one sits too: a 3 cm cube fits between the fingers, so only the bottom
  // one gets a candidate - the reverse of the real pile.
  EXPECT_EQ(slotsOf(seed.plan(state, SearchMode::Heuristic)), std::vector<int>({0}));
  checker.setState(state);
  const SeedCodeCheckResult top = checker.check(1, freeGrasp(0.9));
  EXPECT_FALSE(top.free);
  EXPECT_EQ(top.hit_slot, 0);
  EXPECT_EQ(top.backoff_index, 0);
}

TEST(SeedCodeCheck, NeighbourNearTheFloorCentreLandsAtTheOriginAndBlocks) {
  // A 6 x 6 cm slab at the floor centre; the cube in a corner, free in the real pile.
  const PileState state = pileOf({poseAt(kCube, {-0.03, -0.045, 0.015}), poseAt(kSlab, {0.0, 0.0, 0.01})});
  CandidatePlanner sweep = makePlanner(sweepConfig());
  sweep.checker().setState(state);
  EXPECT_EQ(sweep.checker().check(0, *toTopDownGrasp(freeGrasp(0.9), state.items[0], 0.1)), GraspBlock::Free)
      << "the scene must leave the grasp free in the real pile";
  // Fake world: the slab at (0, 0, -0.01), z in [-20, 0] mm, x and y within +-30 mm: the
  // finger at x in [25, 31] mm, y in [-5, 40] mm, z within +-6 mm overlaps it at d = 0.
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  SeedCodeChecker& checker = *seed.seedCodeChecker();
  checker.setState(state);
  EXPECT_FALSE(checker.atOrigin(1));
  const SeedCodeCheckResult r = checker.check(0, freeGrasp(0.9));
  EXPECT_FALSE(r.free);
  EXPECT_EQ(r.hit_slot, 1);
  EXPECT_EQ(r.backoff_index, 0);
  EXPECT_FALSE(checker.atOrigin(1));  // a neighbour is never moved by another item's check
}

TEST(SeedCodeCheck, AHigherItemCheckedEarlierStaysAtTheOriginAndBlocks) {
  // The slab high up (fake z in [-70, -50] mm, far), the cube in a corner below.
  const PileState state = pileOf({poseAt(kCube, {-0.035, -0.04, 0.015}), poseAt(kSlab, {0.035, 0.035, 0.06})});
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  SeedCodeChecker& checker = *seed.seedCodeChecker();
  checker.setState(state);
  EXPECT_TRUE(checker.check(0, freeGrasp(0.9)).free);  // the cube first: the slab is far away
  checker.setState(state);
  const SeedCodeCheckResult slab = checker.check(1, seedDatabase({}).items[kSlab].grasps[0]);
  EXPECT_FALSE(slab.free);  // the slab's 6 cm hit the fingers of its own grasp
  EXPECT_EQ(slab.hit_slot, 1);
  const SeedCodeCheckResult cube = checker.check(0, freeGrasp(0.9));
  EXPECT_FALSE(cube.free);  // the slab, left at the origin, overlaps the fingers
  EXPECT_EQ(cube.hit_slot, 1);
  EXPECT_EQ(cube.backoff_index, 0);
  // plan() visits the slab first (higher): no candidate at all; the sweep finds the cube's.
  PlanStats stats;
  EXPECT_TRUE(seed.plan(state, SearchMode::Heuristic, &stats).empty());
  EXPECT_EQ(stats.grasps_checked, 2u);
  EXPECT_GT(stats.narrowphase_queries, 0u);
  CandidatePlanner sweep = makePlanner(sweepConfig());
  EXPECT_EQ(slotsOf(sweep.plan(state, SearchMode::Heuristic)), std::vector<int>({0}));
}

TEST(SeedCodeCheck, TheCrateIsLeftOut) {
  // The cube against the +x wall: the sweep's outer finger (x up to 91 mm) enters the wall.
  const PileState state = pileOf({poseAt(kCube, {0.06, 0.0, 0.015})});
  CandidatePlanner sweep = makePlanner(sweepConfig());
  EXPECT_TRUE(sweep.plan(state, SearchMode::Heuristic).empty());
  EXPECT_EQ(sweep.checker().check(0, *toTopDownGrasp(freeGrasp(0.9), state.items[0], 0.1)),
            GraspBlock::ApproachHitsWall);
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  EXPECT_EQ(slotsOf(seed.plan(state, SearchMode::Heuristic)), std::vector<int>({0}));
}

TEST(SeedCodeCheck, ElevenSampledPosesNotASweep) {
  // The target at the origin; a neighbour whose fake pose is (0, 0.5, 0) (identity pose:
  // x, y kept). The bar (6 cm along x, y in [485, 515] mm) meets the fingers at d = 0.5
  // (y in [495, 540] mm) and nothing before: first hit at pose 5.
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  SeedCodeChecker& checker = *seed.seedCodeChecker();
  checker.setState(pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), poseAt(kBar, {0.0, 0.5, 0.0})}));
  const SeedCodeCheckResult bar = checker.check(0, freeGrasp(0.9));
  EXPECT_FALSE(bar.free);
  EXPECT_EQ(bar.hit_slot, 1);
  EXPECT_EQ(bar.backoff_index, 5);
  // A 3 cm cube there fits between the fingers at d = 0.5, and the palm passes it between
  // the samples (it would cross it for d in [0.43, 0.475]): free.
  checker.setState(pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), poseAt(kCube, {0.0, 0.5, 0.0})}));
  EXPECT_TRUE(checker.check(0, freeGrasp(0.9)).free);
  // Beyond the 1 m back-off nothing counts.
  checker.setState(pileOf({poseAt(kCube, {0.0, 0.0, 0.015}), poseAt(kBar, {0.0, 1.1, 0.0})}));
  EXPECT_TRUE(checker.check(0, freeGrasp(0.9)).free);
}

TEST(SeedCodeCheck, TheTargetItselfBlocks) {
  CandidatePlanner seed = makePlanner(seedCodeConfig());
  SeedCodeChecker& checker = *seed.seedCodeChecker();
  checker.setState(pileOf({poseAt(kCube, {0.0, 0.0, 0.015})}));
  const SeedCodeCheckResult r = checker.check(0, selfBlockedGrasp(0.9));
  EXPECT_FALSE(r.free);
  EXPECT_EQ(r.hit_slot, 0);
  EXPECT_EQ(r.backoff_index, 0);
  EXPECT_EQ(checker.graspChecks(), 1u);
}

TEST(SeedCodeCheck, SampledRanksWrapModuloTheGraspCount) {
  PlannerConfig config = seedCodeConfig();
  config.fully_searched_items = 0;  // the one item is searched at the sampled ranks
  const PileState state = pileOf({poseAt(kCube, {0.0, 0.0, 0.015})});
  // 5 grasps, only the third free: ranks 0, 11, 22 are grasps 0, 1, 2.
  const std::vector<Grasp> five = {selfBlockedGrasp(0.9), selfBlockedGrasp(0.8), freeGrasp(0.7),
                                   selfBlockedGrasp(0.6), selfBlockedGrasp(0.5)};
  PlanStats stats;
  CandidatePlanner seed = makePlanner(config, five);
  const auto found = seed.plan(state, SearchMode::Heuristic, &stats);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].grasp_index, 2);
  EXPECT_NEAR(found[0].action.p_grasp, 0.7, 1e-12);
  EXPECT_EQ(stats.grasps_checked, 3u);
  // The sweep mode skips ranks beyond the list: only grasp 0, blocked.
  PlannerConfig sweep_config = config;
  sweep_config.check.mode = CheckMode::Sweep;
  CandidatePlanner sweep = makePlanner(sweep_config, five);
  EXPECT_TRUE(sweep.plan(state, SearchMode::Heuristic, &stats).empty());
  EXPECT_EQ(stats.grasps_checked, 1u);
  // 11 grasps: 0, 11 and 22 are all grasp 0, checked three times (the seed's duplicates);
  // the free grasp 1 is never tried.
  std::vector<Grasp> eleven = {selfBlockedGrasp(0.9)};
  for (int k = 1; k < 11; ++k) eleven.push_back(freeGrasp(0.8 - 0.01 * k));
  CandidatePlanner seed11 = makePlanner(config, eleven);
  EXPECT_TRUE(seed11.plan(state, SearchMode::Heuristic, &stats).empty());
  EXPECT_EQ(stats.grasps_checked, 3u);
}

TEST(SeedCodeCheck, NoTopDownFilterAndExecutableActions) {
  // A vertical jaw axis is not usable top-down; the seed checks it (approach along +x).
  const std::vector<Grasp> vertical = {centredGrasp(Eigen::Vector3d::UnitZ(), 0.03, 0.6, {0.0, 0.0, 0.004})};
  const ItemPose pose = poseAt(kCube, {0.01, -0.02, 0.015},
                               Eigen::Quaterniond(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ())));
  EXPECT_TRUE(makePlanner(sweepConfig(), vertical).usableGrasps(pose).empty());
  CandidatePlanner seed = makePlanner(seedCodeConfig(), vertical);
  const auto usable = seed.usableGrasps(pose);
  ASSERT_EQ(usable.size(), 1u);
  const auto found = seed.plan(pileOf({pose}), SearchMode::Heuristic);
  ASSERT_EQ(found.size(), 1u);
  const GraspAction& a = found[0].action;
  EXPECT_EQ(a.kind, GraspAction::Kind::Grasp);
  EXPECT_EQ(a.item_id, kCube);
  EXPECT_NEAR(a.p_grasp, 0.6, 1e-12);
  EXPECT_NEAR(a.x_m, 0.01, 1e-12);
  EXPECT_NEAR(a.y_m, -0.02, 1e-12);
  EXPECT_NEAR(a.depth_m, 0.019, 1e-12);  // the grasp centre
  EXPECT_NEAR(a.theta_rad, 0.0, 1e-12);  // no horizontal projection
  EXPECT_NEAR(a.opening_m, 0.03, 1e-12);
  EXPECT_NEAR(a.gripper_orientation.angularDistance(Eigen::Quaterniond::Identity()), 0.0, 1e-12);
  // A 45 deg axis, item turned 0.5 rad about z: theta 0.5 from the horizontal projection.
  const Grasp tilted = centredGrasp(Eigen::Vector3d(1, 0, 1), 0.02, 0.5);
  const PlacedGrasp placed = seedCodePlacedGrasp(tilted, pose, degrees(15));
  EXPECT_NEAR(placed.theta_rad, 0.5, 1e-12);
  EXPECT_NEAR(placed.closing_width_m, 0.02, 1e-12);
  expectNear(placed.rotation, Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  // Within the top-down limit the top-down form is used as is.
  const Grasp level = centredGrasp(Eigen::Vector3d::UnitY(), 0.02, 0.5);
  const PlacedGrasp top_down = seedCodePlacedGrasp(level, pose, degrees(15));
  EXPECT_NEAR(top_down.theta_rad, toTopDownGrasp(level, pose, degrees(15))->theta_rad, 0.0);
}

TEST(SeedCodeCheck, ModeNamesAndDefaults) {
  PlannerConfig config = seedCodeConfig();
  config.max_approach_tilt_deg = 20.0;  // no tilted poses in seed_code mode: one per grasp
  EXPECT_EQ(makePlanner(config, {freeGrasp(0.9), freeGrasp(0.8)}).usableGrasps(poseAt(kCube, {0, 0, 0.015})).size(), 2u);
  EXPECT_EQ(parseCheckMode("seed_code"), CheckMode::SeedCode);
  EXPECT_EQ(parseCheckMode("sweep"), CheckMode::Sweep);
  EXPECT_THROW(parseCheckMode("seed"), std::invalid_argument);
  EXPECT_EQ(PlannerConfig{}.check.mode, CheckMode::Sweep);
  EXPECT_EQ(makePlanner(PlannerConfig{}).seedCodeChecker(), nullptr);
}

}  // namespace
}  // namespace deepbin
