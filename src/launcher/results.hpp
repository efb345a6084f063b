// What the launcher reads back from a run's folder, as typed structs (nlohmann-json): the
// agent's summary.json / train_summary.json and its progress lines. A missing file or field,
// or one of the wrong type, is an error naming the file and the field.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace deepbin::launcher {

/// The fields of DIR/summary.json (or train_summary.json) the launcher uses.
struct RunSummary {
  std::string policy;
  std::int64_t episodes = 0;
  double mean_return = 0.0;
  std::optional<double> ci95;  // null for a single episode
  std::int64_t seed = 0;
  std::string lcm_url;
  double wall_s = 0.0;
  std::int64_t steps_total = 0;
};

/// Reads `path`; throws LaunchError naming the file (and field) when it cannot.
RunSummary readRunSummary(const std::string& path);

/// One progress line of the agent (supervisor progress pipe).
struct AgentProgress {
  std::int64_t episodes_done = 0;
  std::int64_t episodes_wanted = 0;  // 0: training (by steps)
  std::int64_t steps_done = 0;
  std::int64_t steps_wanted = 0;     // 0: evaluation (by episodes)
  double running_return = 0.0;
  double elapsed_s = 0.0;
};

/// Parses one progress line; nothing (and no exception) for a malformed one.
std::optional<AgentProgress> parseAgentProgress(const std::string& line);

}  // namespace deepbin::launcher
