// Tests of the multi-pass candidate search (seed §3.3.2) on a scripted scene whose grasps'
// feasibility is known: order by height, full search of the top two, ranks 1/11/22, the
// unlikely rounds and their limits, determinism, and exhaustive ⊇ heuristic.
#include "planner/candidate_planner.hpp"

#include "planner/planner_scenes.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <random>
#include <set>

namespace deepbin {
namespace {

using test::boxItem;
using test::centredGrasp;
using test::pileOf;
using test::poseAt;

constexpr int kItems = 6;
constexpr int kGrasps = 30;
// Heights by rank (rank 0 highest); all 3 x 3 cm footprints, standing on the floor.
constexpr double kHeights[kItems] = {0.030, 0.028, 0.026, 0.024, 0.022, 0.020};
// Slot s of the scripted state holds the item of height rank kRankOfSlot[s] (scrambled).
constexpr int kRankOfSlot[kItems] = {3, 0, 5, 1, 4, 2};

Catalog scriptedCatalog() {
  Catalog c;
  for (int r = 0; r < kItems; ++r) c.items.push_back(boxItem("box" + std::to_string(r), {0.03, 0.03, kHeights[r]}));
  return c;
}

/// Grasps with p_g 0.9, 0.88, ...: feasible ones close 3 cm along x; infeasible ones claim
/// 7 cm (wider than the opening); "vertical" ones have a vertical jaw axis (not top-down).
enum class Kind { Feasible, Infeasible, Vertical };
ItemGrasps graspsOf(const std::vector<Kind>& kinds) {
  ItemGrasps item;
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    const double p = 0.9 - 0.02 * static_cast<double>(k);
    switch (kinds[k]) {
      case Kind::Feasible: item.grasps.push_back(centredGrasp(Eigen::Vector3d::UnitX(), 0.03, p)); break;
      case Kind::Infeasible: item.grasps.push_back(centredGrasp(Eigen::Vector3d::UnitX(), 0.07, p)); break;
      case Kind::Vertical: item.grasps.push_back(centredGrasp(Eigen::Vector3d::UnitZ(), 0.03, p)); break;
    }
  }
  return item;
}

std::vector<Kind> kindsWhere(int n, const std::function<bool(int)>& feasible) {
  std::vector<Kind> kinds;
  for (int k = 0; k < n; ++k) kinds.push_back(feasible(k) ? Kind::Feasible : Kind::Infeasible);
  return kinds;
}

/// The scripted database, by height rank:
///  r0: grasps 0..24 infeasible, 25.. feasible (found only by the full search)
///  r1: nothing feasible
///  r2: two vertical grasps first, then feasible (the ranks count usable grasps only)
///  r3: 0 infeasible, the rest feasible (the 11th is taken, not the 2nd)
///  r4: 0 and 10 infeasible (the 22nd is taken)
///  r5: `r5_kinds`
GraspDatabase scriptedDatabase(const std::vector<Kind>& r5_kinds) {
  GraspDatabase db;
  db.fc90 = 0.01;
  db.items.push_back(graspsOf(kindsWhere(kGrasps, [](int k) { return k >= 25; })));
  db.items.push_back(graspsOf(kindsWhere(kGrasps, [](int) { return false; })));
  std::vector<Kind> r2 = {Kind::Vertical, Kind::Vertical};
  for (int k = 0; k < kGrasps - 2; ++k) r2.push_back(Kind::Feasible);
  db.items.push_back(graspsOf(r2));
  db.items.push_back(graspsOf(kindsWhere(kGrasps, [](int k) { return k != 0; })));
  db.items.push_back(graspsOf(kindsWhere(kGrasps, [](int k) { return k != 0 && k != 10; })));
  db.items.push_back(graspsOf(r5_kinds));
  return db;
}

std::vector<Kind> r5Default() { return kindsWhere(kGrasps, [](int k) { return k != 0 && k != 10 && k != 21; }); }

/// 2 x 3 grid on the floor, far enough apart for the fingers (x) and the palm (y).
PileState scriptedState(std::int64_t episode = 7, int step = 2) {
  const double xs[2] = {-0.03, 0.03}, ys[3] = {-0.05, 0.0, 0.05};
  std::vector<ItemPose> items;
  for (int s = 0; s < kItems; ++s) {
    const int rank = kRankOfSlot[s];
    items.push_back(poseAt(rank, {xs[s % 2], ys[s / 2], 0.5 * kHeights[rank]}));
  }
  return pileOf(items, episode, step);
}

PlannerConfig withMin(int min_candidates) {
  PlannerConfig config;
  // The seed's action space: these tests follow its search (seed §3.3.2) grasp by grasp.
  config.max_approach_tilt_deg = 0.0;
  config.pushes = false;
  config.min_candidates = min_candidates;
  return config;
}

struct Planned {
  std::vector<Candidate> candidates;
  PlanStats stats;
};
Planned planScripted(const PlannerConfig& config, SearchMode mode, const std::vector<Kind>& r5 = r5Default()) {
  CandidatePlanner planner(scriptedCatalog(), scriptedDatabase(r5), ParallelJawGripper{}, CrateConfig{}, config);
  Planned out;
  out.candidates = planner.plan(scriptedState(), mode, &out.stats);
  return out;
}

int slotOfRank(int rank) {
  for (int s = 0; s < kItems; ++s) {
    if (kRankOfSlot[s] == rank) return s;
  }
  return -1;
}

TEST(CandidatePlanner, SortsSlotsByDecreasingHeight) {
  const auto order = CandidatePlanner::slotsByHeight(scriptedState());
  ASSERT_EQ(order.size(), static_cast<std::size_t>(kItems));
  for (int r = 0; r < kItems; ++r) EXPECT_EQ(static_cast<int>(order[r]), slotOfRank(r)) << r;
}

TEST(CandidatePlanner, FirstPassFollowsTheSeedHeuristic) {
  const Planned p = planScripted(withMin(4), SearchMode::Heuristic);
  // (item, grasp index) in the order found; r1 has none, r5 went to the unlikely list.
  const std::vector<std::pair<int, int>> expected = {{0, 25}, {2, 2}, {3, 10}, {4, 21}};
  ASSERT_EQ(p.candidates.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(p.candidates[i].action.item_id, expected[i].first) << i;
    EXPECT_EQ(p.candidates[i].grasp_index, expected[i].second) << i;
    EXPECT_EQ(p.candidates[i].slot, slotOfRank(expected[i].first));
    EXPECT_EQ(p.candidates[i].search_pass, 1);
    EXPECT_EQ(p.candidates[i].action.kind, GraspAction::Kind::Grasp);
  }
  // Checks: r0 26 (full, stops at the first free), r1 30 (full), r2 1, r3 2, r4 3, r5 3.
  EXPECT_EQ(p.stats.grasps_checked, 26u + 30u + 1u + 2u + 3u + 3u);
  EXPECT_EQ(p.stats.unlikely_after_first_pass, 1);
  EXPECT_EQ(p.stats.unlikely_rounds_run, 0);  // 4 >= min_candidates: returned after the first pass
  // The candidate carries the grasp's p_g and its 4-DOF pose (the item's centre here).
  const Candidate& top = p.candidates[0];
  EXPECT_NEAR(top.action.p_grasp, 0.9 - 0.02 * 25, 1e-12);
  EXPECT_NEAR(top.action.depth_m, 0.5 * kHeights[0], 1e-12);
  EXPECT_NEAR(top.action.theta_rad, 0.0, 1e-12);
}

TEST(CandidatePlanner, UnlikelyItemsGetRandomUntriedGrasps) {
  const Planned p = planScripted(withMin(5), SearchMode::Heuristic);
  ASSERT_EQ(p.candidates.size(), 5u);
  const Candidate& last = p.candidates.back();
  EXPECT_EQ(last.action.item_id, 5);
  EXPECT_EQ(last.search_pass, 2);
  EXPECT_NE(last.grasp_index, 0);
  EXPECT_NE(last.grasp_index, 10);
  EXPECT_NE(last.grasp_index, 21);
  EXPECT_EQ(p.stats.unlikely_rounds_run, 1);
  EXPECT_EQ(p.stats.grasps_checked, 65u + 1u);
  // Item r1 (fully searched, nothing free) never enters the unlikely rounds.
  for (const Candidate& c : p.candidates) EXPECT_NE(c.action.item_id, 1);
}

TEST(CandidatePlanner, UnlikelyRoundsStopAfterTen) {
  const Planned p = planScripted(withMin(5), SearchMode::Heuristic, kindsWhere(kGrasps, [](int) { return false; }));
  EXPECT_EQ(p.candidates.size(), 4u);
  EXPECT_EQ(p.stats.unlikely_rounds_run, 10);
  EXPECT_EQ(p.stats.grasps_checked, 65u + 10u);  // one draw per round
}

TEST(CandidatePlanner, UnlikelyDrawsAreWithoutReplacement) {
  // r5 has 5 infeasible grasps: the first pass tries the 1st (the 11th and 22nd do not exist);
  // the rounds draw the 4 others once each, then the item leaves the list.
  const Planned p = planScripted(withMin(5), SearchMode::Heuristic, kindsWhere(5, [](int) { return false; }));
  EXPECT_EQ(p.candidates.size(), 4u);
  EXPECT_EQ(p.stats.grasps_checked, 26u + 30u + 1u + 2u + 3u + 1u + 4u);
  EXPECT_LT(p.stats.unlikely_rounds_run, 10);
}

TEST(CandidatePlanner, MinimumZeroStillReturnsTheFirstPass) {
  const Planned p = planScripted(withMin(0), SearchMode::Heuristic);
  EXPECT_EQ(p.candidates.size(), 4u);
  EXPECT_EQ(p.stats.unlikely_rounds_run, 0);
}

TEST(CandidatePlanner, ExhaustiveFindsEveryItemsFirstFreeGrasp) {
  const Planned p = planScripted(withMin(4), SearchMode::Exhaustive);
  const std::vector<std::pair<int, int>> expected = {{0, 25}, {2, 2}, {3, 1}, {4, 1}, {5, 1}};
  ASSERT_EQ(p.candidates.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(p.candidates[i].action.item_id, expected[i].first) << i;
    EXPECT_EQ(p.candidates[i].grasp_index, expected[i].second) << i;
  }
  EXPECT_EQ(p.stats.grasps_checked, 26u + 30u + 1u + 2u + 2u + 2u);
}

TEST(CandidatePlanner, SameStateSameCandidates) {
  // r5 with 26 free grasps, so the random round has real choices.
  PlannerConfig config = withMin(6);
  CandidatePlanner a(scriptedCatalog(), scriptedDatabase(r5Default()), ParallelJawGripper{}, CrateConfig{}, config);
  CandidatePlanner b(scriptedCatalog(), scriptedDatabase(r5Default()), ParallelJawGripper{}, CrateConfig{}, config);
  const PileState s = scriptedState();
  const auto first = a.plan(s, SearchMode::Heuristic);
  a.plan(scriptedState(99, 0), SearchMode::Heuristic);  // another state in between
  const auto again = a.plan(s, SearchMode::Heuristic);
  const auto other_planner = b.plan(s, SearchMode::Heuristic);
  ASSERT_EQ(first.size(), again.size());
  ASSERT_EQ(first.size(), other_planner.size());
  for (std::size_t i = 0; i < first.size(); ++i) {
    EXPECT_EQ(first[i].action.item_id, again[i].action.item_id);
    EXPECT_EQ(first[i].grasp_index, again[i].grasp_index);
    EXPECT_EQ(first[i].grasp_index, other_planner[i].grasp_index);
    EXPECT_EQ(first[i].action.x_m, other_planner[i].action.x_m);
    EXPECT_EQ(first[i].action.theta_rad, other_planner[i].action.theta_rad);
  }
  EXPECT_EQ(CandidatePlanner::stateSeed(s, 0), CandidatePlanner::stateSeed(scriptedState(), 0));
  EXPECT_NE(CandidatePlanner::stateSeed(s, 0), CandidatePlanner::stateSeed(scriptedState(7, 3), 0));
  EXPECT_NE(CandidatePlanner::stateSeed(s, 0), CandidatePlanner::stateSeed(s, 1));
}

TEST(CandidatePlanner, ExhaustiveCoversTheHeuristicOnRandomPiles) {
  // Random, possibly overlapping piles of the six boxes turned about z, some stacked.
  PlannerConfig config = withMin(3);
  CandidatePlanner planner(scriptedCatalog(), scriptedDatabase(r5Default()), ParallelJawGripper{}, CrateConfig{},
                           config);
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> xy(-0.06, 0.06), z(0.0, 0.08), angle(-M_PI, M_PI);
  int heuristic_total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<ItemPose> items;
    for (int id = 0; id < kItems; ++id) {
      items.push_back(poseAt(id, {xy(rng), xy(rng), 0.5 * kHeights[id] + z(rng)},
                             Eigen::Quaterniond(Eigen::AngleAxisd(angle(rng), Eigen::Vector3d::UnitZ()))));
    }
    const PileState s = pileOf(items, trial, 0);
    const auto heuristic = planner.plan(s, SearchMode::Heuristic);
    const auto exhaustive = planner.plan(s, SearchMode::Exhaustive);
    std::set<int> exhaustive_items;
    for (const Candidate& c : exhaustive) {
      EXPECT_TRUE(exhaustive_items.insert(c.action.item_id).second) << "two candidates for one item";
      // The exhaustive candidate is the item's first free usable grasp.
      const auto usable = planner.usableGrasps(s.items[c.slot]);
      for (const auto& [index, grasp] : usable) {
        if (index == c.grasp_index) break;
        EXPECT_FALSE(planner.checker().isFree(c.slot, grasp)) << "an earlier free grasp was skipped";
      }
    }
    std::set<int> heuristic_items;
    for (const Candidate& c : heuristic) {
      EXPECT_TRUE(heuristic_items.insert(c.action.item_id).second) << "two candidates for one item";
      EXPECT_TRUE(exhaustive_items.count(c.action.item_id)) << "trial " << trial << " item " << c.action.item_id;
      bool checked = false;
      for (const auto& [index, grasp] : planner.usableGrasps(s.items[c.slot])) {
        if (index != c.grasp_index) continue;
        EXPECT_TRUE(planner.checker().isFree(c.slot, grasp)) << "a candidate in collision";
        checked = true;
      }
      EXPECT_TRUE(checked) << "candidate grasp " << c.grasp_index << " is not usable top-down";
    }
    heuristic_total += static_cast<int>(heuristic.size());
  }
  EXPECT_GT(heuristic_total, 0);  // the scenes are not all blocked
}

TEST(CandidatePlanner, RejectsADatabaseForAnotherCatalog) {
  GraspDatabase db = scriptedDatabase(r5Default());
  db.items.pop_back();
  EXPECT_THROW(CandidatePlanner(scriptedCatalog(), db, ParallelJawGripper{}, CrateConfig{}), std::invalid_argument);
  db = scriptedDatabase(r5Default());
  std::swap(db.items[0].grasps[0], db.items[0].grasps[5]);  // no longer sorted by p_g
  EXPECT_THROW(CandidatePlanner(scriptedCatalog(), db, ParallelJawGripper{}, CrateConfig{}), std::invalid_argument);
  PlannerConfig bad;
  bad.max_axis_tilt_rad = -0.1;
  EXPECT_THROW(CandidatePlanner(scriptedCatalog(), scriptedDatabase(r5Default()), ParallelJawGripper{}, CrateConfig{},
                                bad),
               std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
