// One agent serving its simulators (workers), without any transport: takes their pile states,
// candidates and step results as plain structs, keeps a session per worker (stale and
// duplicate messages ignored, silent workers marked lost and their unfinished episode
// discarded, restarted ones rejoining), decides ready workers together (one forward pass),
// learns and checkpoints (--train), and writes summary.json / episodes.csv at the end.
// The transport calls the on*() handlers, tick() in its loop, and sends what `send` is given.
#pragma once

#include "agent/agent_options.hpp"
#include "agent/candidate_policies.hpp"
#include "agent/worker_session.hpp"
#include "evaluation/episode_stats.hpp"
#include "learner/dqn_agent.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstdint>
#include <deque>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace deepbin::agent {

/// Adds the wall time of its scope to a busy-time counter [s].
class BusyScope {
 public:
  explicit BusyScope(double& busy_s) : busy_s_(busy_s), started_(Clock::now()) {}
  ~BusyScope() { busy_s_ += std::chrono::duration<double>(Clock::now() - started_).count(); }
  BusyScope(const BusyScope&) = delete;
  BusyScope& operator=(const BusyScope&) = delete;

 private:
  double& busy_s_;
  Clock::time_point started_;
};

class AgentCoordinator {
 public:
  /// Publishes the action for one step of worker `worker_id` (called again for a re-send).
  using ActionSender = std::function<void(int worker_id, const PendingAction& action)>;
  /// The time the coordinator goes by (tests pass a hand-moved clock).
  using TimeSource = std::function<Clock::time_point()>;
  /// How far the run is, after each recorded episode (for a launcher's progress display).
  struct Progress {
    std::int64_t episodes_done = 0;
    std::int64_t episodes_wanted = 0;  // 0 when training (it runs by steps)
    std::int64_t steps_done = 0;       // environment steps of the recorded episodes (training: the learner's)
    std::int64_t steps_wanted = 0;     // training: --steps; 0 for an evaluation
    double running_return = 0.0;       // training: the curve's running average; evaluation: the mean so far
    double elapsed_s = 0.0;            // since start()
  };
  using ProgressSink = std::function<void(const Progress&)>;

  /// `trainer` (may be null): the DqnAgent that learns from every transition (--train); with
  /// --resume, the curve rows up to its step are reloaded from the out folder.
  /// `expected_catalog_hash` 0: whatever the first state says. `lcm_url`: for the summary and logs.
  AgentCoordinator(const AgentOptions& options, std::string lcm_url, std::unique_ptr<Policy> policy,
                   ActionSender send, DqnAgent* trainer = nullptr, std::uint64_t expected_catalog_hash = 0,
                   TimeSource now = &Clock::now);

  bool needsCandidates() const { return policy_->needsPlanner(); }

  // Handlers of the three kinds of message (already decoded and validated).
  void onPileState(int worker_id, std::uint64_t catalog_hash, PileState state);
  void onCandidates(int worker_id, StepKey key, std::vector<PlannedCandidate> candidates);
  void onStepResult(int worker_id, StepKey key, const StepResult& result);
  /// A message that failed decoding or validation: counted and warned about, never acted on.
  void rejectMalformed(const std::string& what);
  /// Counts the scope's wall time as the agent's busy time (message handling).
  BusyScope measureBusy() { return BusyScope(busy_s_); }

  /// Called after each recorded episode (none by default).
  void setProgressSink(ProgressSink sink) { progress_sink_ = std::move(sink); }
  /// Marks the start of the run (the first-state timeout counts from here).
  void start();
  /// True when the episodes (or the training steps, or --max-wall-s) are done.
  bool finished() const;
  /// Workers whose state can be decided now (the transport should not wait for messages).
  bool hasReadyDecisions() const { return !ready_.empty(); }
  /// Decides the ready workers, re-sends unanswered actions, marks silent workers lost, logs
  /// health; an exit code (logged) when the run must stop with an error: 3 no state, 4 stall,
  /// 6 no candidates, 7 fatal (catalog mismatch, training error).
  std::optional<int> tick();
  /// The final save (training) and the outputs; call once after finished().
  void finish();

  // For the log and tests.
  std::size_t recordedEpisodes() const { return static_cast<std::size_t>(totals_.episodes()); }
  int episodesWanted() const { return options_.episodes; }
  const std::map<int, WorkerSession>& workers() const { return workers_; }
  /// The latest recorded episodes (at most kKeptRecords; every record went to episodes.csv as it
  /// happened, and into the running summary) and the worker of each.
  const std::deque<EpisodeRecord>& records() const { return recent_records_; }
  const std::deque<int>& recordWorkers() const { return recent_workers_; }
  const LearningCurve& curve() const { return curve_; }
  /// How many records records() holds at most: memory stays bounded over long runs.
  static constexpr std::size_t kKeptRecords = 256;
  /// How many steps' candidates a worker's session holds at most (those not yet decided).
  static constexpr std::size_t kCandidateSetsKept = 8;

 private:
  static std::chrono::duration<double> seconds(double s) { return std::chrono::duration<double>(s); }
  bool multiWorker() const { return options_.workers > 0; }
  std::string workerWords() const;
  bool anyWaitingForCandidates() const;
  std::int64_t quota(int id) const;
  WorkerSession* session(int id);
  /// onPileState's stages. The first state's catalog hash is the run's (checked against
  /// --catalog); false when the state is to be ignored (another catalog, not joinable yet).
  bool acceptCatalog(int worker_id, std::uint64_t catalog_hash, bool joinable);
  /// Starts recording the worker at a joinable state; false while it is not.
  bool startRecording(WorkerSession& w, int worker_id, StepKey key, bool joinable);
  /// An episode start from a worker we acted for: restarts the session when the simulator
  /// started over; false when the state is a stale copy to ignore (for now).
  bool checkEpisodeStart(WorkerSession& w, StepKey key, Clock::time_point now);
  /// False (the state is held) the first time a state skips ahead of the step after the one
  /// acted on and of the next episode's start; true for those, and for a held key that comes again.
  bool confirmJump(WorkerSession& w, StepKey key);
  /// onStepResult's last stage: a finished episode that counts, recorded and reported.
  void recordEpisode(WorkerSession& w, StepKey key, const StepResult& result, double wall_s);
  void markLost(WorkerSession& w, Clock::time_point now);
  void restartSession(WorkerSession& w, const char* why);
  void queueIfReady(WorkerSession& w);
  /// A worker's state about to be decided: its planned candidates, the policy's candidates
  /// (planned or oracle), then the policy's choice or why it could not choose.
  struct ReadyDecision {
    WorkerSession* w = nullptr;
    PileState state;
    std::vector<PlannedCandidate> planned;
    std::vector<GraspAction> candidates;
    int index = -1;
    std::string error;
  };
  void decideReady();
  std::vector<ReadyDecision> takeReadyDecisions();
  void beginStep(ReadyDecision& item);
  void chooseFor(std::vector<ReadyDecision>& items);
  void act(const ReadyDecision& item);
  void sendPending(WorkerSession& w);
  void completeOpenTransition(WorkerSession& w, const PileState& state, const std::vector<PlannedCandidate>& candidates);
  void observe(WorkerSession& w, bool has_next, const PileState& next_state, std::vector<GraspAction> next);
  void saveTraining();
  nlohmann::json healthJson() const;
  void logHealth() const;
  void writeOutputs(double wall_s, double process_wall_s);
  void warnRateLimited(const std::string& text);

  AgentOptions options_;
  std::string lcm_url_;
  std::unique_ptr<Policy> policy_;
  ActionSender send_;
  DqnAgent* trainer_ = nullptr;
  std::uint64_t expected_catalog_hash_ = 0;  // 0: whatever the first state says
  TimeSource now_;
  std::map<int, WorkerSession> workers_;     // by worker id
  std::vector<int> ready_;                   // workers whose latest state can be decided now
  std::string fatal_error_;  // set in a handler, acted on in tick()
  LearningCurve curve_;
  std::int64_t last_checkpoint_steps_ = 0;
  bool seen_any_state_ = false;
  bool seen_any_candidates_ = false;
  bool catalog_known_ = false;
  std::uint64_t catalog_hash_ = 0;
  std::optional<Clock::time_point> first_wait_;  // first wait for candidates
  Clock::time_point started_{}, first_state_at_{}, last_progress_{}, last_health_log_{};
  ProgressSink progress_sink_;
  std::int64_t recorded_steps_ = 0;           // steps of the recorded episodes (progress)
  EpisodeTotals totals_;                      // running summary of every recorded episode
  std::deque<EpisodeRecord> recent_records_;  // the latest kKeptRecords records
  std::deque<int> recent_workers_;            // worker of each of those
  std::unique_ptr<StreamedCsvFile> episodes_csv_;         // (train_)episodes.csv, a row per record as it happens
  std::unique_ptr<StreamedCsvFile> episode_workers_csv_;  // (train_)episode_workers.csv, likewise
  // curve_workers.csv (training): its first worker_rows_written_ rows are on disk (a resume's kept
  // rows and every save's); the rows recorded since the last save wait in pending_worker_rows_.
  std::size_t worker_rows_written_ = 0, worker_rows_total_ = 0;
  std::string pending_worker_rows_;
  double busy_s_ = 0.0;              // time in handlers, decisions and learning [s]
  std::uint64_t malformed_messages_ = 0;  // states, candidates, results that failed decoding or validation
  std::uint64_t warnings_ = 0, resends_ = 0, steps_seen_ = 0, no_candidate_steps_ = 0, states_while_waiting_ = 0;
  std::uint64_t jumps_held_ = 0;  // states skipping ahead of the protocol, held until they came again
  std::uint64_t attempts_seen_ = 0;
  std::uint64_t physics_failure_transitions_dropped_ = 0;  // training: steps the simulator blew up in
  bool replay_full_logged_ = false;
  std::vector<double> checkpoint_write_s_;                // training: wall time of each save [s]
  std::int64_t spare_quota_ = 0;  // evaluation: episodes of lost workers, recorded from any other
};

}  // namespace deepbin::agent
