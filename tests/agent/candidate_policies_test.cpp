// Tests of the agent's policies: the random choice is a function of (seed, state) only,
// whatever order the states of several workers arrive in; the DQN's batched choice over
// several workers is the one it makes for each alone.
#include "agent/candidate_policies.hpp"

#include <gtest/gtest.h>

#include <random>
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

// One forward pass over several workers' states (chooseMany) must build the same features as
// DqnAgent::selectAction, the length unit included, and so choose the same candidates; an
// ensemble's batched choice, like its single one, follows the members' mean q.
TEST(DqnPolicy, BatchedChoicesEqualSingleChoices) {
  for (const FeatureKind kind : {FeatureKind::Simple, FeatureKind::Stack}) {
    for (const double unit : {1.0, 0.02}) {
      for (const int ensemble : {1, 3}) {
        DqnConfig config;
        config.ensemble_size = ensemble;
        config.hidden1 = 24;
        config.hidden2 = 6;
        config.feature_length_unit_m = unit;
        DqnAgent agent(config, kind, ModelKind::Mlp, 12, 17);
        DqnPolicy policy(agent, /*explore=*/false, 1);
        std::mt19937_64 rng(5);
        std::uniform_real_distribution<double> u(0.0, 1.0);
        std::vector<PileState> states(30);
        std::vector<std::vector<PlannedCandidate>> candidates(30);
        std::vector<Decision> decisions;
        for (std::size_t i = 0; i < states.size(); ++i) {
          for (int id = 0; id < 6; ++id) {
            ItemPose p;
            p.item_id = (id * 5 + static_cast<int>(i)) % 12;
            p.position_m = Eigen::Vector3d(0.1 * u(rng) - 0.05, 0.1 * u(rng) - 0.05, 0.12 * u(rng));
            states[i].items.push_back(p);
            PlannedCandidate c;
            c.grasp.item_id = p.item_id;
            c.grasp.depth_m = 0.03 * u(rng);
            c.grasp.p_grasp = u(rng);
            candidates[i].push_back(c);
          }
          decisions.push_back({&states[i], &candidates[i]});
        }
        std::vector<Choice> batched;
        std::vector<std::string> errors;
        policy.chooseMany(decisions, batched, errors);
        ASSERT_EQ(batched.size(), states.size());
        std::set<int> chosen_items;
        for (std::size_t i = 0; i < states.size(); ++i) {
          EXPECT_TRUE(errors[i].empty()) << errors[i];
          const Choice single = policy.choose(states[i], candidates[i]);
          EXPECT_EQ(batched[i].action.item_id, single.action.item_id)
              << toString(kind) << " unit " << unit << " ensemble " << ensemble << " decision " << i;
          chosen_items.insert(single.action.item_id);
        }
        EXPECT_GT(chosen_items.size(), 1u);  // the network's choice depends on the state
      }
    }
  }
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
