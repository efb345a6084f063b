// One episode at a time, step by step, for an agent outside this library (the Python
// environment, python/): reset to a pile, the candidate actions of each state, a step by
// candidate index, the episode's record. EpisodeRunner::run drives its policies through it, so
// an agent choosing the same indices gets the same episode, bit for bit.
// Pipeline: reset -> candidates (planner, or one oracle removal per item) -> step(index) ->
// PileSim::step -> record -> candidates of the next state (unless done).
#pragma once

#include "evaluation/episode_stats.hpp"
#include "evaluation/robot_time_model.hpp"
#include "planner/candidate_planner.hpp"
#include "rollout/rollout_setup.hpp"
#include "sim/pile_sim.hpp"

#include <cstdint>
#include <optional>
#include <vector>

namespace deepbin {

/// Where a state's candidates come from.
enum class CandidateSource {
  Planner,  // CandidatePlanner::plan (heuristic search): collision-free grasps and pushes
  Oracle,   // one OracleRemove per item in the crate, in slot order (the bound policies, seed §3.5)
};

class BinPickingSession {
 public:
  /// Throws std::invalid_argument for a missing catalog/database or a bad config (as
  /// EpisodeRunner). The setup's catalog and database must outlive the session.
  explicit BinPickingSession(const RolloutSetup& setup);

  /// Starts episode `episode_id` of `seed` (PileSim::reset: same arguments, same pile) and
  /// computes its candidates.
  const PileState& reset(std::uint64_t seed, std::int64_t episode_id, CandidateSource source = CandidateSource::Planner);
  /// Starts an episode on exactly the given pile (PileSim::placeItems: no drop, no settle),
  /// for tests and constructed scenes; throws std::invalid_argument for an item id outside the
  /// catalog.
  const PileState& placePile(const std::vector<ItemPose>& items, std::int64_t episode_id,
                             CandidateSource source = CandidateSource::Planner);

  /// Executes candidate `index` of the current state, or, with index -1 when the state has no
  /// candidates, the NoCandidate action that ends the episode (seed §3.1). Then records the
  /// step and computes the next state's candidates unless the episode is over. Throws
  /// InvalidAction (nothing changes) for another index, or when no episode is running.
  const StepResult& step(int index);

  bool running() const { return started_ && !sim_.done(); }
  bool done() const { return sim_.done(); }
  const PileState& state() const { return sim_.state(); }
  /// The current state's candidates (empty once the episode is over).
  const std::vector<Candidate>& candidates() const { return candidates_; }
  /// The last step's result (empty before the first step of an episode).
  const std::optional<StepResult>& lastStep() const { return last_step_; }
  CandidateSource source() const { return source_; }
  int itemsAtStart() const { return items_at_start_; }
  /// Planner answers seen before each choice (Planner source only), as RolloutEpisode has them.
  const std::vector<int>& candidatesPerStep() const { return candidates_per_step_; }
  /// The episode so far; `wall_s` from the caller's clock.
  EpisodeRecord record(double wall_s) const;

  PileSim& sim() { return sim_; }
  const PileSim& sim() const { return sim_; }
  CandidatePlanner& planner() { return planner_; }

 private:
  void start(CandidateSource source);
  void refreshCandidates();

  PileSim sim_;
  CandidatePlanner planner_;
  RobotTimeModel time_model_;
  SearchMode search_;
  CandidateSource source_ = CandidateSource::Planner;
  bool started_ = false;
  int items_at_start_ = 0;
  std::optional<std::uint64_t> pile_seed_;  // reset's seed (none for a pile placed by hand)
  std::vector<Candidate> candidates_;
  std::vector<int> candidates_per_step_;
  std::optional<EpisodeAccumulator> accumulator_;
  std::optional<StepResult> last_step_;
};

}  // namespace deepbin
