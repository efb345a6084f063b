// The dqn behind the Policy interface: ε-greedy (training) or greedy (evaluation) over the
// online network's q; several pending states (of different workers) are scored in one
// forward pass over all their candidates. With a baseline rule as the config's behaviour,
// training acts by that rule (ε-random besides) and the targets may bootstrap on its choices.
#pragma once

#include "learner/dqn_agent.hpp"
#include "learner/q_features.hpp"
#include "policy/policy.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace deepbin {

/// The baseline rule of a behaviour (Greedy, GreedyHighest); throws std::invalid_argument for Self.
BaselinePolicy baselineOf(BehaviourKind behaviour);
/// Index of the behaviour rule's choice among `candidates` (-1 when empty); throws like
/// chooseBaselineCandidate, and std::invalid_argument for Self.
int ruleChoice(BehaviourKind behaviour, const PileState& state, const std::vector<GraspAction>& candidates);

/// The next state's candidates a transition keeps for its TD target: all of them (bootstrap
/// max), or only the one the behaviour rule chooses in `next_state` (bootstrap behaviour; none
/// when there are none). Throws std::invalid_argument when a candidate is not in next_state.
std::vector<ActionFeatures> bootstrapCandidates(const DqnConfig& config, const PileState& next_state,
                                                const std::vector<GraspAction>& next_candidates);

class DqnPolicy final : public Policy {
 public:
  /// `seed` seeds the ε draws of batched decisions (see chooseMany).
  DqnPolicy(DqnAgent& agent, bool explore, std::uint64_t seed);
  bool needsPlanner() const override { return true; }
  /// DqnAgent::selectAction (its ε draws, when exploring, come from the agent's own generator
  /// as training's schedule does; `rng` is not drawn from). Exploring with a baseline rule as
  /// behaviour: the ε draw, else the rule's choice (no network evaluation).
  int choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64& rng) override;
  /// One decision: as choose(). Several: ε draws from this policy's generator, then one
  /// forward pass of the online network over the candidates of every state that exploits.
  void chooseMany(const std::vector<PolicyDecision>& decisions, std::vector<int>& choices,
                  std::vector<std::string>& errors) override;

 private:
  DqnAgent& agent_;
  bool explore_;
  FeatureBuilder builder_;
  FeatureBatch batch_;
  Eigen::VectorXf q_;
  std::mt19937_64 rng_;  // ε draws of batched decisions (one decision uses DqnAgent's own)
};

}  // namespace deepbin
