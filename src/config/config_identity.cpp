// Per-consumer config identities and the grasp database cache name (see config_identity.hpp).
#include "config/config_identity.hpp"

#include "config/toml_table.hpp"
#include "graspdb/cache_name.hpp"

namespace deepbin {

std::string graspDatabaseIdentity(const RunConfig& config) {
  const std::string tables = dumpRunConfigTables(config, [](std::string_view table) {
    return table == "gripper" || table == "grasps" || table == "catalog";
  });
  // The one key of another table: the crate's inner size decides which items fit
  // (runFitLimits), hence the catalog the database is built over.
  return tables + "\n[sim.crate]\ninner_size_m = " + config::tomlFloat(config.sim.crate.inner_size_m) + "\n";
}

std::string mdpIdentity(const RunConfig& config) {
  return dumpRunConfigTables(config, [](std::string_view table) { return table != "learner" && table != "metrics"; });
}

std::string graspdbCacheFileName(const std::string& catalog_dir, const RunConfig& config) {
  static const std::string defaults = graspDatabaseIdentity(RunConfig{});
  return graspdbCacheName(catalog_dir, graspDatabaseIdentity(config), defaults);
}

std::string graspdbCacheFileName(const std::string& catalog_dir, const std::string& config_path,
                                 const std::vector<std::string>& overrides) {
  return graspdbCacheFileName(catalog_dir, loadRunConfigWithOverrides(config_path, overrides));
}

RunConfig loadRunConfigWithOverrides(const std::string& path_or_empty, const std::vector<std::string>& overrides) {
  if (!path_or_empty.empty()) return loadRunConfig(path_or_empty, overrides);
  if (overrides.empty()) return RunConfig{};
  return parseRunConfig("", "--set", overrides);
}

}  // namespace deepbin
