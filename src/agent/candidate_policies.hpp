// The agent's policies behind one interface: oracles, baselines over the planner's candidates,
// and the DQN (ε-greedy or greedy), which scores the states of several workers in one pass.
#pragma once

#include "learner/baseline_policies.hpp"
#include "learner/dqn_agent.hpp"
#include "learner/oracle_policies.hpp"
#include "learner/q_features.hpp"
#include "mdp/pile_types.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace deepbin::agent {

/// The policy names deepbin_agent accepts (--policy).
extern const std::vector<std::string> kPolicyNames;

/// One planned grasp as the planner sends it (kind is always Grasp).
struct PlannedCandidate {
  GraspAction grasp;
  int grasp_index = -1;  // index into the item's grasp list
};

/// The decision of one step: the action and, for a planned grasp, its index in the item's
/// grasp list (sent along for the log).
struct Choice {
  GraspAction action;
  int grasp_index = -1;
};

/// One pending decision: a worker's state and the candidates planned for it.
struct Decision {
  const PileState* state = nullptr;
  const std::vector<PlannedCandidate>* candidates = nullptr;
};

/// A policy as the agent process sees it.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual bool needsCandidates() const = 0;
  virtual Choice choose(const PileState& state, const std::vector<PlannedCandidate>& candidates) = 0;
  /// Chooses for every decision (of different workers); errors[i] non-empty when decision i
  /// could not be made (its choice is then meaningless). Default: one choose() each.
  virtual void chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                          std::vector<std::string>& errors);
  std::uint64_t forwardPasses() const { return forward_passes_; }
  std::uint64_t batchedDecisions() const { return batched_decisions_; }
  std::size_t largestBatch() const { return largest_batch_; }

 protected:
  std::uint64_t forward_passes_ = 0;     // network evaluations (dqn)
  std::uint64_t batched_decisions_ = 0;  // decisions made in a forward pass shared with others
  std::size_t largest_batch_ = 0;        // most states in one forward pass
};

class OracleBoundPolicy : public Policy {
 public:
  explicit OracleBoundPolicy(OraclePolicy policy) : policy_(policy) {}
  bool needsCandidates() const override { return false; }
  Choice choose(const PileState& state, const std::vector<PlannedCandidate>&) override;

 private:
  OraclePolicy policy_;
};

class CandidateBaselinePolicy : public Policy {
 public:
  CandidateBaselinePolicy(BaselinePolicy policy, std::uint64_t seed) : policy_(policy), seed_(seed) {}
  bool needsCandidates() const override { return true; }
  /// Random draws come from a generator seeded by (seed, the state: episode, step, item ids and
  /// poses), so a choice does not depend on the order in which workers' states arrive.
  Choice choose(const PileState& state, const std::vector<PlannedCandidate>& candidates) override;

 private:
  BaselinePolicy policy_;
  std::uint64_t seed_;
};

/// ε-greedy (training) or greedy (evaluation) over the online network's q. Several pending
/// states (of different workers) are scored in one forward pass over all their candidates.
class DqnPolicy : public Policy {
 public:
  DqnPolicy(DqnAgent& agent, bool explore, std::uint64_t seed);
  bool needsCandidates() const override { return true; }
  Choice choose(const PileState& state, const std::vector<PlannedCandidate>& candidates) override;

  /// One decision: as choose() (DqnAgent::selectAction and its own ε draws, as with one
  /// worker). Several: ε draws from this policy's generator, then one forward pass of the
  /// online network over the candidates of every state that exploits.
  void chooseMany(const std::vector<Decision>& decisions, std::vector<Choice>& choices,
                  std::vector<std::string>& errors) override;

 private:
  DqnAgent& agent_;
  bool explore_;
  FeatureBuilder builder_;
  FeatureBatch batch_;
  Eigen::VectorXf q_;
  std::mt19937_64 rng_;  // ε draws of batched decisions (one decision uses DqnAgent's own)
};

/// An oracle or baseline policy by name (not dqn); `seed` is the run's --seed. Throws
/// std::invalid_argument for an unknown name.
std::unique_ptr<Policy> makeNonLearningPolicy(const std::string& name, std::uint64_t seed);

}  // namespace deepbin::agent
