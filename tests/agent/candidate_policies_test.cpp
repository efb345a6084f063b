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

// Random states of six items with one grasp each (distinct heights and p_grasp).
struct RandomDecisions {
  explicit RandomDecisions(int n) : states(n), candidates(n) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < n; ++i) {
      for (int id = 0; id < 6; ++id) {
        ItemPose p;
        p.item_id = (id * 5 + i) % 12;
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
  }
  std::mt19937_64 rng{7};
  std::vector<PileState> states;
  std::vector<std::vector<GraspAction>> candidates;
  std::vector<PolicyDecision> decisions;
};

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
        RandomDecisions d(30);
        const std::vector<PileState>& states = d.states;
        const std::vector<std::vector<GraspAction>>& candidates = d.candidates;
        const std::vector<PolicyDecision>& decisions = d.decisions;
        std::mt19937_64& rng = d.rng;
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

// [learner] behaviour = a rule: training acts by the rule (no network evaluated) besides the
// ε-random choices, alone and batched; evaluation (explore false) stays greedy over q.
TEST(DqnPolicy, TrainingWithARuleAsBehaviourActsByTheRuleBesidesEpsilon) {
  for (const BehaviourKind behaviour : {BehaviourKind::Greedy, BehaviourKind::GreedyHighest}) {
    DqnConfig config;
    config.hidden1 = 16;
    config.hidden2 = 4;
    config.epsilon_start = config.epsilon_end = 0.0;
    config.behaviour = behaviour;
    DqnAgent agent(config, FeatureKind::Stack, ModelKind::Mlp, 12, 3);
    DqnPolicy policy(agent, /*explore=*/true, 1);
    DqnPolicy greedy(agent, /*explore=*/false, 1);
    RandomDecisions d(40);
    std::vector<int> batched;
    std::vector<std::string> errors;
    policy.chooseMany(d.decisions, batched, errors);
    int differs_from_q = 0;
    for (std::size_t i = 0; i < d.states.size(); ++i) {
      std::mt19937_64 unused(0);
      const int rule = chooseBaselineCandidate(baselineOf(behaviour), d.states[i], d.candidates[i], unused);
      EXPECT_EQ(policy.choose(d.states[i], d.candidates[i], d.rng), rule) << toString(behaviour) << " " << i;
      EXPECT_EQ(batched[i], rule) << toString(behaviour) << " " << i;
      EXPECT_TRUE(errors[i].empty()) << errors[i];
      differs_from_q += greedy.choose(d.states[i], d.candidates[i], d.rng) != rule;
    }
    EXPECT_EQ(policy.forwardPasses(), 0u);  // the rule needs no network
    EXPECT_GT(differs_from_q, 0);           // (so the choices above are the rule's, not q's)
  }
  // ε = 1: every choice random, spread over the candidates.
  DqnConfig config;
  config.hidden1 = 16;
  config.hidden2 = 4;
  config.epsilon_start = config.epsilon_end = 1.0;
  config.behaviour = BehaviourKind::GreedyHighest;
  DqnAgent agent(config, FeatureKind::Stack, ModelKind::Mlp, 12, 3);
  DqnPolicy policy(agent, /*explore=*/true, 1);
  RandomDecisions d(1);
  std::vector<int> counts(6, 0);
  for (int i = 0; i < 3000; ++i) ++counts[static_cast<std::size_t>(policy.choose(d.states[0], d.candidates[0], d.rng))];
  for (int c : counts) EXPECT_NEAR(c, 500, 90);
}

// What a transition keeps of the next state's candidates for its target.
TEST(DqnPolicy, BootstrapCandidatesAreAllOrTheRulesChoice) {
  RandomDecisions d(20);
  DqnConfig config;
  for (std::size_t i = 0; i < d.states.size(); ++i) {
    config.behaviour = BehaviourKind::GreedyHighest;
    config.bootstrap = BootstrapKind::Max;
    const std::vector<ActionFeatures> all = bootstrapCandidates(config, d.states[i], d.candidates[i]);
    ASSERT_EQ(all.size(), d.candidates[i].size());
    for (std::size_t k = 0; k < all.size(); ++k) EXPECT_EQ(all[k].item_id, d.candidates[i][k].item_id);
    for (const BehaviourKind behaviour : {BehaviourKind::Greedy, BehaviourKind::GreedyHighest}) {
      config.behaviour = behaviour;
      config.bootstrap = BootstrapKind::Behaviour;
      const std::vector<ActionFeatures> one = bootstrapCandidates(config, d.states[i], d.candidates[i]);
      ASSERT_EQ(one.size(), 1u);
      // By hand: the highest item, or the largest p_grasp.
      std::size_t expected = 0;
      for (std::size_t k = 1; k < d.candidates[i].size(); ++k) {
        const auto z = [&](std::size_t j) { return d.states[i].items[j].position_m.z(); };
        const bool better = behaviour == BehaviourKind::GreedyHighest
                                ? z(k) > z(expected)
                                : d.candidates[i][k].p_grasp > d.candidates[i][expected].p_grasp;
        if (better) expected = k;
      }
      EXPECT_EQ(one[0].item_id, d.candidates[i][expected].item_id) << toString(behaviour) << " " << i;
      EXPECT_EQ(one[0].p_grasp, d.candidates[i][expected].p_grasp);
    }
  }
  EXPECT_TRUE(bootstrapCandidates(config, d.states[0], {}).empty());
  // A candidate on an item the state does not hold is refused, not bootstrapped on.
  std::vector<GraspAction> foreign = d.candidates[0];
  foreign[0].item_id = 99;
  EXPECT_THROW(bootstrapCandidates(config, d.states[0], foreign), std::invalid_argument);
  // The rule's bootstrap needs a rule.
  config.behaviour = BehaviourKind::Self;
  EXPECT_THROW(config.validate(), std::invalid_argument);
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
