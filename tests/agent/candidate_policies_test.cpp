// Tests of the agent's baseline policies: the random choice is a function of (seed, state)
// only, whatever order the states of several workers arrive in.
#include "agent/candidate_policies.hpp"

#include <gtest/gtest.h>

#include <set>

namespace deepbin::agent {
namespace {

PileState stateOf(std::int64_t episode, int step, double x_m) {
  PileState s;
  s.episode_id = episode;
  s.step_index = step;
  for (int i = 0; i < 4; ++i) {
    ItemPose p;
    p.item_id = i;
    p.position_m = Eigen::Vector3d(x_m + 0.01 * i, 0.0, 0.02 * i);
    s.items.push_back(p);
  }
  return s;
}

std::vector<PlannedCandidate> candidatesFor(const PileState& s) {
  std::vector<PlannedCandidate> out;
  for (const ItemPose& p : s.items) {
    PlannedCandidate c;
    c.grasp.item_id = p.item_id;
    c.grasp.p_grasp = 0.5;
    c.grasp_index = p.item_id;
    out.push_back(c);
  }
  return out;
}

TEST(CandidateBaselinePolicy, RandomChoiceDependsOnTheSeedAndTheStateOnly) {
  std::vector<PileState> states;
  for (int k = 0; k < 40; ++k) states.push_back(stateOf(k / 4, k % 4, 0.001 * k));
  CandidateBaselinePolicy forward(BaselinePolicy::Random, 7), backward(BaselinePolicy::Random, 7);
  std::vector<int> first(states.size()), second(states.size());
  for (std::size_t k = 0; k < states.size(); ++k) first[k] = forward.choose(states[k], candidatesFor(states[k])).grasp_index;
  for (std::size_t k = states.size(); k-- > 0;) second[k] = backward.choose(states[k], candidatesFor(states[k])).grasp_index;
  EXPECT_EQ(first, second);  // the other order (another interleaving of workers), the same choices
  std::set<int> seen(first.begin(), first.end());
  EXPECT_GT(seen.size(), 2u);  // and they are spread over the candidates
  CandidateBaselinePolicy other_seed(BaselinePolicy::Random, 8);
  int differ = 0;
  for (std::size_t k = 0; k < states.size(); ++k) {
    differ += other_seed.choose(states[k], candidatesFor(states[k])).grasp_index != first[k] ? 1 : 0;
  }
  EXPECT_GT(differ, 10);  // ~30 of 40 expected for independent draws over 4 candidates
}

TEST(CandidateBaselinePolicy, NoCandidateEndsTheEpisode) {
  CandidateBaselinePolicy policy(BaselinePolicy::Greedy, 1);
  EXPECT_EQ(policy.choose(stateOf(0, 0, 0.0), {}).action.kind, GraspAction::Kind::NoCandidate);
}

}  // namespace
}  // namespace deepbin::agent
