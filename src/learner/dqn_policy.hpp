// The dqn behind the Policy interface: ε-greedy (training) or greedy (evaluation) over the
// online network's q; several pending states (of different workers) are scored in one
// forward pass over all their candidates.
#pragma once

#include "learner/dqn_agent.hpp"
#include "learner/policy.hpp"
#include "learner/q_features.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace deepbin {

class DqnPolicy final : public Policy {
 public:
  /// `seed` seeds the ε draws of batched decisions (see chooseMany).
  DqnPolicy(DqnAgent& agent, bool explore, std::uint64_t seed);
  bool needsPlanner() const override { return true; }
  /// DqnAgent::selectAction (its ε draws, when exploring, come from the agent's own generator
  /// as training's schedule does; `rng` is not drawn from).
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
