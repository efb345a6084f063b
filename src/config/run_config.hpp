// A run's configuration file (TOML): one table per library's config struct, every key
// optional (default = the struct's default), errors naming file:line:column, key and value.
#pragma once

#include "catalog/catalog.hpp"
#include "evaluation/robot_time_model.hpp"
#include "graspdb/grasp_database.hpp"
#include "gripper/gripper.hpp"
#include "learner/dqn_config.hpp"
#include "planner/candidate_planner.hpp"
#include "sim/sim_config.hpp"

#include <cstddef>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace deepbin {

/// A config file that cannot be used. what() is "<file>:<line>:<column>: [<table>] <key> =
/// <value>: <problem>" (line and column omitted when the key is not in the file).
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Everything a run is configured by. Tables of the file:
///   [sim] (SimConfig), [sim.crate] (CrateConfig), [gripper] (ParallelJawGripper),
///   [grasps] (GraspSamplingParams), [grasps.quality] (FerrariCannyParams),
///   [planner] (PlannerConfig), [planner.check] (GripperCheckConfig), [catalog] (ImportOptions).
/// Extension point: a new table is a member here plus a read and a write function in
/// run_config.cpp (see the comment above readAllTables there) using config/toml_table.hpp.
/// [learner]: the DQN's settings (seed Table 1 defaults) and the learning curve's window.
/// DqnConfig::gamma is not read here: the agent takes [sim] gamma.
/// [metrics] (RobotTimeModel): the simulated robot time per action phase behind robot_time_s
/// and picks_per_hour of the evaluations.
struct LearnerSettings {
  DqnConfig dqn;
  int running_average_episodes = 250;  // Table 1: running average over 250 episodes
};

struct RunConfig {
  SimConfig sim;
  ParallelJawGripper gripper;
  GraspSamplingParams grasps;
  PlannerConfig planner;
  ImportOptions catalog;
  LearnerSettings learner;
  RobotTimeModel metrics;
};

/// Config files larger than this are refused before parsing.
inline constexpr std::size_t kMaxConfigFileBytes = 1 << 20;

/// Reads and validates a config file (UTF-8 TOML; each struct's validate() runs). Throws
/// ConfigError for a missing/unreadable file, invalid UTF-8 (its line, column and byte offset),
/// a non-ASCII character outside comments and strings, TOML syntax errors, unknown tables or
/// keys, wrong value types, non-finite or unrepresentable numbers and values the structs'
/// validate() refuses.
/// `overrides`: "section.key=value" assignments (the command lines' --set, value in TOML
/// syntax, e.g. "sim.crate.inner_size_m=0.2", "planner.check.mode=\"seed_code\""), applied in order
/// to the parsed document before any table is read (config/config_override.hpp), so they are
/// validated exactly as the file's keys are; an error then names the overrides too.
RunConfig loadRunConfig(const std::filesystem::path& path, const std::vector<std::string>& overrides = {});

/// Same, for TOML text; `source_name` stands for the file name in error messages.
RunConfig parseRunConfig(std::string_view toml_text, const std::string& source_name,
                         const std::vector<std::string>& overrides = {});

/// The complete config as TOML: every table and every key with its value (no comments),
/// such that parseRunConfig(dumpRunConfig(c)) == c exactly (shortest round-trip decimals).
/// Throws ConfigError for a value TOML cannot hold (an unsigned seed >= 2^63).
std::string dumpRunConfig(const RunConfig& config);

/// The same dump restricted to the top-level tables `keep` accepts ("sim", "gripper",
/// "grasps", "planner", "catalog", "learner", "metrics"; a table's sub-tables come with it):
/// the canonical text behind the config identities (config/config_identity.hpp).
std::string dumpRunConfigTables(const RunConfig& config, const std::function<bool(std::string_view table)>& keep);

}  // namespace deepbin
