// Config identities: for each consumer, the canonical text (dumpRunConfigTables of the parsed
// config) of the tables that consumer depends on, so that two configs are "the same" for it
// exactly when those values are equal, whatever their comments, layout, key order or the
// tables it ignores. No TOML text is looked at.
//   grasp database: [gripper], [grasps] (with [grasps.quality]) and [catalog] (the import
//     options behind the catalog's meshes and masses): what buildGraspDatabase and
//     graspDatabaseKey read; and [sim.crate] inner_size_m, which decides the items that fit
//     (runFitLimits) and so the catalog it is built over. Any other [sim] key, [planner],
//     [learner] or [metrics] change shares the default's cache file.
//   MDP (compare's "same piles and candidates"): every table but [learner] (the DQN's settings)
//     and [metrics] (the robot time model, bookkeeping applied to recorded episodes); a new
//     table joins the MDP identity unless it is added to the exclusions here.
// graspdbCacheFileName lives here rather than in graspdb/ because config depends on graspdb.
#pragma once

#include "config/run_config.hpp"

#include <string>
#include <vector>

namespace deepbin {

/// Canonical TOML of the tables the grasp database depends on.
std::string graspDatabaseIdentity(const RunConfig& config);

/// Canonical TOML of the tables that define the MDP (all but [learner] and [metrics]).
std::string mdpIdentity(const RunConfig& config);

/// The grasp database cache file's name (graspdb/cache_name.hpp) for `catalog_dir` (empty:
/// built-in) and `config`: "-config<cksum>" only when graspDatabaseIdentity differs from the
/// defaults' (RunConfig{}, which configs/default.toml equals: tests/config checks it).
std::string graspdbCacheFileName(const std::string& catalog_dir, const RunConfig& config);

/// Same for a config file (empty: every default) with `overrides` (--set) applied. Throws
/// ConfigError for a bad config or override, std::runtime_error for a bad catalog folder.
std::string graspdbCacheFileName(const std::string& catalog_dir, const std::string& config_path,
                                 const std::vector<std::string>& overrides = {});

/// The config of `--config FILE --set ...`: the file (empty: every default, errors then
/// naming "--set") with the overrides applied, validated as a file is.
RunConfig loadRunConfigWithOverrides(const std::string& path_or_empty, const std::vector<std::string>& overrides);

}  // namespace deepbin
