// deepbin_sim --replay: reads a run.lcmlog (lcm::LogFile, no network), re-executes every
// episode from its logged seed with the logged actions, and compares each pile state and
// step result with the logged one bit for bit; reports the first mismatch.
#pragma once

#include "transport/messages.hpp"

#include <deepbin/grasp_action_t.hpp>
#include <deepbin/pile_state_t.hpp>
#include <deepbin/sim_info_t.hpp>
#include <deepbin/step_result_t.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace deepbin {
struct RunConfig;  // config/run_config.hpp
}

namespace deepbin::replay {

/// Published before the first pile state of every episode (what --replay needs).
using transport::kSimInfoChannel;

using StepKey = std::pair<std::int64_t, int>;  // (episode, step)

/// One worker's logged traffic; for states and results the first copy (re-sends are copies).
struct LoggedWorker {
  std::optional<deepbin::sim_info_t> info;
  std::map<StepKey, deepbin::pile_state_t> states;
  std::map<StepKey, std::vector<deepbin::grasp_action_t>> actions;  // in log order
  std::map<StepKey, deepbin::step_result_t> results;
  std::int64_t duplicate_states = 0;
};

struct LoggedRun {
  std::map<int, LoggedWorker> workers;
  std::int64_t events = 0, undecodable = 0;
  bool truncated = false;
  std::string truncation;  // what is wrong at the end of the file
};

/// Thrown at the first difference between the replay and the log.
class ReplayMismatch : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads every event of the log (no network); a truncated or damaged end is reported in
/// LoggedRun::truncation, not thrown. Throws std::runtime_error for a missing or unreadable file.
LoggedRun readLog(const std::string& path);

/// Throws ReplayMismatch naming episode, step, item and field at the first difference.
void comparePileStates(const deepbin::pile_state_t& logged, const deepbin::pile_state_t& replayed);
/// Throws ReplayMismatch naming the field at the first difference of two step results.
void compareResults(const deepbin::step_result_t& logged, const deepbin::step_result_t& replayed);

/// Returns the process exit code: 0 when everything matched, 1 at a mismatch or a bad log.
/// `run_config` is the run's effective config (deepbin_sim --config; the log holds only items per
/// episode, seeds and catalog): it must be the recorded run's for the piles to be the same.
/// `only_episode`: re-execute only the episodes with this id (on every worker); 1 when the log
/// has none.
int replayLog(const std::string& path, const std::optional<std::string>& catalog_override,
              const deepbin::RunConfig& run_config, std::optional<std::int64_t> only_episode = std::nullopt);

}  // namespace deepbin::replay
