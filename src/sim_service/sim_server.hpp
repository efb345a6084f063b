// The simulator process's protocol without any transport: serves one PileSim to agents.
// Pipeline: start() -> reset -> SIM_INFO + PILE_STATE -> onAction (decoded and validated; only
// this worker's current episode and step are executed, a re-sent action for the step just
// executed gets its result again, stale ones are ignored, malformed ones rejected with a
// reason) -> step -> STEP_RESULT -> next PILE_STATE (or the next episode's reset).
// tick() re-publishes the state after action_timeout_s without an action. What is to be sent
// goes to a SimOutbox; the time comes from a TimeSource (tests pass a hand-moved clock).
#pragma once

#include "sim/pile_sim.hpp"
#include "transport/messages.hpp"
#include "transport/process_control.hpp"

#include <deepbin/grasp_action_t.hpp>
#include <deepbin/pile_state_t.hpp>
#include <deepbin/sim_info_t.hpp>
#include <deepbin/step_result_t.hpp>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace deepbin::sim_service {

using Clock = std::chrono::steady_clock;
using StepKey = std::pair<std::int64_t, int>;  // (episode id, step index)

struct SimServerOptions {
  int worker_id = 0;
  std::uint64_t seed = 0;          // base seed; piles depend on (seed, worker id, episode id)
  std::string catalog_dir;         // reported in sim_info_t (what --replay loads); empty: built-in
  double action_timeout_s = 0.5;   // re-publish the state after this long without an action
  std::int64_t max_episodes = -1;  // < 0: unlimited
  std::int64_t first_episode = 0;  // id of the first episode
  // Fault injection (tests only): (episode id, step index) before whose action the physics is
  // made to explode; a step that does not simulate (a failed grasp) passes it to the next one.
  std::vector<StepKey> inject_explosions;
};

/// Where the server's messages go (the process: LCM channels; tests: a recording).
class SimOutbox {
 public:
  virtual ~SimOutbox() = default;
  virtual void publish(const deepbin::sim_info_t& info) = 0;
  virtual void publish(const deepbin::pile_state_t& state) = 0;
  virtual void publish(const deepbin::step_result_t& result) = 0;
};

/// What became of one received action.
enum class ActionOutcome {
  Executed,       // stepped; its STEP_RESULT (and the next state) published
  ResultResent,   // a re-send for the step just executed: its result published again
  Malformed,      // failed decoding or validation: not acted on
  ForeignWorker,  // for another worker (expected on a shared URL): not acted on
  Stale,          // an old or future episode/step: not acted on
  Invalid,        // well-formed but refused by the simulator (e.g. an item not in the crate)
};
const char* toString(ActionOutcome outcome);

struct ActionVerdict {
  ActionOutcome outcome = ActionOutcome::Executed;
  std::string reason;  // why it was not executed (empty for Executed and ResultResent)
};

struct SimServerCounts {
  std::int64_t steps_executed = 0, episodes_finished = 0, state_republished = 0, duplicates_answered = 0;
  double step_busy_s = 0.0, reset_busy_s = 0.0;  // time in PileSim::step / reset [s]
};

class SimServer {
 public:
  using TimeSource = std::function<Clock::time_point()>;

  /// `sim` and `outbox` must outlive the server; nothing is published before start().
  SimServer(PileSim& sim, SimServerOptions options, std::uint64_t catalog_hash, SimOutbox& outbox,
            TimeSource now = &Clock::now);

  /// Starts the first episode (resets the pile, publishes SIM_INFO and the first PILE_STATE).
  void start();
  /// One received ACTION message (its raw bytes): decoded and validated here.
  ActionVerdict onAction(const void* data, std::size_t size);
  /// Re-publishes the state after action_timeout_s of silence. False once the server is done:
  /// max_episodes finished and a grace period (for re-sent final actions) over.
  bool tick();
  /// The run's summary in the log (counts, rejections by kind, busy time); `why` it stops.
  void logSummary(const char* why) const;

  bool finished() const { return finished_; }
  const SimServerCounts& counts() const { return counts_; }
  /// Rejected or ignored actions by kind (e.g. "stale action ignored").
  const transport::RateLimitedLog& rejections() const { return log_; }
  const PileState& state() const { return sim_.state(); }
  std::uint64_t pileSeed() const { return pile_seed_; }

 private:
  void startEpisode(std::int64_t episode_id);
  void publishSimInfo(std::int64_t episode_id);
  void publishState();
  bool explosionDue(const StepKey& key);
  ActionVerdict execute(const deepbin::grasp_action_t& msg);
  void injectExplosion(const deepbin::grasp_action_t& msg);
  void finishEpisode(const deepbin::grasp_action_t& msg, const StepResult& result);
  ActionVerdict reject(ActionOutcome outcome, const std::string& kind, const std::string& text);
  double secondsSince(Clock::time_point t) const { return std::chrono::duration<double>(now_() - t).count(); }

  PileSim& sim_;
  SimServerOptions options_;
  std::uint64_t catalog_hash_;
  std::uint64_t pile_seed_;
  SimOutbox& outbox_;
  TimeSource now_;
  transport::ValidationLimits limits_;
  transport::RateLimitedLog log_;
  std::optional<deepbin::step_result_t> last_result_;
  std::optional<StepKey> explosion_carried_;  // fault injection passed on by a failed grasp
  Clock::time_point started_{}, last_state_publish_{}, finished_at_{};
  bool finished_ = false;
  SimServerCounts counts_;
};

}  // namespace deepbin::sim_service
