// Everything the agent knows about one simulator (worker): its protocol position (last step
// acted on, the action in flight), its episode in progress, its open transition, its health.
#pragma once

#include "agent/candidate_policies.hpp"
#include "evaluation/episode_stats.hpp"
#include "learner/q_features.hpp"
#include "mdp/pile_types.hpp"

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <utility>
#include <vector>

namespace deepbin::agent {

using Clock = std::chrono::steady_clock;
using StepKey = std::pair<std::int64_t, int>;  // (episode id, step index)

/// The action sent for one step, kept until its result arrives (re-sent on silence).
struct PendingAction {
  StepKey key{-1, -1};
  GraspAction action;
  int grasp_index = -1;  // planned grasp: its index in the item's grasp list
};

/// A transition waiting for its next state (training).
struct OpenTransition {
  PileState state;
  ActionFeatures action;
  StepKey key{-1, -1};
  double reward = 0.0;
  bool has_result = false;
};

/// Nothing here is shared between workers, so their episodes never mix.
struct WorkerSession {
  int worker_id = 0;
  // Protocol.
  bool recording = false;
  std::optional<StepKey> last_acted;
  std::optional<PileState> latest_state;
  std::map<StepKey, std::vector<PlannedCandidate>> candidates;  // received, not yet used
  std::optional<Clock::time_point> waiting_since;  // waiting for the candidates of latest_state
  std::optional<PendingAction> pending;
  Clock::time_point pending_sent_at{}, pending_first_sent_at{}, episode_started_at{}, last_seen{}, first_seen{};
  std::optional<Clock::time_point> stale_since;  // step-0 states older than what we acted on keep coming
  std::optional<StepKey> unconfirmed_jump;        // a state that skipped ahead, seen once (confirmJump)
  bool queued = false;                            // in the agent's ready list
  // Episode and learning.
  std::optional<EpisodeAccumulator> episode;
  bool episode_done = false;
  StepKey expected_next{-1, -1};
  std::optional<OpenTransition> open;
  std::mt19937_64 policy_rng;             // the policy's draws in this worker's episode ...
  std::int64_t policy_rng_episode = -1;   // ... of this id (episodePolicyRng)
  // Health.
  bool healthy = true;
  bool revived = false;  // heard from again after being lost, no step completed since
  std::optional<std::int64_t> quota_cap;  // evaluation: episodes it may still record after being lost
  std::int64_t attempts = 0;  // steps that tried to remove an item (grasp or oracle removal)
  std::int64_t states = 0, steps = 0, episodes = 0, recorded = 0, discarded = 0, restarts = 0, lost = 0,
               resends = 0;
};

}  // namespace deepbin::agent
