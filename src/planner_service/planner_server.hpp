// The planner process's protocol without any transport: a PILE_STATE (raw bytes) -> decode +
// validate against the catalog and the crate's workspace (malformed, another worker's or
// another catalog's states are not answered; the
// reason is counted and logged, rate-limited) -> CandidatePlanner::plan -> the CANDIDATES
// reply, with the state's worker, episode and step ids, handed to a sender. A re-sent state
// (same worker, episode, step and contents) gets the same reply without planning again.
#pragma once

#include "planner/candidate_planner.hpp"
#include "transport/messages.hpp"
#include "transport/process_control.hpp"

#include <deepbin/grasp_candidates_t.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace deepbin::planner_service {

using Clock = std::chrono::steady_clock;

/// What became of one received pile state.
enum class StateOutcome {
  Planned,        // planned and answered
  ReplyResent,    // a re-sent state: the cached reply sent again
  Malformed,      // failed decoding or validation
  ForeignWorker,  // not the worker this planner serves (--worker-id)
  OtherCatalog,   // made from another catalog (its item ids would mean other items)
  Invalid,        // well-formed but refused by the planner
};

struct StateVerdict {
  StateOutcome outcome = StateOutcome::Planned;
  std::string reason;  // why it was not answered (empty for Planned and ReplyResent)
};

class PlannerServer {
 public:
  /// Sends one CANDIDATES reply.
  using CandidatesSender = std::function<void(const deepbin::grasp_candidates_t& reply)>;
  using TimeSource = std::function<Clock::time_point()>;

  /// `planner` must outlive the server. `worker_filter` < 0: answer every worker.
  PlannerServer(CandidatePlanner& planner, SearchMode mode, int worker_filter, int catalog_size,
                std::uint64_t catalog_hash, CandidatesSender send, TimeSource now = &Clock::now);

  /// One received PILE_STATE message (its raw bytes).
  StateVerdict onPileState(const void* data, std::size_t size);
  /// The run's summary in the log (states planned, median planning time, rejections, busy time).
  void logSummary() const;

  std::uint64_t planned() const { return planned_; }
  std::uint64_t answeredFromCache() const { return answered_from_cache_; }
  /// Rejected or ignored states by kind (e.g. "malformed pile state rejected").
  const transport::RateLimitedLog& rejections() const { return log_; }

 private:
  struct LastReply {
    std::int64_t episode_id = 0;
    int step_index = 0;
    std::uint64_t state_seed = 0;
    deepbin::grasp_candidates_t reply;
  };

  StateVerdict answer(const deepbin::pile_state_t& msg);
  StateVerdict reject(StateOutcome outcome, const std::string& kind, const std::string& text);
  void recordPlanTime(double plan_ms);
  void remember(int worker_id, LastReply reply);

  CandidatePlanner& planner_;
  SearchMode mode_;
  int worker_filter_;
  std::uint64_t catalog_hash_;
  CandidatesSender send_;
  TimeSource now_;
  Clock::time_point started_;
  transport::ValidationLimits limits_;
  transport::RateLimitedLog log_;
  std::map<int, LastReply> last_reply_;  // per worker, at most kRepliesKept workers
  static constexpr std::size_t kRepliesKept = 1024;
  static constexpr std::size_t kPlanTimesKept = 10000;
  std::vector<double> plan_ms_;  // planning times [ms] of the last kPlanTimesKept states (for the median)
  double busy_s_ = 0.0;          // wall time in the state handler (decode, plan, send) [s]
  std::uint64_t planned_ = 0, answered_from_cache_ = 0;
};

}  // namespace deepbin::planner_service
