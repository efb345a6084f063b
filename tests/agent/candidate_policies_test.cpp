// Tests of the agent's side of the Policy interface: the DQN's batched choice over several
// workers is the one it makes for each alone; planned candidates and choices translate.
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
    c.grasp.p_grasp = 0.5 + 0.1 * p.item_id;
    c.grasp_index = 10 + p.item_id;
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
        std::vector<std::vector<GraspAction>> candidates(30);
        std::vector<PolicyDecision> decisions;
        for (std::size_t i = 0; i < states.size(); ++i) {
          for (int id = 0; id < 6; ++id) {
            ItemPose p;
            p.item_id = (id * 5 + static_cast<int>(i)) % 12;
            p.position_m = Eigen::Vector3d(0.1 * u(rng) - 0.05, 0.1 * u(rng) - 0.05, 0.12 * u(rng));
            states[i].items.push_back(p);
            GraspAction c;
            c.item_id = p.item_id;
            c.depth_m = 0.03 * u(rng);
            c.p_grasp = u(rng);
            candidates[i].push_back(c);
          }
          decisions.push_back({&states[i], &candidates[i], &rng});
        }
        std::vector<int> batched;
        std::vector<std::string> errors;
        policy.chooseMany(decisions, batched, errors);
        ASSERT_EQ(batched.size(), states.size());
        std::set<int> chosen_items;
        for (std::size_t i = 0; i < states.size(); ++i) {
          EXPECT_TRUE(errors[i].empty()) << errors[i];
          const int single = policy.choose(states[i], candidates[i], rng);
          ASSERT_GE(single, 0);
          EXPECT_EQ(batched[i], single)
              << toString(kind) << " unit " << unit << " ensemble " << ensemble << " decision " << i;
          chosen_items.insert(candidates[i][static_cast<std::size_t>(single)].item_id);
        }
        EXPECT_GT(chosen_items.size(), 1u);  // the network's choice depends on the state
      }
    }
  }
}

TEST(CandidatePolicies, PlannedGraspsKeepTheirIndexOraclesGetOneRemovalPerItem) {
  const PileState state = stateOf(3, 1, 0.0);
  const std::vector<PlannedCandidate> planned = candidatesFor(state);
  const std::unique_ptr<Policy> greedy = makeNonLearningPolicy("greedy");
  const std::vector<GraspAction> actions = policyCandidates(*greedy, state, planned);
  ASSERT_EQ(actions.size(), planned.size());
  std::mt19937_64 rng(1);
  const int index = greedy->choose(state, actions, rng);
  ASSERT_EQ(index, 3);  // the largest p_grasp
  const Choice choice = choiceOf(index, actions, planned);
  EXPECT_EQ(choice.action.item_id, 3);
  EXPECT_EQ(choice.grasp_index, 13);

  const std::unique_ptr<Policy> lowest = makeNonLearningPolicy("lowest");
  const std::vector<GraspAction> removals = policyCandidates(*lowest, state, {});
  ASSERT_EQ(removals.size(), state.items.size());
  for (const GraspAction& a : removals) EXPECT_EQ(a.kind, GraspAction::Kind::OracleRemove);
  const Choice removal = choiceOf(lowest->choose(state, removals, rng), removals, {});
  EXPECT_EQ(removal.action.item_id, 0);  // the lowest item
  EXPECT_EQ(removal.grasp_index, -1);
}

TEST(CandidatePolicies, NoCandidateEndsTheEpisode) {
  const std::unique_ptr<Policy> policy = makeNonLearningPolicy("greedy");
  std::mt19937_64 rng(1);
  const int index = policy->choose(stateOf(0, 0, 0.0), {}, rng);
  EXPECT_EQ(index, -1);
  EXPECT_EQ(choiceOf(index, {}, {}).action.kind, GraspAction::Kind::NoCandidate);
}

}  // namespace
}  // namespace deepbin::agent
