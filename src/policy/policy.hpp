// One policy interface for the agent process and the in-process rollouts: a choice among a
// state's candidates (the planner's, or one oracle removal per item), random draws only from
// the episode's generator that the caller owns, and a batched form for several workers'
// states (the dqn scores them in one forward pass). The oracles and the baselines live here
// (deepbin_policy); the dqn in learner/dqn_policy.hpp (deepbin_learner, which depends on this).
#pragma once

#include "mdp/pile_types.hpp"
#include "policy/baseline_policies.hpp"
#include "policy/oracle_policies.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace deepbin {

/// The generator of a policy's random draws in episode `episode_id` of the pile seed `seed`
/// (the seed PileSim::reset gets): a function of the two only, so the random policy draws
/// the same on every path that shows it the same candidates.
std::mt19937_64 episodePolicyRng(std::uint64_t seed, std::int64_t episode_id);

/// The candidates of the bound policies (lowest, highest): one OracleRemove per item of the
/// state, in slot order.
std::vector<GraspAction> oracleCandidates(const PileState& state);

/// One pending choice: a state, its candidates and the generator of its episode.
struct PolicyDecision {
  const PileState* state = nullptr;
  const std::vector<GraspAction>* candidates = nullptr;
  std::mt19937_64* rng = nullptr;
};

class Policy {
 public:
  virtual ~Policy() = default;
  /// True: the candidates are the planner's; false: oracleCandidates(state) (no planner).
  virtual bool needsPlanner() const = 0;
  /// Index into `candidates` of the choice, or -1 when there is none (the NoCandidate step
  /// that ends the episode). Random draws come from `rng` only. Throws
  /// std::invalid_argument when the candidates do not fit the state.
  virtual int choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64& rng) = 0;
  /// One choice per decision (of different workers, in any order); errors[i] non-empty when
  /// decision i could not be made (choices[i] is then -1). Default: one choose() each.
  virtual void chooseMany(const std::vector<PolicyDecision>& decisions, std::vector<int>& choices,
                          std::vector<std::string>& errors);

  std::uint64_t forwardPasses() const { return forward_passes_; }
  std::uint64_t batchedDecisions() const { return batched_decisions_; }
  std::size_t largestBatch() const { return largest_batch_; }

 protected:
  std::uint64_t forward_passes_ = 0;     // network evaluations (dqn)
  std::uint64_t batched_decisions_ = 0;  // decisions made in a forward pass shared with others
  std::size_t largest_batch_ = 0;        // most states in one forward pass
};

/// lowest / highest: the candidate removing chooseOracleSlot's item.
class OracleBoundPolicy final : public Policy {
 public:
  explicit OracleBoundPolicy(OraclePolicy policy) : policy_(policy) {}
  bool needsPlanner() const override { return false; }
  int choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64& rng) override;

 private:
  OraclePolicy policy_;
};

/// random / greedy / greedy_highest over the planner's candidates (chooseBaselineCandidate).
class BaselineCandidatePolicy final : public Policy {
 public:
  explicit BaselineCandidatePolicy(BaselinePolicy policy) : policy_(policy) {}
  bool needsPlanner() const override { return true; }
  int choose(const PileState& state, const std::vector<GraspAction>& candidates, std::mt19937_64& rng) override;

 private:
  BaselinePolicy policy_;
};

/// True for lowest, highest, random, greedy and greedy_highest.
bool isNonLearningPolicyName(const std::string& name);
/// The oracle or baseline of that name; throws std::invalid_argument naming it otherwise.
std::unique_ptr<Policy> makeNonLearningPolicy(const std::string& name);

}  // namespace deepbin
