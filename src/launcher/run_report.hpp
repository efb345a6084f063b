// The main job's report (runs/<UTC time>/report.md): the policies' table and tests from
// compare.md/.json, each trained network against the criterion (above greedy_highest and the
// best other planning baseline by Welch's and the paired test), the trainings, the grasp
// database and the snapshots, filled from the results read back as JSON.
#pragma once

#include "launcher/launch_context.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace deepbin::launcher {

/// One of the run's trainings: `name` is its evaluation's folder (and label), `name`_train its own.
struct Training {
  std::int64_t seed = 0;
  std::string name;                   // "dqn" (one training) or "dqn_s<seed>"
  std::filesystem::path dir;          // the training's output folder
  std::string status = "not started";  // how it ended ("exit status 0", ...)
  bool ok = false;                    // exited with 0 and wrote its checkpoint
  long wait_s = 0;                    // how long the run waited for it
};

/// What the report says beyond what it reads from the run's folder.
struct ReportInput {
  std::filesystem::path run_dir;
  std::string episodes, seed, train_steps, config, graspdb_state;
  std::vector<Training> trainings;
  int ensemble = 5;                   // networks per training
  long weak_baseline_episodes = 100;  // lowest's and random's episodes at most
  long total_s = 0;
  std::vector<std::string> times;  // "policy seconds"
};

/// p one-tailed for "`a` > `b`" (Welch, paired) from compare.json's pairs, which list the
/// higher mean first: the other way round, the complement. `paired` is NaN when the two ran
/// other piles (no paired test).
struct Superiority {
  double welch = 1.0, paired = 1.0;
  bool found = false;
};

/// p one-tailed for "`a` > `b`" from compare.json (its labels); `found` false when no such pair.
Superiority superiority(const nlohmann::json& compare, const std::string& a, const std::string& b);

/// The criterion's table, one row per training (its evaluation folder is `Training::name`), and
/// how many meet it; empty when compare.json or one of greedy_highest, greedy and random is missing.
std::string criterionSection(const std::filesystem::path& run_dir, const std::vector<Training>& trainings);

/// Writes run_dir/report.md (atomically); throws LaunchError when it cannot.
void writeReport(const LaunchContext& context, const ReportInput& in);

/// The text of a file ("" when it cannot be read).
std::string readText(const std::filesystem::path& path);

}  // namespace deepbin::launcher
