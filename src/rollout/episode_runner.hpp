// In-process episodes: a PileSim, a CandidatePlanner and a policy in one loop, with no LCM.
// The same episode as the three processes give for the same seed, episode id and policy
// (the planner is a pure function of the state, the sim owns every random draw), so it is
// the fast path for experiments and benchmarks; runEpisodes spreads episodes over processes.
#pragma once

#include "evaluation/episode_stats.hpp"
#include "learner/dqn_agent.hpp"
#include "learner/dqn_policy.hpp"
#include "planner/candidate_planner.hpp"
#include "policy/baseline_policies.hpp"
#include "policy/oracle_policies.hpp"
#include "policy/policy.hpp"
#include "rollout/bin_picking_session.hpp"
#include "rollout/rollout_setup.hpp"
#include "sim/pile_sim.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace deepbin {

/// A named baseline or oracle policy (seed §3.5): random, greedy, greedy_highest, lowest,
/// highest; or dqn: a checkpoint's online network, greedy over its q (as `eval --policy dqn`).
struct RolloutPolicy {
  std::string name;
  std::string checkpoint;  // dqn only
  bool isDqn() const { return !checkpoint.empty(); }
  bool isOracle() const { return name == "lowest" || name == "highest"; }
};
/// Throws std::invalid_argument naming the value and the accepted names, and for dqn
/// without a checkpoint (or a checkpoint given to another policy). The checkpoint is
/// read when an episode runs (CheckpointError names the file and the problem).
RolloutPolicy parseRolloutPolicy(const std::string& name, const std::string& checkpoint = "");

/// What one episode looked like besides its return.
struct RolloutEpisode {
  EpisodeRecord record;
  std::vector<int> candidates_per_step;   // planner answers seen before each grasp choice
  int items_at_start = 0;
  int items_left = 0;                     // in the crate at the end
  int items_left_without_grasp_pose = 0;  // of those: no gripper pose in the approach cone fits their grasps
  int items_left_blocked_by_crate = 0;    // of those: no grasp free even alone in the crate (these included)
};

class EpisodeRunner {
 public:
  /// Throws std::invalid_argument for a missing catalog/database or a bad config.
  explicit EpisodeRunner(const RolloutSetup& setup);
  /// Runs episode `episode_id` of `seed` to its end on a BinPickingSession: the policy
  /// chooses a candidate index at each state through the Policy interface (the oracles among
  /// the session's oracle removals). The random policy draws from episodePolicyRng(seed,
  /// episode_id), as the agent process does for a worker of that pile seed.
  /// A dqn policy's checkpoint is loaded on first use (and again when the path changes);
  /// throws CheckpointError for a bad file or one trained on a catalog of another size.
  RolloutEpisode run(const RolloutPolicy& policy, std::uint64_t seed, std::int64_t episode_id);
  PileSim& sim() { return session_.sim(); }
  CandidatePlanner& planner() { return session_.planner(); }
  BinPickingSession& session() { return session_; }

 private:
  DqnAgent& agentFor(const std::string& checkpoint);
  Policy& policyFor(const RolloutPolicy& policy, std::uint64_t seed);

  BinPickingSession session_;
  std::unique_ptr<DqnAgent> agent_;
  std::string agent_checkpoint_;
  std::unique_ptr<Policy> policy_;  // of policy_name_ (a dqn one over agent_)
  std::string policy_name_;
};

/// Episodes first_episode .. first_episode + count - 1 on `workers` forked processes (0 = one
/// per core; ODE's random generator is process-global, so threads would break determinism),
/// each with its own simulator and planner; results in episode order, the same whatever the
/// worker count. Throws std::runtime_error naming the worker when one fails.
std::vector<RolloutEpisode> runEpisodes(const RolloutSetup& setup, const RolloutPolicy& policy, std::uint64_t seed,
                                        std::int64_t first_episode, int count, int workers = 0);

}  // namespace deepbin
