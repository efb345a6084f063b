// Tests of the random, greedy and greedy-highest baselines on a scripted pile state with
// candidates: seeded determinism, max p_g, highest item among the candidates, empty list.
#include "policy/baseline_policies.hpp"

#include <gtest/gtest.h>

#include <map>

namespace deepbin {
namespace {

PileState scriptedPile() {
  PileState s;
  s.episode_id = 3;
  s.step_index = 2;
  const std::pair<int, double> id_z[] = {{7, 0.030}, {2, 0.012}, {9, 0.095}, {4, 0.060}, {5, 0.060}, {1, 0.050}};
  for (const auto& [id, z] : id_z) {
    ItemPose p;
    p.item_id = id;
    p.position_m = {0.001 * id, -0.002 * id, z};
    s.items.push_back(p);
  }
  return s;
}

GraspAction candidate(int item_id, double p_grasp) {
  GraspAction a;
  a.kind = GraspAction::Kind::Grasp;
  a.item_id = item_id;
  a.x_m = 0.01 * item_id;
  a.p_grasp = p_grasp;
  return a;
}

// Item 9 (the highest) has no candidate: it is blocked.
std::vector<GraspAction> scriptedCandidates() {
  return {candidate(7, 0.80), candidate(2, 0.90), candidate(4, 0.30), candidate(5, 0.55), candidate(1, 0.90)};
}

TEST(BaselinePolicies, GreedyTakesLargestProbabilityTieBrokenBySmallerId) {
  std::mt19937_64 rng(1);
  const auto c = scriptedCandidates();
  const int i = chooseBaselineCandidate(BaselinePolicy::Greedy, scriptedPile(), c, rng);
  EXPECT_EQ(c[i].item_id, 1);  // p 0.90 shared by items 2 and 1
  EXPECT_DOUBLE_EQ(chooseBaselineAction(BaselinePolicy::Greedy, scriptedPile(), c, rng).p_grasp, 0.90);
}

TEST(BaselinePolicies, GreedyHighestTakesHighestItemAmongCandidates) {
  std::mt19937_64 rng(1);
  const auto c = scriptedCandidates();
  // Items 4 and 5 share z 0.060 (9 at 0.095 has no candidate): 5 has the larger p_g.
  const GraspAction a = chooseBaselineAction(BaselinePolicy::GreedyHighest, scriptedPile(), c, rng);
  EXPECT_EQ(a.kind, GraspAction::Kind::Grasp);
  EXPECT_EQ(a.item_id, 5);
  EXPECT_DOUBLE_EQ(a.x_m, 0.05);
  // Once 9 gets a candidate, even a poor one, it is chosen.
  auto with9 = c;
  with9.push_back(candidate(9, 0.01));
  EXPECT_EQ(chooseBaselineAction(BaselinePolicy::GreedyHighest, scriptedPile(), with9, rng).item_id, 9);
}

TEST(BaselinePolicies, GreedyHighestRejectsCandidateForAnItemNotInThePile) {
  std::mt19937_64 rng(1);
  auto c = scriptedCandidates();
  c.push_back(candidate(42, 0.5));
  EXPECT_THROW(chooseBaselineCandidate(BaselinePolicy::GreedyHighest, scriptedPile(), c, rng), std::invalid_argument);
}

TEST(BaselinePolicies, RandomIsDeterministicForASeedAndCoversAllCandidates) {
  const auto c = scriptedCandidates();
  std::mt19937_64 a(77), b(77), other(78);
  std::vector<int> seq_a, seq_b, seq_other;
  std::map<int, int> counts;
  for (int k = 0; k < 5000; ++k) {
    seq_a.push_back(chooseBaselineCandidate(BaselinePolicy::Random, scriptedPile(), c, a));
    seq_b.push_back(chooseBaselineCandidate(BaselinePolicy::Random, scriptedPile(), c, b));
    seq_other.push_back(chooseBaselineCandidate(BaselinePolicy::Random, scriptedPile(), c, other));
    ++counts[seq_a.back()];
  }
  EXPECT_EQ(seq_a, seq_b);
  EXPECT_NE(seq_a, seq_other);
  ASSERT_EQ(counts.size(), c.size());
  for (const auto& [index, n] : counts) {
    EXPECT_GE(index, 0);
    EXPECT_LT(index, static_cast<int>(c.size()));
    EXPECT_NEAR(n, 1000, 150) << "candidate " << index;  // binomial sd ~ 28
  }
}

TEST(BaselinePolicies, NoCandidatesGivesNoCandidateWithoutDrawing) {
  for (BaselinePolicy p : {BaselinePolicy::Random, BaselinePolicy::Greedy, BaselinePolicy::GreedyHighest}) {
    std::mt19937_64 rng(5), untouched(5);
    EXPECT_EQ(chooseBaselineCandidate(p, scriptedPile(), {}, rng), -1);
    EXPECT_EQ(chooseBaselineAction(p, scriptedPile(), {}, rng).kind, GraspAction::Kind::NoCandidate);
    EXPECT_EQ(rng(), untouched());  // no random draw was used
  }
}

TEST(BaselinePolicies, Parsing) {
  EXPECT_EQ(parseBaselinePolicy("random"), BaselinePolicy::Random);
  EXPECT_EQ(parseBaselinePolicy("greedy"), BaselinePolicy::Greedy);
  EXPECT_EQ(parseBaselinePolicy("greedy_highest"), BaselinePolicy::GreedyHighest);
  EXPECT_STREQ(toString(BaselinePolicy::GreedyHighest), "greedy_highest");
  EXPECT_TRUE(isBaselinePolicyName("greedy"));
  EXPECT_FALSE(isBaselinePolicyName("lowest"));
  EXPECT_THROW(parseBaselinePolicy("greedy-highest"), std::invalid_argument);
}

}  // namespace
}  // namespace deepbin
