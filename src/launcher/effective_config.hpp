// A command's effective run config: its --config file (or every default) with its --set
// overrides, validated in the launcher by the config library's own reader (the same path as a
// file's keys) and written as the canonical full dump to the run folder's config.toml, which
// every child of the command is then started with (--config), so the overrides reach them all.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace deepbin::launcher {

/// Writes `path` (its folder made) with dumpRunConfig of `config_file` (empty: every default)
/// with `sets` applied; returns `path` as a string. Throws LaunchError with the config
/// library's message (file, table, key, value, the known keys of an unknown one) for a bad
/// file or override, or when `path` cannot be written.
std::string writeEffectiveConfig(const std::filesystem::path& path, const std::string& config_file,
                                 const std::vector<std::string>& sets);

/// Checks `config_file` with `sets` without writing anything (LaunchError as above).
void checkEffectiveConfig(const std::string& config_file, const std::vector<std::string>& sets);

}  // namespace deepbin::launcher
